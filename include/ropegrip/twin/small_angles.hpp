// cos, sin and atan2 for the small rotations of the co-rotational finger.
// A node turns, and an element's chord turns against its rest direction, by
// tenths of a radian; there short series are exact to a few ulp and cost a
// fraction of libm's general routines, which the twin calls some 10⁸ times
// a grasp set (docs/twin.md, "Cost"). Larger angles go to libm.
#pragma once

#include <Eigen/Core>
#include <cmath>

namespace ropegrip::twin {

// Below this |angle| (rad) the series are used: the first term left out is
// under 10⁻¹⁸ of the result there.
inline constexpr double kSmallAngleRad = 0.5;

// cos and sin of `angle`: Taylor series to θ¹⁵ (sin) and θ¹⁴ (cos) for
// |θ| < kSmallAngleRad, else std::cos and std::sin.
inline void small_angle_cos_sin(double angle, double* c, double* s) {
  if (!(std::fabs(angle) < kSmallAngleRad)) {
    *c = std::cos(angle);
    *s = std::sin(angle);
    return;
  }
  const double u = angle * angle;
  double ps = -1.0 / 1307674368000.0;  // −1/15!
  ps = ps * u + 1.0 / 6227020800.0;    // 1/13!
  ps = ps * u - 1.0 / 39916800.0;      // −1/11!
  ps = ps * u + 1.0 / 362880.0;        // 1/9!
  ps = ps * u - 1.0 / 5040.0;
  ps = ps * u + 1.0 / 120.0;
  ps = ps * u - 1.0 / 6.0;
  *s = angle + angle * u * ps;
  double pc = 1.0 / 87178291200.0;  // 1/14!
  pc = pc * u - 1.0 / 479001600.0;  // −1/12!
  pc = pc * u + 1.0 / 3628800.0;    // 1/10!
  pc = pc * u - 1.0 / 40320.0;      // −1/8!
  pc = pc * u + 1.0 / 720.0;
  pc = pc * u - 1.0 / 24.0;
  pc = pc * u + 0.5;
  *c = 1.0 - u * pc;
}

// atan2(y, x) of a unit vector (x, y): for x > 0.95 (|angle| < 0.318 rad),
// the half-angle form 2·atan(t), t = y/(1 + x) with |t| < 0.161, and atan's
// series to t²³ (the first term left out is under 10⁻¹⁸ of t); else
// std::atan2.
inline double unit_vector_angle(double x, double y) {
  if (!(x > 0.95)) return std::atan2(y, x);
  const double t = y / (1.0 + x);
  const double u = t * t;
  double p = -1.0 / 23.0;
  p = p * u + 1.0 / 21.0;
  p = p * u - 1.0 / 19.0;
  p = p * u + 1.0 / 17.0;
  p = p * u - 1.0 / 15.0;
  p = p * u + 1.0 / 13.0;
  p = p * u - 1.0 / 11.0;
  p = p * u + 1.0 / 9.0;
  p = p * u - 1.0 / 7.0;
  p = p * u + 1.0 / 5.0;
  p = p * u - 1.0 / 3.0;
  return 2.0 * (t + t * u * p);
}

// v turned by `angle` (a node's rotation, an offset carried with it).
inline Eigen::Vector2d rotated(const Eigen::Vector2d& v, double angle) {
  double c = 1.0, s = 0.0;
  small_angle_cos_sin(angle, &c, &s);
  return {c * v.x() - s * v.y(), s * v.x() + c * v.y()};
}

}  // namespace ropegrip::twin
