// The QEMU harness (docs/qemu.md §3): the plant (the digital twin behind
// sil::TwinHal) and the host in lock-step with a device that runs the
// firmware core, over the protocol's hil_* pair, and the same case through
// the SIL in-process for comparison. The devices:
// - HilDevice over a ByteStream: QEMU's TCP chardev (QemuProcess) or, for
//   tests, the image's portable application on the host (InProcessHil);
// - SilDevice: GripperCore + CoreLink with the twin as their HAL.
// Per tick, in both: the twin reads its sensors at the position the device
// commanded in the last tick → one core tick → events, telemetry (and, for
// HIL, the step position) → the host's frames for the next tick, which the
// device handles before its next tick → the clock advances.
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "ropegrip/firmware/core/core_link.hpp"
#include "ropegrip/firmware/core/gripper_core.hpp"
#include "ropegrip/firmware/ports/qemu/hil_firmware.hpp"
#include "ropegrip/firmware/ports/sil/twin_hal.hpp"
#include "ropegrip/model/gripper_config.hpp"
#include "ropegrip/protocol/framing.hpp"
#include "ropegrip/protocol/messages.hpp"
#include "ropegrip/twin/gripper_twin.hpp"

namespace ropegrip::firmware::qemu::harness {

namespace p = ropegrip::protocol;

// The harness could not run a case (a timeout, QEMU failing or going away,
// a device breaking the lock-step): not a verdict on the firmware's results.
class HarnessError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

using Clock = std::chrono::steady_clock;
// The earlier of the run's hard deadline and now + `step_ms`.
Clock::time_point deadline_in(Clock::time_point hard, int step_ms);

// The device's line: bytes both ways.
class ByteStream {
 public:
  virtual ~ByteStream() = default;
  virtual void write(const std::uint8_t* data, std::size_t size) = 0;
  // Appends at least one received byte to *out; HarnessError at the deadline
  // or when the peer is gone. `what` says what was awaited (for the error).
  virtual void read_some(std::vector<std::uint8_t>* out, Clock::time_point deadline,
                         const std::string& what) = 0;
};

// The plant: the twin, and the stuck-sensor fault injection (codes frozen
// at their last value while the twin goes on).
class Plant final : public sil::TwinHal {
 public:
  using sil::TwinHal::TwinHal;
  void read_adc(std::uint16_t (&codes)[core::kFingerCount]) override;
  void set_frozen(bool frozen) { frozen_ = frozen; }
  bool frozen() const { return frozen_; }

 private:
  bool frozen_ = false;
  std::uint16_t last_[core::kFingerCount] = {};
};

// What the device sent during one tick (and the plant's state after it).
struct TickLog {
  std::uint32_t time_us = 0;
  long plant_microsteps = 0;  // the twin's drive position after the tick
  std::uint16_t last_sequence = 0;
  bool has_telemetry = false;
  p::Telemetry telemetry;
  std::vector<p::Event> events;
  std::vector<p::Ack> acks;
  std::vector<p::Nack> nacks;
  std::vector<p::ParamValue> params;
  bool host_sent = false;  // the host sent frames after this tick
};

// Sorts one device frame into a TickLog; false for a type no tick carries
// (hello, hil_step_position: the caller's).
bool absorb(const p::Frame& frame, TickLog* tick);

class LockStepDevice {
 public:
  virtual ~LockStepDevice() = default;
  virtual const char* name() const = 0;
  // Before the first tick: the line is up (HIL: the banner hello came).
  virtual void open(Clock::time_point deadline) = 0;
  // Sends one request and returns the device's frames up to the answer (the
  // first frame for which is_answer holds); every frame goes to on_frame.
  virtual void request(const std::vector<std::uint8_t>& bytes,
                       const std::function<bool(const p::Frame&)>& is_answer,
                       Clock::time_point deadline, const std::string& what) = 0;
  // Host frames the device handles before its next tick.
  virtual void host_write(const std::vector<std::uint8_t>& bytes) = 0;
  // One control tick against the plant.
  virtual void run_tick(Plant& plant, TickLog* tick, Clock::time_point deadline) = 0;
  virtual const p::DecoderCounters& counters() const = 0;
};

// The firmware on the far side of a byte stream, speaking hil_*.
class HilDevice final : public LockStepDevice {
 public:
  HilDevice(ByteStream& stream, const char* name) : stream_(stream), name_(name) {}
  const char* name() const override { return name_; }
  void open(Clock::time_point deadline) override;
  void request(const std::vector<std::uint8_t>& bytes,
               const std::function<bool(const p::Frame&)>& is_answer, Clock::time_point deadline,
               const std::string& what) override;
  void host_write(const std::vector<std::uint8_t>& bytes) override;
  void run_tick(Plant& plant, TickLog* tick, Clock::time_point deadline) override;
  const p::DecoderCounters& counters() const override { return decoder_.counters(); }
  const p::Hello& banner() const { return banner_; }

 private:
  // Frames from the stream until on_frame returns true.
  void receive(const std::function<bool(const p::Frame&)>& on_frame, Clock::time_point deadline,
               const std::string& what);

