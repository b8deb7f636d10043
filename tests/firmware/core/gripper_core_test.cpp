// The firmware core against a fake HAL: every state transition, each fault
// path to the safe state within one tick, the force-limit stop on a
// synthetic rising rope signal (tests/sensing/synthetic_tables.hpp).
#include "ropegrip/firmware/core/gripper_core.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "../../sensing/synthetic_tables.hpp"

namespace ropegrip::firmware::core {
namespace {

using sensing::SensingTables;
using sensing::testing::kCountsPerN;
using sensing::testing::kSlope;
using sensing::testing::synthetic_tables;

// The plant: one rope signal per finger, rising at `slope` counts/rad past
// the finger's contact angle (no contact: contact_rad < 0), plus noise.
class FakeHal : public Hal {
 public:
  explicit FakeHal(const SensingTables& t) : tables_(t), noise_(0.0f, 1.0f) {}
  virtual ~FakeHal() = default;

  void set_motor_enabled(bool on) override {
    enabled = on;
    ++enable_calls;
  }
  void command_position(std::int32_t microsteps) override {
    if (!enabled) ++commands_while_disabled;
    position = microsteps;
    ++commands;
  }
  void read_adc(std::uint16_t (&codes)[kFingerCount]) override {
    drive_.update(tables_, position);
    for (int i = 0; i < kFingerCount; ++i) {
      const float turn = drive_.finger_angle_rad() - contact_rad[i];
      true_counts[i] = contact_rad[i] >= 0.0f && turn > 0.0f ? slope[i] * turn : 0.0f;
      float code = std::round(2048.3f + true_counts[i] + noise * noise_(rng_));
      code = std::fmod(code, 4096.0f);
      if (code < 0.0f) code += 4096.0f;
      codes[i] = override_code[i] >= 0 ? static_cast<std::uint16_t>(override_code[i])
                                       : static_cast<std::uint16_t>(code);
    }
  }
  std::uint32_t now_us() override { return time_us; }
  void kick_watchdog() override { ++kicks; }
  bool watchdog_reset_at_boot() override { return watchdog_flag; }
  // The switch closes at or below HAL position open_limit_at (a gripper that
  // boots partly closed has it below 0); never if switch_broken.
  bool open_limit_active() override { return !switch_broken && position <= open_limit_at; }

  float true_force(int i) const { return true_counts[i] / kCountsPerN[1]; }

  bool enabled = false;
  int enable_calls = 0;
  int commands = 0;
  int commands_while_disabled = 0;
  std::int32_t position = 0;
  std::uint32_t time_us = 0;
  int kicks = 0;
  bool watchdog_flag = false;
  std::int32_t open_limit_at = 0;
  bool switch_broken = false;
  float contact_rad[kFingerCount] = {-1.0f, -1.0f, -1.0f};
  float slope[kFingerCount] = {kSlope[1], kSlope[1], kSlope[1]};
  int override_code[kFingerCount] = {-1, -1, -1};
  float noise = 0.5f;
  float true_counts[kFingerCount] = {};

