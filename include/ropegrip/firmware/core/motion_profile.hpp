// Trapezoidal stepper profile of the firmware core, one advance per control
// tick, in integer microsteps. Same behaviour as the twin's TrapezoidMove
// (include/ropegrip/twin/gripper_twin.hpp) in the closing direction, extended
// to both directions (opening) and a reversal mid-move. float, no heap.
#pragma once

#include <cstdint>

namespace ropegrip::firmware::core {

class TrapezoidProfile {
 public:
  // Speed in microsteps/s, acceleration in microsteps/s², dt the control
  // period in s. Returns false (and keeps the old values) unless all three
  // are finite and positive.
  bool configure(float max_speed, float acceleration, float dt_s);
  // Still at `position`, stop request cleared.
  void reset(std::int32_t position);
  // One tick toward `target`: accelerates to the max speed, decelerates to
  // stop on the target (or, after stop_soon, to a stop as soon as possible),
  // the speed changing by at most acceleration · dt a tick. A target that
  // came nearer than the drive can stop is passed and returned to; float
  // rounding can do the same by 1–4 microsteps on a fixed target (13 of
  // 4,000 random moves, none at the default limits; docs/firmware.md).
  // Returns the commanded position (floor of the exact one).
  std::int32_t advance(std::int32_t target);
  void stop_soon() { stopping_ = true; }
  void resume() { stopping_ = false; }
  // Immediate stop (safe state): speed to 0, position kept.
  void halt() { speed_ = 0.0f; }

  std::int32_t position() const { return whole_; }
  float speed() const { return speed_; }  // signed, microsteps/s
  bool still() const { return speed_ == 0.0f; }
  bool stopping() const { return stopping_; }
  float max_speed() const { return max_speed_; }
  float acceleration() const { return acceleration_; }

 private:
  float max_speed_ = 1.0f;
  float acceleration_ = 1.0f;
  float dt_ = 1e-3f;
  std::int32_t whole_ = 0;  // exact position = whole_ + frac_, frac_ in [0, 1)
  float frac_ = 0.0f;
  float speed_ = 0.0f;
  bool stopping_ = false;
};

}  // namespace ropegrip::firmware::core
