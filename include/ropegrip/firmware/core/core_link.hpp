// The protocol glue of the firmware core (docs/protocol.md): bytes from the
// host → commands to the GripperCore with ack/nack; core events and periodic
// telemetry → frames to the host. Every valid frame from the host (not the
// HIL plant's samples) is a heartbeat.
// Handles hello, start_grasp, stop, open, clear_fault, get/set_param, the
// chunked table upload (when the port gives it somewhere to assemble the
// blob) and, for the emulated run, hil_sensor_sample (handed to the port).
#pragma once

#include <cstddef>
#include <cstdint>

#include "ropegrip/firmware/core/gripper_core.hpp"
#include "ropegrip/firmware/core/hal.hpp"
#include "ropegrip/protocol/framing.hpp"
#include "ropegrip/protocol/messages.hpp"

namespace ropegrip::firmware::core {

inline constexpr char kFirmwareVersion[] = "ropegrip-0.1.0";

// Where an upload goes: the blob is assembled in `store`, parsed into
// `staging` and, only if every check passes, copied into `active` (the
// tables the core runs on).
struct TableUpload {
  TableStore* store = nullptr;
  sensing::SensingTables* staging = nullptr;
  sensing::SensingTables* active = nullptr;
};

// The emulated port's plant input (hil_sensor_sample frames).
class HilSink {
 public:
  virtual void on_sensor_sample(const protocol::HilSensorSample& sample) = 0;

 protected:
  ~HilSink() = default;
};

class CoreLink {
 public:
  // telemetry_every_ticks: one telemetry frame per that many calls of
  // after_tick() (0: none). Without an upload (store null) table frames are
  // answered "unsupported"; without a HIL sink, hil frames are.
  CoreLink(GripperCore& core, SerialPort& port, std::uint16_t telemetry_every_ticks = 10,
           TableUpload upload = {}, HilSink* hil = nullptr);
  // Takes up to max_bytes received bytes and handles the frames they complete.
  // 256 bytes per call outpaces 921600 baud (92 bytes per 1 ms tick).
  void poll(int max_bytes = 256);
  // After GripperCore::tick(): sends the pending events and, when due,
  // telemetry; true if a telemetry frame went out.
  bool after_tick(std::uint32_t now_us);
  const protocol::DecoderCounters& counters() const { return decoder_.counters(); }
  std::uint32_t tx_failures() const { return tx_failures_; }
  std::uint16_t telemetry_every() const { return telemetry_every_; }
  // Sends this device's hello unprompted: a port's ready banner once its
  // line is up (the same frame that answers the host's hello).
  void send_hello();
  // Sends one frame now (the port's own messages, e.g. hil_step_position).
  template <class Message>
  void send(const Message& message);

 private:
  void handle(const protocol::Frame& frame);
  void handle_param(const protocol::Frame& frame);
  void handle_chunk(const protocol::Frame& frame);
  void handle_commit(const protocol::Frame& frame);
  void send_param_result(std::uint16_t sequence, std::uint16_t id, ParamResult result);
  // Decodes the frame's message, or answers nack "bad value" and returns false.
  template <class Message>
  bool decode_or_nack(const protocol::Frame& frame, Message* out);
  // True while idle or in fault; else answers nack "wrong state".
  bool drive_still_or_nack(std::uint16_t sequence);
  void send_ack(std::uint16_t sequence);
  void send_nack(std::uint16_t sequence, protocol::NackReason reason);
  void send_result(std::uint16_t sequence, CommandResult result);

  GripperCore& core_;
  SerialPort& port_;
  std::uint16_t telemetry_every_;
  std::uint16_t ticks_to_telemetry_ = 0;
  std::uint16_t tx_sequence_ = 0;
  std::uint32_t tx_failures_ = 0;
  TableUpload upload_;
  HilSink* hil_ = nullptr;
  std::uint32_t upload_total_ = 0;  // 0: no upload in progress
  std::uint32_t upload_next_ = 0;   // offset the next chunk must have
  std::uint8_t rx_buffer_[protocol::kMaxPayloadBytes] = {};
  protocol::FrameDecoder decoder_;
  std::uint8_t tx_buffer_[protocol::kMaxFrameBytes] = {};
};

}  // namespace ropegrip::firmware::core