 private:
  const SensingTables& tables_;
  sensing::DriveTracker drive_;
  std::mt19937 rng_{5};
  std::normal_distribution<float> noise_;
};

CoreParams test_params() {
  CoreParams p;
  p.max_speed_steps_per_s = 4000.0f;
  p.acceleration_steps_per_s2 = 40000.0f;
  p.max_travel_microsteps = 10800;
  p.stuck_ticks = 100;
  p.heartbeat_timeout_ms = 200;
  p.baseline_ticks = 0;
  return p;
}

struct Rig {
  SensingTables tables = synthetic_tables();
  FakeHal hal{tables};
  GripperCore core{hal, test_params()};
  explicit Rig(const CoreParams& p = test_params()) : core(hal, p) {}
  // Boots and starts a force-limit grasp, the fingers touching at 50, 55
  // and 60 mrad (finger 0 first).
  CommandResult boot_and_grasp_to(float force_limit_n) {
    hal.contact_rad[0] = 0.050f;
    hal.contact_rad[1] = 0.055f;
    hal.contact_rad[2] = 0.060f;
    core.boot(tables);
    return core.start_grasp(GraspMode::kToForceLimit, 0, force_limit_n);
  }
  void tick(bool heartbeat = true) {
    hal.time_us += 1000;
    if (heartbeat) core.heartbeat();
    core.tick();
  }
  // Ticks until the state is `s` (or max_ticks); returns the ticks taken (-1: never).
  int run_until(State s, int max_ticks = 20000) {
    for (int k = 0; k < max_ticks; ++k) {
      if (core.state() == s) return k;
      tick();
    }
    return core.state() == s ? max_ticks : -1;
  }
  std::vector<Event> drain() {
    std::vector<Event> out;
    Event e;
    while (core.pop_event(&e)) out.push_back(e);
    return out;
  }
};

bool has_event(const std::vector<Event>& ev, EventKind kind, std::uint16_t code) {
  for (const Event& e : ev)
    if (e.kind == kind && e.code == code) return true;
  return false;
}

TEST(GripperCore, DoesNothingBeforeBootThenBootsIdleWithTheMotorEnabled) {
  Rig r;
  r.tick();
  EXPECT_EQ(r.hal.commands, 0);
  EXPECT_EQ(r.hal.enable_calls, 0);
  EXPECT_EQ(r.core.start_grasp(GraspMode::kToStepTarget, 100, 0.0f), CommandResult::kWrongState);
  r.core.boot(r.tables);
  EXPECT_EQ(r.core.state(), State::kIdle);
  EXPECT_TRUE(r.hal.enabled);
  r.tick();
  EXPECT_EQ(r.hal.kicks, 1);
  EXPECT_EQ(r.hal.position, 0);
  EXPECT_TRUE(r.drain().empty());
}

TEST(GripperCore, StepTargetGraspClosesHoldsThenOpensBackToZeroAndIdle) {
  Rig r;
  r.core.boot(r.tables);
  for (int k = 0; k < 20; ++k) r.tick();
  EXPECT_EQ(r.core.state(), State::kIdle);  // idle without a heartbeat is fine
  ASSERT_EQ(r.core.start_grasp(GraspMode::kToStepTarget, 3000, 0.0f), CommandResult::kOk);
  EXPECT_EQ(r.core.state(), State::kClosing);
  ASSERT_GT(r.run_until(State::kHolding), 0);
  EXPECT_EQ(r.hal.position, 3000);
  EXPECT_EQ(r.core.position(), 3000);
  const int commands = r.hal.commands;
  for (int k = 0; k < 100; ++k) r.tick();
  EXPECT_EQ(r.core.state(), State::kHolding);
  EXPECT_EQ(r.hal.position, 3000);
  EXPECT_EQ(r.hal.commands, commands + 100);  // still commanded every tick, same position
  ASSERT_EQ(r.core.open(), CommandResult::kOk);
  EXPECT_EQ(r.core.state(), State::kOpening);
  ASSERT_GT(r.run_until(State::kIdle), 0);
  EXPECT_EQ(r.hal.position, 0);
  EXPECT_TRUE(r.hal.enabled);
  EXPECT_TRUE(r.drain().empty());  // no contact, no limit, no fault
  // A second grasp from idle works.
  EXPECT_EQ(r.core.start_grasp(GraspMode::kToStepTarget, 500, 0.0f), CommandResult::kOk);
  EXPECT_GT(r.run_until(State::kHolding), 0);
}

TEST(GripperCore, ForceLimitGraspGoesThroughContactAndTheLimitStopsTheMotor) {
  CoreParams p = test_params();
  p.baseline_ticks = 200;
  Rig r(p);
  const float limit = 1.5f;
  ASSERT_EQ(r.boot_and_grasp_to(limit), CommandResult::kOk);
  for (int k = 0; k < 150; ++k) r.tick();
  EXPECT_EQ(r.hal.position, 0);  // waits for the sensing's baseline first
  ASSERT_GT(r.run_until(State::kContact), 0);
  std::vector<Event> ev = r.drain();
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].kind, EventKind::kContact);
  EXPECT_EQ(ev[0].finger, 0);
  // Runs to the limit event, then to holding.
  int limit_tick = -1;
  std::int32_t at_limit = 0;
  for (int k = 0; k < 20000 && r.core.state() != State::kHolding; ++k) {
    r.tick();
    for (const Event& e : r.drain()) {
      if (e.kind == EventKind::kLimit) {
        EXPECT_EQ(e.code, static_cast<std::uint16_t>(LimitCode::kForceLimit));
        limit_tick = k;
        at_limit = r.hal.position;
        EXPECT_GE(r.core.contact_force_n(), limit);
      }
    }
  }
  ASSERT_GE(limit_tick, 0);
  ASSERT_EQ(r.core.state(), State::kHolding);
  // Stopped within the braking distance v²/2a = 200 microsteps.
  EXPECT_LE(r.hal.position - at_limit, 205);
  const std::int32_t held = r.hal.position;
  for (int k = 0; k < 200; ++k) r.tick();
  EXPECT_EQ(r.hal.position, held);
  EXPECT_EQ(r.core.state(), State::kHolding);
  // The true mean force where it stopped is near the limit (above it by the braking).
  float truth = 0.0f;
  for (int i = 0; i < kFingerCount; ++i) truth += r.hal.true_force(i) / kFingerCount;
  EXPECT_GE(truth, limit);
  EXPECT_LE(truth, 1.25f * limit);
  EXPECT_NEAR(r.core.contact_force_n(), truth, 0.25f * truth);
  ASSERT_EQ(r.core.open(), CommandResult::kOk);
  ASSERT_GT(r.run_until(State::kIdle), 0);
  EXPECT_EQ(r.hal.position, 0);
}

