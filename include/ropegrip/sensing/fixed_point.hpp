// Integer arithmetic for the sensing update's per-tick path (docs/qemu.md
// §4): the Cortex-M3 has no FPU, so a soft-float operation costs tens of
// instructions where a 32×32→64 multiply or a 32-bit division costs one.
// The same code runs on the host, so the SIL and the emulated firmware give
// the same numbers bit for bit.
#pragma once

#include <cstdint>
#include <cstring>

namespace ropegrip::sensing::fixed {

// Inlined always: one CLZ (two for 64 bits), where a call would cost more
// than the count (the image is built for size, -Os).
__attribute__((always_inline)) inline int leading_zeros(std::uint32_t v) {
  return v == 0 ? 32 : __builtin_clz(v);
}

__attribute__((always_inline)) inline int leading_zeros(std::uint64_t v) {
  const auto high = static_cast<std::uint32_t>(v >> 32);
  return high != 0 ? __builtin_clz(high) : 32 + leading_zeros(static_cast<std::uint32_t>(v));
}

// floor(n / d) for a quotient that fits 32 bits ((n >> 32) < d, d > 0):
// two 16-bit digits of long division on the hardware's 32-bit divide
// (Knuth's algorithm D as in Hacker's Delight, "divlu"). A 64-bit division
// would call the library's generic routine, several times as long.
inline std::uint32_t divide_u64_by_u32(std::uint64_t n, std::uint32_t d) {
  constexpr std::uint32_t kDigit = 65536u;
  const int s = leading_zeros(d);
  const std::uint32_t v = d << s;
  const std::uint32_t vn1 = v >> 16, vn0 = v & 0xFFFFu;
  const auto u1 = static_cast<std::uint32_t>(n >> 32);
  const auto u0 = static_cast<std::uint32_t>(n);
  const std::uint32_t un32 = s == 0 ? u1 : (u1 << s) | (u0 >> (32 - s));
  const std::uint32_t un10 = u0 << s;
  const std::uint32_t un1 = un10 >> 16, un0 = un10 & 0xFFFFu;
  std::uint32_t q1 = un32 / vn1;
  std::uint32_t rhat = un32 - q1 * vn1;
  while (q1 >= kDigit || q1 * vn0 > kDigit * rhat + un1) {
    --q1;
    rhat += vn1;
    if (rhat >= kDigit) break;
  }
  const std::uint32_t un21 = un32 * kDigit + un1 - q1 * v;
  std::uint32_t q0 = un21 / vn1;
  rhat = un21 - q0 * vn1;
  while (q0 >= kDigit || q0 * vn0 > kDigit * rhat + un0) {
    --q0;
    rhat += vn1;
    if (rhat >= kDigit) break;
  }
  return q1 * kDigit + q0;
}

// a · b / 2^Q for 0 <= b <= 2^Q (a gain or a decay in Q format, Q <= 30),
// floored; the result's magnitude is at most |a| (+1 for a negative a).
template <int Q>
inline std::uint64_t multiply_fraction(std::uint64_t a, std::uint32_t b) {
  static_assert(Q > 0 && Q <= 30, "the fraction must fit 31 bits");
  const std::uint64_t high = (a >> 32) * b;  // < 2^62
  const std::uint64_t low = (a & 0xFFFFFFFFu) * b;
  return (high << (32 - Q)) + (low >> Q);
}

// The signed product, floored: a = high · 2^32 + low (high signed, low
// unsigned), so a · b / 2^Q = high · b · 2^(32 − Q) + low · b / 2^Q.
template <int Q>
inline std::int64_t multiply_fraction(std::int64_t a, std::uint32_t b) {
  static_assert(Q > 0 && Q <= 30, "the fraction must fit 31 bits");
  const auto high = static_cast<std::int32_t>(a >> 32);
  const auto low = static_cast<std::uint32_t>(a);
  const std::int64_t h = static_cast<std::int64_t>(high) * static_cast<std::int64_t>(b);
  return static_cast<std::int64_t>(static_cast<std::uint64_t>(h) << (32 - Q)) +
         static_cast<std::int64_t>((static_cast<std::uint64_t>(low) * b) >> Q);
}

inline float power_of_two(int shift) {
  // 2^shift from its exponent bits (a 64-bit integer's conversion would
  // bring the library's double routines into the image), 0 <= shift < 128.
  const std::uint32_t bits = static_cast<std::uint32_t>(127 + shift) << 23;
  float f;
  std::memcpy(&f, &bits, sizeof f);
  return f;
}

// v · 2^-shift as a float, for 0 <= shift < 64, rounded to nearest even as
// the conversion static_cast<float>(v) is: the bits assembled from the
// leading-zero count (one CLZ on the M3). The library's conversion and an
// exponent fix-up cost about 35 instructions, this about 15; a tick in
// contact makes five a finger (docs/qemu.md §4).
template <int Shift>
inline float scaled_to_float(std::int32_t v) {
  static_assert(Shift >= 0 && Shift < 64, "a float's exponent range");
  if (v == 0) return 0.0f;
  const std::uint32_t magnitude =
      v < 0 ? 0u - static_cast<std::uint32_t>(v) : static_cast<std::uint32_t>(v);
  const int zeros = __builtin_clz(magnitude);
  const std::uint32_t normal = magnitude << zeros;  // the leading 1 at bit 31
  // Exponent 127 + (31 − zeros) − Shift (never below 1 here), then the 23
  // bits under the leading 1; the 8 below them round it, half to even (a
  // carry out of the mantissa steps the exponent, as it should).
  std::uint32_t bits =
      (static_cast<std::uint32_t>(158 - Shift - zeros) << 23) + ((normal >> 8) & 0x7FFFFFu);
  const std::uint32_t rest = normal & 0xFFu;
  if (rest > 0x80u || (rest == 0x80u && (bits & 1u) != 0)) ++bits;
  if (v < 0) bits |= 0x80000000u;
  float f;
  std::memcpy(&f, &bits, sizeof f);
  return f;
}

// round(v · 2^shift) of a float, saturated to the int32 range (NaN: 0), for
// 0 <= shift < 63. For values derived from the tables once, not per tick
// (float, not double: no double-precision library in the image).
inline std::int32_t to_fixed(float v, int shift) {
  const float scaled = v * power_of_two(shift);
  if (!(scaled == scaled)) return 0;
  if (scaled >= 2147483520.0f) return INT32_MAX;  // the largest float below 2^31
  if (scaled <= -2147483648.0f) return INT32_MIN;
  return static_cast<std::int32_t>(scaled >= 0.0f ? scaled + 0.5f : scaled - 0.5f);
}

// A quadratic c0 + c1·d + c2·d² over 0 <= d <= d_max, evaluated in
// integers (docs/qemu.md §4): built once in float (build_quadratic)
// wherever the coefficients change, read every tick. d is read as u = d ·
// 2^k, its range's top bit at bit 30, so both products take a 32×32→64
// multiply's high word or a fixed shift of it: about 12 instructions, where
// shifts chosen per product cost 43.
struct IntegerQuadratic {
  std::int32_t c0 = 0;  // the value at d = 0, output units
  // Read through high words (fast): (c1 + c2·d) at d = 0, · 2^s, and
  // c2 · 2^(s − k + 32 − q2). Otherwise: c1 · 2^out and c2 · 2^(out + q2).
  std::int32_t c1 = 0;
  std::int32_t c2 = 0;
  std::uint8_t k = 0;    // d_max · 2^k < 2^31
  std::uint8_t q2 = 0;   // fast: the curvature's high word shifted up by q2 (0 or 1)
  std::uint8_t out = 0;  // otherwise: the outer product's shift (s1), q2 the inner's (q)
  bool fast = false;     // the value's range over [0, d_max] is below about 2^27 units
  // d in [0, d_max] (the callers clamp it); clamped here to [0, 2^(31 − k))
  // only so that the shifts are defined (then d < 2·d_max: no overflow).
  // Inline: the tick reads two a finger (docs/qemu.md §4); the wider
  // quadratics' reading is a call.
  __attribute__((always_inline)) std::int32_t at(std::int32_t d) const {
    const std::int32_t top = INT32_MAX >> k;
    const std::int32_t dc = d < 0 ? 0 : (d > top ? top : d);
    if (!fast) return at_wide(dc);
    // The usual case: u = d · 2^k, both products' high words, rounded.
    constexpr std::int64_t kHalf = std::int64_t{1} << 31;
    const std::int32_t u = dc << k;
    const auto curvature =
        static_cast<std::int32_t>((static_cast<std::int64_t>(c2) * u + kHalf) >> 32);
    const std::int32_t inner = c1 + curvature * (1 << q2);  // |.| < 3 · 2^28
    const auto part =
        static_cast<std::int32_t>((static_cast<std::int64_t>(inner) * u + kHalf) >> 32);
    std::int32_t v;
    if (__builtin_add_overflow(c0, part, &v)) v = part > 0 ? INT32_MAX : INT32_MIN;
    return v;
  }
  // Larger ranges: shifts chosen per quadratic, every intermediate in 64
  // bits; past d_max (up to the clamp) the product may leave them: then
  // the value is beyond the int32 range, saturated by its sign.
  __attribute__((noinline)) std::int32_t at_wide(std::int32_t dc) const {
    const std::int64_t inner = c1 + ((static_cast<std::int64_t>(c2) * dc) >> q2);
    std::int64_t product;
    if (__builtin_mul_overflow(inner, static_cast<std::int64_t>(dc), &product))
      return inner > 0 ? INT32_MAX : INT32_MIN;
    const std::int64_t v = c0 + (product >> out);
    return v > INT32_MAX ? INT32_MAX : (v < INT32_MIN ? INT32_MIN : static_cast<std::int32_t>(v));
  }
};

// A shift s in [0, 62] with |v| · 2^s < 2^30 and at most one bit short of
// the largest such (from the float's exponent: no loop of soft-float
// products); 62 for 0.
inline int fit_shift_q30(float v) {
  std::uint32_t bits;
  std::memcpy(&bits, &v, sizeof bits);
  const int biased = static_cast<int>((bits >> 23) & 0xFFu);
  if (biased == 0) return 62;         // zero or subnormal
  const int s = 29 - (biased - 127);  // |v| < 2^(E+1)
  return s < 0 ? 0 : (s > 62 ? 62 : s);
}

// c0 + c1·d + c2·d² (float, output units) for 0 <= d <= d_max (a d_max
// from 2^31 is taken as 2^31 − 128): read through high words when the
// inner part (c1 + c2·d), scaled for that, stays below 2^28 (a value range
// of about 2^27 units: every read-out the sensing builds), else with
// shifts chosen for the quadratic, exact in 64 bits as well.
inline IntegerQuadratic build_quadratic(float c0, float c1, float c2, float d_max) {
  IntegerQuadratic p;
  p.c0 = to_fixed(c0, 0);
  // Below 1 (or NaN): d = 0 only; from 2^31 (or infinite): 2^31 − 128.
  const float range = d_max >= 1.0f ? (d_max < 2147483648.0f ? d_max : 2147483520.0f) : 0.0f;
  const auto d_top = static_cast<std::uint32_t>(range);
  if (d_top == 0) return p;                        // the value at 0 only
  const int k = 31 - (32 - leading_zeros(d_top));  // d_top · 2^k in [2^30, 2^31)
  p.k = static_cast<std::uint8_t>(k);
  // c1 + c2·d over the range is linear: its largest magnitude is at an end.
  const float end = c1 + c2 * range;
  const float inner = (c1 < 0.0f ? -c1 : c1) > (end < 0.0f ? -end : end) ? c1 : end;
  if (!(inner < 2147483648.0f && inner > -2147483648.0f)) {
    // Beyond 2^31 output units a d unit (the sensing builds none:
    // check_tables bounds the levels' spacing): the steepest line of its
    // larger end's sign, safe and saturating, not exact. NaN: the negative end.
    p.c1 = inner > 0.0f ? INT32_MAX : INT32_MIN;
    return p;
  }
  // Fast when |inner| · 2^(32 − k) < 2^28 (from the float's exponent E:
  // |inner| < 2^(E+1)): so that up to 2·d_max the inner part stays within
  // 3 · 2^28 and the curvature's coefficient within 2^31.
  std::uint32_t inner_bits;
  std::memcpy(&inner_bits, &inner, sizeof inner_bits);
  const int biased = static_cast<int>((inner_bits >> 23) & 0xFFu);
  const int s_fast = 32 - k;
  if (biased == 0 || 27 - (biased - 127) >= s_fast) {
    p.fast = true;
    p.c1 = to_fixed(c1 * power_of_two(s_fast), 0);
    float curvature = c2 * power_of_two(64 - 2 * k);  // c2 · 2^(s − k + 32), <= 2^31
    if (!(curvature < 1073741824.0f && curvature > -1073741824.0f)) {
      curvature *= 0.5f;
      p.q2 = 1;
    }
    p.c2 = to_fixed(curvature, 0);
    return p;
  }
  const int s1 = fit_shift_q30(inner);
  p.out = static_cast<std::uint8_t>(s1);
  p.c1 = to_fixed(c1, s1);
  const float c2_scaled = c2 * power_of_two(s1);
  int q = fit_shift_q30(c2_scaled);
  if (q + s1 > 62) q = 62 - s1;
  p.q2 = static_cast<std::uint8_t>(q);
  p.c2 = to_fixed(c2_scaled, q);
  return p;
}

// The least-squares line e = φ₀ + U·Δ with U clamped to [0, 2^u_shift],
// from n × its centred sums cdd = nΣΔ² − (ΣΔ)² (>= 0), cde, cee (>= 0):
// U = cde / cdd, and the residual sse = cee − 2U·cde + U²·cdd (cee −
// cde²/cdd inside). In integers (docs/sensing.md §8): U in Q32 by two
// 64/32 divides after cdd is brought to 32 bits, cde · U by 32-bit
// partial products. For cdd < 2^44, cde < 2^55, cee < 2^63 (the location
// fit's sums, n <= 20 levels) the residual is within 2^-31 of cde²/cdd
// plus 2^-31 · cde of the exact one.
struct ClampedLineFit {
  std::uint64_t u_q32 = 0;  // U · 2^32
  std::uint64_t sse = 0;
};

inline ClampedLineFit fit_clamped_line(std::int64_t cdd, std::int64_t cde, std::int64_t cee,
                                       int u_shift) {
  const std::int64_t u_max = std::int64_t{1} << u_shift;
  ClampedLineFit r;
  if (cdd <= 0 || cde <= 0) {  // U = 0
    r.sse = cee > 0 ? static_cast<std::uint64_t>(cee) : 0;
    return r;
  }
  if (cde >= u_max * cdd) {  // U at its top: cee − U·(2·cde − U·cdd), >= 0
    r.u_q32 = static_cast<std::uint64_t>(u_max) << 32;
    const std::int64_t v = cee - u_max * (2 * cde - u_max * cdd);
    r.sse = v > 0 ? static_cast<std::uint64_t>(v) : 0;
    return r;
  }
  auto den = static_cast<std::uint64_t>(cdd);
  auto num = static_cast<std::uint64_t>(cde);
  const int bits = 64 - leading_zeros(den);
  const int shift = bits > 32 ? bits - 32 : 0;
  den >>= shift;
  num >>= shift;
  const auto d32 = static_cast<std::uint32_t>(den);
  const std::uint32_t whole = divide_u64_by_u32(num, d32);                   // < 2^u_shift
  const std::uint64_t rest = num - static_cast<std::uint64_t>(whole) * d32;  // < d32
  const std::uint32_t part = divide_u64_by_u32(rest << 32, d32);
  r.u_q32 = (static_cast<std::uint64_t>(whole) << 32) | part;
  // cde · U / 2^32 (<= cee) from 32-bit halves.
  const auto c = static_cast<std::uint64_t>(cde);
  const std::uint64_t c1 = c >> 32, c0 = c & 0xFFFFFFFFu;
  const std::uint64_t p = ((c1 * whole) << 32) + c1 * part + c0 * whole + ((c0 * part) >> 32);
  const auto e = static_cast<std::uint64_t>(cee);
  r.sse = e > p ? e - p : 0;
  return r;
}

// floor(√n) (Newton's iteration on the hardware's 32-bit divide, then one
// 64/32 step and an exact correction).
inline std::uint32_t square_root_u32(std::uint32_t x) {
  if (x == 0) return 0;
  const int bits = 32 - leading_zeros(x);
  std::uint32_t r = 1u << ((bits + 1) / 2);  // >= √x
  for (;;) {
    const std::uint32_t next = (r + x / r) / 2;
    if (next >= r) break;
    r = next;
  }
  return r;
}

inline std::uint32_t square_root_u64(std::uint64_t n) {
  if (n >> 32 == 0) return square_root_u32(static_cast<std::uint32_t>(n));
  if (n >> 62 != 0) {
    // √n = 2·√(n/4) or one more (r + 1 <= 2^32 − 1: no overflow).
    std::uint64_t r = static_cast<std::uint64_t>(square_root_u64(n >> 2)) << 1;
    if ((r + 1) * (r + 1) <= n) ++r;
    return static_cast<std::uint32_t>(r);
  }
  // √(n / 4^k) · 2^k from the top 32 (or 31) bits, then one Newton step.
  const int k = (32 - leading_zeros(static_cast<std::uint32_t>(n >> 32)) + 1) / 2;
  std::uint64_t r =
      static_cast<std::uint64_t>(square_root_u32(static_cast<std::uint32_t>(n >> (2 * k)))) << k;
  if (r > n >> 32) {
    r = (r + divide_u64_by_u32(n, static_cast<std::uint32_t>(r))) / 2;
  } else {
    r = 0xFFFFFFFFu;  // not reached below 2^62 (√n > n / 2^32 there): a guard
  }
  while (r * r > n) --r;  // at most a few steps: the start was within 2^-15
  while (r < 0xFFFFFFFFu && (r + 1) * (r + 1) <= n) ++r;
  return static_cast<std::uint32_t>(r);
}

// Q30 products for the series below: a · b / 2^30, rounded.
inline std::int32_t multiply_q30(std::int32_t a, std::int32_t b) {
  return static_cast<std::int32_t>((static_cast<std::int64_t>(a) * b + (1 << 29)) >> 30);
}

// sin x for |x| <= 1 rad in Q30 (x in Q30): its Taylor series to x⁹ (the
// first term left out is below 3·10⁻⁸).
inline std::int32_t sine_q30(std::int32_t x, std::int32_t z /* x² in Q30 */) {
  constexpr std::int32_t s3 = -178956971, s5 = 8947849, s7 = -213044, s9 = 2959;  // ±2^30/k!
  std::int32_t p = s7 + multiply_q30(z, s9);
  p = s5 + multiply_q30(z, p);
  p = s3 + multiply_q30(z, p);
  return x + multiply_q30(multiply_q30(x, z), p);
}

// sin x and 1 − cos x for |x| <= 1 rad in Q30, to x⁹ and x¹⁰ (1 − cos x
// by its own series: no cancellation for small x).
inline void sine_and_versine_q30(std::int32_t x, std::int32_t* sine, std::int32_t* versine) {
  const std::int32_t z = multiply_q30(x, x);
  *sine = sine_q30(x, z);
  constexpr std::int32_t c2 = 536870912, c4 = -44739243, c6 = 1491308, c8 = -26631, c10 = 296;
  std::int32_t q = c8 + multiply_q30(z, c10);
  q = c6 + multiply_q30(z, q);
  q = c4 + multiply_q30(z, q);
  q = c2 + multiply_q30(z, q);
  *versine = multiply_q30(z, q);
}

// 2·sin(x/2) for 0 <= x <= π/2 in Q30 (x/2 within the sine's range; x² would
// not fit Q30).
inline std::int32_t two_sin_half_q30(std::int32_t x) {
  const std::int32_t h = x / 2;
  return 2 * sine_q30(h, multiply_q30(h, h));
}

// exp(−v) in Q30 for v >= 0 in Q24 (0 beyond v = 21): 2^-(v·log2 e), the
// fraction's power by its Taylor series in t = f·ln 2 < 0.7 (to t⁸: error
// below 2·10⁻⁸).
inline std::int32_t exp_negative_q30(std::uint32_t v_q24) {
  if (v_q24 >= (21u << 24)) return 0;
  // v · log2 e in Q24 (log2 e = 1.4426950408889634 in Q30).
  const std::uint64_t y = (static_cast<std::uint64_t>(v_q24) * 1549082005u) >> 30;
  const int whole = static_cast<int>(y >> 24);
  const auto fraction = static_cast<std::int32_t>(y & 0xFFFFFFu);  // Q24
  // t = fraction · ln 2 in Q30 (ln 2 = 0.6931471805599453 in Q30 = 744261118).
  const auto t = static_cast<std::int32_t>((static_cast<std::int64_t>(fraction) * 744261118) >> 24);
  // e^-t = 1 − t(1 − t/2(1 − t/3(1 − … ))), Horner from t⁸.
  std::int32_t p = (1 << 30) - t / 8;
  p = (1 << 30) - multiply_q30(t / 7, p);
  p = (1 << 30) - multiply_q30(t / 6, p);
  p = (1 << 30) - multiply_q30(t / 5, p);
  p = (1 << 30) - multiply_q30(t / 4, p);
  p = (1 << 30) - multiply_q30(t / 3, p);
  p = (1 << 30) - multiply_q30(t / 2, p);
  p = (1 << 30) - multiply_q30(t, p);
  return whole >= 31 ? 0 : p >> whole;
}

}  // namespace ropegrip::sensing::fixed
