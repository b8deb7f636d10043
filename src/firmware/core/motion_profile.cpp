#include "ropegrip/firmware/core/motion_profile.hpp"

#include <cmath>

namespace ropegrip::firmware::core {

namespace {
bool positive_finite(float x) {
  return std::isfinite(x) && x > 0.0f;
}
}  // namespace

bool TrapezoidProfile::configure(float max_speed, float acceleration, float dt_s) {
  if (!positive_finite(max_speed) || !positive_finite(acceleration) || !positive_finite(dt_s))
    return false;
  max_speed_ = max_speed;
  acceleration_ = acceleration;
  dt_ = dt_s;
  return true;
}

void TrapezoidProfile::reset(std::int32_t position) {
  whole_ = position;
  frac_ = 0.0f;
  speed_ = 0.0f;
  stopping_ = false;
}

std::int32_t TrapezoidProfile::advance(std::int32_t target) {
  // The speed changes by at most dv = acceleration · dt a tick, whatever
  // happens to the target or the speed bound (a stepper pushed harder loses
  // steps). Toward the target it runs at most at the speed from which
  // stepping down by dv a tick stops it in the distance left, this tick's
  // step included: d(v) = dt · Σ_k≥0 (v − k·dv) = v² / 2a + v·dt / 2, so
  // v_stop(r) = √((a·dt/2)² + 2·a·r) − a·dt/2.
  const float remaining = static_cast<float>(target - whole_) - frac_;
  const float dir = remaining > 0.0f ? 1.0f : (remaining < 0.0f ? -1.0f : 0.0f);
  const float dv = acceleration_ * dt_;
  float want = 0.0f;  // the speed to move toward
  if (!stopping_ && dir != 0.0f) {
    const float half = 0.5f * dv;
    const float v_stop =
        std::sqrt(half * half + 2.0f * acceleration_ * std::fabs(remaining)) - half;
    want = dir * std::fmin(max_speed_, v_stop);
  }
  speed_ = speed_ < want ? std::fmin(want, speed_ + dv) : std::fmax(want, speed_ - dv);
  frac_ += speed_ * dt_;
  const float whole = std::floor(frac_);
  whole_ += static_cast<std::int32_t>(whole);
  frac_ -= whole;
  // Arrival: reaching the target at a speed the next tick takes away (at
  // most dv) or that it would stop from within less than a step
  // (v²/2a + v·dt/2 < 1), the position stays on it and the speed runs down
  // to 0 at dv a tick. Faster (a target that came nearer than the drive can
  // stop) it runs on past it, slowing down, and comes back. (The bound of dv
  // alone let float rounding at low accelerations run a fraction past a
  // target below, which is a whole step there.)
  const float past = static_cast<float>(whole_ - target) + frac_;  // > 0: beyond, going up
  const bool reached = (dir > 0.0f && past >= 0.0f) || (dir < 0.0f && past <= 0.0f);
  const float v = std::fabs(speed_);
  if ((reached || dir == 0.0f) &&
      (v <= 1.001f * dv || v * v / (2.0f * acceleration_) + 0.5f * v * dt_ < 1.0f)) {
    whole_ = target;
    frac_ = 0.0f;
  }
  return whole_;
}

}  // namespace ropegrip::firmware::core