// The firmware runs the model method only (CoreParams::paper_method off):
// nothing on the board reads the paper method's estimate. On, the grasp
// is the same tick for tick (the force limit acts on the model method's
// forces) and the paper method's estimate is there.
TEST(GripperCore, ThePaperMethodIsOffUnlessAskedForAndChangesNothingElse) {
  EXPECT_FALSE(CoreParams{}.paper_method);
  CoreParams with = test_params();
  with.paper_method = true;
  Rig off, on(with);
  EXPECT_FALSE(off.core.sensing().runs_paper_method());
  EXPECT_TRUE(on.core.sensing().runs_paper_method());
  for (Rig* r : {&off, &on}) {
    ASSERT_EQ(r->boot_and_grasp_to(1.5f), CommandResult::kOk);
  }
  int paper_seen = 0;
  for (int k = 0; k < 4000; ++k) {
    off.tick();
    on.tick();
    ASSERT_EQ(off.core.state(), on.core.state()) << k;
    ASSERT_EQ(off.hal.position, on.hal.position) << k;
    ASSERT_EQ(off.core.contact_force_n(), on.core.contact_force_n()) << k;
    const sensing::FingerReadout& a = off.core.sensing().finger(0);
    const sensing::FingerReadout& b = on.core.sensing().finger(0);
    if (!a.contact) continue;
    EXPECT_EQ(a.paper.flags, sensing::kFlagNotEstimated) << k;
    EXPECT_EQ(b.paper.flags & sensing::kFlagNotEstimated, 0) << k;
    paper_seen += b.paper.force_n > 0.0f ? 1 : 0;
  }
  EXPECT_EQ(on.core.state(), State::kHolding);
  EXPECT_GT(paper_seen, 100);
}

// The STM32 loop runs control_tick() and then background steps in the
// tick's spare time, a few at a time; tick() runs them all at once (the
// SIL, the QEMU image). The sensing takes each result in at its due update
// (docs/sensing.md §8), so both read the same at every tick.
TEST(GripperCore, BackgroundStepsInTheSpareTimeReadAsTheTicksOwn) {
  CoreParams p = test_params();
  p.baseline_ticks = 200;
  Rig all(p), spare(p);
  for (Rig* r : {&all, &spare}) {
    ASSERT_EQ(r->boot_and_grasp_to(1.5f), CommandResult::kOk);
  }
  int steps = 0, fits = 0, contact_ticks = 0;
  for (int k = 0; k < 3000; ++k) {
    all.tick();
    spare.hal.time_us += 1000;
    spare.core.heartbeat();
    spare.core.control_tick();
    // Three steps a tick: a location fit on the synthetic tables (three
    // columns) is three; a sweep behind it waits for the next tick.
    for (int n = 0; n < 3; ++n) {
      const sensing::BackgroundStep b = spare.core.background_step();
      if (b.work == sensing::FitWork::kNone) break;
      ++steps;
      fits += b.work == sensing::FitWork::kLocationFit && b.finished ? 1 : 0;
    }
    ASSERT_EQ(spare.hal.position, all.hal.position) << "tick " << k;
    ASSERT_EQ(spare.core.state(), all.core.state()) << "tick " << k;
    for (int i = 0; i < kFingerCount; ++i) {
      ASSERT_EQ(spare.core.sensing().finger(i).model.force_n,
                all.core.sensing().finger(i).model.force_n)
          << "tick " << k << " finger " << i;
    }
    contact_ticks += spare.core.sensing().finger(0).contact ? 1 : 0;
  }
  EXPECT_EQ(all.core.state(), State::kHolding);
  EXPECT_GT(contact_ticks, 100);
  EXPECT_GE(fits, kFingerCount * 2);
  EXPECT_GT(steps, 3 * fits);  // the sweeps' steps too
  EXPECT_EQ(spare.core.sensing().late_results(), 0u);
  // Nothing waits once the work has been done: the loop may sleep.
  while (spare.core.background_step().work != sensing::FitWork::kNone) {
  }
  EXPECT_FALSE(spare.core.sensing().background_waiting());
}

TEST(GripperCore, ForceLimitNotReachedWithinTheTravelHoldsWithATravelEndEvent) {
  Rig r;
  r.core.boot(r.tables);
  ASSERT_EQ(r.core.start_grasp(GraspMode::kToForceLimit, 1500, 2.0f), CommandResult::kOk);
  ASSERT_GT(r.run_until(State::kHolding), 0);
  EXPECT_EQ(r.hal.position, 1500);
  EXPECT_TRUE(
      has_event(r.drain(), EventKind::kLimit, static_cast<std::uint16_t>(LimitCode::kTravelEnd)));
}

TEST(GripperCore, StopWhileClosingHoldsAndStopWhileOpeningGoesIdle) {
  Rig r;
  r.core.boot(r.tables);
  ASSERT_EQ(r.core.start_grasp(GraspMode::kToStepTarget, 9000, 0.0f), CommandResult::kOk);
  for (int k = 0; k < 300; ++k) r.tick();
  ASSERT_EQ(r.core.state(), State::kClosing);
  ASSERT_EQ(r.core.stop(), CommandResult::kOk);
  ASSERT_GT(r.run_until(State::kHolding), 0);
  EXPECT_LT(r.hal.position, 9000);
  ASSERT_EQ(r.core.open(), CommandResult::kOk);
  for (int k = 0; k < 100; ++k) r.tick();
  ASSERT_EQ(r.core.state(), State::kOpening);
  ASSERT_EQ(r.core.stop(), CommandResult::kOk);
  for (int k = 0; k < 5; ++k) r.tick();
  ASSERT_EQ(r.core.state(), State::kOpening);  // still slowing down
  // Open again before the stop ends: the opening resumes to 0.
  ASSERT_EQ(r.core.open(), CommandResult::kOk);
  ASSERT_GT(r.run_until(State::kIdle), 0);
  EXPECT_EQ(r.hal.position, 0);
  // Once more, and let this stop end short of 0.
  ASSERT_EQ(r.core.start_grasp(GraspMode::kToStepTarget, 9000, 0.0f), CommandResult::kOk);
  ASSERT_GT(r.run_until(State::kHolding), 0);
  ASSERT_EQ(r.core.open(), CommandResult::kOk);
  for (int k = 0; k < 100; ++k) r.tick();
  ASSERT_EQ(r.core.stop(), CommandResult::kOk);
  ASSERT_GT(r.run_until(State::kIdle), 0);
  EXPECT_GT(r.hal.position, 0);
  EXPECT_LT(r.hal.position, 9000);
  // Open from idle away from 0 returns to 0.
  ASSERT_EQ(r.core.open(), CommandResult::kOk);
  ASSERT_GT(r.run_until(State::kIdle), 0);
  EXPECT_EQ(r.hal.position, 0);
}

