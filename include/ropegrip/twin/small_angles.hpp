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
  // Estrin's scheme, not Horner's: the same terms in a tree a third as
  // deep, since these sit on the twin's latency-bound paths.
  const double u = angle * angle;
  const double u2 = u * u;
  const double u4 = u2 * u2;
  const double s01 = -1.0 / 6.0 + u * (1.0 / 120.0);
  const double s23 = -1.0 / 5040.0 + u * (1.0 / 362880.0);          // −1/7!, 1/9!
  const double s45 = -1.0 / 39916800.0 + u * (1.0 / 6227020800.0);  // −1/11!, 1/13!
  const double s6 = -1.0 / 1307674368000.0;                         // −1/15!
  const double ps = (s01 + u2 * s23) + u4 * (s45 + u2 * s6);
  *s = angle + angle * u * ps;
  const double c01 = 0.5 - u * (1.0 / 24.0);
  const double c23 = 1.0 / 720.0 - u * (1.0 / 40320.0);          // 1/6!, −1/8!
  const double c45 = 1.0 / 3628800.0 - u * (1.0 / 479001600.0);  // 1/10!, −1/12!
  const double c6 = 1.0 / 87178291200.0;                         // 1/14!
  const double pc = (c01 + u2 * c23) + u4 * (c45 + u2 * c6);
  *c = 1.0 - u * pc;
}

// atan2(y, x) of a vector (x, y) whose length is known: for x > 0.95 ·
// length (|angle| < 0.318 rad), the half-angle form 2·atan(t), t = y/(length
// + x) with |t| < 0.161, and atan's series to t²³ (the first term left out is
// under 10⁻¹⁸ of t); else std::atan2. Given the length, the vector need not
// be normalised first: one division, not two, on the element's path.
inline double vector_angle(double x, double y, double length) {
  if (!(x > 0.95 * length)) return std::atan2(y, x);
  const double t = y / (length + x);
  const double u = t * t;
  const double u2 = u * u;
  const double u4 = u2 * u2;
  const double u8 = u4 * u4;
  // Estrin's scheme (see small_angle_cos_sin): −1/3 + u/5 − u²/7 + … − u¹⁰/23.
  const double a01 = -1.0 / 3.0 + u * (1.0 / 5.0);
  const double a23 = -1.0 / 7.0 + u * (1.0 / 9.0);
  const double a45 = -1.0 / 11.0 + u * (1.0 / 13.0);
  const double a67 = -1.0 / 15.0 + u * (1.0 / 17.0);
  const double a89 = -1.0 / 19.0 + u * (1.0 / 21.0);
  const double a10 = -1.0 / 23.0;
  const double p = ((a01 + u2 * a23) + u4 * (a45 + u2 * a67)) + u8 * (a89 + u2 * a10);
  return 2.0 * (t + t * u * p);
}

// atan2(y, x) of a unit vector (x, y).
inline double unit_vector_angle(double x, double y) {
  return vector_angle(x, y, 1.0);
}

// v turned by `angle` (a node's rotation, an offset carried with it).
inline Eigen::Vector2d rotated(const Eigen::Vector2d& v, double angle) {
  double c = 1.0, s = 0.0;
  small_angle_cos_sin(angle, &c, &s);
  return {c * v.x() - s * v.y(), s * v.x() + c * v.y()};
}

}  // namespace ropegrip::twin
