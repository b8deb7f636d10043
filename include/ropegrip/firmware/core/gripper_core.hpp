// The firmware core (DESIGN.md §4, issue 5 item 2): the grasp state machine
// homing → idle → closing → contact → holding → opening → idle, fault from
// any state,
// the trapezoidal drive profile and the sensing library at the control rate
// (1 kHz), the force-limit stop and the safe state. Portable C++17: float, no
// heap, no exceptions, no RTTI; fixed work per tick. The serial protocol glue
// sits on top of it (commands in, events/telemetry out).
#pragma once

#include <cstdint>

#include "ropegrip/firmware/core/hal.hpp"
#include "ropegrip/firmware/core/motion_profile.hpp"
#include "ropegrip/firmware/core/params.hpp"
#include "ropegrip/sensing/finger_sensing.hpp"
#include "ropegrip/sensing/sensing_tables.hpp"

namespace ropegrip::firmware::core {

// Values equal to protocol::GripperState on the wire.
enum class State : std::uint8_t {
  kIdle = 0,
  kClosing = 1,
  kContact = 2,
  kHolding = 3,
  kOpening = 4,
  kFault = 5,
  kHoming = 6,  // driving open until the open-limit switch closes: position 0
};
const char* to_string(State state);

// Values equal to protocol::GraspMode.
enum class GraspMode : std::uint8_t { kToStepTarget = 0, kToForceLimit = 1, kForceControl = 2 };

// Fault codes (the `code` of a kFault event).
enum class FaultCode : std::uint16_t {
  kNone = 0,
  kAdcOutOfRange = 1,  // a code ≥ the tables' adc_modulus
  kSensorStuck = 2,    // the same code for stuck_ticks ticks while the drive moved
  kBadTables = 3,      // check_tables failed
  kHeartbeatLost = 4,  // no host heartbeat for heartbeat_timeout_ms while not idle
  kWatchdogReset = 5,  // the last reset came from the watchdog
  kBadParams = 6,      // CoreParams out of range
  kHomingFailed = 7,   // no open-limit switch within the homing search travel
  kHomingStopped = 8,  // a stop during homing: the drive halted short of the switch, not homed
};
const char* to_string(FaultCode code);

// Codes of a kLimit event.
enum class LimitCode : std::uint16_t {
  kForceLimit = 0,    // the mean force of the fingers in contact reached the limit
  kTravelEnd = 1,     // force-limit or force-control mode: the travel bound was reached first
  kForceSettled = 2,  // force control: the force is within the tolerance of the target
};

// Values equal to protocol::EventKind.
enum class EventKind : std::uint8_t { kContact = 0, kLimit = 1, kFault = 2 };
inline constexpr std::uint8_t kNoFinger = 0xFF;

struct Event {
  EventKind kind = EventKind::kContact;
  std::uint8_t finger = kNoFinger;
  std::uint16_t code = 0;
  std::uint32_t time_us = 0;
};

// Fixed ring of events; when full the oldest is overwritten (and counted).
class EventRing {
 public:
  static constexpr int kCapacity = 16;
  void push(const Event& e);
  bool pop(Event* out);
  int size() const { return count_; }
  std::uint32_t dropped() const { return dropped_; }
  void clear() { head_ = count_ = 0; }

 private:
  Event items_[kCapacity] = {};
  int head_ = 0;  // oldest
  int count_ = 0;
  std::uint32_t dropped_ = 0;
};

struct CoreParams {
  float control_period_s = 1e-3f;              // one tick()
  float max_speed_steps_per_s = 8000.0f;       // microsteps/s
  float acceleration_steps_per_s2 = 8e4f;      // microsteps/s²
  std::int32_t max_travel_microsteps = 10800;  // closing bound (fully closed)
  std::uint16_t stuck_ticks = 250;             // 0: stuck detection off
  std::uint32_t heartbeat_timeout_ms = 1000;   // 0: heartbeat supervision off
  float homing_speed_steps_per_s = 1600.0f;    // search for the open-limit switch
  // Closing waits until the sensing has had this many still readings since
  // idle began; at least the tables' baseline_readings (its free baseline).
  std::uint16_t baseline_ticks = 0;
  // Force control (docs/firmware.md §2): settled within this fraction of the
  // target; each tick aims gain · (target − force) / stiffness ahead, at a
  // speed that would close the error in settle_time_s.
  float force_tolerance_fraction = 0.01f;
  float force_settle_time_s = 0.1f;
  float force_approach_gain = 0.7f;
  // The sensing's paper method beside the model method. Off: nothing on
  // the board reads it (telemetry and the force limit are the model
  // method's), and the host runs it on the recorded codes (docs/qemu.md §4).
  // The QEMU port's second image turns it on to show its cost.
  bool paper_method = false;
};

// Homing searches this far (max travel + a quarter) before it gives up.
constexpr std::int32_t homing_search_microsteps(const CoreParams& p) {
  return p.max_travel_microsteps + p.max_travel_microsteps / 4;
}

enum class CommandResult : std::uint8_t { kOk = 0, kBadValue = 1, kWrongState = 2 };

// Optional: brackets every sensing update (GripperSensing::update) and
// every step of the sensing's background work so that a port can time them
// (the QEMU port counts their instructions with SysTick). Not owned; no
// calls while none is set.
class SensingProbe {
 public:
  virtual void before_sensing() = 0;
  virtual void after_sensing() = 0;
  virtual void before_background() {}
  virtual void after_background(const sensing::BackgroundStep& step) { (void)step; }