TEST(GripperCore, OpenWhileClosingBrakesReversesAndReturnsToZero) {
  Rig r;
  r.core.boot(r.tables);
  ASSERT_EQ(r.core.start_grasp(GraspMode::kToStepTarget, 9000, 0.0f), CommandResult::kOk);
  for (int k = 0; k < 400; ++k) r.tick();
  ASSERT_EQ(r.core.open(), CommandResult::kOk);
  std::int32_t lowest = r.hal.position;
  for (int k = 0; k < 20000 && r.core.state() != State::kIdle; ++k) {
    r.tick();
    lowest = std::min(lowest, r.hal.position);
  }
  EXPECT_EQ(r.core.state(), State::kIdle);
  EXPECT_EQ(r.hal.position, 0);
  EXPECT_EQ(lowest, 0);  // no overshoot below 0
}

TEST(GripperCore, AGraspCanCloseSlowerAndOpenFromContact) {
  Rig r;
  r.hal.contact_rad[1] = 0.02f;
  r.core.boot(r.tables);
  ASSERT_EQ(r.core.start_grasp(GraspMode::kToStepTarget, 6000, 0.0f, 1000.0f), CommandResult::kOk);
  std::int32_t last = 0;
  int fastest = 0;
  for (int k = 0; k < 20000 && r.core.state() != State::kContact; ++k) {
    r.tick();
    fastest = std::max(fastest, r.hal.position - last);
    last = r.hal.position;
  }
  ASSERT_EQ(r.core.state(), State::kContact);
  EXPECT_LE(fastest, 2);  // 1000 microsteps/s = 1 per tick (+1 for the floor)
  std::vector<Event> ev = r.drain();
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].finger, 1);
  ASSERT_EQ(r.core.open(), CommandResult::kOk);
  ASSERT_GT(r.run_until(State::kIdle), 0);
  EXPECT_EQ(r.hal.position, 0);
  EXPECT_EQ(r.core.start_grasp(GraspMode::kToStepTarget, 6000, 0.0f, 4001.0f),
            CommandResult::kBadValue);
}

TEST(GripperCore, CommandsAreRefusedInTheWrongStateOrWithBadValues) {
  Rig r;
  r.core.boot(r.tables);
  EXPECT_EQ(r.core.start_grasp(GraspMode::kToStepTarget, 0, 0.0f), CommandResult::kBadValue);
  EXPECT_EQ(r.core.start_grasp(GraspMode::kToStepTarget, 10801, 0.0f), CommandResult::kBadValue);
  EXPECT_EQ(r.core.start_grasp(GraspMode::kToForceLimit, 0, 0.0f), CommandResult::kBadValue);
  EXPECT_EQ(r.core.start_grasp(GraspMode::kToForceLimit, 0, std::nanf("")),
            CommandResult::kBadValue);
  EXPECT_EQ(r.core.start_grasp(static_cast<GraspMode>(7), 100, 1.0f), CommandResult::kBadValue);
  EXPECT_EQ(r.core.clear_fault(), CommandResult::kWrongState);
  EXPECT_EQ(r.core.stop(), CommandResult::kOk);  // no-op in idle
  EXPECT_EQ(r.core.state(), State::kIdle);
  ASSERT_EQ(r.core.start_grasp(GraspMode::kToStepTarget, 1000, 0.0f), CommandResult::kOk);
  EXPECT_EQ(r.core.start_grasp(GraspMode::kToStepTarget, 1000, 0.0f), CommandResult::kWrongState);
}

// --- Faults: the safe state within the tick that sees the cause. ---

// Asserts the tick that just ran put the core in the safe state: motor off,
// no position command in that tick or after, a fault event with `code`.
void expect_safe_state(Rig& r, FaultCode code, int commands_before) {
  EXPECT_EQ(r.core.state(), State::kFault);
  EXPECT_EQ(r.core.fault(), code);
  EXPECT_FALSE(r.hal.enabled);
  EXPECT_FALSE(r.core.motor_enabled());
  EXPECT_EQ(r.hal.commands, commands_before);
  const std::int32_t at = r.hal.position;
  for (int k = 0; k < 50; ++k) r.tick();
  EXPECT_EQ(r.hal.commands, commands_before);
  EXPECT_EQ(r.hal.commands_while_disabled, 0);
  EXPECT_EQ(r.hal.position, at);
  EXPECT_TRUE(has_event(r.drain(), EventKind::kFault, static_cast<std::uint16_t>(code)));
  EXPECT_EQ(r.core.start_grasp(GraspMode::kToStepTarget, 100, 0.0f), CommandResult::kWrongState);
  EXPECT_EQ(r.core.open(), CommandResult::kWrongState);
}

