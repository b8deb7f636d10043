// The protocol glue of the firmware core (docs/protocol.md): bytes from the
// host → commands to the GripperCore with ack/nack; core events and periodic
// telemetry → frames to the host. Every valid frame is a heartbeat.
// Minimal: hello, start_grasp, stop, open; the rest (parameters, table
// upload, HIL pair) is answered with nack "unsupported" for now.
#pragma once

#include <cstddef>
#include <cstdint>

#include "ropegrip/firmware/core/gripper_core.hpp"
#include "ropegrip/firmware/core/hal.hpp"
#include "ropegrip/protocol/framing.hpp"
#include "ropegrip/protocol/messages.hpp"

namespace ropegrip::firmware::core {

inline constexpr char kFirmwareVersion[] = "ropegrip-0.1.0";

class CoreLink {
 public:
  // telemetry_every_ticks: one telemetry frame per that many calls of
  // after_tick() (0: none).
  CoreLink(GripperCore& core, SerialPort& port, std::uint16_t telemetry_every_ticks = 10);
  // Takes up to max_bytes received bytes and handles the frames they complete.
  void poll(int max_bytes = 64);
  // After GripperCore::tick(): sends the pending events and, when due, telemetry.
  void after_tick(std::uint32_t now_us);
  const protocol::DecoderCounters& counters() const { return decoder_.counters(); }
  std::uint32_t tx_failures() const { return tx_failures_; }

 private:
  void handle(const protocol::Frame& frame);
  void send_ack(std::uint16_t sequence);
  void send_nack(std::uint16_t sequence, protocol::NackReason reason);
  void send_result(std::uint16_t sequence, CommandResult result);
  template <class Message>
  void send(const Message& message);

  GripperCore& core_;
  SerialPort& port_;
  std::uint16_t telemetry_every_;
  std::uint16_t ticks_to_telemetry_ = 0;
  std::uint16_t tx_sequence_ = 0;
  std::uint32_t tx_failures_ = 0;
  std::uint8_t rx_buffer_[protocol::kMaxPayloadBytes] = {};
  protocol::FrameDecoder decoder_;
  std::uint8_t tx_buffer_[protocol::kMaxFrameBytes] = {};
};

}  // namespace ropegrip::firmware::core
