// The short series for the finger's small rotations against libm, over the
// range each is used on and across the switch to libm (docs/twin.md, "Cost").
#include "ropegrip/twin/small_angles.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace ropegrip::twin {
namespace {

constexpr double kUlp = std::numeric_limits<double>::epsilon();

TEST(SmallAngles, CosSinAgreeWithLibmToAFewUlp) {
  double worst = 0.0;
  for (int k = -200000; k <= 200000; ++k) {
    const double angle = 0.6 * k / 200000.0;  // both sides of kSmallAngleRad
    double c = 0.0, s = 0.0;
    small_angle_cos_sin(angle, &c, &s);
    worst = std::max(worst, std::fabs(c - std::cos(angle)) / kUlp);
    // sin is judged against its own size near 0, against 1 ulp of 1 elsewhere.
    worst = std::max(worst, std::fabs(s - std::sin(angle)) /
                                (kUlp * std::max(std::fabs(std::sin(angle)), 1e-300)));
  }
  EXPECT_LE(worst, 4.0) << "worst error in ulp";
  double c = 0.0, s = 0.0;
  small_angle_cos_sin(0.0, &c, &s);
  EXPECT_EQ(c, 1.0);
  EXPECT_EQ(s, 0.0);
  small_angle_cos_sin(3.0, &c, &s);  // libm's branch
  EXPECT_EQ(c, std::cos(3.0));
  EXPECT_EQ(s, std::sin(3.0));
}

TEST(SmallAngles, UnitVectorAngleAgreesWithAtan2ToAFewUlp) {
  double worst = 0.0;
  for (int k = -200000; k <= 200000; ++k) {
    const double angle = 0.45 * k / 200000.0;  // both sides of x = 0.95 (0.318 rad)
    const double x = std::cos(angle), y = std::sin(angle);
    const double want = std::atan2(y, x);
    const double got = unit_vector_angle(x, y);
    worst = std::max(worst, std::fabs(got - want) / (kUlp * std::max(std::fabs(want), 1e-300)));
  }
  EXPECT_LE(worst, 4.0) << "worst error in ulp";
  EXPECT_EQ(unit_vector_angle(1.0, 0.0), 0.0);
  EXPECT_EQ(unit_vector_angle(-1.0, 0.0), std::atan2(0.0, -1.0));  // π, libm's branch
  EXPECT_EQ(unit_vector_angle(0.0, 1.0), std::atan2(1.0, 0.0));
  EXPECT_TRUE(std::isnan(unit_vector_angle(std::nan(""), 0.0)));
}

// The element hands over its chord unnormalised, with its length.
TEST(SmallAngles, VectorAngleOfAnyLengthAgreesWithAtan2ToAFewUlp) {
  double worst = 0.0;
  for (const double length : {1e-3, 0.37, 2.5, 41.0, 1e4}) {
    for (int k = -20000; k <= 20000; ++k) {
      const double angle = 0.45 * k / 20000.0;  // both sides of the switch
      const double x = length * std::cos(angle), y = length * std::sin(angle);
      const double want = std::atan2(y, x);
      const double got = vector_angle(x, y, std::hypot(x, y));
      worst = std::max(worst, std::fabs(got - want) / (kUlp * std::max(std::fabs(want), 1e-300)));
    }
  }
  EXPECT_LE(worst, 4.0) << "worst error in ulp";
  // In the element's form: dot and cross with a rest chord d0, and the
  // length as the product of the two chords' lengths (the element takes
  // the cross product as du × d0, the angle from d to d0).
  double worst_element = 0.0;
  const Eigen::Vector2d d0(3.1, -1.7);
  for (int k = -20000; k <= 20000; ++k) {
    const double angle = 0.45 * k / 20000.0;
    const Eigen::Vector2d d = 1.03 * rotated(d0, angle);
    const double want = std::atan2(d0.x() * d.y() - d0.y() * d.x(), d0.dot(d));
    const double got =
        vector_angle(d0.dot(d), d0.x() * d.y() - d0.y() * d.x(), d0.norm() * d.norm());
    worst_element =
        std::max(worst_element, std::fabs(got - want) / (kUlp * std::max(std::fabs(want), 1e-300)));
  }
  EXPECT_LE(worst_element, 8.0) << "worst error in ulp, element form";
  EXPECT_EQ(vector_angle(3.0, 0.0, 3.0), 0.0);
  EXPECT_EQ(vector_angle(-2.0, 0.0, 2.0), std::atan2(0.0, -2.0));  // libm's branch
}

}  // namespace
}  // namespace ropegrip::twin