// Brings a rig to `s` (contact: finger 0 touches early).
void go_to(Rig& r, State s) {
  r.hal.contact_rad[0] = 0.02f;
  r.core.boot(r.tables);
  if (s == State::kIdle) return;
  ASSERT_EQ(r.core.start_grasp(GraspMode::kToStepTarget, 4000, 0.0f), CommandResult::kOk);
  if (s == State::kClosing) {
    for (int k = 0; k < 50; ++k) r.tick();
  } else if (s == State::kContact) {
    ASSERT_GT(r.run_until(State::kContact), 0);
    for (int k = 0; k < 10; ++k) r.tick();
  } else {
    ASSERT_GT(r.run_until(State::kHolding), 0);
    if (s == State::kOpening) {
      ASSERT_EQ(r.core.open(), CommandResult::kOk);
      for (int k = 0; k < 50; ++k) r.tick();
    }
  }
  ASSERT_EQ(r.core.state(), s);
}

TEST(GripperCoreFault, AnAdcCodeOutOfRangeInEveryStateIsTheSafeStateWithinOneTick) {
  for (const State s :
       {State::kIdle, State::kClosing, State::kContact, State::kHolding, State::kOpening}) {
    SCOPED_TRACE(to_string(s));
    Rig r;
    go_to(r, s);
    r.drain();
    r.hal.override_code[1] = 4096;  // = adc_modulus
    const int before = r.hal.commands;
    r.tick();
    expect_safe_state(r, FaultCode::kAdcOutOfRange, before);
  }
}

TEST(GripperCoreFault, AStuckSensorWhileTheDriveMovesIsAFault) {
  Rig r;
  r.core.boot(r.tables);
  r.hal.override_code[2] = 2050;           // frozen
  for (int k = 0; k < 300; ++k) r.tick();  // idle, drive still: not a fault
  ASSERT_EQ(r.core.state(), State::kIdle);
  ASSERT_EQ(r.core.start_grasp(GraspMode::kToStepTarget, 9000, 0.0f), CommandResult::kOk);
  int ticks = 0;
  int moving = 0;  // ticks whose command moved the drive by at least one microstep
  int before = r.hal.commands;
  while (r.core.state() != State::kFault && ticks < 1000) {
    before = r.hal.commands;
    const std::int32_t was = r.hal.position;
    r.tick();
    if (r.hal.position != was) ++moving;
    ++ticks;
  }
  // Faults on the reading after stuck_ticks = 100 moving commands.
  EXPECT_EQ(moving, 100);
  EXPECT_LT(ticks, 130);
  expect_safe_state(r, FaultCode::kSensorStuck, before);
}

TEST(GripperCoreFault, NoisySensorsAreNotStuck) {
  Rig r;
  r.core.boot(r.tables);
  ASSERT_EQ(r.core.start_grasp(GraspMode::kToStepTarget, 9000, 0.0f), CommandResult::kOk);
  ASSERT_GT(r.run_until(State::kHolding), 0);
}

TEST(GripperCoreFault, InvalidTablesAtBootAreTheSafeStateAndCannotBeCleared) {
  Rig r;
  r.tables.adc_modulus = 0;
  ASSERT_NE(sensing::check_tables(r.tables).status, sensing::TablesStatus::kOk);
  r.core.boot(r.tables);
  EXPECT_EQ(r.hal.enable_calls, 1);
  expect_safe_state(r, FaultCode::kBadTables, 0);
  EXPECT_EQ(r.core.clear_fault(), CommandResult::kWrongState);
  r.tables = synthetic_tables();  // a valid upload
  EXPECT_EQ(r.core.clear_fault(), CommandResult::kOk);
  EXPECT_EQ(r.core.state(), State::kIdle);
  EXPECT_TRUE(r.hal.enabled);
}

TEST(GripperCoreFault, BadParamsAtBootAreTheSafeState) {
  CoreParams p = test_params();
  p.acceleration_steps_per_s2 = 0.0f;
  Rig r(p);
  r.core.boot(r.tables);
  expect_safe_state(r, FaultCode::kBadParams, 0);
}

// A port's boot values pass set_param's ranges (params.hpp) too: a
// heartbeat timeout of 4294968 ms would wrap the µs comparison and fault
// after a millisecond; stuck and baseline ticks, speeds, gains alike.
TEST(GripperCoreFault, BootParamsOutsideTheWireRangesAreTheSafeState) {
  for (int which = 0; which < 4; ++which) {
    CoreParams p = test_params();
    if (which == 0) p.heartbeat_timeout_ms = 4294968u;
    if (which == 1) p.max_speed_steps_per_s = 1e6f;
    if (which == 2) p.max_travel_microsteps = 20000000;
    if (which == 3) p.force_tolerance_fraction = 0.9f;
    Rig r(p);
    r.core.boot(r.tables);
    expect_safe_state(r, FaultCode::kBadParams, 0);
  }
}

