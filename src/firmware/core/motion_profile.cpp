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
  const float remaining = static_cast<float>(target - whole_) - frac_;
  const float dir = remaining > 0.0f ? 1.0f : (remaining < 0.0f ? -1.0f : 0.0f);
  const float braking = speed_ * speed_ / (2.0f * acceleration_);
  const float dv = acceleration_ * dt_;
  if (stopping_ || dir == 0.0f || speed_ * dir < 0.0f || std::fabs(remaining) <= braking) {
    // Decelerate toward a standstill (also: moving away from the target).
    speed_ = speed_ > 0.0f ? std::fmax(0.0f, speed_ - dv) : std::fmin(0.0f, speed_ + dv);
  } else {
    speed_ = dir > 0.0f ? std::fmin(max_speed_, speed_ + dv) : std::fmax(-max_speed_, speed_ - dv);
  }
  frac_ += speed_ * dt_;
  const float whole = std::floor(frac_);
  whole_ += static_cast<std::int32_t>(whole);
  frac_ -= whole;
  // Arrival: clamp on the target (never past it) and stand still there.
  const float past = static_cast<float>(whole_ - target) + frac_;  // > 0: beyond, going up
  if ((dir > 0.0f && speed_ >= 0.0f && past >= 0.0f) ||
      (dir < 0.0f && speed_ <= 0.0f && past <= 0.0f) || (dir == 0.0f && speed_ == 0.0f)) {
    whole_ = target;
    frac_ = 0.0f;
    speed_ = 0.0f;
  }
  return whole_;
}

}  // namespace ropegrip::firmware::core
