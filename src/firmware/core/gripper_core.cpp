#include "ropegrip/firmware/core/gripper_core.hpp"

#include <cmath>

namespace ropegrip::firmware::core {

const char* to_string(State state) {
  switch (state) {
    case State::kIdle:
      return "idle";
    case State::kClosing:
      return "closing";
    case State::kContact:
      return "contact";
    case State::kHolding:
      return "holding";
    case State::kOpening:
      return "opening";
    case State::kFault:
      return "fault";
    case State::kHoming:
      return "homing";
  }
  return "?";
}

const char* to_string(FaultCode code) {
  switch (code) {
    case FaultCode::kNone:
      return "none";
    case FaultCode::kAdcOutOfRange:
      return "adc out of range";
    case FaultCode::kSensorStuck:
      return "sensor stuck";
    case FaultCode::kBadTables:
      return "bad tables";
    case FaultCode::kHeartbeatLost:
      return "heartbeat lost";
    case FaultCode::kWatchdogReset:
      return "watchdog reset";
    case FaultCode::kBadParams:
      return "bad params";
    case FaultCode::kHomingFailed:
      return "homing failed";
    case FaultCode::kHomingStopped:
      return "homing stopped";
  }
  return "?";
}

void EventRing::push(const Event& e) {
  if (count_ == kCapacity) {
    head_ = (head_ + 1) % kCapacity;
    --count_;
    ++dropped_;
  }
  items_[(head_ + count_) % kCapacity] = e;
  ++count_;
}

bool EventRing::pop(Event* out) {
  if (count_ == 0) return false;
  *out = items_[head_];
  head_ = (head_ + 1) % kCapacity;
  --count_;
  return true;
}

GripperCore::GripperCore(Hal& hal, const CoreParams& params) : hal_(hal), params_(params) {
  sensing_.run_paper_method(params.paper_method);
}

bool GripperCore::params_ok() const {
  // Every parameter the link can read within the range it may be set to
  // (params.hpp): a port's boot values pass the same checks as set_param's
  // (a heartbeat timeout past 600 s would wrap the µs comparison).
  for (const ParamInfo& info : kParams) {
    float value = 0.0f;
    if (info.id == ParamId::kMicrostepsPerMm ||
        get_param(static_cast<std::uint16_t>(info.id), &value) != ParamResult::kOk)
      continue;  // the tables', or the link's own
    if (!std::isfinite(value) || value < info.min || value > info.max ||
        (info.integer && std::floor(value) != value))
      return false;
  }
  return params_.control_period_s > 0.0f;
}

std::uint16_t GripperCore::baseline_ticks() const {
  const std::uint16_t tables = tables_ ? tables_->baseline_readings : 0;
  return params_.baseline_ticks > tables ? params_.baseline_ticks : tables;
}

void GripperCore::command(std::int32_t goal) {
  moved_last_tick_ = goal != last_commanded_;
  last_commanded_ = goal;
  hal_.command_position(goal + origin_);
}

void GripperCore::push(EventKind kind, std::uint8_t finger, std::uint16_t code, std::uint32_t now) {
  Event e;
  e.kind = kind;
  e.finger = finger;
  e.code = code;
  e.time_us = now;
  events_.push(e);
}

void GripperCore::boot(const sensing::SensingTables& tables) {
  tables_ = &tables;
  booted_ = true;
  const std::uint32_t now = hal_.now_us();
  last_heartbeat_us_ = now;
  profile_.reset(0);
  last_commanded_ = 0;
  FaultCode first = FaultCode::kNone;
  const auto report = [&](FaultCode code) {
    if (first == FaultCode::kNone) first = code;
    push(EventKind::kFault, kNoFinger, static_cast<std::uint16_t>(code), now);
  };
  if (hal_.watchdog_reset_at_boot()) report(FaultCode::kWatchdogReset);
  if (!params_ok() ||
      !profile_.configure(params_.max_speed_steps_per_s, params_.acceleration_steps_per_s2,
                          params_.control_period_s))
    report(FaultCode::kBadParams);
  if (sensing::check_tables(tables).status != sensing::TablesStatus::kOk)
    report(FaultCode::kBadTables);
  if (first != FaultCode::kNone) {
    hal_.set_motor_enabled(false);
    motor_enabled_ = false;
    state_ = State::kFault;
    fault_ = first;
    return;
  }
  hal_.set_motor_enabled(true);
  motor_enabled_ = true;
  if (hal_.open_limit_active()) {
    enter_idle();  // already at the open limit: that is position 0
  } else {
    enter_homing();
  }
}

void GripperCore::enter_homing() {
  state_ = State::kHoming;
  fault_ = FaultCode::kNone;
  stop_requested_ = false;
  limit_reached_ = false;
  sensing_.reset(*tables_);
  still_ticks_ = 0;
  profile_.reset(profile_.position());
  profile_.configure(params_.homing_speed_steps_per_s, params_.acceleration_steps_per_s2,
                     params_.control_period_s);
  homing_from_ = profile_.position();
  for (int i = 0; i < kFingerCount; ++i) same_ticks_[i] = 0;
}

void GripperCore::enter_idle() {
  state_ = State::kIdle;
  fault_ = FaultCode::kNone;
  stop_requested_ = false;
  limit_reached_ = false;
  sensing_.reset(*tables_);  // the next baseline is taken while idle
  still_ticks_ = 0;
  profile_.reset(profile_.position());
  for (int i = 0; i < kFingerCount; ++i) same_ticks_[i] = 0;
}

void GripperCore::enter_fault(FaultCode code, std::uint8_t finger, std::uint32_t now) {
  // Safe state first: driver off, no further position commands.
  hal_.set_motor_enabled(false);
  motor_enabled_ = false;
  profile_.halt();
  state_ = State::kFault;
  fault_ = code;
  push(EventKind::kFault, finger, static_cast<std::uint16_t>(code), now);
}

void GripperCore::heartbeat() {
  if (booted_) last_heartbeat_us_ = hal_.now_us();
}

float GripperCore::contact_force_n() const {
  float sum = 0.0f;
  int n = 0;
  for (int i = 0; i < kFingerCount; ++i) {
    const sensing::FingerReadout& r = sensing_.finger(i);
    if (r.contact) {
      sum += r.model.force_n;
      ++n;
    }
  }
  return n > 0 ? sum / static_cast<float>(n) : 0.0f;
}

bool GripperCore::supervise(std::uint32_t now) {
  for (int i = 0; i < kFingerCount; ++i) {
    if (codes_[i] >= tables_->adc_modulus) {
      enter_fault(FaultCode::kAdcOutOfRange, static_cast<std::uint8_t>(i), now);
      return false;
    }
  }
  if (params_.stuck_ticks > 0) {
    for (int i = 0; i < kFingerCount; ++i) {
      if (codes_[i] != last_code_[i]) {
        same_ticks_[i] = 0;
      } else if (moved_last_tick_ && same_ticks_[i] < 0xFFFF) {
        ++same_ticks_[i];
      }
      last_code_[i] = codes_[i];
      if (same_ticks_[i] >= params_.stuck_ticks) {
        enter_fault(FaultCode::kSensorStuck, static_cast<std::uint8_t>(i), now);
        return false;
      }
    }
  }
  if (params_.heartbeat_timeout_ms > 0 && state_ != State::kIdle &&
      now - last_heartbeat_us_ > params_.heartbeat_timeout_ms * 1000u) {
    enter_fault(FaultCode::kHeartbeatLost, kNoFinger, now);
    return false;
  }
  return true;
}

void GripperCore::tick() {
  control_tick();
  while (background_step().work != sensing::FitWork::kNone) {
  }
}

sensing::BackgroundStep GripperCore::background_step() {
  if (!booted_ || tables_ == nullptr) return {};
  if (probe_ != nullptr) probe_->before_background();
  const sensing::BackgroundStep step = sensing_.background_step(*tables_);
  if (probe_ != nullptr) probe_->after_background(step);
  return step;
}

void GripperCore::control_tick() {
  if (!booted_) return;
  hal_.kick_watchdog();
  ++ticks_;
  if (state_ == State::kFault) {
    if (motor_enabled_) {
      hal_.set_motor_enabled(false);
      motor_enabled_ = false;
    }
    return;
  }
  const std::uint32_t now = hal_.now_us();
  hal_.read_adc(codes_);
  if (!supervise(now)) return;

  // The open-limit switch, where the drive is meant to reach it, re-zeroes it:
  // HAL position origin_ + here becomes the core's 0.
  const bool at_open_limit =
      (state_ == State::kHoming || state_ == State::kOpening) && hal_.open_limit_active();
  if (at_open_limit) {
    origin_ += profile_.position();
    profile_.reset(0);
    last_commanded_ = 0;
    enter_idle();
  }
  const std::int32_t here = profile_.position();
  if (state_ == State::kHoming) {
    if (stop_requested_) {
      // Stopped on request: decelerate, then fault (the drive is not homed;
      // clear_fault searches again).
      if (profile_.still()) {
        enter_fault(FaultCode::kHomingStopped, kNoFinger, now);
        return;
      }
      command(profile_.advance(here));
      return;
    }
    std::int32_t goal = here;
    const std::int32_t search_end = homing_from_ - homing_search_microsteps(params_);
    if (here <= search_end && profile_.still()) {
      enter_fault(FaultCode::kHomingFailed, kNoFinger, now);
      return;
    }
    goal = profile_.advance(search_end);
    command(goal);
    return;
  }

  // Sensing on the position the drive reached during the last tick.
  if (probe_ != nullptr) probe_->before_sensing();
  sensing_.update(*tables_, here, codes_, now);
  if (probe_ != nullptr) probe_->after_sensing();
  if (!sensing_.drive().has_moved()) ++still_ticks_;

  std::int32_t goal = here;
  switch (state_) {
    case State::kHoming:  // handled above
    case State::kIdle:
    case State::kFault:
      break;
    case State::kHolding:
      if (stop_requested_) {
        // A stop while the force control moves: decelerate to a standstill.
        if (!profile_.still()) goal = profile_.advance(here);
      } else if (mode_ == GraspMode::kForceControl) {
        goal = regulate_force(here, now);
      }
      break;
    case State::kClosing:
    case State::kContact: {
      if (state_ == State::kClosing) {
        for (int i = 0; i < kFingerCount; ++i) {
          if (sensing_.finger(i).contact) {
            state_ = State::kContact;
            contact_position_ = here;
            push(EventKind::kContact, static_cast<std::uint8_t>(i), 0, now);
            break;
          }
        }
      }
      if (mode_ == GraspMode::kForceControl && state_ == State::kContact && !stop_requested_) {
        goal = regulate_force(here, now);
        break;
      }
      if (mode_ == GraspMode::kToForceLimit && !limit_reached_ && state_ == State::kContact &&
          contact_force_n() >= force_limit_n_) {
        limit_reached_ = true;
        profile_.stop_soon();
        push(EventKind::kLimit, kNoFinger, static_cast<std::uint16_t>(LimitCode::kForceLimit), now);
      }
      const bool arrived = here == target_ && profile_.still();
      if ((profile_.stopping() && profile_.still()) || arrived) {
        if (arrived && mode_ != GraspMode::kToStepTarget && !limit_reached_)
          push(EventKind::kLimit, kNoFinger, static_cast<std::uint16_t>(LimitCode::kTravelEnd),
               now);
        state_ = State::kHolding;
        profile_.reset(here);
        break;
      }
      if (still_ticks_ >= baseline_ticks() || sensing_.drive().has_moved())
        goal = profile_.advance(target_);
      break;
    }
    case State::kOpening:
      if (profile_.stopping() && profile_.still()) {
        enter_idle();  // stopped on request, short of the open limit
        break;
      }
      if (here == 0 && profile_.still()) {
        enter_homing();  // at 0 but no switch: steps were lost, search on
        break;
      }
      goal = profile_.advance(0);
      break;
  }
  command(goal);
}

CommandResult GripperCore::start_grasp(GraspMode mode, std::int32_t target_microsteps,
                                       float force_limit_n, float speed_steps_per_s) {
  if (!booted_ || state_ != State::kIdle) return CommandResult::kWrongState;
  if (mode == GraspMode::kToForceLimit || mode == GraspMode::kForceControl) {
    if (!std::isfinite(force_limit_n) || force_limit_n <= 0.0f) return CommandResult::kBadValue;
    if (target_microsteps <= 0) target_microsteps = params_.max_travel_microsteps;
  } else if (mode != GraspMode::kToStepTarget) {
    return CommandResult::kBadValue;
  }
  if (target_microsteps <= profile_.position() || target_microsteps > params_.max_travel_microsteps)
    return CommandResult::kBadValue;
  if (!std::isfinite(speed_steps_per_s) || speed_steps_per_s < 0.0f ||
      speed_steps_per_s > params_.max_speed_steps_per_s)
    return CommandResult::kBadValue;
  profile_.configure(speed_steps_per_s > 0.0f ? speed_steps_per_s : params_.max_speed_steps_per_s,
                     params_.acceleration_steps_per_s2, params_.control_period_s);
  mode_ = mode;
  target_ = target_microsteps;
  force_limit_n_ = force_limit_n;
  limit_reached_ = false;
  slope_count_ = slope_head_ = 0;
  stiffness_n_per_step_ = 0.0f;
  settled_ticks_ = 0;
  settled_reported_ = false;
  stop_requested_ = false;
  profile_.resume();
  state_ = State::kClosing;
  heartbeat();
  return CommandResult::kOk;
}

CommandResult GripperCore::stop() {
  if (!booted_) return CommandResult::kWrongState;
  // Every state that can move the drive decelerates it to a standstill:
  // closing, contact and opening hold where they stop, holding stops its
  // force control, homing ends in fault (not homed). Idle and fault do not
  // move.
  if (state_ == State::kClosing || state_ == State::kContact || state_ == State::kOpening ||
      state_ == State::kHolding || state_ == State::kHoming) {
    stop_requested_ = true;
    profile_.stop_soon();
  }
  heartbeat();
  return CommandResult::kOk;
}

CommandResult GripperCore::open() {
  if (!booted_ || state_ == State::kFault || state_ == State::kHoming)
    return CommandResult::kWrongState;
  // Opening again after a stop during the opening resumes it.
  if (state_ != State::kOpening || stop_requested_) {
    state_ = State::kOpening;
    stop_requested_ = false;
    profile_.configure(params_.max_speed_steps_per_s, params_.acceleration_steps_per_s2,
                       params_.control_period_s);
    profile_.resume();  // keeps the speed: a closing drive decelerates and reverses
  }
  heartbeat();
  return CommandResult::kOk;
}

CommandResult GripperCore::clear_fault() {
  if (!booted_ || state_ != State::kFault) return CommandResult::kWrongState;
  if (!params_ok() ||
      !profile_.configure(params_.max_speed_steps_per_s, params_.acceleration_steps_per_s2,
                          params_.control_period_s) ||
      sensing::check_tables(*tables_).status != sensing::TablesStatus::kOk)
    return CommandResult::kWrongState;
  last_commanded_ = profile_.position();
  moved_last_tick_ = false;
  heartbeat();
  hal_.set_motor_enabled(true);
  motor_enabled_ = true;
  if (hal_.open_limit_active()) {
    origin_ += profile_.position();
    profile_.reset(0);
    last_commanded_ = 0;
    enter_idle();
  } else {
    enter_homing();
  }
  return CommandResult::kOk;
}

ParamResult GripperCore::get_param(std::uint16_t id, float* value) const {
  switch (static_cast<ParamId>(id)) {
    case ParamId::kMaxSpeedStepsPerS:
      *value = params_.max_speed_steps_per_s;
      return ParamResult::kOk;
    case ParamId::kAccelerationStepsPerS2:
      *value = params_.acceleration_steps_per_s2;
      return ParamResult::kOk;
    case ParamId::kMaxTravelMicrosteps:
      *value = static_cast<float>(params_.max_travel_microsteps);
      return ParamResult::kOk;
    case ParamId::kStuckTicks:
      *value = params_.stuck_ticks;
      return ParamResult::kOk;
    case ParamId::kHeartbeatTimeoutMs:
      *value = static_cast<float>(params_.heartbeat_timeout_ms);
      return ParamResult::kOk;
    case ParamId::kHomingSpeedStepsPerS:
      *value = params_.homing_speed_steps_per_s;
      return ParamResult::kOk;
    case ParamId::kBaselineTicks:
      *value = params_.baseline_ticks;
      return ParamResult::kOk;
    case ParamId::kControlPeriodS:
      *value = params_.control_period_s;
      return ParamResult::kOk;
    case ParamId::kMicrostepsPerMm:
      *value = tables_ ? tables_->microsteps_per_mm : 0.0f;
      return ParamResult::kOk;
    case ParamId::kForceToleranceFraction:
      *value = params_.force_tolerance_fraction;
      return ParamResult::kOk;
    case ParamId::kForceSettleTimeS:
      *value = params_.force_settle_time_s;
      return ParamResult::kOk;
    case ParamId::kForceApproachGain:
      *value = params_.force_approach_gain;
      return ParamResult::kOk;
    case ParamId::kTelemetryEveryTicks:  // the link's
      break;
  }
  return ParamResult::kUnknown;
}

ParamResult GripperCore::set_param(std::uint16_t id, float value) {
  const ParamInfo* info = find_param(id);
  if (info == nullptr || info->id == ParamId::kTelemetryEveryTicks) return ParamResult::kUnknown;
  if (!info->writable) return ParamResult::kReadOnly;
  if (state_ != State::kIdle && state_ != State::kFault) return ParamResult::kWrongState;
  if (!std::isfinite(value) || value < info->min || value > info->max ||
      (info->integer && std::floor(value) != value))
    return ParamResult::kBadValue;
  switch (info->id) {
    case ParamId::kMaxSpeedStepsPerS:
      params_.max_speed_steps_per_s = value;
      break;
    case ParamId::kAccelerationStepsPerS2:
      params_.acceleration_steps_per_s2 = value;
      break;
    case ParamId::kMaxTravelMicrosteps:
      params_.max_travel_microsteps = static_cast<std::int32_t>(value);
      break;
    case ParamId::kStuckTicks:
      params_.stuck_ticks = static_cast<std::uint16_t>(value);
      break;
    case ParamId::kHeartbeatTimeoutMs:
      params_.heartbeat_timeout_ms = static_cast<std::uint32_t>(value);
      break;
    case ParamId::kHomingSpeedStepsPerS:
      params_.homing_speed_steps_per_s = value;
      break;
    case ParamId::kBaselineTicks:
      params_.baseline_ticks = static_cast<std::uint16_t>(value);
      break;
    case ParamId::kForceToleranceFraction:
      params_.force_tolerance_fraction = value;
      break;
    case ParamId::kForceSettleTimeS:
      params_.force_settle_time_s = value;
      break;
    case ParamId::kForceApproachGain:
      params_.force_approach_gain = value;
      break;
    case ParamId::kTelemetryEveryTicks:
    case ParamId::kControlPeriodS:
    case ParamId::kMicrostepsPerMm:
      return ParamResult::kReadOnly;
  }
  return ParamResult::kOk;
}

void GripperCore::update_stiffness(std::int32_t here, float force_n) {
  slope_position_[slope_head_] = here;
  slope_force_[slope_head_] = force_n;
  slope_head_ = (slope_head_ + 1) % kSlopeWindow;
  if (slope_count_ < kSlopeWindow) ++slope_count_;
  // The secant from first contact and the slope over the last window: the
  // finger stiffens as the contact moves toward its base, so take the larger
  // (the smaller step): the force is approached from below.
  float s = 0.0f;
  const std::int32_t travel = here - contact_position_;
  if (travel >= 10 && force_n > 0.0f) s = force_n / static_cast<float>(travel);
  const int oldest = slope_count_ < kSlopeWindow ? 0 : slope_head_;
  const std::int32_t dx = here - slope_position_[oldest];
  const float df = force_n - slope_force_[oldest];
  if (dx >= 10 && df > 0.0f) s = std::fmax(s, df / static_cast<float>(dx));
  if (s > stiffness_n_per_step_ || (s > 0.0f && dx >= 10)) stiffness_n_per_step_ = s;
}

std::int32_t GripperCore::regulate_force(std::int32_t here, std::uint32_t now) {
  const float force = contact_force_n();
  const float error = force_limit_n_ - force;
  const float band = params_.force_tolerance_fraction * force_limit_n_;
  update_stiffness(here, force);
  if (stiffness_n_per_step_ <= 0.0f) return profile_.advance(target_);  // no slope yet: close on

  // Holding inside twice the band: stand still (no hunting on sensor noise).
  if (state_ == State::kHolding && std::fabs(error) <= 2.0f * band && profile_.still()) return here;

  float ahead = params_.force_approach_gain * error / stiffness_n_per_step_;
  const float bound = static_cast<float>(params_.max_travel_microsteps);
  ahead = std::fmax(-bound, std::fmin(bound, ahead));
  std::int32_t aim = here + static_cast<std::int32_t>(ahead);
  if (aim > target_) aim = target_;
  if (aim < 0) aim = 0;
  float speed = std::fabs(error) / (stiffness_n_per_step_ * params_.force_settle_time_s);
  speed = std::fmax(1.0f, std::fmin(params_.max_speed_steps_per_s, speed));
  profile_.configure(speed, params_.acceleration_steps_per_s2, params_.control_period_s);
  const std::int32_t goal = profile_.advance(aim);

  if (std::fabs(error) <= band && profile_.still()) {
    if (settled_ticks_ < 0xFFFF) ++settled_ticks_;
  } else {
    settled_ticks_ = 0;
  }
  if (state_ == State::kContact && settled_ticks_ >= 10) {
    state_ = State::kHolding;
    if (!settled_reported_) {
      settled_reported_ = true;
      push(EventKind::kLimit, kNoFinger, static_cast<std::uint16_t>(LimitCode::kForceSettled), now);
    }
  }
  if (state_ == State::kContact && here >= target_ && error > band && profile_.still()) {
    state_ = State::kHolding;  // the travel ends short of the force
    push(EventKind::kLimit, kNoFinger, static_cast<std::uint16_t>(LimitCode::kTravelEnd), now);
  }
  return goal;
}

CommandResult GripperCore::tables_replaced() {
  if (!booted_ || (state_ != State::kIdle && state_ != State::kFault))
    return CommandResult::kWrongState;
  sensing_.reset();
  still_ticks_ = 0;
  if (sensing::check_tables(*tables_).status != sensing::TablesStatus::kOk) {
    if (state_ != State::kFault) enter_fault(FaultCode::kBadTables, kNoFinger, hal_.now_us());
    return CommandResult::kBadValue;
  }
  sensing_.reset(*tables_);  // derived from the new tables now, not in a tick
  return CommandResult::kOk;
}

}  // namespace ropegrip::firmware::core