TEST(GripperCoreFault, HeartbeatLossWhileNotIdleIsTheSafeStateWithinOneTick) {
  Rig r;
  r.core.boot(r.tables);
  for (int k = 0; k < 500; ++k) r.tick(false);  // idle: no supervision
  ASSERT_EQ(r.core.state(), State::kIdle);
  ASSERT_EQ(r.core.start_grasp(GraspMode::kToStepTarget, 9000, 0.0f), CommandResult::kOk);
  int ticks = 0;
  int before = r.hal.commands;
  while (r.core.state() != State::kFault && ticks < 1000) {
    before = r.hal.commands;
    r.tick(false);
    ++ticks;
  }
  EXPECT_EQ(ticks, 201);  // first tick past 200 ms
  expect_safe_state(r, FaultCode::kHeartbeatLost, before);
  // The drive was off, so clearing homes: back to the open-limit switch.
  EXPECT_EQ(r.core.clear_fault(), CommandResult::kOk);
  EXPECT_EQ(r.core.state(), State::kHoming);
  EXPECT_EQ(r.core.open(), CommandResult::kWrongState);
  ASSERT_GT(r.run_until(State::kIdle), 0);
  EXPECT_EQ(r.core.position(), 0);
  EXPECT_LE(r.hal.position, 0);  // where the switch closed
  EXPECT_GE(r.hal.position, -2);
}

TEST(GripperCoreHoming, BootingPartlyClosedSearchesOpenForTheSwitchAndCallsItZero) {
  Rig r;
  r.hal.open_limit_at = -700;  // booted 700 microsteps closed of the open limit
  r.core.boot(r.tables);
  EXPECT_EQ(r.core.state(), State::kHoming);
  EXPECT_EQ(r.core.start_grasp(GraspMode::kToStepTarget, 500, 0.0f), CommandResult::kWrongState);
  std::int32_t last = 0;
  int ticks = 0;
  while (r.core.state() == State::kHoming && ticks < 5000) {
    r.tick();
    EXPECT_LE(r.hal.position, last);  // only ever opens
    last = r.hal.position;
    ++ticks;
  }
  ASSERT_EQ(r.core.state(), State::kIdle);
  // 700 microsteps at 1600/s after ramping up at 40000/s²: about 0.46 s.
  EXPECT_GT(ticks, 430);
  EXPECT_LT(ticks, 500);
  EXPECT_EQ(r.core.position(), 0);
  const std::int32_t zero = r.hal.position;
  EXPECT_LE(zero, -700);
  // The grasp now counts from the switch: 500 microsteps beyond it.
  ASSERT_EQ(r.core.start_grasp(GraspMode::kToStepTarget, 500, 0.0f), CommandResult::kOk);
  ASSERT_GT(r.run_until(State::kHolding), 0);
  EXPECT_EQ(r.core.position(), 500);
  EXPECT_EQ(r.hal.position, zero + 500);
  // Opening stops where the switch closes again.
  ASSERT_EQ(r.core.open(), CommandResult::kOk);
  ASSERT_GT(r.run_until(State::kIdle), 0);
  EXPECT_EQ(r.core.position(), 0);
  EXPECT_LE(r.hal.position, -700);
  EXPECT_TRUE(r.drain().empty());
}

// A stop during homing decelerates the search and ends in fault: the drive
// is not homed, so no grasp may start until clear_fault searches again.
TEST(GripperCoreHoming, AStopDuringHomingHaltsTheSearchInFault) {
  Rig r;
  r.hal.open_limit_at = -3000;
  r.core.boot(r.tables);
  for (int k = 0; k < 200; ++k) r.tick();
  ASSERT_EQ(r.core.state(), State::kHoming);
  ASSERT_EQ(r.core.stop(), CommandResult::kOk);
  std::int32_t last = r.hal.position;
  int ticks = 0;
  while (r.core.state() == State::kHoming && ticks < 1000) {
    r.tick();
    last = r.hal.position;
    ++ticks;
  }
  // 1600 microsteps/s down at 40000/s²: 40 ticks.
  EXPECT_LE(ticks, 45);
  EXPECT_EQ(r.core.state(), State::kFault);
  EXPECT_EQ(r.core.fault(), FaultCode::kHomingStopped);
  EXPECT_GT(last, -3000);  // short of the switch
  EXPECT_FALSE(r.hal.enabled);
  EXPECT_TRUE(has_event(r.drain(), EventKind::kFault,
                        static_cast<std::uint16_t>(FaultCode::kHomingStopped)));
  EXPECT_EQ(r.core.start_grasp(GraspMode::kToStepTarget, 500, 0.0f), CommandResult::kWrongState);
  ASSERT_EQ(r.core.clear_fault(), CommandResult::kOk);
  EXPECT_EQ(r.core.state(), State::kHoming);
  ASSERT_GT(r.run_until(State::kIdle), 0);
  EXPECT_EQ(r.hal.position, -3000);
}

TEST(GripperCoreHoming, NoSwitchWithinTheSearchTravelIsAFaultInTheSafeState) {
  CoreParams p = test_params();
  p.max_travel_microsteps = 800;
  p.homing_speed_steps_per_s = 4000.0f;
  Rig r(p);
  r.hal.switch_broken = true;
  r.core.boot(r.tables);
  ASSERT_EQ(r.core.state(), State::kHoming);
  ASSERT_GT(r.run_until(State::kFault, 3000), 0);
  EXPECT_EQ(r.core.fault(), FaultCode::kHomingFailed);
  EXPECT_FALSE(r.hal.enabled);
  EXPECT_EQ(r.hal.position, -homing_search_microsteps(p));  // searched the whole travel, no more
  const std::vector<Event> ev = r.drain();
  EXPECT_TRUE(
      has_event(ev, EventKind::kFault, static_cast<std::uint16_t>(FaultCode::kHomingFailed)));
}

