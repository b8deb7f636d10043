#include "ropegrip/firmware/core/core_link.hpp"

#include <cmath>

namespace ropegrip::firmware::core {

namespace p = ropegrip::protocol;

CoreLink::CoreLink(GripperCore& core, SerialPort& port, std::uint16_t telemetry_every_ticks)
    : core_(core),
      port_(port),
      telemetry_every_(telemetry_every_ticks),
      decoder_(rx_buffer_, sizeof rx_buffer_) {}

template <class Message>
void CoreLink::send(const Message& message) {
  const p::EncodeResult r = p::encode_message(message, tx_sequence_, tx_buffer_, sizeof tx_buffer_);
  if (r.status != p::Status::kOk) {
    ++tx_failures_;
    return;
  }
  ++tx_sequence_;
  port_.write(tx_buffer_, r.size);
}

void CoreLink::send_ack(std::uint16_t sequence) {
  p::Ack ack;
  ack.acked_sequence = sequence;
  send(ack);
}

void CoreLink::send_nack(std::uint16_t sequence, p::NackReason reason) {
  p::Nack nack;
  nack.nacked_sequence = sequence;
  nack.reason = reason;
  send(nack);
}

void CoreLink::send_result(std::uint16_t sequence, CommandResult result) {
  switch (result) {
    case CommandResult::kOk:
      send_ack(sequence);
      return;
    case CommandResult::kBadValue:
      send_nack(sequence, p::NackReason::kBadValue);
      return;
    case CommandResult::kWrongState:
      send_nack(sequence, p::NackReason::kWrongState);
      return;
  }
}

void CoreLink::poll(int max_bytes) {
  std::uint8_t byte = 0;
  for (int i = 0; i < max_bytes && port_.read_byte(&byte); ++i) {
    if (decoder_.push(byte) == p::Status::kFrame) handle(decoder_.frame());
  }
}

void CoreLink::handle(const p::Frame& frame) {
  core_.heartbeat();
  const std::uint16_t seq = frame.header.sequence;
  switch (frame.header.type) {
    case p::MessageType::kHello: {
      p::Hello in;
      if (p::decode_message(frame, &in) != p::Status::kOk) {
        send_nack(seq, p::NackReason::kBadValue);
        return;
      }
      decoder_.restart_sequence();
      p::Hello out;
      for (std::size_t i = 0; i + 1 < sizeof kFirmwareVersion; ++i)
        out.firmware_version[i] = kFirmwareVersion[i];
      out.capabilities = p::kCapabilityModelMethod;
      send(out);
      return;
    }
    case p::MessageType::kStartGrasp: {
      p::StartGrasp m;
      if (p::decode_message(frame, &m) != p::Status::kOk) {
        send_nack(seq, p::NackReason::kBadValue);
        return;
      }
      const sensing::SensingTables* t = core_.tables();
      const float speed = t ? m.speed_mm_per_s * t->microsteps_per_mm : 0.0f;
      send_result(seq, core_.start_grasp(static_cast<GraspMode>(m.mode), m.target_microsteps,
                                         m.force_limit_n, std::isfinite(speed) ? speed : -1.0f));
      return;
    }
    case p::MessageType::kStop:
      send_result(seq, core_.stop());
      return;
    case p::MessageType::kOpen:
      send_result(seq, core_.open());
      return;
    case p::MessageType::kAck:
    case p::MessageType::kNack:
      return;  // the host's answers need no answer
    default:
      send_nack(seq, p::NackReason::kUnsupported);
      return;
  }
}

void CoreLink::after_tick(std::uint32_t now_us) {
  Event e;
  while (core_.pop_event(&e)) {
    p::Event m;
    m.kind = static_cast<p::EventKind>(e.kind);
    m.finger = e.finger;
    m.code = e.code;
    m.time_us = e.time_us;
    send(m);
  }
  if (telemetry_every_ == 0) return;
  if (ticks_to_telemetry_ > 0) {
    --ticks_to_telemetry_;
    return;
  }
  ticks_to_telemetry_ = static_cast<std::uint16_t>(telemetry_every_ - 1);
  p::Telemetry t;
  t.time_us = now_us;
  t.state = static_cast<p::GripperState>(core_.state());
  t.microsteps = core_.position();
  for (int i = 0; i < kFingerCount; ++i) {
    const sensing::FingerReadout& r = core_.sensing().finger(i);
    p::FingerTelemetry& f = t.fingers[static_cast<std::size_t>(i)];
    f.adc_code = core_.adc_codes()[i];
    f.contact = r.contact ? 1 : 0;
    f.node = r.contact ? r.model.node_id : 0;
    f.position_mm = r.contact ? r.model.position_s_mm : 0.0f;
    f.force_n = r.contact ? r.model.force_n : 0.0f;
    f.confidence = r.contact ? r.model.confidence : 0.0f;
    if (r.moment == sensing::GraspMoment::kComplete) f.flags |= p::kFingerFlagComplete;
    if (core_.state() == State::kFault &&
        (core_.fault() == FaultCode::kAdcOutOfRange || core_.fault() == FaultCode::kSensorStuck))
      f.flags |= p::kFingerFlagSensorFault;
  }
  send(t);
}

}  // namespace ropegrip::firmware::core