  ByteStream& stream_;
  const char* name_;
  std::vector<std::uint8_t> pending_;  // host frames, sent with the next sample
  std::vector<std::uint8_t> backlog_;
  std::size_t backlog_at_ = 0;
  std::uint8_t rx_buffer_[p::kMaxPayloadBytes] = {};
  p::FrameDecoder decoder_{rx_buffer_, sizeof rx_buffer_};
  std::uint16_t tx_sequence_ = 0;
  p::Hello banner_;
  bool plant_started_ = false;
};

// A serial port in memory (the in-process devices' line).
class MemoryPort final : public core::SerialPort {
 public:
  bool read_byte(std::uint8_t* out) override;
  void write(const std::uint8_t* data, std::size_t size) override;
  void push_input(const std::vector<std::uint8_t>& bytes);
  std::vector<std::uint8_t> take_output();
  bool input_empty() const { return in_.empty(); }

 private:
  std::deque<std::uint8_t> in_;
  std::vector<std::uint8_t> out_;
};

// The SIL: the core and its link in this process, the plant as their HAL.
class SilDevice final : public LockStepDevice {
 public:
  SilDevice(Plant& plant, const sensing::SensingTables& tables, const core::CoreParams& params);
  const char* name() const override { return "SIL"; }
  void open(Clock::time_point) override {}
  void request(const std::vector<std::uint8_t>& bytes,
               const std::function<bool(const p::Frame&)>& is_answer, Clock::time_point deadline,
               const std::string& what) override;
  void host_write(const std::vector<std::uint8_t>& bytes) override;
  void run_tick(Plant& plant, TickLog* tick, Clock::time_point deadline) override;
  const p::DecoderCounters& counters() const override { return decoder_.counters(); }

 private:
  // Decodes what the link wrote, frame by frame.
  void drain(const std::function<void(const p::Frame&)>& on_frame);

  const sensing::SensingTables& tables_;
  MemoryPort port_;
  core::GripperCore core_;
  core::CoreLink link_;
  bool booted_ = false;
  std::uint8_t rx_buffer_[p::kMaxPayloadBytes] = {};
  p::FrameDecoder decoder_{rx_buffer_, sizeof rx_buffer_};
};

// The QEMU image's application on the host, behind a byte stream: the HIL
// path without QEMU (the harness's tests, `--firmware host`).
class InProcessHil final : public ByteStream {
 public:
  InProcessHil(const sensing::SensingTables& tables, const core::CoreParams& params);
  void write(const std::uint8_t* data, std::size_t size) override;
  void read_some(std::vector<std::uint8_t>* out, Clock::time_point deadline,
                 const std::string& what) override;
  const HilFirmware& firmware() const { return *firmware_; }

 private:
  MemoryPort port_;
  std::unique_ptr<HilFirmware> firmware_;
};

enum class CaseKind { kGrasp, kStuckSensor, kLostLink };
const char* to_string(CaseKind kind);

struct CaseSpec {
  CaseKind kind = CaseKind::kGrasp;
  twin::GraspCase grasp;                     // the object (default: D 90 mm, node 13, seed 1)
  long start_closed_microsteps = 400;        // boots short of the switch: homes first
  float force_limit_n = 10.0f;               // start_grasp mode 1
  int hold_ticks = 300;                      // grasp: ticks in holding before the end
  int heartbeat_every_ticks = 250;           // host heartbeat (an ack)
  std::uint32_t lost_link_timeout_ms = 200;  // lost link: heartbeat_timeout_ms set while idle
  // Fault cases: once closing has moved this far, the codes freeze (stuck
  // sensor) or the host falls silent (lost link).
  int freeze_after_moved_microsteps = 200;
  int after_fault_ticks = 100;  // fault cases: ticks watched after the fault
  int max_ticks = 20000;        // a case that has not ended by then fails
};

struct RunLog {
  std::string device;
  CaseKind kind = CaseKind::kGrasp;
  p::Hello hello;
  std::vector<TickLog> ticks;
  p::DecoderCounters counters;
  double wall_s = 0.0;
  std::int64_t start_tick = -1;  // the tick after which start_grasp went out
  std::uint16_t start_sequence = 0;
  std::int64_t freeze_tick = -1;      // fault cases: codes frozen / host silent after this tick
  std::int64_t last_host_tick = -1;   // the last tick after which the host sent anything
  std::vector<std::string> failures;  // the case's own checks (check_case)
};

// The parameters the device must report (get_param, before it boots) for
// the config.
struct ExpectedParams {
  core::CoreParams core;
};

// Hello, telemetry every tick, the parameter check (a mismatch is a
// failure in the log, and the case does not run), then the ticks.
RunLog run_case(LockStepDevice& device, Plant& plant, const CaseSpec& spec,
                const ExpectedParams& expected, Clock::time_point hard_deadline);

// The case's own expectations (events, final state, the safe state on the
// wire); appends to log->failures.
void check_case(const CaseSpec& spec, RunLog* log);

struct Tolerances {
  double force_n = 0.05;         // per finger, per tick, model-method force
  int event_ticks = 3;           // event times
  int state_mismatch_ticks = 6;  // ticks whose state differs (around shifted events)
  long microsteps = 50;          // drive position per tick
};

struct Comparison {
  bool same_events = false;
  int max_event_shift_ticks = 0;
  std::size_t ticks_compared = 0;
  int state_mismatches = 0;
  double max_force_diff_n = 0.0;
  std::int64_t max_force_diff_tick = -1;
  long max_microsteps_diff = 0;
  bool same_final_state = false;
  std::vector<std::string> failures;
};
Comparison compare_runs(const RunLog& a, const RunLog& b, const Tolerances& tolerances);

// Human-readable one-liners.
std::string describe_events(const RunLog& log);
std::string describe_final(const RunLog& log);

}  // namespace ropegrip::firmware::qemu::harness