TEST(GripperCoreHoming, OpeningToZeroWithoutTheSwitchSearchesOn) {
  Rig r;
  r.core.boot(r.tables);
  ASSERT_EQ(r.core.state(), State::kIdle);
  ASSERT_EQ(r.core.start_grasp(GraspMode::kToStepTarget, 2000, 0.0f), CommandResult::kOk);
  ASSERT_GT(r.run_until(State::kHolding), 0);
  r.hal.open_limit_at = -300;  // 300 steps were lost while closing
  ASSERT_EQ(r.core.open(), CommandResult::kOk);
  ASSERT_GT(r.run_until(State::kHoming), 0);
  ASSERT_GT(r.run_until(State::kIdle), 0);
  EXPECT_EQ(r.core.position(), 0);
  EXPECT_LE(r.hal.position, -300);
  EXPECT_GE(r.hal.position, -302);
}

TEST(GripperCoreParams, GetAndSetCheckIdRangeWholenessAndState) {
  Rig r;
  r.core.boot(r.tables);
  float v = 0.0f;
  EXPECT_EQ(r.core.get_param(static_cast<std::uint16_t>(ParamId::kMaxSpeedStepsPerS), &v),
            ParamResult::kOk);
  EXPECT_EQ(v, 4000.0f);
  EXPECT_EQ(r.core.get_param(999, &v), ParamResult::kUnknown);
  const auto id = [](ParamId p) { return static_cast<std::uint16_t>(p); };
  EXPECT_EQ(r.core.set_param(id(ParamId::kMaxSpeedStepsPerS), 6000.0f), ParamResult::kOk);
  EXPECT_EQ(r.core.params().max_speed_steps_per_s, 6000.0f);
  EXPECT_EQ(r.core.set_param(id(ParamId::kMaxSpeedStepsPerS), 0.0f), ParamResult::kBadValue);
  EXPECT_EQ(r.core.set_param(id(ParamId::kMaxSpeedStepsPerS), std::nanf("")),
            ParamResult::kBadValue);
  EXPECT_EQ(r.core.set_param(id(ParamId::kStuckTicks), 10.5f), ParamResult::kBadValue);
  EXPECT_EQ(r.core.set_param(id(ParamId::kStuckTicks), 70000.0f), ParamResult::kBadValue);
  EXPECT_EQ(r.core.params().stuck_ticks, 100);  // refused values change nothing
  EXPECT_EQ(r.core.set_param(id(ParamId::kControlPeriodS), 0.002f), ParamResult::kReadOnly);
  EXPECT_EQ(r.core.get_param(id(ParamId::kMicrostepsPerMm), &v), ParamResult::kOk);
  EXPECT_EQ(v, r.tables.microsteps_per_mm);
  // Not while the drive moves.
  ASSERT_EQ(r.core.start_grasp(GraspMode::kToStepTarget, 3000, 0.0f), CommandResult::kOk);
  r.tick();
  EXPECT_EQ(r.core.set_param(id(ParamId::kMaxTravelMicrosteps), 5000.0f), ParamResult::kWrongState);
  EXPECT_EQ(r.core.get_param(id(ParamId::kMaxTravelMicrosteps), &v), ParamResult::kOk);
  EXPECT_EQ(v, 10800.0f);
  // The new speed bound is the one a grasp may ask for.
  ASSERT_GT(r.run_until(State::kHolding), 0);
  ASSERT_EQ(r.core.open(), CommandResult::kOk);
  ASSERT_GT(r.run_until(State::kIdle), 0);
  EXPECT_EQ(r.core.start_grasp(GraspMode::kToStepTarget, 3000, 0.0f, 5999.0f), CommandResult::kOk);
}

TEST(GripperCoreTables, ReplacedTablesAreRecheckedAndBadOnesAreTheSafeState) {
  Rig r;
  r.core.boot(r.tables);
  ASSERT_EQ(r.core.state(), State::kIdle);
  EXPECT_EQ(r.core.tables_replaced(), CommandResult::kOk);
  EXPECT_EQ(r.core.state(), State::kIdle);
  r.tables.column_count = 0;
  EXPECT_EQ(r.core.tables_replaced(), CommandResult::kBadValue);
  EXPECT_EQ(r.core.state(), State::kFault);
  EXPECT_EQ(r.core.fault(), FaultCode::kBadTables);
  EXPECT_FALSE(r.hal.enabled);
}

TEST(GripperCoreFault, AWatchdogResetAtBootIsReportedAndClearable) {
  Rig r;
  r.hal.watchdog_flag = true;
  r.core.boot(r.tables);
  expect_safe_state(r, FaultCode::kWatchdogReset, 0);
  EXPECT_GT(r.hal.kicks, 0);  // still kicked in the safe state
  EXPECT_EQ(r.core.clear_fault(), CommandResult::kOk);
  EXPECT_EQ(r.core.start_grasp(GraspMode::kToStepTarget, 500, 0.0f), CommandResult::kOk);
  EXPECT_GT(r.run_until(State::kHolding), 0);
}

