// The sensing update's integer arithmetic against exact references
// (u128 and double on the host).
#include "ropegrip/sensing/fixed_point.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>

#include "ropegrip/sensing/finger_sensing.hpp"

namespace ropegrip::sensing {
namespace {

__extension__ typedef unsigned __int128 u128;  // the exact reference (GCC, Clang)

TEST(FixedPoint, DivideU64ByU32IsTheExactFloorQuotient) {
  std::mt19937_64 rng(7);
  int checked = 0;
  const std::uint32_t edges[] = {1u,       2u,          3u,          0xFFFFu,     0x10000u,
                                 0x10001u, 0x7FFFFFFFu, 0x80000000u, 0xFFFFFFFEu, 0xFFFFFFFFu};
  for (std::uint32_t d : edges) {
    for (int k = 0; k < 2000; ++k) {
      // Any dividend whose quotient fits 32 bits: n < d · 2^32.
      const std::uint64_t n = static_cast<std::uint64_t>((static_cast<u128>(rng()) * d) >> 32)
                                  << 32 |
                              (rng() & 0xFFFFFFFFu);
      if ((n >> 32) >= d) continue;
      ASSERT_EQ(fixed::divide_u64_by_u32(n, d), static_cast<std::uint32_t>(n / d))
          << n << " / " << d;
      ++checked;
    }
    // The largest dividend for this divisor.
    const std::uint64_t top = (static_cast<std::uint64_t>(d) << 32) - 1;
    ASSERT_EQ(fixed::divide_u64_by_u32(top, d), static_cast<std::uint32_t>(top / d));
  }
  for (int k = 0; k < 100000; ++k) {
    const auto d = static_cast<std::uint32_t>(rng() >> (rng() % 32)) | 1u;
    const std::uint64_t n = rng() % (static_cast<std::uint64_t>(d) << 32);
    ASSERT_EQ(fixed::divide_u64_by_u32(n, d), static_cast<std::uint32_t>(n / d)) << n << " / " << d;
    ++checked;
  }
  EXPECT_GT(checked, 100000);
}

TEST(FixedPoint, MultiplyFractionTruncatesTheExactProduct) {
  std::mt19937_64 rng(11);
  for (int k = 0; k < 100000; ++k) {
    const std::uint64_t a = rng() >> (rng() % 64);
    const auto b = static_cast<std::uint32_t>(rng() % ((1u << 24) + 1));
    const auto exact = static_cast<std::uint64_t>((static_cast<u128>(a) * b) >> 24);
    ASSERT_EQ(fixed::multiply_fraction<24>(a, b), exact) << a << " · " << b;
    const auto s = static_cast<std::int64_t>(a >> 1) * ((k & 1) != 0 ? -1 : 1);
    __extension__ typedef __int128 s128;
    ASSERT_EQ(fixed::multiply_fraction<24>(s, b),
              static_cast<std::int64_t>((static_cast<s128>(s) * b) >> 24))  // floored
        << s << " · " << b;
  }
  EXPECT_EQ(fixed::multiply_fraction<30>(std::uint64_t{1} << 62, 1u << 30), std::uint64_t{1} << 62);
}

TEST(FixedPoint, ScaledToFloatIsTheExactPowerOfTwoProduct) {
  std::mt19937 rng(5);
  for (int k = 0; k < 100000; ++k) {
    const auto v = static_cast<std::int32_t>(rng() >> (rng() % 32)) * ((k & 1) != 0 ? -1 : 1);
    ASSERT_EQ(fixed::scaled_to_float<14>(v), std::ldexp(static_cast<float>(v), -14)) << v;
    ASSERT_EQ(fixed::scaled_to_float<30>(v), std::ldexp(static_cast<float>(v), -30)) << v;
  }
  EXPECT_EQ(fixed::scaled_to_float<8>(0), 0.0f);
  EXPECT_FALSE(std::signbit(fixed::scaled_to_float<8>(0)));
  EXPECT_EQ(fixed::scaled_to_float<63>(1), std::ldexp(1.0f, -63));
  // Rounded as the conversion is: ties to even, a carry into the exponent,
  // the extremes.
  const std::int32_t edges[] = {INT32_MIN,
                                INT32_MIN + 1,
                                INT32_MAX,
                                INT32_MAX - 64,
                                INT32_MAX - 128,
                                (1 << 24) + 1,
                                (1 << 24) + 3,
                                (1 << 25) + 2,
                                (1 << 25) + 6,
                                (1 << 30) + 64,
                                (1 << 30) + 192,
                                (1 << 30) - 32,
                                0x7FFFFFC0,
                                -((1 << 24) + 1),
                                -((1 << 25) + 6),
                                1,
                                -1,
                                (1 << 24) - 1};
  for (const std::int32_t v : edges) {
    ASSERT_EQ(fixed::scaled_to_float<0>(v), static_cast<float>(v)) << v;
    ASSERT_EQ(fixed::scaled_to_float<20>(v), std::ldexp(static_cast<float>(v), -20)) << v;
    ASSERT_EQ(fixed::scaled_to_float<63>(v), std::ldexp(static_cast<float>(v), -63)) << v;
  }
  for (std::int64_t v = (1 << 24) - 4096; v < (1 << 24) + 4096 * 64; v += 7) {
    const auto x = static_cast<std::int32_t>(v);
    ASSERT_EQ(fixed::scaled_to_float<8>(x), std::ldexp(static_cast<float>(x), -8)) << x;
    ASSERT_EQ(fixed::scaled_to_float<8>(-x), std::ldexp(static_cast<float>(-x), -8)) << -x;
  }
}

TEST(FixedPoint, ToFixedRoundsAndSaturates) {
  EXPECT_EQ(fixed::to_fixed(1.5f, 8), 384);
  EXPECT_EQ(fixed::to_fixed(-0.75f, 2), -3);
  EXPECT_EQ(fixed::to_fixed(0.3f, 24), 5033165);  // round(0.3 · 2^24) of the float 0.3
  EXPECT_EQ(fixed::to_fixed(1e9f, 8), INT32_MAX);
  EXPECT_EQ(fixed::to_fixed(-1e9f, 8), INT32_MIN);
  EXPECT_EQ(fixed::to_fixed(std::nanf(""), 8), 0);
}

// A quadratic built from float coefficients reads within a unit (plus the
// float coefficients' own rounding) of the exact value over its range, for
// coefficients of the read-out's sizes: force in 2^-20 N over a level's
// interval in 1/256 count.
TEST(FixedPoint, IntegerQuadraticFollowsTheExactPolynomial) {
  std::mt19937 rng(13);
  std::uniform_real_distribution<float> unit(-1.0f, 1.0f);
  for (int k = 0; k < 20000; ++k) {
    const float d_max = std::ldexp(1.0f, 4 + static_cast<int>(rng() % 27));  // up to 2^30
    const float c0 = std::ldexp(unit(rng), 20 + static_cast<int>(rng() % 10));
    const float c1 = std::ldexp(unit(rng), -static_cast<int>(rng() % 24)) * 1e4f;
    const float c2 = unit(rng) * std::fabs(c1) / d_max;  // curvature at most the slope's size
    const fixed::IntegerQuadratic p = fixed::build_quadratic(c0, c1, c2, d_max);
    for (const float f : {0.0f, 0.13f, 0.5f, 0.77f, 1.0f}) {
      const auto d = static_cast<std::int32_t>(f * d_max);
      const double exact =
          static_cast<double>(c0) + static_cast<double>(c1) * d + static_cast<double>(c2) * d * d;
      if (std::fabs(exact) > 2e9) continue;
      const double bound = 2.0 + 1e-6 * (std::fabs(c0) + std::fabs(c1) * d +
                                         std::fabs(c2) * static_cast<double>(d) * d);
      ASSERT_NEAR(p.at(d), exact, bound) << c0 << " " << c1 << " " << c2 << " at " << d;
    }
    // Outside the range it stays defined (the sanitizer build checks): below
    // it reads the value at 0, and up to 1.9 · d_max the polynomial.
    ASSERT_EQ(p.at(-5), p.at(0));
    const auto beyond = static_cast<std::int32_t>(1.9f * d_max);
    const double exact = static_cast<double>(c0) + static_cast<double>(c1) * beyond +
                         static_cast<double>(c2) * beyond * beyond;
    if (std::fabs(exact) < 2e9) {
      const double bound = 4.0 + 1e-6 * (std::fabs(c0) + std::fabs(c1) * beyond +
                                         std::fabs(c2) * static_cast<double>(beyond) * beyond);
      ASSERT_NEAR(p.at(beyond), exact, bound) << c0 << " " << c1 << " " << c2 << " at " << beyond;
    }
    (void)p.at(INT32_MAX);
  }
  // Ranges from 2^31, infinite or NaN, and NaN coefficients: defined (the
  // sanitizer build checks), and NaN reads as 0.
  const float inf = std::numeric_limits<float>::infinity(), nan = std::nanf("");
  for (const float d_max : {2147483648.0f, 4e9f, inf, nan, 0.5f, 0.0f, -3.0f}) {
    for (const float c : {0.0f, 1.0f, -7e5f, 3e12f, inf, -inf, nan}) {
      const fixed::IntegerQuadratic p = fixed::build_quadratic(1.0f, c, c, d_max);
      for (const std::int32_t d : {INT32_MIN, -1, 0, 1, 1000, INT32_MAX}) (void)p.at(d);
    }
  }
  EXPECT_EQ(fixed::build_quadratic(0.0f, nan, nan, 100.0f).at(50), INT32_MIN);  // the negative end
  EXPECT_EQ(fixed::build_quadratic(5.0f, 2.0f, 0.0f, nan).at(50), 5);  // the value at 0 only
  EXPECT_EQ(fixed::build_quadratic(5.0f, 2.0f, 0.0f, 0.5f).at(50), 5);
}

// A slope beyond 2^31 output units a d unit does not fit 31 bits (the
// sensing builds none: check_tables bounds the levels' spacing). Such a
// quadratic's product overflowed 64 bits (undefined: a review found it
// through tables with two levels a float's step apart); now it is built
// as the steepest line, which reads without overflow (the sanitizer build
// checks), and a slope and curvature of one sign saturate on their side,
// monotone.
TEST(FixedPoint, IntegerQuadraticSaturatesPastAThirtyOneBitSlope) {
  // A review found steep-but-exact slopes (5·10⁸ a unit) read as a flat
  // line once d_max passed 2^27: the ranges up to 2^31 are checked too.
  for (const float d_max : {16777216.0f, 134217728.0f, 268435456.0f, 1073741824.0f, 2147483520.0f})
    for (const float c1 : {1e10f, -1e10f, 3e12f, -3e12f, 5e8f, -5e8f}) {
      for (const float c2 : {0.0f, 1e3f, -1e3f, 1e6f}) {
        const fixed::IntegerQuadratic p = fixed::build_quadratic(0.0f, c1, c2, d_max);
        std::int64_t last = 0;
        for (std::int64_t wide_d = 1; wide_d <= static_cast<std::int64_t>(d_max); wide_d *= 2) {
          const auto d = static_cast<std::int32_t>(wide_d);
          const double exact = static_cast<double>(c1) * d + static_cast<double>(c2) * d * d;
          const std::int32_t v = p.at(d);
          const bool one_sign = c2 == 0.0f || (c1 > 0) == (c2 > 0);
          if (one_sign && exact >= 2147483647.0) {
            ASSERT_EQ(v, INT32_MAX) << c1 << " " << c2 << " at " << d;
          } else if (one_sign && exact <= -2147483648.0) {
            ASSERT_EQ(v, INT32_MIN) << c1 << " " << c2 << " at " << d;
          }
          if (one_sign) {
            if (c1 > 0) {
              ASSERT_GE(v, last) << c1 << " " << c2 << " at " << d;
            } else {
              ASSERT_LE(v, last) << c1 << " " << c2 << " at " << d;
            }
          }
          // Exact while the value fits (the old 64-bit reading was).
          if (std::fabs(exact) < 2e9 && std::fabs(c1 + static_cast<double>(c2) * d_max) < 2e9) {
            ASSERT_NEAR(v, exact, 2.0 + 1e-6 * std::fabs(exact)) << c1 << " " << c2 << " at " << d;
          }
          last = v;
        }
      }
    }
}

// The location fit's clamped one-parameter line (docs/sensing.md §8)
// against the exact solve in 128-bit integers and long double, over the
// sums' whole range: U within 2^-31 of a unit, the residual within 2^-31
// of cde²/cdd plus 2^-31 · cde, and the clamped ends exact.
TEST(FixedPoint, TheClampedLineFitIsTheExactSolve) {
  std::mt19937_64 rng(11);
  int inside = 0, ends = 0, shifted = 0;
  for (int k = 0; k < 200000; ++k) {
    // cdd up to 2^44, cde up to 2^10 · cdd (and beyond: the top end), cee
    // at least cde²/cdd (Cauchy–Schwarz) and below 2^63.
    const int dd_bits = static_cast<int>(rng() % 45);
    const std::int64_t cdd = dd_bits == 0 ? static_cast<std::int64_t>(rng() % 2)
                                          : static_cast<std::int64_t>(rng() >> (64 - dd_bits)) |
                                                (std::int64_t{1} << (dd_bits - 1));
    const long double u_true = static_cast<long double>(rng() % 1200000) / 1000.0L - 50.0L;
    const auto cde = static_cast<std::int64_t>(u_true * cdd);
    long double floor_ee = cdd > 0 ? static_cast<long double>(cde) * cde / cdd : 0.0L;
    if (floor_ee > 4e18L) continue;
    const auto cee = static_cast<std::int64_t>(floor_ee) +
                     static_cast<std::int64_t>(rng() % (std::uint64_t{1} << (rng() % 61)));
    if (cee < 0 || static_cast<long double>(cee) > 9.2e18L) continue;
    const fixed::ClampedLineFit f = fixed::fit_clamped_line(cdd, cde, cee, 10);
    __extension__ typedef __int128 i128;
    const long double got_u = static_cast<long double>(f.u_q32) / 4294967296.0L;
    if (cdd <= 0 || cde <= 0 || cde >= 1024 * cdd) {
      // The ends: U exact, the residual exact integer arithmetic.
      ++ends;
      const std::int64_t u = cdd <= 0 || cde <= 0 ? 0 : 1024;
      const i128 sse =
          static_cast<i128>(cee) - static_cast<i128>(2 * u) * cde + static_cast<i128>(u) * u * cdd;
      ASSERT_EQ(got_u, static_cast<long double>(u)) << cdd << " " << cde << " " << cee;
      ASSERT_EQ(static_cast<i128>(f.sse), sse < 0 ? 0 : sse) << cdd << " " << cde << " " << cee;
      continue;
    }
    ++inside;
    shifted += cdd >= (std::int64_t{1} << 32) ? 1 : 0;
    const long double u = static_cast<long double>(cde) / cdd;
    ASSERT_LE(std::fabs(got_u - u), u * 1e-9L + 1e-9L) << cdd << " " << cde;
    // cee − cde²/cdd exactly: the quotient in 128 bits, its fraction apart.
    const i128 square = static_cast<i128>(cde) * cde;
    const i128 whole = square / cdd;
    const long double fraction = static_cast<long double>(square % cdd) / cdd;
    const long double off =
        static_cast<long double>(static_cast<i128>(f.sse) - (static_cast<i128>(cee) - whole)) +
        fraction;
    const long double bound = 1.0L + (static_cast<long double>(square) / cdd + cde) / 2147483648.0L;
    ASSERT_LE(std::fabs(off), bound) << cdd << " " << cde << " " << cee;
  }
  EXPECT_GT(inside, 50000);
  EXPECT_GT(ends, 10000);
  EXPECT_GT(shifted, 10000);  // the divisor brought to 32 bits
}

TEST(FixedPoint, SquareRootIsTheExactFloor) {
  std::mt19937_64 rng(17);
  for (int k = 0; k < 200000; ++k) {
    const std::uint64_t n = rng() >> (rng() % 64);
    const std::uint64_t r = fixed::square_root_u64(n);
    ASSERT_LE(static_cast<u128>(r) * r, n) << n;
    ASSERT_GT((static_cast<u128>(r) + 1) * (r + 1), n) << n;
  }
  for (const std::uint64_t n :
       {std::uint64_t{0}, std::uint64_t{1}, std::uint64_t{3}, std::uint64_t{1} << 32,
        (std::uint64_t{1} << 32) - 1, ~std::uint64_t{0}, ~std::uint64_t{0} - 1}) {
    const std::uint64_t r = fixed::square_root_u64(n);
    ASSERT_LE(static_cast<u128>(r) * r, n) << n;
    ASSERT_GT((static_cast<u128>(r) + 1) * (r + 1), n) << n;
  }
}

TEST(FixedPoint, SeriesAndExponentialMatchTheLibrary) {
  double worst_sine = 0, worst_versine = 0, worst_half = 0, worst_exp = 0;
  for (int k = -1000; k <= 1000; ++k) {
    const double x = k / 1000.0;
    std::int32_t s = 0, v = 0;
    fixed::sine_and_versine_q30(static_cast<std::int32_t>(std::lround(x * (1 << 30))), &s, &v);
    worst_sine = std::max(worst_sine, std::fabs(s / 1073741824.0 - std::sin(x)));
    worst_versine = std::max(worst_versine, std::fabs(v / 1073741824.0 - (1.0 - std::cos(x))));
    const double h = std::fabs(x) * 1.5707963;
    const std::int32_t t =
        fixed::two_sin_half_q30(static_cast<std::int32_t>(std::lround(h * (1 << 30))));
    worst_half = std::max(worst_half, std::fabs(t / 1073741824.0 - 2.0 * std::sin(0.5 * h)));
    const double e = (k + 1000) * 0.011;  // 0 … 22
    const std::int32_t q =
        fixed::exp_negative_q30(static_cast<std::uint32_t>(std::lround(e * (1 << 24))));
    worst_exp = std::max(worst_exp, std::fabs(q / 1073741824.0 - std::exp(-e)));
  }
  EXPECT_LT(worst_sine, 3e-8);
  EXPECT_LT(worst_versine, 3e-9);
  EXPECT_LT(worst_half, 3e-8);
  EXPECT_LT(worst_exp, 2e-7);  // v in Q24: 6·10⁻⁸ a unit
  EXPECT_EQ(fixed::exp_negative_q30(0), 1 << 30);
}

// The integer line against the same recursion in double precision, with
// the line's own gains, on a curved, noisy rope signal against a finger
// turning at a changing speed (and holding still for a while): its reading
// at the newest angle and its slope agree to a small fraction of a count;
// and its gains are within 0.2 % of the exponential weights' 1/Σλ^k.
TEST(LineSmoother, FollowsTheExactWeightedLineInDouble) {
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.6);
  for (const double window : {8.0, 24.0, 48.0, 400.0}) {
    LineSmoother line;
    const double decay = 1.0 - 1.0 / window;
    const auto decay_q30 = static_cast<std::uint32_t>(std::lround(decay * (1 << 30)));
    double w = 0, mx = 0, my = 0, cxx = 0, cxy = 0;
    double x_rad = 0.0;
    double worst = 0.0, worst_slope = 0.0, worst_gain = 0.0;
    for (int k = 0; k < 3000; ++k) {
      // 0.34 mrad a tick, slowing, holding still for 500 ticks, then fast.
      const double speed = k < 1000 ? 3.4e-4 : (k < 1500 ? 1e-4 : (k < 2000 ? 0.0 : 8e-4));
      x_rad += speed;
      const double counts = 400.0 * x_rad + 900.0 * x_rad * x_rad + noise(rng);
      const auto x = static_cast<std::int32_t>(std::lround(x_rad * std::ldexp(1.0, 30)));
      const auto y = static_cast<std::int32_t>(std::lround(counts * 256.0)) * 64;
      line.add(x, y, decay_q30);
      const double xd = x * std::ldexp(1.0, -30), yd = y * std::ldexp(1.0, -14);
      w = w * decay + 1.0;
      const double a = line.gain_q24 * std::ldexp(1.0, -24);
      worst_gain = std::max(worst_gain, std::fabs(a * w - 1.0));
      const double dx = xd - mx, dy = yd - my;
      mx += a * dx;
      my += a * dy;
      cxx = (1.0 - a) * (cxx + a * dx * dx);
      cxy = (1.0 - a) * (cxy + a * dx * dy);
      if (k < 8) continue;  // the first readings define no slope worth the name
      const double slope = cxy / (cxx + 1e-12);
      const double at = my + slope * (xd - mx);
      worst = std::max(worst, std::fabs(line.at(x) * std::ldexp(1.0, -14) - at));
      if (speed > 0.0 && k % 1000 > 200)
        worst_slope = std::max(worst_slope,
                               std::fabs(line.slope_counts_per_rad() - slope) / std::fabs(slope));
    }
    // counts: the slope to about 15 bits (LineSmoother::add) costs a few
    // 10⁻⁵ of the line's rise over its window, 1/256 count at the default 48.
    EXPECT_LT(worst, window <= 48.0 ? 2e-3 : 2e-2) << "window " << window;
    EXPECT_LT(worst_slope, 1e-4) << "window " << window;
    EXPECT_LT(worst_gain, 2e-3) << "window " << window;
  }
}

TEST(LineSmoother, IsAPlainAverageWhileTheAngleHoldsStill) {
  LineSmoother line;
  const auto decay_q30 = static_cast<std::uint32_t>(std::lround((1.0 - 1.0 / 48.0) * (1 << 30)));
  const std::int32_t ys[] = {100, 300, 200, 400, 250};
  for (std::int32_t y : ys) line.add(5000, y * 16384, decay_q30);
  // Weights 1, λ, λ², … from the newest (within the gains' 0.2 %).
  const double l = 1.0 - 1.0 / 48.0;
  double sum = 0.0, weight = 0.0, lk = 1.0;
  for (int k = 4; k >= 0; --k, lk *= l) {
    sum += ys[k] * lk;
    weight += lk;
  }
  EXPECT_NEAR(line.at(5000) / 16384.0, sum / weight, 0.05);
  EXPECT_EQ(line.slope_q24, 0);
  EXPECT_TRUE(line.readable());
}

}  // namespace
}  // namespace ropegrip::sensing
