#include "ropegrip/firmware/core/core_link.hpp"

#include <cmath>

namespace ropegrip::firmware::core {

namespace p = ropegrip::protocol;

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

CoreLink::CoreLink(GripperCore& core, SerialPort& port, std::uint16_t telemetry_every_ticks,
                   TableUpload upload, HilSink* hil)
    : core_(core),
      port_(port),
      telemetry_every_(telemetry_every_ticks),
      upload_(upload),
      hil_(hil),
      decoder_(rx_buffer_, sizeof rx_buffer_) {
  if (upload_.store == nullptr || upload_.staging == nullptr || upload_.active == nullptr)
    upload_ = {};
}

void CoreLink::send_hello() {
  p::Hello out;
  for (std::size_t i = 0; i + 1 < sizeof kFirmwareVersion; ++i)
    out.firmware_version[i] = kFirmwareVersion[i];
  out.capabilities = p::kCapabilityModelMethod;
  if (upload_.store != nullptr) out.capabilities |= p::kCapabilityTableUpload;
  if (hil_ != nullptr) out.capabilities |= p::kCapabilityHil;
  send(out);
}

template <class Message>
bool CoreLink::decode_or_nack(const p::Frame& frame, Message* out) {
  if (p::decode_message(frame, out) == p::Status::kOk) return true;
  send_nack(frame.header.sequence, p::NackReason::kBadValue);
  return false;
}

bool CoreLink::drive_still_or_nack(std::uint16_t sequence) {
  // Tables change only while the drive is still: idle or in fault.
  if (core_.state() == State::kIdle || core_.state() == State::kFault) return true;
  send_nack(sequence, p::NackReason::kWrongState);
  return false;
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

namespace {

// Frames only a host sends (docs/protocol.md §4, direction H or both). A
// device's own types coming back (a loopback, a half-duplex line, another
// device) prove nothing about a host, and neither do the plant's samples.
bool from_a_host(p::MessageType type) {
  switch (type) {
    case p::MessageType::kHello:
    case p::MessageType::kStartGrasp:
    case p::MessageType::kStop:
    case p::MessageType::kOpen:
    case p::MessageType::kGetParam:
    case p::MessageType::kSetParam:
    case p::MessageType::kTableChunk:
    case p::MessageType::kTableCommit:
    case p::MessageType::kClearFault:
    case p::MessageType::kAck:
    case p::MessageType::kNack:
      return true;
    default:
      return false;
  }
}

}  // namespace

void CoreLink::handle(const p::Frame& frame) {
  const std::uint16_t seq = frame.header.sequence;
  if (frame.header.type == p::MessageType::kHello) {
    p::Hello in;
    if (!decode_or_nack(frame, &in)) return;
    // A hello with capabilities is a device's (ours echoed, or another's):
    // answering it would ping-pong hellos over a loopback. A host's has none.
    if (in.capabilities != 0) return;
    if (in.protocol_version != p::kProtocolVersion) {
      send_nack(seq, p::NackReason::kBadValue);
      return;
    }
    core_.heartbeat();
    decoder_.restart_sequence(seq);  // the host (re)started at this number
    send_hello();
    return;
  }
  if (from_a_host(frame.header.type)) core_.heartbeat();
  switch (frame.header.type) {
    case p::MessageType::kHello:  // above
      return;
    case p::MessageType::kStartGrasp: {
      p::StartGrasp m;
      if (!decode_or_nack(frame, &m)) return;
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
    case p::MessageType::kClearFault:
      send_result(seq, core_.clear_fault());
      return;
    case p::MessageType::kGetParam:
    case p::MessageType::kSetParam:
      handle_param(frame);
      return;
    case p::MessageType::kTableChunk:
      if (upload_.store == nullptr) break;
      handle_chunk(frame);
      return;
    case p::MessageType::kTableCommit:
      if (upload_.store == nullptr) break;
      handle_commit(frame);
      return;
    case p::MessageType::kHilSensorSample: {
      if (hil_ == nullptr) break;
      p::HilSensorSample m;
      if (!decode_or_nack(frame, &m)) return;
      hil_->on_sensor_sample(m);  // lock-step: answered by the next step position, not an ack
      return;
    }
    case p::MessageType::kAck:
    case p::MessageType::kNack:
      return;  // the host's answers need no answer
    default:
      break;
  }
  send_nack(seq, p::NackReason::kUnsupported);
}

void CoreLink::send_param_result(std::uint16_t sequence, std::uint16_t id, ParamResult result) {
  switch (result) {
    case ParamResult::kOk: {
      p::ParamValue v;
      v.param_id = id;
      if (static_cast<ParamId>(id) == ParamId::kTelemetryEveryTicks) {
        v.value = telemetry_every_;
      } else if (core_.get_param(id, &v.value) != ParamResult::kOk) {
        send_nack(sequence, p::NackReason::kUnknownParam);
        return;
      }
      send(v);
      return;
    }
    case ParamResult::kUnknown:
      send_nack(sequence, p::NackReason::kUnknownParam);
      return;
    case ParamResult::kBadValue:
    case ParamResult::kReadOnly:
      send_nack(sequence, p::NackReason::kBadValue);
      return;
    case ParamResult::kWrongState:
      send_nack(sequence, p::NackReason::kWrongState);
      return;
  }
}

void CoreLink::handle_param(const p::Frame& frame) {
  const std::uint16_t seq = frame.header.sequence;
  if (frame.header.type == p::MessageType::kGetParam) {
    p::GetParam m;
    if (!decode_or_nack(frame, &m)) return;
    const ParamInfo* info = find_param(m.param_id);
    send_param_result(seq, m.param_id, info ? ParamResult::kOk : ParamResult::kUnknown);
    return;
  }
  p::SetParam m;
  if (!decode_or_nack(frame, &m)) return;
  // The link's own telemetry period: in any state (it changes what the
  // device sends, not what it does; docs/protocol.md §4).
  if (static_cast<ParamId>(m.param_id) == ParamId::kTelemetryEveryTicks) {
    const ParamInfo* info = find_param(m.param_id);
    if (info == nullptr || m.value < info->min || m.value > info->max ||
        std::floor(m.value) != m.value) {
      send_nack(seq, p::NackReason::kBadValue);
      return;
    }
    telemetry_every_ = static_cast<std::uint16_t>(m.value);
    ticks_to_telemetry_ = 0;
    send_param_result(seq, m.param_id, ParamResult::kOk);
    return;
  }
  send_param_result(seq, m.param_id, core_.set_param(m.param_id, m.value));
}

void CoreLink::handle_chunk(const p::Frame& frame) {
  const std::uint16_t seq = frame.header.sequence;
  p::TableChunk m;
  if (!decode_or_nack(frame, &m)) return;
  if (!drive_still_or_nack(seq)) return;
  if (m.offset == 0) {
    // A first chunk (re)starts the upload; the tables in use stay as they are.
    upload_total_ = 0;
    upload_next_ = 0;
    if (m.total_bytes > upload_.store->capacity() || !upload_.store->begin(m.total_bytes)) {
      send_nack(seq, p::NackReason::kTableInvalid);
      return;
    }
    upload_total_ = m.total_bytes;
  } else if (upload_total_ == 0 || m.total_bytes != upload_total_ || m.offset != upload_next_) {
    send_nack(seq, p::NackReason::kTableOutOfOrder);  // the host resends from upload_next_
    return;
  }
  if (!upload_.store->write(m.offset, m.data.data(), m.data_bytes)) {
    upload_total_ = 0;
    send_nack(seq, p::NackReason::kTableInvalid);
    return;
  }
  upload_next_ = m.offset + m.data_bytes;
  send_ack(seq);
}

void CoreLink::handle_commit(const p::Frame& frame) {
  const std::uint16_t seq = frame.header.sequence;
  p::TableCommit m;
  if (!decode_or_nack(frame, &m)) return;
  if (!drive_still_or_nack(seq)) return;
  const bool complete = upload_total_ != 0 && m.total_bytes == upload_total_ &&
                        upload_next_ == upload_total_ && upload_.store->finish();
  upload_total_ = 0;  // one commit per upload, valid or not
  // Checked into the staging copy alone; kept for the next boot (the
  // store's commit) and only then put to use, so that a refusal or a store
  // that cannot keep it changes nothing.
  if (!complete || sensing::crc32(upload_.store->data(), m.total_bytes) != m.crc32 ||
      sensing::parse_tables(upload_.store->data(), m.total_bytes, upload_.staging, upload_.staging)
              .status != sensing::TablesStatus::kOk ||
      !upload_.store->commit()) {
    send_nack(seq, p::NackReason::kTableInvalid);
    return;
  }
  *upload_.active = *upload_.staging;
  send_result(seq, core_.tables_replaced());
}

bool CoreLink::after_tick(std::uint32_t now_us) {
  Event e;
  while (core_.pop_event(&e)) {
    p::Event m;
    m.kind = static_cast<p::EventKind>(e.kind);
    m.finger = e.finger;
    m.code = e.code;
    m.time_us = e.time_us;
    send(m);
  }
  if (telemetry_every_ == 0) return false;
  if (ticks_to_telemetry_ > 0) {
    --ticks_to_telemetry_;
    return false;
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
    if (r.contact && r.object.levels > 0) {
      f.flags |= p::kFingerFlagObject;
      f.object_compliance_mm_per_n = r.object.compliance_mm_per_n;
      f.object_sigma_mm_per_n = r.object.sigma_mm_per_n;
    }
    if (core_.state() == State::kFault &&
        (core_.fault() == FaultCode::kAdcOutOfRange || core_.fault() == FaultCode::kSensorStuck))
      f.flags |= p::kFingerFlagSensorFault;
  }
  send(t);
  return true;
}

template void CoreLink::send(const p::HilStepPosition&);
template void CoreLink::send(const p::PlantTruth&);

}  // namespace ropegrip::firmware::core