TEST(EventRing, KeepsTheNewestAndCountsTheOverwritten) {
  EventRing ring;
  for (int i = 0; i < EventRing::kCapacity + 3; ++i) {
    Event e;
    e.code = static_cast<std::uint16_t>(i);
    ring.push(e);
  }
  EXPECT_EQ(ring.size(), EventRing::kCapacity);
  EXPECT_EQ(ring.dropped(), 3u);
  Event e;
  ASSERT_TRUE(ring.pop(&e));
  EXPECT_EQ(e.code, 3);
  int n = 1;
  while (ring.pop(&e)) ++n;
  EXPECT_EQ(n, EventRing::kCapacity);
  EXPECT_EQ(e.code, EventRing::kCapacity + 2);
}

}  // namespace
}  // namespace ropegrip::firmware::core

namespace ropegrip::firmware::core {
namespace {

float mean_true_force(const FakeHal& hal) {
  return (hal.true_force(0) + hal.true_force(1) + hal.true_force(2)) / 3.0f;
}

TEST(GripperCoreForceControl, ClosesToTheTargetHoldsItAndBacksOffWhenTheObjectPushesBack) {
  CoreParams p = test_params();
  p.heartbeat_timeout_ms = 0;
  Rig r(p);
  r.hal.contact_rad[0] = r.hal.contact_rad[1] = r.hal.contact_rad[2] = 0.050f;
  r.core.boot(r.tables);
  const float target = 1.5f;
  ASSERT_EQ(r.core.start_grasp(GraspMode::kForceControl, 0, target), CommandResult::kOk);
  ASSERT_GT(r.run_until(State::kHolding), 0);
  bool settled = false;
  for (const Event& e : r.drain())
    settled = settled || (e.kind == EventKind::kLimit &&
                          e.code == static_cast<std::uint16_t>(LimitCode::kForceSettled));
  EXPECT_TRUE(settled);
  EXPECT_NEAR(r.core.contact_force_n(), target, 0.02f * target);
  EXPECT_NEAR(mean_true_force(r.hal), target, 0.05f * target);
  const std::int32_t held = r.hal.position;

  // The object swells (the same turn now means 30 % more force): the drive
  // backs off until the force is back at the target.
  for (float& s : r.hal.slope) s *= 1.3f;
  for (int k = 0; k < 3000; ++k) r.tick();
  EXPECT_LT(r.hal.position, held);
  EXPECT_EQ(r.core.state(), State::kHolding);
  EXPECT_NEAR(r.core.contact_force_n(), target, 0.02f * target);

  // It shrinks again: the drive closes back in.
  const std::int32_t backed = r.hal.position;
  for (float& s : r.hal.slope) s /= 1.5f;
  for (int k = 0; k < 3000; ++k) r.tick();
  EXPECT_GT(r.hal.position, backed);
  EXPECT_NEAR(r.core.contact_force_n(), target, 0.02f * target);
  EXPECT_TRUE(r.hal.enabled);
}

// A stop while the force control holds: it stops regulating, and the drive
// stays where it stopped however the object changes (it used to be acked
// and the regulation went on).
TEST(GripperCoreForceControl, AStopWhileHoldingEndsTheRegulation) {
  CoreParams p = test_params();
  p.heartbeat_timeout_ms = 0;
  Rig r(p);
  r.hal.contact_rad[0] = r.hal.contact_rad[1] = r.hal.contact_rad[2] = 0.050f;
  r.core.boot(r.tables);
  ASSERT_EQ(r.core.start_grasp(GraspMode::kForceControl, 0, 1.5f), CommandResult::kOk);
  ASSERT_GT(r.run_until(State::kHolding), 0);
  ASSERT_EQ(r.core.stop(), CommandResult::kOk);
  for (int k = 0; k < 50; ++k) r.tick();  // any motion in progress runs down
  const std::int32_t stopped = r.hal.position;
  for (float& s : r.hal.slope) s /= 1.5f;  // the object relaxes
  for (int k = 0; k < 2000; ++k) r.tick();
  EXPECT_EQ(r.hal.position, stopped);
  EXPECT_EQ(r.core.state(), State::kHolding);
  // Open still works from there.
  ASSERT_EQ(r.core.open(), CommandResult::kOk);
  ASSERT_GT(r.run_until(State::kIdle), 0);
  EXPECT_EQ(r.core.position(), 0);
}

TEST(GripperCoreForceControl, ATargetBeyondTheTravelEndsInHoldingWithATravelLimit) {
  CoreParams p = test_params();
  p.max_travel_microsteps = 3000;
  Rig r(p);
  r.hal.contact_rad[0] = r.hal.contact_rad[1] = r.hal.contact_rad[2] = 0.050f;
  r.core.boot(r.tables);
  ASSERT_EQ(r.core.start_grasp(GraspMode::kForceControl, 0, 500.0f), CommandResult::kOk);
  ASSERT_GT(r.run_until(State::kHolding), 0);
  EXPECT_EQ(r.hal.position, 3000);
  const std::vector<Event> ev = r.drain();
  EXPECT_TRUE(has_event(ev, EventKind::kLimit, static_cast<std::uint16_t>(LimitCode::kTravelEnd)));
  EXPECT_FALSE(
      has_event(ev, EventKind::kLimit, static_cast<std::uint16_t>(LimitCode::kForceSettled)));
}

}  // namespace
}  // namespace ropegrip::firmware::core
