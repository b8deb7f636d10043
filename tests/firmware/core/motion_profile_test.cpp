// The firmware's trapezoidal profile: arrival without overshoot, the speed
// and acceleration limits, both directions, stop_soon, and the same motion as
// the twin's TrapezoidMove (copied below in double, as the reference).
#include "ropegrip/firmware/core/motion_profile.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace ropegrip::firmware::core {
namespace {

constexpr float kDt = 1e-3f;

// The twin's TrapezoidMove::advance (src/twin/gripper_twin.cpp), verbatim in double.
struct TwinReference {
  double max_speed, acceleration, position = 0.0, speed = 0.0;
  bool stopping = false;
  long advance(double dt, long target) {
    const double remaining = static_cast<double>(target) - position;
    const double dv = acceleration * dt;
    double want = 0.0;
    if (!stopping && remaining > 0.0) {
      const double half = 0.5 * dv;
      want = std::min(max_speed, std::sqrt(half * half + 2.0 * acceleration * remaining) - half);
    }
    speed = speed < want ? std::min(want, speed + dv) : std::max(want, speed - dv);
    position = std::min(position + speed * dt, static_cast<double>(target));
    if (position >= target) speed = 0.0;
    return static_cast<long>(std::floor(position));
  }
};

// Runs to a standstill on target; returns the positions, one per tick.
std::vector<std::int32_t> run(TrapezoidProfile& p, std::int32_t target, int max_ticks = 100000) {
  std::vector<std::int32_t> out{p.position()};
  for (int k = 0; k < max_ticks; ++k) {
    out.push_back(p.advance(target));
    if (p.position() == target && p.still()) break;
  }
  return out;
}

void expect_within_limits(const std::vector<std::int32_t>& x, std::int32_t target, float vmax,
                          float acc) {
  const bool up = target >= x.front() && x.front() != target;
  // Per-tick step counts: ≤ vmax·dt (+1 for the integer floor), change
  // between ticks ≤ acc·dt² (+2 for the floor of both), never past the target.
  for (size_t k = 1; k < x.size(); ++k) {
    if (up) {
      EXPECT_LE(x[k], target) << "tick " << k;
    } else {
      EXPECT_GE(x[k], target) << "tick " << k;
    }
    const float v = static_cast<float>(std::abs(x[k] - x[k - 1]));
    EXPECT_LE(v, vmax * kDt + 1.0f) << "tick " << k;
    if (k >= 2) {
      const float dv = static_cast<float>(std::abs((x[k] - x[k - 1]) - (x[k - 1] - x[k - 2])));
      EXPECT_LE(dv, acc * kDt * kDt + 2.0f) << "tick " << k;
    }
  }
  EXPECT_EQ(x.back(), target);
}

TEST(TrapezoidProfile, ReachesTheTargetWithoutOvershootWithinSpeedAndAcceleration) {
  for (const std::int32_t target : {1, 7, 150, 2000, 10800, 40000}) {
    TrapezoidProfile p;
    ASSERT_TRUE(p.configure(8000.0f, 80000.0f, kDt));
    p.reset(0);
    const auto x = run(p, target);
    expect_within_limits(x, target, 8000.0f, 80000.0f);
    EXPECT_TRUE(p.still());
  }
}

TEST(TrapezoidProfile, ReachesMaxSpeedOnALongMoveAndTakesTheTrapezoidsTime) {
  TrapezoidProfile p;
  ASSERT_TRUE(p.configure(4000.0f, 40000.0f, kDt));
  p.reset(0);
  float top = 0.0f;
  int ticks = 0;
  while (!(p.position() == 8000 && p.still()) && ticks < 100000) {
    p.advance(8000);
    top = std::max(top, p.speed());
    ++ticks;
  }
  EXPECT_FLOAT_EQ(top, 4000.0f);
  // 8000 / 4000 + 4000 / 40000 = 2.1 s, a few ticks of discretisation.
  EXPECT_NEAR(ticks, 2100, 20);
}

TEST(TrapezoidProfile, MatchesTheTwinsTrapezoidMove) {
  for (const long target : {300L, 5000L, 10800L}) {
    TrapezoidProfile p;
    ASSERT_TRUE(p.configure(6000.0f, 50000.0f, kDt));
    p.reset(0);
    TwinReference ref{6000.0, 50000.0};
    for (int k = 0; k < 4000; ++k) {
      const long expected = ref.advance(1e-3, target);
      const std::int32_t got = p.advance(static_cast<std::int32_t>(target));
      ASSERT_NEAR(got, expected, 1) << "target " << target << " tick " << k;
      if (k == 300 && target == 10800) {
        p.stop_soon();
        ref.stopping = true;
      }
    }
    EXPECT_NEAR(p.speed(), ref.speed, 1.0);
  }
}

TEST(TrapezoidProfile, GoesDownToZeroAndReversesMidMoveWithoutOvershoot) {
  TrapezoidProfile p;
  ASSERT_TRUE(p.configure(8000.0f, 80000.0f, kDt));
  p.reset(6000);
  expect_within_limits(run(p, 0), 0, 8000.0f, 80000.0f);
  // Reversal: close for a while, then open to 0.
  p.reset(0);
  std::vector<std::int32_t> x{0};
  for (int k = 0; k < 150; ++k) x.push_back(p.advance(10000));
  EXPECT_GT(p.speed(), 7000.0f);
  const std::int32_t at_reverse = p.position();
  for (int k = 0; k < 100000 && !(p.position() == 0 && p.still()); ++k) x.push_back(p.advance(0));
  expect_within_limits(x, 0, 8000.0f, 80000.0f);
  EXPECT_GT(*std::max_element(x.begin(), x.end()), at_reverse);  // braked before reversing
  EXPECT_GE(*std::min_element(x.begin(), x.end()), 0);
}

// The speed never changes by more than a·dt a tick, whatever the target
// and the bound do (the force control re-aims and re-bounds every tick): a
// target that jumps back inside the braking distance is passed, slowing
// down, and returned to; a bound lowered below the speed is come down to.
TEST(TrapezoidProfile, NoSpeedStepAboveTheAccelerationWhenTheTargetOrTheBoundMoves) {
  TrapezoidProfile p;
  ASSERT_TRUE(p.configure(8000.0f, 80000.0f, kDt));
  p.reset(0);
  const float dv = 80000.0f * kDt * 1.001f;
  float last = 0.0f;
  auto step = [&](std::int32_t target) {
    p.advance(target);
    EXPECT_LE(std::fabs(p.speed() - last), dv) << "at " << p.position();
    last = p.speed();
  };
  for (int k = 0; k < 200; ++k) step(20000);
  ASSERT_FLOAT_EQ(p.speed(), 8000.0f);
  const std::int32_t jump_back = p.position() + 5;  // 5 steps ahead at 8 steps a tick
  for (int k = 0; k < 400 && !(p.position() == jump_back && p.still()); ++k) step(jump_back);
  EXPECT_EQ(p.position(), jump_back);
  EXPECT_TRUE(p.still());
  // Under way again, then the bound drops from 8000 to 1000 microsteps/s.
  for (int k = 0; k < 200; ++k) step(40000);
  ASSERT_TRUE(p.configure(1000.0f, 80000.0f, kDt));
  int ticks = 0;
  while (p.speed() > 1000.0f && ticks < 1000) {
    step(40000);
    ++ticks;
  }
  EXPECT_NEAR(ticks, 7000 / 80, 2);  // (8000 − 1000) / (a·dt) ticks
  for (int k = 0; k < 50; ++k) step(40000);
  EXPECT_FLOAT_EQ(p.speed(), 1000.0f);
}

TEST(TrapezoidProfile, StopSoonDeceleratesAtTheAccelerationAndStaysStill) {
  TrapezoidProfile p;
  ASSERT_TRUE(p.configure(8000.0f, 80000.0f, kDt));
  p.reset(0);
  for (int k = 0; k < 200; ++k) p.advance(20000);
  ASSERT_FLOAT_EQ(p.speed(), 8000.0f);
  p.stop_soon();
  int ticks = 0;
  const std::int32_t from = p.position();
  while (!p.still() && ticks < 1000) {
    p.advance(20000);
    ++ticks;
  }
  EXPECT_EQ(ticks, 100);                         // 8000 / 80000 s
  EXPECT_NEAR(p.position() - from, 400 - 4, 6);  // v²/2a less the discretisation
  const std::int32_t stopped = p.position();
  for (int k = 0; k < 50; ++k) p.advance(20000);
  EXPECT_EQ(p.position(), stopped);
  p.resume();
  p.advance(20000);
  EXPECT_GT(p.speed(), 0.0f);
}

TEST(TrapezoidProfile, ConfigureRefusesNonPositiveOrNonFiniteValues) {
  TrapezoidProfile p;
  EXPECT_FALSE(p.configure(0.0f, 1.0f, kDt));
  EXPECT_FALSE(p.configure(1.0f, -1.0f, kDt));
  EXPECT_FALSE(p.configure(1.0f, 1.0f, 0.0f));
  EXPECT_FALSE(p.configure(std::nanf(""), 1.0f, kDt));
  EXPECT_TRUE(p.configure(1.0f, 1.0f, kDt));
}

}  // namespace
}  // namespace ropegrip::firmware::core