 protected:
  ~SensingProbe() = default;
};

class GripperCore {
 public:
  // Neither touches the HAL until boot(); `tables` must outlive the core.
  GripperCore(Hal& hal, const CoreParams& params);
  // Checks the params, the tables and the watchdog flag, then homes (idle at
  // once if the open-limit switch is already closed) with the motor enabled;
  // or the safe state with fault events.
  void boot(const sensing::SensingTables& tables);
  // One control tick: kick the watchdog, read the ADC, supervise, run the
  // sensing and the state machine, command the drive; then the sensing's
  // background work until none waits (the SIL, the QEMU image, the tests:
  // docs/sensing.md §8).
  void tick();
  // The control tick alone; the STM32 loop runs background_step() in the
  // tick's spare time.
  void control_tick();
  // One bounded step of the sensing's background work (work == kNone: none
  // waits).
  sensing::BackgroundStep background_step();

  // Only from idle. kToStepTarget: close to target (1 … max travel) and
  // hold. kToForceLimit: close (target ≤ 0: max travel) until the mean
  // model-method force of the fingers in contact reaches force_limit_n.
  // kForceControl: close to force_limit_n and hold it there, closing further
  // or backing off as the force estimate asks (target: the travel bound).
  // speed_steps_per_s: closing speed, 0 = params' max speed (more is refused).
  CommandResult start_grasp(GraspMode mode, std::int32_t target_microsteps, float force_limit_n,
                            float speed_steps_per_s = 0.0f);
  // Closing/contact: decelerate and hold; opening: decelerate and go idle.
  CommandResult stop();
  // Drive back to 0 (at the params' max speed), then idle; the open-limit
  // switch, closing on the way, stops the drive and re-zeroes it. Reaching 0
  // without the switch homes again. Not from fault or homing.
  CommandResult open();
  // Fault → homing (the drive was off: steps may be lost) if the params and
  // tables now check out.
  CommandResult clear_fault();
  // Only while idle or in fault (the drive is still).
  ParamResult get_param(std::uint16_t id, float* value) const;
  ParamResult set_param(std::uint16_t id, float value);
  const CoreParams& params() const { return params_; }
  // The tables' contents changed under the same reference (a committed
  // upload, idle or fault only): rechecked, sensing restarted. kBadValue (and
  // the fault state) if they fail their checks.
  CommandResult tables_replaced();
  // Host link alive (any valid frame). Commands count as a heartbeat too.
  void heartbeat();

  bool pop_event(Event* out) { return events_.pop(out); }
  const EventRing& events() const { return events_; }

  State state() const { return state_; }
  FaultCode fault() const { return fault_; }
  bool motor_enabled() const { return motor_enabled_; }
  std::int32_t position() const { return profile_.position(); }
  const TrapezoidProfile& profile() const { return profile_; }
  const sensing::GripperSensing& sensing() const { return sensing_; }
  const std::uint16_t (&adc_codes() const)[kFingerCount] { return codes_; }
  // Mean model-method force of the fingers in contact (0 if none).
  float contact_force_n() const;
  std::uint32_t ticks() const { return ticks_; }
  const sensing::SensingTables* tables() const { return tables_; }
  // nullptr: none (the default).
  void set_sensing_probe(SensingProbe* probe) { probe_ = probe; }

 private:
  void enter_fault(FaultCode code, std::uint8_t finger, std::uint32_t now);
  void enter_idle();
  void enter_homing();
  // The drive position the HAL sees: the core's position + origin_.
  void command(std::int32_t goal);
  std::uint16_t baseline_ticks() const;
  // Force control: the drive goal this tick (closing, contact or holding).
  std::int32_t regulate_force(std::int32_t here, std::uint32_t now);
  // N per microstep near the current force, from the recent force rise.
  void update_stiffness(std::int32_t here, float force_n);
  void push(EventKind kind, std::uint8_t finger, std::uint16_t code, std::uint32_t now);
  bool supervise(std::uint32_t now);  // false: entered the safe state
  bool params_ok() const;

  Hal& hal_;
  CoreParams params_;
  const sensing::SensingTables* tables_ = nullptr;
  TrapezoidProfile profile_;
  sensing::GripperSensing sensing_;
  EventRing events_;

  bool booted_ = false;
  State state_ = State::kIdle;
  FaultCode fault_ = FaultCode::kNone;
  bool motor_enabled_ = false;
  GraspMode mode_ = GraspMode::kToStepTarget;
  std::int32_t target_ = 0;
  float force_limit_n_ = 0.0f;
  bool limit_reached_ = false;
  bool stop_requested_ = false;
  std::uint32_t ticks_ = 0;
  std::uint32_t still_ticks_ = 0;  // sensing updates since idle began, drive still
  std::uint32_t last_heartbeat_us_ = 0;
  std::int32_t last_commanded_ = 0;  // core coordinates
  std::int32_t origin_ = 0;          // HAL position of the open limit (core 0)
  std::int32_t homing_from_ = 0;     // core position where the search began
  bool moved_last_tick_ = false;
  std::uint16_t codes_[kFingerCount] = {};
  std::uint16_t last_code_[kFingerCount] = {};
  std::uint16_t same_ticks_[kFingerCount] = {};
  SensingProbe* probe_ = nullptr;

  // Force control.
  static constexpr int kSlopeWindow = 32;
  std::int32_t slope_position_[kSlopeWindow] = {};
  float slope_force_[kSlopeWindow] = {};
  int slope_count_ = 0;
  int slope_head_ = 0;
  std::int32_t contact_position_ = 0;
  float stiffness_n_per_step_ = 0.0f;  // 0: not measured yet
  std::uint16_t settled_ticks_ = 0;
  bool settled_reported_ = false;
};

}  // namespace ropegrip::firmware::core
