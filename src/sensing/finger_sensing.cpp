#include "ropegrip/sensing/finger_sensing.hpp"

#include <cmath>
#include <cstdint>
#include <limits>

#include "ropegrip/sensing/fixed_point.hpp"

namespace ropegrip::sensing {
namespace {

constexpr float kInfinity = std::numeric_limits<float>::infinity();
// The paper method's mismatch of a node that is no candidate (2^-20 mm).
constexpr std::uint32_t kNoCandidate = 0xFFFFFFFFu;
// A location fit this uncertain is flagged as not observable.
constexpr float kUnobservableSigmaMm = 3.0f;
// Readings the free baseline needs before an outlier is a spike rather than
// a bad reference (FingerSensing::update).
constexpr std::uint32_t kBaselineSettleReadings = 3;

// The fits' angle unit: kRotationScale / 2^kFitShift rad (2·10⁻⁸ rad), the
// tables' rotation unit 2^kFitShift finer, so that a level's turn less a
// table turn is an exact integer and the fits' sums exact.
constexpr int kFitShift = 10;
// |turn| between two levels at most 2^26 units (1.3 rad; the table holds at
// most 0.65 rad): every sum below fits in 64 bits for n <= kMaxLevels.
constexpr std::int64_t kFitMaxUnits = 67108863;

// A turn between two levels (2^-30 rad) in fit units: × 2^-30 / (2·10⁻⁵ /
// 2^10) = × 204,800,000 / 2^32 exactly, rounded, clamped.
std::int32_t fit_units(std::int64_t turn_difference) {
  std::int64_t v = (turn_difference * 204800000 + (std::int64_t{1} << 31)) >> 32;
  v = v > kFitMaxUnits ? kFitMaxUnits : (v < -kFitMaxUnits ? -kFitMaxUnits : v);
  return static_cast<std::int32_t>(v);
}

float clampf(float v, float lo, float hi) {
  return v < lo ? lo : (v > hi ? hi : v);
}

float lerp(float a, float b, float t) {
  return a + (b - a) * t;
}

// A force (2^-20 N, >= 0) times a finger's scale (Q24, 0.5 … 2), within
// the int32 range (2048 N): saturated after the product, not before it.
std::int32_t scaled_force(std::int64_t force, std::int32_t scale_q24) {
  const std::int64_t v = (force * scale_q24) >> 24;
  return v > INT32_MAX ? INT32_MAX : (v < 0 ? 0 : static_cast<std::int32_t>(v));
}

// Signed difference of two wrapped ADC codes, in (−modulus/2, modulus/2].
std::int32_t code_difference(std::uint16_t code, std::uint16_t reference, std::uint16_t modulus) {
  // A code at or beyond the modulus (a 16-bit word from a 12-bit ADC) is the
  // same angle as its remainder.
  std::int32_t d =
      static_cast<std::int32_t>(code % modulus) - static_cast<std::int32_t>(reference % modulus);
  const std::int32_t m = modulus;
  if (d > m / 2) d -= m;
  if (d <= -m / 2) d += m;
  return d;
}

// The first level of the quadratic of a column with `levels` levels, m
// between its levels k−1 and k (0 < k < levels, levels >= 3).
// Inlined: the read-out before the fit asks it for every column.
__attribute__((always_inline)) inline int quadratic_first(int k, int levels) {
  int a = k - 1;
  if (a + 2 >= levels) a = levels - 3;
  if (a < 0) a = 0;
  return a;
}

}  // namespace

namespace {

float column_s(const SensingTables& t, float column) {
  const int last = t.column_count - 1;
  const float c = clampf(column, 0.0f, static_cast<float>(last));
  int j = static_cast<int>(c);
  if (j >= last) j = last - 1;
  return lerp(t.column_s_mm[j], t.column_s_mm[j + 1], c - static_cast<float>(j));
}

// The column nearest to s, as a fractional column.
float column_of_s(const SensingTables& t, float s_mm) {
  const int last = t.column_count - 1;
  if (s_mm <= t.column_s_mm[0]) return 0.0f;
  for (int j = 0; j < last; ++j) {
    if (s_mm <= t.column_s_mm[j + 1]) {
      return static_cast<float>(j) +
             (s_mm - t.column_s_mm[j]) / (t.column_s_mm[j + 1] - t.column_s_mm[j]);
    }
  }
  return static_cast<float>(last);
}

}  // namespace

const char* to_string(GraspMoment moment) {
  switch (moment) {
    case GraspMoment::kInitial:
      return "initial";
    case GraspMoment::kApproach:
      return "approach";
    case GraspMoment::kContact:
      return "contact";
    case GraspMoment::kComplete:
      return "complete";
  }
  return "unknown";
}

namespace {

// Angles within ±(2^30 − 1) units (±64 rad; check_tables allows ±3.2):
// their differences then stay within 32 bits.
std::int32_t clamp_angle_units(std::int64_t v) {
  constexpr std::int64_t kLimit = (1 << 30) - 1;
  return static_cast<std::int32_t>(v > kLimit ? kLimit : (v < -kLimit ? -kLimit : v));
}

}  // namespace

void DriveTracker::reset() {
  *this = DriveTracker{};
}

void DriveTracker::prepare(const SensingTables& t) {
  // Once per tables (reset() forgets them: tables replaced in place). The
  // products here are float, the tick's work integers.
  // Tables that fail check_tables give meaningless angles here but no
  // undefined conversion: every float is range-checked before it becomes
  // an integer.
  scale_for_ = &t;
  angle_current_ = false;  // the next update computes it on these tables
  const float per_mm = t.microsteps_per_mm * 256.0f;
  // At most 2.6·10⁹ (10 mm at 10⁶ microsteps a mm): within 32 bits unsigned
  // (a float's conversion to 64 bits would bring in the double routines).
  const float backlash = t.backlash_mm * per_mm + 0.5f;
  backlash_ = backlash >= 0.0f && backlash < 4.2e9f ? static_cast<std::uint32_t>(backlash) : 0u;
  // index = travel · 65536 / step, as a multiplier of 23–24 bits and a
  // shift: the travel (at most 2^39 in 1/256 microstep) times it stays
  // within 64 bits.
  const float step = t.linkage_travel_step_mm * per_mm;  // 1/256 microstep
  int shift = 0;
  float multiplier = 65536.0f / step;
  if (!(multiplier > 0.0f && multiplier < 1e30f)) multiplier = 0.0f;  // no step: angle 0
  while (multiplier > 0.0f && multiplier < 8388608.0f && shift < 62) {
    multiplier *= 2.0f;
    ++shift;
  }
  while (multiplier >= 16777216.0f && shift > 0) {  // a step below 1/256 microstep
    multiplier *= 0.5f;
    --shift;
  }
  index_multiplier_ = multiplier < 16777216.0f ? static_cast<std::int32_t>(multiplier + 0.5f) : 0;
  index_shift_ = shift;
  for (int k = 0; k < kMaxLinkagePoints; ++k)
    angle_table_[k] = k < t.linkage_points
                          ? clamp_angle_units(fixed::to_fixed(t.finger_angle_rad[k], kAngleShift))
                          : 0;
}

void DriveTracker::update(const SensingTables& t, std::int32_t microsteps) {
  if (scale_for_ != &t) {
    prepare(t);
  } else if (started_ && angle_current_ && microsteps == last_microsteps_) {
    moving_ = false;  // the links and the angle are where the last update left them
    return;
  }
  angle_current_ = true;
  const std::int64_t travel = static_cast<std::int64_t>(microsteps) * 256;
  if (!started_) {
    // As after an opening move: the links sit where the sleeve is, with the
    // whole play to take up before closing moves them (the twin's Backlash).
    started_ = true;
    link_travel_ = travel;
    last_microsteps_ = microsteps;
  }
  moving_ = microsteps != last_microsteps_;
  has_moved_ = has_moved_ || moving_;
  last_microsteps_ = microsteps;
  if (travel > link_travel_ + backlash_) link_travel_ = travel - backlash_;
  if (travel < link_travel_) link_travel_ = travel;
  // Quadratic through the three nearest points: a straight chord's error
  // (~h²ψ''/8) would be a visible fraction of the small turns between the
  // first rope levels, which locate the contact (docs/sensing.md §4).
  if (t.linkage_points < 3 ||
      t.linkage_points > kMaxLinkagePoints) {  // tables check_tables refuses
    angle_units_ = 0;
    return;
  }
  const std::int32_t last = t.linkage_points - 1;
  const std::int64_t travel_clamped = link_travel_ > 0 ? link_travel_ : 0;
  std::int64_t k = (travel_clamped * index_multiplier_) >> index_shift_;  // 1/65536 point
  if (k > static_cast<std::int64_t>(last) << 16) k = static_cast<std::int64_t>(last) << 16;
  std::int32_t i = static_cast<std::int32_t>((k + 32768) >> 16);
  if (i < 1) i = 1;
  if (i > last - 1) i = last - 1;
  const std::int64_t u = k - (static_cast<std::int64_t>(i) << 16);  // |u| <= 1.5 · 2^16
  const std::int64_t a = angle_table_[i - 1], b = angle_table_[i], c = angle_table_[i + 1];
  angle_units_ =
      clamp_angle_units(b + ((u * (c - a)) >> 17) + ((((u * u) >> 16) * (c - 2 * b + a)) >> 17));
}

void FingerSensing::reset() {
  *this = FingerSensing{};
}

void FingerSensing::restart_paper_search(const SensingTables& t) {
  paper_node_ = t.prior_node_index;
  for (std::uint32_t& m : paper_mismatch_) m = kNoCandidate;
  paper_cursor_ = 0;
  paper_fresh_ = 0;
  paper_best_ = -1;
  paper_best_mismatch_ = kNoCandidate;
  paper_confidence_ = 0.0f;
  paper_confidence_for_ = kNoCandidate;
  paper_search_stale_ = false;
}

void FingerSensing::start_contact(const SensingTables& t, std::int32_t angle_units,
                                  std::uint32_t time_us) {
  out_.contact = true;
  out_.moment = GraspMoment::kContact;
  out_.contact_time_us = time_us;
  out_.complete_time_us = 0;
  contact_angle_units_ = angle_units;
  line_ = LineSmoother{};
  smoothed_line_ = 0;
  last_level_x_ = 0;
  last_smoothed_line_ = 0;
  levels_seen_ = 0;
  fitted_ = false;
  fit_levels_ = 0;
  ++generation_;  // a background result for the last contact is dropped
  outliers_ = 0;
  column_ = column_of_s(t, t.nodes[t.prior_node_index].s_mm);
  first_contact_s_mm_ = column_s(t, column_);
  model_node_ = t.prior_node_index;
  restart_paper_search(t);
  sigma_s_mm_ = 0.0f;
  fit_chi_ = 0.0f;
  fit_confidence_ = 0.0f;
  readout_ = Readout{};
  readout_wanted_ = -1;
  pending_below_ = 0;
  still_ = 0;
  out_.object = ObjectEstimate{};
  object_sweep_.next_pair = -1;
  object_swept_levels_ = 0;
  fit_pending_ = false;
}

namespace {

// The slope's regulariser: 10⁻¹² rad² of spread in x (the float line's
// before it), in x units² (2^-60 rad²).
constexpr std::uint64_t kLineSpreadFloor = 1152922;
// 128 y units per x unit (8.4·10⁶ counts a radian; a step after a long hold
// can come near it) in Q24.
constexpr std::int32_t kLineSlopeMax = INT32_MAX;

}  // namespace

void LineSmoother::add(std::int32_t x, std::int32_t y, std::uint32_t decay_q30) {
  // weight ← weight · decay + 1 and the gain a = 1/weight, as the float line
  // had them; the gain by the hardware's 32-bit division (2^32 / weight_q8
  // in Q24, exactly 1 for the first reading). Every statistic below takes
  // the same gain, so the line is an exact weighted fit for weights within
  // 0.2 % of the exponential ones (the weight's rounding in Q8).
  constexpr std::uint32_t kOne = 1u << 24;
  weight_q8 = static_cast<std::uint32_t>(
                  (static_cast<std::uint64_t>(weight_q8) * decay_q30 + (1u << 29)) >> 30) +
              256u;
  gain_q24 = weight_q8 == 256u ? kOne : 0xFFFFFFFFu / weight_q8;
  const std::uint32_t a = gain_q24;
  const auto signed_a = static_cast<std::int32_t>(a);  // <= 2^24: one signed multiply
  const std::int32_t dx = x - mean_x;                  // |x|, |mean_x| < 2^30
  const std::int32_t dy = y - mean_y;
  // a · dx and a · dy, rounded (a floor would bias the means by half a unit
  // a reading); |tx| <= |dx|.
  const auto tx =
      static_cast<std::int32_t>((static_cast<std::int64_t>(signed_a) * dx + (1 << 23)) >> 24);
  mean_x += tx;
  mean_y += static_cast<std::int32_t>((static_cast<std::int64_t>(signed_a) * dy + (1 << 23)) >> 24);
  const std::uint32_t keep = kOne - a;
  // cxx ← (1 − a)(cxx + a·dx²), cxy ← (1 − a)(cxy + a·dx·dy): within 2^63.
  cxx = fixed::multiply_fraction<24>(
      cxx + static_cast<std::uint64_t>(static_cast<std::int64_t>(tx) * dx), keep);
  cxy = fixed::multiply_fraction<24>(cxy + static_cast<std::int64_t>(tx) * dy, keep);
  // slope = cxy / (cxx + floor) to about 15 bits: the divisor's top 16 bits
  // into the dividend's top 32, by the hardware's 32-bit divide. The reading
  // at the newest angle needs no more: slope · (x − mean_x) is the line's
  // rise over its window, tens of counts, so 2^-15 of it is below the
  // signal's 1/256-count unit (a 64/32 long division cost three times as
  // much, docs/qemu.md §4).
  const std::uint64_t den = cxx + kLineSpreadFloor;
  const std::uint64_t num =
      cxy < 0 ? 0 - static_cast<std::uint64_t>(cxy) : static_cast<std::uint64_t>(cxy);
  std::int32_t slope = 0;
  if ((num >> 7) >= den) {
    slope = kLineSlopeMax;  // 128 and above saturate (Q24 range)
  } else if (num != 0) {
    // Both normalised (e_d, e_n bits): num32 / den16 has 15–17 significant
    // bits whatever the slope's size, and slope · 2^24 = quotient ·
    // 2^(e_n − e_d + 8).
    const int e_d = 64 - fixed::leading_zeros(den);  // >= 21: the floor
    const int e_n = 64 - fixed::leading_zeros(num);
    const auto den16 = static_cast<std::uint32_t>(den >> (e_d - 16));
    const auto num32 =
        static_cast<std::uint32_t>(e_n >= 32 ? num >> (e_n - 32) : num << (32 - e_n));
    const std::uint32_t quotient = num32 / den16;
    const int shift = e_n - e_d + 8;  // <= 15 (num < 128 den)
    const std::uint64_t q = shift >= 0 ? static_cast<std::uint64_t>(quotient) << shift
                                       : (shift > -32 ? quotient >> -shift : 0u);
    slope = q > static_cast<std::uint64_t>(kLineSlopeMax) ? kLineSlopeMax
                                                          : static_cast<std::int32_t>(q);
  }
  slope_q24 = cxy < 0 ? -slope : slope;
}

float LineSmoother::weight() const {
  return fixed::scaled_to_float<8>(static_cast<std::int32_t>(weight_q8));
}

float LineSmoother::cxx_rad2() const {
  return static_cast<float>(cxx) * (1.0f / 1152921504606846976.0f);  // 2^-60
}

float LineSmoother::slope_counts_per_rad() const {
  // y units per x unit = 2^-14 count per 2^-30 rad = 2^16 counts a radian; Q24.
  return fixed::scaled_to_float<8>(slope_q24);
}

namespace {

// Line units: x in 2^-30 rad, y in 2^-14 count.
constexpr int kLineXShift = 30 - kAngleShift;                 // angle units → x units
constexpr int kLineYShift = 14 - 8;                           // 1/256 count → y units
constexpr std::int32_t kLineXLimit = (1 << kAngleShift) - 1;  // ±1 rad since contact

}  // namespace

__attribute__((always_inline)) inline void FingerSensing::smooth(const Derived& d, std::int32_t x,
                                                                 std::int32_t y) {
  // One exponentially weighted line, read at its newest end
  // (docs/sensing.md §1). Glitch gate: a reading far off the line's
  // prediction at x is held back for up to three readings in a row (a
  // spike), accepted after that (a real step). Unchecked, one spike would
  // latch a false level crossing for the grasp.
  if (line_.readable()) {
    // |y| <= 2 · 32767 counts · 2^14 = 2^30 − 2^15 (a code difference is
    // within half the 16-bit modulus, and so is the baseline), |at| <= 2^30:
    // the difference is within 2^31 − 2^15.
    const std::int32_t off = y - line_.at(x);
    if ((off > d.gate_line || off < -d.gate_line) && outliers_ < 3) {
      ++outliers_;
      return;
    }
  }
  outliers_ = 0;
  line_.add(x, y, d.line_decay_q30);
  smoothed_line_ = line_.at(x);
}

__attribute__((always_inline)) inline void FingerSensing::record_levels(const SensingTables& t,
                                                                        const Derived& d,
                                                                        std::int32_t x) {
  bool crossed = false;
  // A line through fewer readings is mostly noise: no crossings from it.
  while (line_.readable() && levels_seen_ < t.level_count &&
         smoothed_line_ >= d.level_line[levels_seen_]) {
    // The turn where the signal crossed the level, between the last
    // reading's and this one's (in integers: 2^-30 rad).
    std::int32_t a = x;
    // In 64 bits: the line is within ±2^30 units, a rise within ±2^31.
    const std::int64_t rise = static_cast<std::int64_t>(smoothed_line_) - last_smoothed_line_;
    if (rise > 0) {
      std::int64_t part =
          static_cast<std::int64_t>(d.level_line[levels_seen_]) - last_smoothed_line_;
      part = part < 0 ? 0 : (part > rise ? rise : part);
      const std::int64_t step = static_cast<std::int64_t>(x) - last_level_x_;
      const std::uint64_t magnitude =
          static_cast<std::uint64_t>(step < 0 ? -step : step) * static_cast<std::uint64_t>(part);
      const auto moved = static_cast<std::int64_t>(
          fixed::divide_u64_by_u32(magnitude, static_cast<std::uint32_t>(rise)));
      a = static_cast<std::int32_t>(last_level_x_ + (step < 0 ? -moved : moved));
    }
    // As the fits take it: fit units since level 0's turn.
    if (levels_seen_ == 0) first_level_turn_ = a;
    level_phi_[levels_seen_] =
        levels_seen_ == 0 ? 0 : fit_units(static_cast<std::int64_t>(a) - first_level_turn_);
    ++levels_seen_;
    crossed = true;
  }
  last_level_x_ = x;
  last_smoothed_line_ = smoothed_line_;
  // The fit itself runs in update() on a lone finger, in the background
  // under GripperSensing (docs/sensing.md §8).
  if (crossed && levels_seen_ >= 2) fit_pending_ = true;
}

namespace {

constexpr int kMinObjectLevels = 5;

// The object fit on one pair of columns (j, j+1) over the first n_seen
// levels (those the pair reaches): replaces *best if its residual variance
// is below *best_var.
// Against a compliant object the finger turns φ_k = φ₀ + rot_k(s₀) +
// C · ∫₀^F_k dF/L(F) to reach level k: rot and F the rigid table's turn and
// force at first-contact position s₀, L the force's lever (the object's
// approach per radian), C the object's give per newton (docs/sensing.md
// §7). The surplus turn looks like a contact further along the flank, so
// the location and C are fitted together, per neighbouring pair of columns
// (s₀ between them at u), with φ₀ free: least squares in (u, C) after
// centring.
bool fit_object_pair(const SensingTables& t, int j, int n_seen, const std::int32_t* level_phi,
                     float* best_var, ObjectEstimate* best) {
  int n = n_seen;
  if (n > t.column_levels[j]) n = t.column_levels[j];
  if (n > t.column_levels[j + 1]) n = t.column_levels[j + 1];
  if (n < kMinObjectLevels || t.column_lever_mm[j] == 0.0f || t.column_lever_mm[j + 1] == 0.0f)
    return false;
  const std::int16_t* r0 = t.rotation[j];
  const std::int16_t* r1 = t.rotation[j + 1];
  const std::int16_t* f0 = t.force[j];
  const std::int16_t* f1 = t.force[j + 1];
  const float lever_a0 = t.column_lever_mm[j], lever_a1 = t.column_lever_mm[j + 1];
  const float lever_b0 = t.column_lever_mm_per_n[j], lever_b1 = t.column_lever_mm_per_n[j + 1];
  // In integers (docs/qemu.md §4): e (the surplus turn over column j) and d
  // (column j+1 less j) in fit units, f (the turn per unit of compliance) in
  // 2^-20 N/mm; the sums exact in 64 bits, n times the centred ones, and
  // only the 2 × 2 solve in float. e and d do not depend on u: their sums
  // once; only f is redone per pass.
  std::int32_t e[kMaxLevels], d[kMaxLevels];
  std::int64_t se = 0, sd = 0, see = 0, sdd = 0, sde = 0;
  for (int k = 0; k < n; ++k) {
    e[k] = level_phi[k] - static_cast<std::int32_t>(r0[k]) * (1 << kFitShift);
    d[k] = (static_cast<std::int32_t>(r1[k]) - r0[k]) * (1 << kFitShift);
    se += e[k];
    sd += d[k];
    see += static_cast<std::int64_t>(e[k]) * e[k];
    sdd += static_cast<std::int64_t>(d[k]) * d[k];
    sde += static_cast<std::int64_t>(d[k]) * e[k];
  }
  const std::int64_t nn = n;
  // Back to physical units (rad, N/mm), divided by n: the old float fit's
  // centred sums.
  constexpr float kFitUnitRad = kRotationScale / static_cast<float>(1 << kFitShift);
  constexpr float kFUnit = 1.0f / 1048576.0f;  // N/mm
  const float inv_n2 = 1.0f / static_cast<float>(n * n);
  const float scale_ee = kFitUnitRad * kFitUnitRad * inv_n2;
  const float cee = static_cast<float>(nn * see - se * se) * scale_ee;
  const float cdd = static_cast<float>(nn * sdd - sd * sd) * scale_ee;
  const float cde = static_cast<float>(nn * sde - sd * se) * scale_ee;
  float u = 0.5f;
  float g = 0.0f;
  float sse = kInfinity;
  float sff = 0.0f;
  float det = 0.0f;
  // Twice: the force at the level depends (mildly) on u.
  for (int pass = 0; pass < 2; ++pass) {
    // f_k = ∫₀^F_k dF / L(F), midpoint rule between levels; the force in
    // mN, the lever in 1/256 mm (at least 1 mm).
    const auto u_q16 = static_cast<std::int32_t>(u * 65536.0f + 0.5f);
    const std::int32_t lever_a = fixed::to_fixed(lerp(lever_a0, lever_a1, u), 8);
    // lever_b (mm/N) · (F + F_before) / 2 with the forces in mN: in 1/256 mm,
    // · 2^20 for precision.
    const std::int32_t lever_b = fixed::to_fixed(lerp(lever_b0, lever_b1, u) * 0.128f, 20);
    std::int32_t force_before = 0;
    std::int64_t turn_per_compliance = 0;
    std::int64_t sf = 0, sff_i = 0, sfe = 0, sdf = 0;
    for (int k = 0; k < n; ++k) {
      const std::int32_t force =
          f0[k] + static_cast<std::int32_t>(
                      (static_cast<std::int64_t>(f1[k] - f0[k]) * u_q16 + 32768) >> 16);
      std::int64_t lever =
          lever_a + ((static_cast<std::int64_t>(force + force_before) * lever_b) >> 20);
      lever = lever < 256 ? 256 : (lever > 256000000 ? 256000000 : lever);
      const std::int32_t df = force - force_before;  // mN, >= 0 along a column
      // df / 1000 / (lever / 256) N/mm in 2^-20 N/mm, rounded: df · 2^28 /
      // (1000 · lever) (a floor in 2^-16 N/mm biased the compliance by up to
      // 5 % for long levers).
      const std::uint64_t product = static_cast<std::uint64_t>(lever) * 1000u;
      const auto divisor =
          static_cast<std::uint32_t>(product > 0xFFFFFFFFu ? 0xFFFFFFFFu : product);
      if (df > 0)
        turn_per_compliance +=
            fixed::divide_u64_by_u32((static_cast<std::uint64_t>(df) << 28) + divisor / 2, divisor);
      force_before = force;
      const std::int64_t fk = turn_per_compliance;  // < 2^25.1 (32.8 N over 1 mm)
      sf += fk;
      sff_i += fk * fk;
      sfe += fk * e[k];
      sdf += fk * d[k];
    }
    sff = static_cast<float>(nn * sff_i - sf * sf) * (kFUnit * kFUnit * inv_n2);
    const float cfe = static_cast<float>(nn * sfe - sf * se) * (kFUnit * kFitUnitRad * inv_n2);
    const float cdf = static_cast<float>(nn * sdf - sf * sd) * (kFUnit * kFitUnitRad * inv_n2);
    det = cdd * sff - cdf * cdf;
    if (!(sff > 0.0f)) break;
    float uu = det > 0.0f ? (sff * cde - cdf * cfe) / det : 0.0f;
    float gg;
    if (det > 0.0f && uu >= 0.0f && uu <= 1.0f) {
      gg = (cdd * cfe - cdf * cde) / det;
    } else {
      // On the pair's edge: u fixed there, g alone.
      uu = clampf(uu, 0.0f, 1.0f);
      gg = (cfe - uu * cdf) / sff;
    }
    u = uu;
    g = gg;
    sse = cee - 2.0f * u * cde - 2.0f * g * cfe + u * u * cdd + g * g * sff + 2.0f * u * g * cdf;
  }
  // Pairs reach different numbers of levels: compared by the residual
  // variance (three parameters: φ₀, u, C); the sums are n-scaled means, so
  // n × sse is the residual sum.
  const float var = (sse > 0.0f ? sse * static_cast<float>(n) : 0.0f) / static_cast<float>(n - 3);
  if (!(var < *best_var)) return false;
  *best_var = var;
  // Standard error of C: the residual variance times (A⁻¹)_CC = sdd / det
  // (A of the sums, not of the means: 1/n of it here).
  const float inv_gg = det > 0.0f ? cdd / det : (sff > 0.0f ? 1.0f / sff : 0.0f);
  best->levels = static_cast<std::uint8_t>(n);
  best->compliance_mm_per_n = g;
  best->sigma_mm_per_n = std::sqrt(var * inv_gg / static_cast<float>(n));
  return true;
}

}  // namespace

void ObjectSweep::start(std::uint8_t level_count) {
  next_pair = 0;
  levels = level_count;
  best_var = kInfinity;
  best = ObjectEstimate{};
}

bool ObjectSweep::step(const SensingTables& t, const std::int32_t* level_phi) {
  if (next_pair < 0 || next_pair + 1 >= t.column_count) return true;
  fit_object_pair(t, next_pair, levels, level_phi, &best_var, &best);
  return ++next_pair + 1 >= t.column_count;
}

bool FingerSensing::wants_object_sweep(const SensingTables& t, bool drive_moving) const {
  // Only while the drive is still (the grasp holding or paused): all the
  // levels are in by then. A new level asks for it again.
  (void)t;
  return out_.contact && fitted_ && levels_seen_ >= kMinObjectLevels && !drive_moving &&
         levels_seen_ != object_swept_levels_;
}

void FingerSensing::take_object_sweep(const SensingTables& t, const ObjectSweep& sweep) {
  if (sweep.levels != levels_seen_) return;  // a level came in meanwhile: swept again
  if (sweep.best.levels > 0) {
    out_.object = sweep.best;
    // The fit is in the nominal finger's newtons; this finger's are 1 + c_i
    // of them, so its give per newton is 1 / (1 + c_i) of the fit's (once a
    // sweep; exact for uncalibrated tables).
    const float scale = 1.0f + t.finger_force_correction[finger_index_];
    out_.object.compliance_mm_per_n /= scale;
    out_.object.sigma_mm_per_n /= scale;
  }
  object_swept_levels_ = sweep.levels;
}

void FingerSensing::step_object_fit_now(const SensingTables& t, bool drive_moving) {
  // A lone finger sweeps a pair an update; a level coming in restarts it.
  if (object_sweep_.next_pair < 0) {
    if (!wants_object_sweep(t, drive_moving)) return;
    object_sweep_.start(levels_seen_);
  }
  if (levels_seen_ != object_sweep_.levels) {
    object_sweep_.next_pair = -1;
    return;
  }
  if (object_sweep_.step(t, level_phi_)) {
    take_object_sweep(t, object_sweep_);
    object_sweep_.next_pair = -1;
  }
}

ObjectEstimate combine_object_estimates(const ObjectEstimate* estimates, int count) {
  ObjectEstimate out;
  float sum_w = 0.0f, sum_wc = 0.0f;
  for (int i = 0; i < count; ++i) {
    const ObjectEstimate& e = estimates[i];
    if (e.levels == 0) continue;
    // A zero standard error (a perfect line) weighs as one of 1e-6 mm/N.
    const float sigma = e.sigma_mm_per_n > 1e-6f ? e.sigma_mm_per_n : 1e-6f;
    const float w = 1.0f / (sigma * sigma);
    sum_w += w;
    sum_wc += w * e.compliance_mm_per_n;
    out.levels = out.levels == 0 || e.levels < out.levels ? e.levels : out.levels;
  }
  if (!(sum_w > 0.0f)) return ObjectEstimate{};
  out.compliance_mm_per_n = sum_wc / sum_w;
  out.sigma_mm_per_n = 1.0f / std::sqrt(sum_w);
  return out;
}

float object_total_sigma_mm_per_n(const ObjectEstimate& e) {
  const float relative = kObjectModelRelativeSigma * e.compliance_mm_per_n;
  return std::sqrt(e.sigma_mm_per_n * e.sigma_mm_per_n +
                   kObjectModelSigmaMmPerN * kObjectModelSigmaMmPerN + relative * relative);
}

float object_stiffer_than_n_per_mm(const ObjectEstimate& e) {
  const float c = e.compliance_mm_per_n > 0.0f ? e.compliance_mm_per_n : 0.0f;
  return 1.0f / (c + 2.0f * object_total_sigma_mm_per_n(e));
}

float object_stiffness_n_per_mm(const ObjectEstimate& e) {
  if (e.levels == 0) return 0.0f;
  return e.compliance_mm_per_n > 2.0f * object_total_sigma_mm_per_n(e)
             ? 1.0f / e.compliance_mm_per_n
             : 0.0f;
}

bool FingerSensing::wants_location_fit(LocationFitJob* job) {
  if (!fit_pending_ || !out_.contact) return false;
  fit_pending_ = false;
  const int n = levels_seen_;
  // Past the levels the fitted pair reaches, fewer columns could compete and
  // the fit would be pushed onto far ones: the location stays as found.
  if (n < 2 || (fitted_ && n > fit_levels_)) return false;
  job->levels = static_cast<std::uint8_t>(n);
  job->slope_counts_per_rad = std::fabs(line_.slope_counts_per_rad());
  job->next_pair = 0;
  job->best_j = -1;
  job->best_sse = UINT64_MAX;
  job->best_u = 0.0f;
  job->best_spread = 0;
  job->count = 0;
  return true;
}

bool FingerSensing::LocationFitJob::step(const SensingTables& t, const std::int32_t* phi) {
  // Each column predicts the turn since contact at which every level is
  // reached; the contact angle is an unknown offset. Between columns j and
  // j+1 the prediction is interpolated linearly in u (as the force is), so
  // for each neighbouring pair the best u and offset are a straight-line
  // least-squares fit in closed form (docs/sensing.md §4). One pair a step
  // (those that do not reach the levels are passed over).
  static_assert(kMaxLevels <= 20, "the fit's 64-bit sums hold at most 20 levels");
  const int n = levels;
  const std::int64_t nn = n;
  while (next_pair + 1 < t.column_count) {
    const int j = next_pair++;
    if (t.column_levels[j] < n || t.column_levels[j + 1] < n) continue;
    // e_k = φ_k − rot_j,k and Δ_k = rot_j+1,k − rot_j,k: fit e = φ₀ + u·Δ.
    // Both shifted by their k = 0 values (the fit does not see a shift).
    const std::int16_t* r0 = t.rotation[j];
    const std::int16_t* r1 = t.rotation[j + 1];
    const std::int32_t e0 = r0[0], d0 = r1[0] - r0[0];
    std::int64_t se = 0, see = 0, sdd = 0, sde = 0;
    std::int32_t sd = 0;
    for (int k = 1; k < n; ++k) {
      const std::int32_t e = phi[k] - (r0[k] - e0) * (1 << kFitShift);
      const std::int32_t d = (r1[k] - r0[k]) - d0;
      se += e;
      sd += d;
      see += static_cast<std::int64_t>(e) * e;
      sdd += static_cast<std::int64_t>(d) * d;
      sde += static_cast<std::int64_t>(e) * d;
    }
    // n × the centred sums, exactly; then the solve in integers too
    // (docs/qemu.md §4: in float it was three quarters of the fit's cost).
    const std::int64_t cdd = nn * sdd - static_cast<std::int64_t>(sd) * sd;  // >= 0
    const std::int64_t cde = nn * sde - se * sd;
    const std::int64_t cee = nn * see - se * se;  // >= 0
    const fixed::ClampedLineFit solve = fixed::fit_clamped_line(cdd, cde, cee, kFitShift);
    // Residuals below 2^12 units² (n × (2·10⁻⁸ rad)², far below a level's
    // scatter) are the solve's rounding: such fits tie, and the first pair
    // wins, as an exact fit of two levels (every pair that brackets them)
    // would.
    const std::uint64_t sse = solve.sse >> 12 << 12;
    // Keep the kHypotheses smallest, sorted (insertion into a tiny array).
    int at = count < kHypotheses ? count++ : kHypotheses;
    while (at > 0 && hyp_sse[at - 1] > sse) {
      if (at < kHypotheses) {
        hyp_sse[at] = hyp_sse[at - 1];
        hyp_column[at] = hyp_column[at - 1];
      }
      --at;
    }
    const bool best = sse < best_sse;
    if (at < kHypotheses || best) {
      // u = U / 2^kFitShift, U in Q32.
      const float u = static_cast<float>(solve.u_q32) * (1.0f / 4398046511104.0f);
      if (at < kHypotheses) {
        hyp_sse[at] = sse;
        hyp_column[at] = static_cast<float>(j) + u;
      }
      if (best) {
        best_sse = sse;
        best_u = u;
        best_spread = static_cast<std::uint64_t>(cdd);
        best_j = static_cast<std::int8_t>(j);
      }
    }
    break;
  }
  return next_pair + 1 < t.column_count;
}

bool FingerSensing::LocationFitJob::finish(const SensingTables& t, float level_sigma_counts,
                                           LocationFit* fit) const {
  if (best_j < 0) return false;  // every pair saturates before this level
  const int n = levels;
  // Into the sums' units: the sums of squares are n / unit² times the
  // physical ones. Back to rad²: e's unit is kRotationScale / 2^kFitShift,
  // Δ's kRotationScale.
  const float inv_n = 1.0f / static_cast<float>(n);
  const float e_unit = kRotationScale / static_cast<float>(1 << kFitShift);
  const float sse_scale = e_unit * e_unit * inv_n;
  const float sse = static_cast<float>(best_sse) * sse_scale;
  const float spread = static_cast<float>(best_spread) * kRotationScale * kRotationScale * inv_n;
  fit->column = static_cast<float>(best_j) + best_u;
  fit->first_contact_s_mm = column_s(t, fit->column);
  const std::uint8_t a = t.column_levels[best_j], b = t.column_levels[best_j + 1];
  fit->fit_levels = a < b ? a : b;
  // Expected scatter of a level's angle: the smoothed signal's noise over
  // the slope; the fit's own residual if that is larger.
  const float slope = slope_counts_per_rad > 1.0f ? slope_counts_per_rad : 1.0f;
  const float sigma_level = level_sigma_counts / slope;
  const float dof = n > 2 ? static_cast<float>(n - 2) : 1.0f;
  const float residual = std::sqrt((sse > 0.0f ? sse : 0.0f) / dof);
  fit->chi = residual / sigma_level;
  const float sigma_phi = residual > sigma_level ? residual : sigma_level;
  const float spacing = t.column_s_mm[best_j + 1] - t.column_s_mm[best_j];
  fit->sigma_s_mm = spread > 0.0f ? spacing * sigma_phi / std::sqrt(spread) : kInfinity;
  fit->hypotheses.count = count;
  const float inv_two_var = 1.0f / (2.0f * sigma_phi * sigma_phi);
  for (int h = 0; h < count; ++h) {
    fit->hypotheses.column[h] = hyp_column[h];
    // exp(−Δsse / 2σ²) in integers (libm's expf costs the M3 hundreds of
    // instructions; fixed::exp_negative_q30 is within 2·10⁻⁷).
    const float v = static_cast<float>(hyp_sse[h] - hyp_sse[0]) * sse_scale * inv_two_var;
    const std::int32_t v_q24 = fixed::to_fixed(v > 0.0f ? v : 0.0f, 24);
    fit->hypotheses.weight[h] =
        fixed::scaled_to_float<30>(fixed::exp_negative_q30(static_cast<std::uint32_t>(v_q24)));
  }
  fit->flags = fit->sigma_s_mm <= kUnobservableSigmaMm ? kFlagNone : kFlagNotObservable;
  fit->poor = fit->chi > 5.0f;
  // The model method's confidence changes only with a fit.
  const float location =
      std::isfinite(fit->sigma_s_mm)
          ? fixed::scaled_to_float<30>(fixed::exp_negative_q30(
                static_cast<std::uint32_t>(fixed::to_fixed(0.5f * fit->sigma_s_mm, 24))))
          : 0.0f;
  const float fit_factor = fit->chi > 3.0f ? 3.0f / fit->chi : 1.0f;
  fit->confidence = location * fit_factor;
  return true;
}

void FingerSensing::take_location_fit(const LocationFit& fit) {
  column_ = fit.column;
  first_contact_s_mm_ = fit.first_contact_s_mm;
  fit_levels_ = fit.fit_levels;
  fit_chi_ = fit.chi;
  sigma_s_mm_ = fit.sigma_s_mm;
  hypotheses_ = fit.hypotheses;
  fit_flags_ = fit.flags;
  fit_poor_ = fit.poor;
  fit_confidence_ = fit.confidence;
  fitted_ = true;
}

void FingerSensing::take_readout(const Readout& readout) {
  readout_ = readout;
  if (readout_wanted_ == readout.below) readout_wanted_ = -1;
}

void FingerSensing::fit_location_now(const SensingTables& t, const Derived& d) {
  LocationFitJob job;
  if (!wants_location_fit(&job)) return;
  while (job.step(t, level_phi_)) {
  }
  LocationFit fit;
  if (!job.finish(t, d.level_sigma_counts, &fit)) return;
  take_location_fit(fit);
  readout_.below = -1;  // built for the new hypotheses by the read-out
}

namespace {

// Column j's force (N) and position (mm) over the signal's interval [m0,
// level k) (k levels below it), the same branches as the read-out before
// the fit (PendingPoint::value_q24): a
// quadratic through three levels (the table's values, summed over the
// columns that share it before its basis is applied: quadratic_first is
// k − 1 or k − 2 there), or else A + B·δ, δ = m − m0 (counts).
struct ColumnPiece {
  int first = -1;  // the quadratic's first level; −1: straight
  float force[2] = {}, position[2] = {};
  bool beyond = false;
};

ColumnPiece column_piece(const SensingTables& t, int j, int k, float m0) {
  ColumnPiece c;
  const int levels = t.column_levels[j];
  const float* x = t.level_counts;
  const std::int16_t* f = t.force[j];
  const std::int16_t* p = t.position[j];
  if (levels == 0) {
    c.position[0] = t.column_s_mm[j];
    c.beyond = true;
    return c;
  }
  const int kk = k < levels ? k : levels;
  if (kk == 0 || (kk == levels && levels == 1)) {
    // Through zero at the first level's slope (m0 = 0 when k = 0).
    const float slope = kForceScale * f[0] / x[0];
    c.force[0] = slope * m0;
    c.force[1] = slope;
    c.position[0] = kPositionScale * p[0];
    c.beyond = kk == levels;
    return c;
  }
  if (kk == levels || levels < 3) {
    // Straight: past the table along its last segment (flagged), or
    // between two levels of a two-level column.
    const int lo = kk == levels ? levels - 2 : kk - 1;
    const float df = kForceScale * static_cast<float>(f[lo + 1] - f[lo]) / (x[lo + 1] - x[lo]);
    c.force[0] = kForceScale * f[lo] + df * (m0 - x[lo]);
    c.force[1] = df;
    if (kk == levels) {
      c.position[0] = kPositionScale * p[levels - 1];
      c.beyond = true;
    } else {
      const float dp = kPositionScale * static_cast<float>(p[lo + 1] - p[lo]) / (x[lo + 1] - x[lo]);
      c.position[0] = kPositionScale * p[lo] + dp * (m0 - x[lo]);
      c.position[1] = dp;
    }
    return c;
  }
  c.first = quadratic_first(kk, levels);
  return c;
}

// Lagrange's basis through levels a … a+2, expanded about m0:
// (m − x_l)(m − x_l') = αβ + (α + β)·δ + δ², α = m0 − x_l, β = m0 − x_l'.
void lagrange_about(const SensingTables& t, int a, float m0, float (*basis)[3]) {
  const float* x = t.level_counts;
  for (int i = 0; i < 3; ++i) {
    const int l1 = a + (i == 0 ? 1 : 0), l2 = a + (i == 2 ? 1 : 2);
    const float xi = x[a + i];
    const float r = 1.0f / ((xi - x[l1]) * (xi - x[l2]));
    const float al = m0 - x[l1], be = m0 - x[l2];
    basis[i][0] = al * be * r;
    basis[i][1] = (al + be) * r;
    basis[i][2] = r;
  }
}

}  // namespace

void FingerSensing::build_readout(const SensingTables& t, const Derived& d,
                                  const FitHypotheses& hypotheses, int below, Readout* readout) {
  // Between two levels every hypothesis' pair of columns keeps its branch,
  // so their likelihood-weighted force is one quadratic in the signal there
  // and the best one's position another: built here, once a level (and
  // after a fit), read every tick in integers.
  readout->below = static_cast<std::int8_t>(below);
  const float m0 = below == 0 ? 0.0f : t.level_counts[below - 1];
  readout->start_line = below == 0 ? 0 : d.level_line[below - 1];
  // The interval's width in 1/256 count (the last one is open: every column
  // is past its table there, so both are straight lines).
  const float width = below == 0 ? t.level_counts[0]
                                 : (below < t.level_count ? t.level_counts[below] - m0 : 65536.0f);
  float force[3] = {}, position[3] = {};
  // The table values on the two possible quadratics (first level k − 1 and
  // k − 2), weighted, before the basis: summed in integers with the weights
  // in Q16 (a float product per value cost the M3 most of this function).
  std::int64_t quad_force[2][3] = {}, quad_position[2][3] = {};
  bool quad_used[2] = {false, false};
  std::int64_t total_q16 = 0;
  readout->flags = kFlagNone;
  for (int h = 0; h < hypotheses.count; ++h) {
    const float w = hypotheses.weight[h];
    if (h > 0 && w < 1e-3f) break;  // sorted: the rest weigh even less
    const float c = clampf(hypotheses.column[h], 0.0f, static_cast<float>(t.column_count - 1));
    int j = static_cast<int>(c);
    if (j >= t.column_count - 1) j = t.column_count - 2;
    const float u = c - static_cast<float>(j);
    const std::int32_t u_q16 = fixed::to_fixed(u, 16);
    const std::int32_t w_q16 = fixed::to_fixed(w, 16);
    for (int side = 0; side < 2; ++side) {
      const int jj = j + side;
      const std::int32_t share_q16 = side == 0 ? 65536 - u_q16 : u_q16;
      // Its share of the force, and of the position (the best hypothesis').
      const auto wf =
          static_cast<std::int32_t>((static_cast<std::int64_t>(w_q16) * share_q16) >> 16);
      const std::int32_t wp = h == 0 ? share_q16 : 0;
      total_q16 += wf;
      const ColumnPiece piece = column_piece(t, jj, below, m0);
      if (h == 0 && piece.beyond && (side == 0 ? u < 1.0f : u > 0.0f))
        readout->flags |= kFlagBeyondTable;
      if (piece.first < 0) {
        const float wf_f = fixed::scaled_to_float<16>(wf), wp_f = fixed::scaled_to_float<16>(wp);
        for (int n = 0; n < 2; ++n) {
          force[n] += wf_f * piece.force[n];
          if (h == 0) position[n] += wp_f * piece.position[n];
        }
        continue;
      }
      const int slot = piece.first == below - 1 ? 0 : 1;
      quad_used[slot] = true;
      for (int i = 0; i < 3; ++i) {
        quad_force[slot][i] += static_cast<std::int64_t>(wf) * t.force[jj][piece.first + i];
        if (h == 0)
          quad_position[slot][i] += static_cast<std::int64_t>(wp) * t.position[jj][piece.first + i];
      }
    }
  }
  for (int slot = 0; slot < 2; ++slot) {
    if (!quad_used[slot]) continue;
    float basis[3][3];
    lagrange_about(t, below - 1 - slot, m0, basis);
    for (int i = 0; i < 3; ++i) {
      const float f = kForceScale / 65536.0f * static_cast<float>(quad_force[slot][i]);
      const float p = kPositionScale / 65536.0f * static_cast<float>(quad_position[slot][i]);
      for (int n = 0; n < 3; ++n) {
        force[n] += f * basis[i][n];
        position[n] += p * basis[i][n];
      }
    }
  }
  const float total = static_cast<float>(total_q16) / 65536.0f;
  const float inv_total = total > 0.0f ? 1.0f / total : 0.0f;
  // δ in 1/256 count: coefficients per 1/256 count and its square; force
  // in 2^-20 N, position in 2^-16 mm.
  constexpr float kPerQ8 = 1.0f / 256.0f, kPerQ8Squared = 1.0f / 65536.0f;
  constexpr float kForceUnits = 1048576.0f, kPositionUnits = 65536.0f;
  const float d_max = width * 256.0f;
  readout->width_q8 = static_cast<std::int32_t>(d_max);
  readout->force = fixed::build_quadratic(
      kForceUnits * force[0] * inv_total, kForceUnits * force[1] * inv_total * kPerQ8,
      kForceUnits * force[2] * inv_total * kPerQ8Squared, d_max);
  readout->position =
      fixed::build_quadratic(kPositionUnits * position[0], kPositionUnits * position[1] * kPerQ8,
                             kPositionUnits * position[2] * kPerQ8Squared, d_max);
}

void FingerSensing::build_pending_basis(const SensingTables& t, const Derived& d, int below,
                                        PendingBasis* b) {
  // Lagrange's weights through levels a … a+2 on the interval, expanded
  // about its start (lagrange_about), as quadratics in δ (1/256 count), Q24.
  b->below = static_cast<std::int8_t>(below);
  const float m0 = below == 0 ? 0.0f : t.level_counts[below - 1];
  b->start_line = below == 0 ? 0 : d.level_line[below - 1];
  const float width = below == 0 ? t.level_counts[0]
                                 : (below < t.level_count ? t.level_counts[below] - m0 : 65536.0f);
  const float d_max = width * 256.0f;
  b->width_q8 = static_cast<std::int32_t>(d_max);
  // Q20: weights up to ±2048 (levels a hundredth of the next gap apart).
  constexpr float kQ20 = 1048576.0f, kPerQ8 = 1.0f / 256.0f, kPerQ8Squared = 1.0f / 65536.0f;
  for (int slot = 0; slot < 2; ++slot) {
    const int a = below - 1 - slot;
    b->first[slot] = -1;
    if (a < 0 || a + 2 >= t.level_count) continue;  // no column's quadratic here
    b->first[slot] = static_cast<std::int8_t>(a);
    float basis[3][3];
    lagrange_about(t, a, m0, basis);
    for (int i = 0; i < 3; ++i)
      b->weight[slot][i] = fixed::build_quadratic(kQ20 * basis[i][0], kQ20 * basis[i][1] * kPerQ8,
                                                  kQ20 * basis[i][2] * kPerQ8Squared, d_max);
  }
}

namespace {

// The signal where the read-out before the fit reads (estimate_model), in
// 1/256 count, with the interval's quadratic weights there: a column's
// force or position by the branches of column_piece, in Q24 table units.
struct PendingPoint {
  int below = 0;
  std::int32_t m_q8 = 0;               // the signal, 1/256 count, >= 0
  std::int32_t weight_q20[2][3] = {};  // on the quadratics from levels below − 1, below − 2
  const std::int32_t* level_line = nullptr;
  std::int64_t ratio = -1;  // m / level 0, Q24, once asked for

  PendingPoint(const std::int32_t* levels, const PendingBasis& b, std::int32_t line)
      : below(b.below), level_line(levels) {
    const std::int32_t m = line >> 6;
    m_q8 = m < 0 ? 0 : m;
    std::int32_t delta = (line - b.start_line) >> 6;
    delta = delta < 0 ? 0 : (delta > b.width_q8 ? b.width_q8 : delta);
    for (int slot = 0; slot < 2; ++slot) {
      if (b.first[slot] < 0) continue;
      for (int i = 0; i < 3; ++i) weight_q20[slot][i] = b.weight[slot][i].at(delta);
    }
  }
  std::int32_t level(int k) const { return level_line[k] >> 6; }
  std::int64_t ratio_q24() {
    if (ratio < 0) {
      const auto x0 = static_cast<std::uint32_t>(level(0) > 0 ? level(0) : 1);
      const std::uint64_t n = static_cast<std::uint64_t>(m_q8) << 24;
      ratio = (n >> 32) >= x0 ? 0xFFFFFFFF : fixed::divide_u64_by_u32(n, x0);  // monotone
    }
    return ratio;
  }
  // Straight between levels lo and lo + 1 (on and past them).
  std::int64_t segment_q24(int lo, const std::int16_t* row) const {
    const std::int64_t base = level(lo);
    const std::int64_t span = static_cast<std::int64_t>(level(lo + 1)) - base;
    std::int64_t num = static_cast<std::int64_t>(m_q8) - base;
    num = num < 0 ? 0 : num;
    std::int64_t u = 0;
    if (span > 0) {
      const std::uint64_t n = static_cast<std::uint64_t>(num) << 24;
      const auto den = static_cast<std::uint32_t>(span);
      u = (n >> 32) >= den ? 0xFFFFFFFF : fixed::divide_u64_by_u32(n, den);  // monotone
    }
    return (static_cast<std::int64_t>(row[lo]) << 24) +
           static_cast<std::int64_t>(row[lo + 1] - row[lo]) * u;
  }
  std::int64_t value_q24(const SensingTables& t, int j, const std::int16_t* row, bool force,
                         bool* beyond) {
    const int levels = t.column_levels[j];
    if (levels == 0) {
      *beyond = true;
      return force
                 ? 0
                 : static_cast<std::int64_t>(fixed::to_fixed(t.column_s_mm[j] / kPositionScale, 8))
                       << 16;
    }
    const int k = below < levels ? below : levels;
    if (k == 0 || (k == levels && levels == 1)) {
      // Below the first level (or past a one-level column): the force ∝
      // the signal, the position as at the first level.
      if (k == levels) *beyond = true;
      return force ? row[0] * ratio_q24() : static_cast<std::int64_t>(row[0]) << 24;
    }
    if (k == levels) {
      // Past the table: straight on along the last segment (a quadratic
      // would run away), never below zero; flagged.
      *beyond = true;
      if (!force) return static_cast<std::int64_t>(row[levels - 1]) << 24;
      const std::int64_t v = segment_q24(levels - 2, row);
      return v > 0 ? v : 0;
    }
    if (levels < 3) return segment_q24(k - 1, row);
    const int a = quadratic_first(k, levels);
    const std::int32_t* w = weight_q20[a == below - 1 ? 0 : 1];
    return (static_cast<std::int64_t>(row[a]) * w[0] +
            static_cast<std::int64_t>(row[a + 1]) * w[1] +
            static_cast<std::int64_t>(row[a + 2]) * w[2]) *
           16;  // Q20 weights, Q24 values
  }
  std::int64_t position_q24(const SensingTables& t, int j, bool* beyond) {
    return value_q24(t, j, t.position[j], false, beyond);
  }
};

}  // namespace

namespace {

// Column j's turn over the segment of the onset the signal is on (rotation
// units): from contact to level 0, or (second) from level 0 to level 1;
// kNoOnsetTurn if the column does not reach that far.
constexpr std::int32_t kNoOnsetTurn = INT32_MIN;

// Inlined: the read-out before the fit asks it for every column.
__attribute__((always_inline)) inline std::int32_t onset_turn(const SensingTables& t, int j,
                                                              bool second) {
  if (t.column_levels[j] < (second ? 2 : 1)) return kNoOnsetTurn;
  return second ? t.rotation[j][1] - t.rotation[j][0] : t.rotation[j][0];
}

}  // namespace

bool FingerSensing::onset_window(const SensingTables& t, const Derived& d,
                                 OnsetWindow* window) const {
  // The location fit with one datum: the line's slope now, read as the
  // turn that reaches the first level, level_counts[0] / slope. Each column
  // tabulates that turn (rotation[j][0]). The slope's standard error is the
  // reading noise over √(weight · spread of the line's angles); a column is
  // in the window if its turn is within twice that (and 3 % for the model)
  // of the slope's turn. A line through fewer readings is mostly noise (as
  // for the levels): no window. In integers but for one ratio (docs/qemu.md
  // §4): the slope S in 2^-14 count per 2^-30 rad (Q24), the spread X in
  // 2^-60 rad², the weight W in Q8.
  const std::int32_t slope = line_.slope_q24;
  const std::uint64_t spread = line_.cxx;
  if (!line_.readable() || slope <= 0 || spread == 0) return false;
  // The segment of the tables the signal is on: onset to level 0, or level 0 to 1.
  const bool second = smoothed_line_ >= d.level_line[0] && t.level_count >= 2;
  const std::int64_t rise = second ? static_cast<std::int64_t>(d.level_line[1]) - d.level_line[0]
                                   : d.level_line[0];  // line units, > 0 (check_tables)
  if (rise <= 0) return false;
  // turn = rise / (slope · kRotationScale) rotation units = rise · 781.25 / S,
  // in 1/256 unit: rise · 200,000 / S.
  const std::uint64_t turn_num = static_cast<std::uint64_t>(rise) * 200000u;
  const auto s = static_cast<std::uint32_t>(slope);
  if ((turn_num >> 32) >= s) return false;  // beyond 2^24 units: wider than any table
  const std::uint32_t turn_q8 = fixed::divide_u64_by_u32(turn_num, s);
  window->second = second;
  // 2 σ_slope / slope = 2 · noise · 2^42 / (√(W · X) · S), the root in
  // integers (X shifted by an even count so that W · X fits 64 bits).
  const std::uint64_t weight = line_.weight_q8;
  const int excess = (64 - fixed::leading_zeros(spread)) + (64 - fixed::leading_zeros(weight)) - 64;
  const int half_shift = excess > 0 ? (excess + 1) / 2 : 0;
  const std::uint64_t root =
      static_cast<std::uint64_t>(fixed::square_root_u64((spread >> (2 * half_shift)) * weight))
      << half_shift;
  const float relative =
      d.onset_sigma_scale / (static_cast<float>(root) * static_cast<float>(s)) + 0.03f;
  const float half_q8 = static_cast<float>(turn_q8) * relative;
  if (!(half_q8 < 65536.0f * 256.0f)) return false;  // wider than any table: no information yet
  const std::int64_t half = static_cast<std::int32_t>(half_q8);
  // Whole units, so that the columns are tested in integers; every table
  // turn is within ±32768 units. Ceilings and floors of the 1/256 units.
  const auto clamp_units = [](std::int64_t v) {
    return static_cast<std::int32_t>(v < -65536 ? -65536 : (v > 65536 ? 65536 : v));
  };
  const std::int64_t turn = turn_q8;
  window->low = clamp_units(-((half - turn) >> 8));  // ceil((turn − half) / 256)
  window->high = clamp_units((turn + half) >> 8);
  const std::int32_t reach = clamp_units((turn + 255) >> 8);
  // The columns' turns grow along the flank (nearly monotone: flat over
  // 45–54 mm on the paper finger, docs/sensing.md §5): the first column
  // that reaches the turn and the one before bracket it.
  int before = -1;
  for (int j = 0; j < t.column_count; ++j) {
    const std::int32_t rj = onset_turn(t, j, second);
    if (rj == kNoOnsetTurn) continue;  // no response tabulated
    if (rj >= reach) {
      const float r = static_cast<float>(rj);
      if (before < 0) {
        window->column = static_cast<float>(j);
      } else {
        const float rb = static_cast<float>(onset_turn(t, before, second));
        const float u =
            r > rb ? (fixed::scaled_to_float<8>(static_cast<std::int32_t>(turn_q8)) - rb) / (r - rb)
                   : 1.0f;
        window->column = static_cast<float>(before) + u * static_cast<float>(j - before);
      }
      return true;
    }
    before = j;
  }
  if (before < 0) return false;
  window->column = static_cast<float>(before);  // beyond every column: the last with a response
  return true;
}

// Inlined (once a finger a tick): mostly no step at all.
__attribute__((always_inline)) inline int FingerSensing::interval_from(const SensingTables& t,
                                                                       const Derived& d,
                                                                       int below) const {
  while (below < t.level_count && smoothed_line_ >= d.level_line[below]) ++below;
  while (below > 0 && smoothed_line_ < d.level_line[below - 1]) --below;
  return below;
}

// The tick's own steps are inlined into update(), their one caller (the
// calls cost a tenth of an update in contact, docs/qemu.md §4); the read-out
// before the fit, with its large frame, stays a call of its own.
__attribute__((always_inline)) inline void FingerSensing::estimate_model(const SensingTables& t,
                                                                         const Derived& d) {
  ContactEstimate& e = out_.model;
  if (fitted_) {
    // After the fit, in integers: the interval's quadratics (build_readout
    // when the signal has moved to another interval).
    const int below = interval_from(t, d, readout_.below < 0 ? 0 : readout_.below);
    if (below == readout_.below) {
      readout_wanted_ = -1;
    } else if (background_ && readout_.below >= 0) {
      // The background builds it (GripperSensing); until it is in, the
      // last interval's read-out, held within that interval.
      readout_wanted_ = static_cast<std::int8_t>(below);
    } else {
      build_readout(t, d, hypotheses_, below, &readout_);
      readout_wanted_ = -1;
    }
    std::int32_t signal = (smoothed_line_ - readout_.start_line) >> (14 - 8);  // 1/256 count
    if (signal < 0) signal = 0;  // below the first level
    if (signal > readout_.width_q8) signal = readout_.width_q8;
    std::int32_t force = readout_.force.at(signal);  // 2^-20 N
    if (force < 0) force = 0;
    if (d.force_corrected)  // this finger's own modulus (a per-finger calibration)
      force = scaled_force(force, d.force_scale_q24[finger_index_]);
    const std::int32_t position = readout_.position.at(signal);  // 2^-16 mm
    e.force_n = fixed::scaled_to_float<20>(force);
    e.position_s_mm = fixed::scaled_to_float<16>(position);
    e.first_contact_s_mm = first_contact_s_mm_;
    model_node_ = static_cast<std::uint8_t>(nearest_node_units(t, d, position, model_node_));
    e.node_id = t.nodes[model_node_].node_id;
    e.flags = readout_.flags | fit_flags_;
    if (levels_seen_ >= 3 && fit_poor_) e.flags |= kFlagPoorFit;
    e.confidence = fit_confidence_;
    return;
  }
  estimate_model_pending(t, d);
}

__attribute__((noinline)) void FingerSensing::estimate_model_pending(const SensingTables& t,
                                                                     const Derived& d) {
  ContactEstimate& e = out_.model;
  e.flags = kFlagLocationPending;
  // Before the fit: the columns whose onset matches the signal's slope so
  // far, within its uncertainty (all of them in the first readings, when
  // the slope is not known yet); their mean force errs less than any single
  // guess among them (docs/sensing.md §4). In integers (docs/qemu.md §4):
  // the columns on one quadratic share its weights, so their table values
  // are summed first; the weights are the interval's integer quadratics.
  const int below = interval_from(t, d, pending_below_);
  pending_below_ = static_cast<std::int8_t>(below);
  // The first intervals' weights are derived with the tables; past them
  // (the fit has not come in after several levels: rare) they are built
  // now, in float.
  // (Only then a basis here: its construction alone clears 100 bytes.)
  const auto point_on_built_basis = [&] {
    PendingBasis built;
    build_pending_basis(t, d, below, &built);  // below the first level: no quadratic
    return PendingPoint(d.level_line, built, smoothed_line_);
  };
  const bool derived = below >= 1 && below <= kPendingIntervals;
  PendingPoint point = derived ? PendingPoint(d.level_line, d.pending[below - 1], smoothed_line_)
                               : point_on_built_basis();
  OnsetWindow window;
  const bool windowed = onset_window(t, d, &window);
  const int last = t.column_count - 1;
  std::int32_t sum[2][3] = {};
  std::int32_t sum0 = 0;        // below the first level: force ∝ signal
  std::int64_t others_q24 = 0;  // the columns on neither (rare here)
  int included = 0;
  int first_in = last, last_in = 0;
  // The whole table for each finger in the first readings of a contact:
  // the window's bounds hoisted, the helpers inlined.
  const bool second = window.second;
  const std::int32_t low = window.low, high = window.high;
  for (int j = 0; j <= last; ++j) {
    const int levels = t.column_levels[j];
    if (windowed) {
      const std::int32_t rj = onset_turn(t, j, second);
      if (rj == kNoOnsetTurn || rj < low || rj > high) continue;
    }
    ++included;
    first_in = j < first_in ? j : first_in;
    last_in = j;
    const std::int16_t* f = t.force[j];
    if (below == 0 && levels >= 1) {
      sum0 += f[0];
    } else if (below > 0 && levels >= 3 && below < levels) {
      const int a = quadratic_first(below, levels);  // below − 1 or below − 2
      std::int32_t* s3 = sum[a == below - 1 ? 0 : 1];
      s3[0] += f[a];
      s3[1] += f[a + 1];
      s3[2] += f[a + 2];
    } else {
      bool beyond = false;
      others_q24 += point.value_q24(t, j, f, true, &beyond);
    }
  }
  std::int64_t total_q24 = others_q24;
  if (sum0 != 0) total_q24 += static_cast<std::int64_t>(sum0) * point.ratio_q24();
  for (int slot = 0; slot < 2; ++slot)
    for (int i = 0; i < 3; ++i)
      total_q24 += static_cast<std::int64_t>(sum[slot][i]) * point.weight_q20[slot][i] * 16;
  // Column 0 (u = 0) sets the flag.
  const int levels0 = t.column_levels[0];
  if (levels0 == 0 || below >= levels0) e.flags |= kFlagBeyondTable;
  // The position: the prior column's, or the window's column nearest it;
  // a window between two columns reads the pair bracketing its centre,
  // force and position.
  float column = column_;
  if (windowed) {
    column = included > 0
                 ? clampf(column_, static_cast<float>(first_in), static_cast<float>(last_in))
                 : window.column;
  }
  const int c = windowed ? static_cast<int>(column) : static_cast<int>(column + 0.5f);
  const int j = c < last ? c : last - 1;
  const std::int32_t u_q16 =
      windowed ? fixed::to_fixed(column - static_cast<float>(j), 16) : (c - j) * 65536;
  const auto lerp_q16 = [u_q16](std::int64_t a, std::int64_t b) {
    return a + (((b - a) * u_q16) >> 16);
  };
  bool beyond0 = false, beyond1 = false;
  const std::int64_t p0 = point.position_q24(t, j, &beyond0);
  const std::int64_t p1 = point.position_q24(t, j + 1, &beyond1);
  // Table units (0.01 mm) in Q24 → 2^-16 mm: × 0.01 · 2^16 / 2^24 = / 25,600.
  const std::int64_t position = lerp_q16(p0, p1) / 25600;
  std::int64_t force_q24 = 0;
  std::uint32_t divisor = 16000;  // Q24 table units (1 mN) → 2^-20 N: × 10⁻³ · 2^20 / 2^24
  if (included > 0) {
    force_q24 = total_q24;
    divisor *= static_cast<std::uint32_t>(included);
  } else {
    bool unused0 = false, unused1 = false;
    force_q24 = lerp_q16(point.value_q24(t, j, t.force[j], true, &unused0),
                         point.value_q24(t, j + 1, t.force[j + 1], true, &unused1));
    if ((u_q16 < 65536 && beyond0) || (u_q16 > 0 && beyond1)) e.flags |= kFlagBeyondTable;
  }
  // Never below zero (as after the fit); rounded, within the int32 range.
  std::int32_t force = 0;
  if (force_q24 > 0) {
    const std::uint64_t n = static_cast<std::uint64_t>(force_q24) + divisor / 2;
    const std::uint32_t q =
        (n >> 32) >= divisor ? 0xFFFFFFFFu : fixed::divide_u64_by_u32(n, divisor);
    force = q > static_cast<std::uint32_t>(INT32_MAX) ? INT32_MAX : static_cast<std::int32_t>(q);
  }
  if (d.force_corrected) force = scaled_force(force, d.force_scale_q24[finger_index_]);
  const std::int32_t position_units = static_cast<std::int32_t>(
      position > INT32_MAX ? INT32_MAX : (position < INT32_MIN ? INT32_MIN : position));
  e.force_n = fixed::scaled_to_float<20>(force);
  e.position_s_mm = fixed::scaled_to_float<16>(position_units);
  e.first_contact_s_mm = first_contact_s_mm_;
  model_node_ = static_cast<std::uint8_t>(nearest_node_units(t, d, position_units, model_node_));
  e.node_id = t.nodes[model_node_].node_id;
  e.confidence = 0.0f;
}

void FingerSensing::Derived::prepare(const SensingTables& t) {
  // Decays within [0, 1) whatever the tables hold (check_tables refuses a
  // window below 8; the lines assume a gain within (0, 1]).
  const auto decay = [](float window) {
    const std::int32_t q = fixed::to_fixed(1.0f - 1.0f / window, 30);
    return static_cast<std::uint32_t>(q < 0 ? 0 : (q >= (1 << 30) ? (1 << 30) - 1 : q));
  };
  line_decay_q30 = decay(t.smoothing_readings);
  gate_counts = 8.0f * t.noise_counts + 6.0f;
  // An exponentially weighted line read at its newest end, readings evenly
  // spread in x: its variance is 5σ²/(4W) for W past 8 (docs/sensing.md §4).
  level_sigma_counts = t.noise_counts * std::sqrt(1.25f / t.smoothing_readings) + 0.05f;
  onset_sigma_scale = 2.0f * t.noise_counts * 4398046511104.0f;  // · 2^42 (onset_window)
  gate_q8 = fixed::to_fixed(gate_counts, 8);
  gate_line = fixed::to_fixed(gate_counts, 14);
  threshold_q8 = fixed::to_fixed(t.detect_threshold_counts, 8);
  release_line = fixed::to_fixed(0.5f * t.detect_threshold_counts, 14);
  rope_mm_per_count = static_cast<float>(t.rope_sign) / t.counts_per_rope_mm;
  const int nodes = t.node_count < kMaxContactNodes ? t.node_count : kMaxContactNodes;
  const float spacing =
      nodes > 1 ? (t.nodes[nodes - 1].s_mm - t.nodes[0].s_mm) / static_cast<float>(nodes - 1)
                : 10.0f;
  inv_spacing_mm = 1.0f / spacing;
  for (int k = 0; k < kMaxLevels; ++k)
    level_line[k] = k < t.level_count ? fixed::to_fixed(t.level_counts[k], 14) : INT32_MAX;
  for (int i = 0; i + 1 < kMaxContactNodes; ++i) {
    // check_tables: s below 10⁴ mm, and apart in these units.
    const std::int64_t a = i < t.node_count ? fixed::to_fixed(t.nodes[i].s_mm, 16) : 0;
    const std::int64_t b = i + 1 < t.node_count ? fixed::to_fixed(t.nodes[i + 1].s_mm, 16) : 0;
    node_mid[i] = static_cast<std::int32_t>((a + b) >> 1);  // floor
  }
  for (int below = 1; below <= kPendingIntervals; ++below)  // after level_line
    build_pending_basis(t, *this, below, &pending[below - 1]);
  force_corrected = false;
  for (int i = 0; i < kFingerCount; ++i) {
    force_scale[i] = 1.0f + t.finger_force_correction[i];
    force_scale_q24[i] = fixed::to_fixed(force_scale[i], 24);
    force_corrected = force_corrected || t.finger_force_correction[i] != 0.0f;
  }
  // The paper method's linear maps, per unit of the signal (2^-14 count).
  float force[kMaxContactNodes] = {}, turn[kMaxContactNodes] = {}, dx[kMaxContactNodes] = {},
        dy[kMaxContactNodes] = {}, eq6[kMaxContactNodes] = {};
  constexpr float kPerLineUnit = 1.0f / 16384.0f;
  for (int i = 0; i < kMaxContactNodes; ++i) {
    const PaperNode& n = t.nodes[i];
    const bool used = i < t.node_count && n.rope_mm_per_n != 0.0f;
    if (!used) continue;
    const float newtons = rope_mm_per_count * kPerLineUnit / n.rope_mm_per_n;  // N a unit
    force[i] = newtons * 1048576.0f;                                           // 2^-20 N
    turn[i] = newtons * n.tip_rotation_rad_per_n * 1073741824.0f;              // 2^-30 rad
    dx[i] = newtons * n.tip_dx_mm_per_n * 1048576.0f;                          // 2^-20 mm
    dy[i] = newtons * n.tip_dy_mm_per_n * 1048576.0f;
    eq6[i] = force[i] * n.k_i9_n_per_mm *
             std::sqrt(n.tip_dx_mm_per_n * n.tip_dx_mm_per_n +
                       n.tip_dy_mm_per_n * n.tip_dy_mm_per_n);  // F = k_i9 · s_i9
  }
  // A shift a node and map, so that each coefficient fits Q30 (nodes may
  // differ by orders of magnitude); the tip's two components share one, so
  // that the chord is one length.
  const auto map = [](const float* per_unit, std::int32_t* out, std::uint8_t* shift) {
    for (int i = 0; i < kMaxContactNodes; ++i) {
      const int s = fixed::fit_shift_q30(per_unit[i]);
      shift[i] = static_cast<std::uint8_t>(s);
      out[i] = fixed::to_fixed(per_unit[i], s);
    }
  };
  map(force, paper_force, paper_force_shift);
  map(turn, paper_turn, paper_turn_shift);
  map(eq6, paper_eq6, paper_eq6_shift);
  for (int i = 0; i < kMaxContactNodes; ++i) {
    const float larger = std::fabs(dx[i]) > std::fabs(dy[i]) ? dx[i] : dy[i];
    const int s = fixed::fit_shift_q30(larger);
    paper_tip_shift[i] = static_cast<std::uint8_t>(s);
    paper_dx[i] = fixed::to_fixed(dx[i], s);
    paper_dy[i] = fixed::to_fixed(dy[i], s);
  }
  for (int i = 0; i < kMaxContactNodes; ++i)
    paper_distance[i] = i < t.node_count ? fixed::to_fixed(t.nodes[i].distance_to_tip_mm, 20) : 0;
  tip_x = fixed::to_fixed(t.tip_x_mm, 20);
  tip_y = fixed::to_fixed(t.tip_y_mm, 20);
  // exp(−mismatch / spacing): the mismatch in 2^-20 mm to Q24.
  const float per_mismatch = 16.0f * inv_spacing_mm;
  paper_confidence_shift = static_cast<std::uint8_t>(fixed::fit_shift_q30(per_mismatch));
  paper_confidence_per_mismatch =
      static_cast<std::uint32_t>(fixed::to_fixed(per_mismatch, paper_confidence_shift));
}

namespace {

// (c · m) >> shift: a linear map of the signal (Derived's paper maps).
std::int64_t map_signal(std::int32_t c, std::int32_t m, int shift) {
  return (static_cast<std::int64_t>(c) * m) >> shift;
}

std::int64_t clamp_magnitude(std::int64_t v, std::int64_t limit) {
  return v > limit ? limit : (v < -limit ? -limit : v);
}

// The paper's law of sines divides by sin(A_bc/2): below a top rotation of
// 0.3° the node is not yet decided (docs/sensing.md §3). Nor from a quarter
// turn: 2·sin(A/2) stops growing at a half turn and is 0 at a full one,
// where FD would have no sign or be infinite (a hypothesis that far is no
// rigid-top reading; the finger's top turns by a few degrees at 10 N). In
// 2^-30 rad.
constexpr std::int64_t kPaperMinTurnUnits = 5621440;     // 0.3° · 2^30
constexpr std::int64_t kPaperMaxTurnUnits = 1686629713;  // π/2 · 2^30

}  // namespace

// Node i's mismatch |chord / den − its distance to the tip| (2^-20 mm) for
// the signal m (line units) and the finger's turn since contact (2^-30 rad);
// kNoCandidate: no press, or the top has not turned (docs/sensing.md §3).
std::uint32_t FingerSensing::paper_node_mismatch(const Derived& d, int i, std::int32_t m,
                                                 std::int32_t turn) {
  if (!(map_signal(d.paper_force[i], m, d.paper_force_shift[i]) > 0)) return kNoCandidate;
  std::int64_t top = map_signal(d.paper_turn[i], m, d.paper_turn_shift[i]) - turn;
  top = top < 0 ? -top : top;
  if (top < kPaperMinTurnUnits || top >= kPaperMaxTurnUnits) return kNoCandidate;
  // The base turns by −turn in the finger frame at moment b: the tip's
  // chord is |u + T₀ − R(turn)·T₀| = |u + W|, with W = ((1 − cos)·x₀ +
  // sin·y₀, (1 − cos)·y₀ − sin·x₀) (1 − cos by its own series).
  std::int32_t sine = 0, versine = 0;
  fixed::sine_and_versine_q30(turn, &sine, &versine);
  const std::int64_t wx =
      (static_cast<std::int64_t>(versine) * d.tip_x + static_cast<std::int64_t>(sine) * d.tip_y) >>
      30;
  const std::int64_t wy =
      (static_cast<std::int64_t>(versine) * d.tip_y - static_cast<std::int64_t>(sine) * d.tip_x) >>
      30;
  constexpr std::int64_t kLengthLimit = INT32_MAX;  // 2048 mm
  const std::int64_t dx =
      clamp_magnitude(wx + map_signal(d.paper_dx[i], m, d.paper_tip_shift[i]), kLengthLimit);
  const std::int64_t dy =
      clamp_magnitude(wy + map_signal(d.paper_dy[i], m, d.paper_tip_shift[i]), kLengthLimit);
  const std::uint32_t chord = fixed::square_root_u64(static_cast<std::uint64_t>(dx * dx) +
                                                     static_cast<std::uint64_t>(dy * dy));
  const std::int32_t den = fixed::two_sin_half_q30(static_cast<std::int32_t>(top));
  if (den <= 0) return kNoCandidate;
  std::int64_t off = static_cast<std::int64_t>(chord) -
                     ((static_cast<std::int64_t>(den) * d.paper_distance[i]) >> 30);
  off = off < 0 ? -off : off;
  const auto den_u = static_cast<std::uint32_t>(den);
  return static_cast<std::uint64_t>(off) < 4u * static_cast<std::uint64_t>(den_u)
             ? fixed::divide_u64_by_u32(static_cast<std::uint64_t>(off) << 30, den_u)
             : kNoCandidate - 1;  // a candidate, but far off (over 4096 mm)
}

void FingerSensing::estimate_paper(const SensingTables& t, const Derived& d, std::int32_t turn) {
  // Eq. 7 with the rigid-top reading of Fig. 4: between moments b and c the
  // part of the finger beyond the contact turns about the (held) contact
  // point, so the tip's chord S_bc and the top's turn A_bc give the
  // contact's distance from the tip, FD = S_bc / (2 sin(A_bc/2)). Each node
  // hypothesis i turns the rope signal into its own tip motion through the
  // linear model; the node whose FD matches its own distance is taken, and
  // F = k_i9 · s_i9 (Eq. 6). Derivation: docs/sensing.md §3. In integers
  // (docs/qemu.md §4): the signal in line units, the turn in 2^-30 rad,
  // lengths in 2^-20 mm.
  ContactEstimate& e = out_.paper;
  const std::int32_t m = smoothed_line_;
  // One node a refresh, in turn (docs/sensing.md §3: all twelve on every
  // tick were half of the M3's sensing update); a GripperSensing refreshes
  // one finger an update, so each node's mismatch |chord / den − FD| is at
  // most 3 · node_count − 1 updates old (node_count − 1 on its own).
  const int count = t.node_count;
  const bool refresh = paper_turn_ && count > 0;
  if (refresh) {
    const int i = paper_cursor_ < count ? paper_cursor_ : 0;
    paper_cursor_ = static_cast<std::uint8_t>(i + 1 < count ? i + 1 : 0);
    const std::uint32_t mi = paper_node_mismatch(d, i, m, turn);
    paper_mismatch_[i] = mi;
    // The best node (the least mismatch, the lowest index of equals)
    // changes only through the refreshed node: all of them are looked at
    // again only when the best one got worse.
    if ((i == paper_best_ && mi > paper_best_mismatch_) || paper_best_ >= count) {
      paper_best_ = -1;
      paper_best_mismatch_ = kNoCandidate;
      for (int n = 0; n < count; ++n) {
        if (paper_mismatch_[n] < paper_best_mismatch_) {
          paper_best_mismatch_ = paper_mismatch_[n];
          paper_best_ = static_cast<std::int8_t>(n);
        }
      }
    } else if (i == paper_best_ || mi < paper_best_mismatch_ ||
               (mi == paper_best_mismatch_ && mi != kNoCandidate && i < paper_best_)) {
      paper_best_mismatch_ = mi;
      paper_best_ = static_cast<std::int8_t>(i);
    }
  }
  const int best = paper_best_;
  const std::uint32_t best_mismatch = paper_best_mismatch_;
  // Decided only once every node has been looked at since the first
  // candidate appeared: before that the first one the cursor reaches would
  // win alone.
  if (refresh && best >= 0 && paper_fresh_ < count) {
    const int fresh = paper_fresh_ + 1;
    paper_fresh_ = static_cast<std::uint8_t>(fresh < count ? fresh : count);
  }
  e.flags = kFlagNone;
  if (best >= 0 && paper_fresh_ >= count) {
    // The confidence, exp(−mismatch / spacing), changes only with the best
    // node's mismatch.
    if (best != paper_node_ || best_mismatch != paper_confidence_for_) {
      paper_confidence_for_ = best_mismatch;
      const std::uint64_t v =
          (static_cast<std::uint64_t>(best_mismatch) * d.paper_confidence_per_mismatch) >>
          d.paper_confidence_shift;
      paper_confidence_ = fixed::scaled_to_float<30>(
          fixed::exp_negative_q30(v > 0xFFFFFFFFu ? 0xFFFFFFFFu : static_cast<std::uint32_t>(v)));
    }
    paper_node_ = static_cast<std::uint8_t>(best);
    e.confidence = paper_confidence_;
  } else {
    e.flags |= kFlagLocationPending;
    e.confidence = 0.0f;
  }
  const PaperNode& n = t.nodes[paper_node_];
  std::int64_t force =
      map_signal(d.paper_eq6[paper_node_], m, d.paper_eq6_shift[paper_node_]);  // 2^-20 N
  force = force > 0 ? (force > INT32_MAX ? INT32_MAX : force) : 0;
  if (d.force_corrected)  // this finger's own modulus (a per-finger calibration)
    force = scaled_force(force, d.force_scale_q24[finger_index_]);
  e.force_n = fixed::scaled_to_float<20>(static_cast<std::int32_t>(force));
  e.position_s_mm = n.s_mm;
  e.first_contact_s_mm = n.s_mm;
  e.node_id = n.node_id;
}

const FingerReadout& FingerSensing::update(const SensingTables& t, const DriveTracker& drive,
                                           std::uint16_t adc_code, std::uint32_t time_us) {
  Derived d;
  d.prepare(t);
  return update(t, d, drive, adc_code, time_us);
}

const FingerReadout& FingerSensing::update(const SensingTables& t, const Derived& derived,
                                           const DriveTracker& drive, std::uint16_t adc_code,
                                           std::uint32_t time_us) {
  if (!has_first_) {
    has_first_ = true;
    first_code_ = adc_code;
  }
  // The code against the first one, in counts and in 1/256 count (the
  // baseline is a mean).
  std::int32_t code_counts = code_difference(adc_code, first_code_, t.adc_modulus);
  std::int32_t code = code_counts * 256;
  if (!drive.has_moved()) {
    // Moment a: the baseline is the mean of the readings before the drive
    // moves, and the first of them is the reference the wrapped codes are
    // taken against. A reading beyond the glitch gate from the baseline so
    // far restarts both while the baseline holds fewer than
    // kBaselineSettleReadings (a first conversion after power-up may be
    // garbage, and against it every later code would wrap), and is left out
    // after that (a spike).
    out_.moment = GraspMoment::kInitial;
    if (baseline_n_ < t.baseline_readings) {
      const std::int32_t off = code - baseline_q8_;
      const bool outlier = baseline_n_ > 0 && (off > derived.gate_q8 || off < -derived.gate_q8);
      if (outlier && baseline_n_ < kBaselineSettleReadings) {
        first_code_ = adc_code;
        code = code_counts = 0;
        baseline_q8_ = 0;
        baseline_sum_ = 0;
        baseline_n_ = 0;
      }
      if (!outlier || baseline_n_ == 0) {
        // The mean of the readings so far, rounded to 1/256 count: from
        // their exact sum (a running mean's truncated steps drift).
        ++baseline_n_;
        baseline_sum_ += code_counts;  // |sum| <= 65535 · 32768 < 2^31
        const std::uint64_t magnitude =
            (static_cast<std::uint64_t>(
                 baseline_sum_ < 0 ? -static_cast<std::int64_t>(baseline_sum_) : baseline_sum_)
             << 8) +
            baseline_n_ / 2;
        const auto mean =
            static_cast<std::int32_t>(fixed::divide_u64_by_u32(magnitude, baseline_n_));
        baseline_q8_ = baseline_sum_ < 0 ? -mean : mean;
      }
    }
    // |code|, |baseline| < 2^23 (half the modulus, in 1/256 count): within 2^30.
    out_.rope_q14 = (code - baseline_q8_) * (1 << 6);
    return out_;
  }
  const std::int32_t counts_q8 = code - baseline_q8_;
  const std::int32_t pressed_q8 = t.rope_sign < 0 ? -counts_q8 : counts_q8;
  if (!out_.contact) {
    out_.moment = GraspMoment::kApproach;
    out_.rope_q14 = counts_q8 * (1 << 6);
    // Moment b: the rope leaves its free baseline for several readings in a
    // row (one noisy reading or a backlash jolt does not start a contact).
    // Pressing moves the rope one way (rope_sign); a departure the other way
    // is no press, and detecting it would flap against the release below.
    if (pressed_q8 >= derived.threshold_q8) {
      if (beyond_ == 0) {
        beyond_angle_units_ = drive.finger_angle_units();
        beyond_time_us_ = time_us;
      }
      if (++beyond_ >= t.detect_consecutive) {
        start_contact(t, beyond_angle_units_, beyond_time_us_);
        beyond_ = 0;
      } else {
        return out_;
      }
    } else {
      beyond_ = 0;
      return out_;
    }
  }
  // The turn since contact, within ±1 rad (the tables hold turns up to
  // 0.65 rad), in the line's units.
  std::int32_t turn_units = drive.finger_angle_units() - contact_angle_units_;
  turn_units = turn_units > kLineXLimit ? kLineXLimit
                                        : (turn_units < -kLineXLimit ? -kLineXLimit : turn_units);
  const std::int32_t x = turn_units * (1 << kLineXShift);
  smooth(derived, x, pressed_q8 * (1 << kLineYShift));
  record_levels(t, derived, x);
  // A lone finger fits here: the location fit a new level asks for, or
  // else one pair of the object fit's sweep (docs/sensing.md §4, §7).
  // GripperSensing runs both in the background (§8).
  if (!background_) {
    if (fit_pending_) {
      fit_location_now(t, derived);
    } else {
      step_object_fit_now(t, drive.moving());
    }
  }
  out_.rope_q14 = t.rope_sign < 0 ? -smoothed_line_ : smoothed_line_;
  out_.turn_q30 = x;
  // Moment c: the drive has held still long enough for the signal to settle.
  still_ = drive.moving() ? 0 : static_cast<std::uint16_t>(still_ < 65535 ? still_ + 1 : still_);
  if (still_ >= t.completion_readings && out_.moment == GraspMoment::kContact) {
    out_.moment = GraspMoment::kComplete;
    out_.complete_time_us = time_us;
  } else if (drive.moving() && out_.moment == GraspMoment::kComplete) {
    out_.moment = GraspMoment::kContact;
  }
  estimate_model(t, derived);
  if (paper_method_) {
    // Turned on again in this contact: what the search had is stale.
    if (paper_search_stale_) restart_paper_search(t);
    estimate_paper(t, derived, x);
  } else {
    out_.paper.flags = kFlagNotEstimated;
    paper_search_stale_ = true;
  }
  // Release: the smoothed signal is back near the baseline.
  if (smoothed_line_ < derived.release_line && drive.moving()) {
    if (++inside_ >= t.detect_consecutive) {
      out_.contact = false;
      out_.moment = GraspMoment::kApproach;
      out_.model = ContactEstimate{};
      out_.paper = ContactEstimate{};
      out_.object = ObjectEstimate{};
      fit_pending_ = false;
      ++generation_;
      inside_ = 0;
    }
  } else {
    inside_ = 0;
  }
  return out_;
}

const char* to_string(FitWork work) {
  switch (work) {
    case FitWork::kNone:
      return "none";
    case FitWork::kLocationFit:
      return "location fit";
    case FitWork::kReadout:
      return "read-out";
    case FitWork::kObjectSweep:
      return "object sweep";
  }
  return "?";
}

void GripperSensing::reset() {
  drive_.reset();
  for (FingerSensing& f : fingers_) f.reset();
  derived_for_ = nullptr;
  object_turn_ = 0;
  paper_turn_ = 0;
  readout_turn_ = 0;
  updates_ = 0;
  fit_job_ = FitJob{};
  sweep_job_ = SweepJob{};
}

void GripperSensing::reset(const SensingTables& tables) {
  reset();
  derived_.prepare(tables);
  derived_for_ = &tables;
  drive_.prepare(tables);
}

void GripperSensing::run_paper_method(bool on) {
  paper_method_ = on;
  for (FingerSensing& f : fingers_) {
    // No estimate from before. Off, a finger in contact says so at once;
    // on, its next update starts the node search afresh (the update hands
    // each finger the setting, and the search needs the tables' prior node).
    f.out_.paper = ContactEstimate{};
    if (f.out_.contact) f.out_.paper.flags = on ? kFlagLocationPending : kFlagNotEstimated;
  }
}

void GripperSensing::update(const SensingTables& tables, std::int32_t microsteps,
                            const std::uint16_t (&adc_codes)[kFingerCount], std::uint32_t time_us) {
  if (derived_for_ != &tables) {
    derived_.prepare(tables);
    derived_for_ = &tables;
    fit_job_ = FitJob{};  // asked for on other tables
    sweep_job_ = SweepJob{};
  }
  ++updates_;
  if (fit_job_.work != FitWork::kNone || sweep_job_.busy) take_results(tables);
  drive_.update(tables, microsteps);
  // The paper method's node refresh, one finger an update in turn
  // (docs/sensing.md §3): a node's mismatch is at most 3 · node_count − 1
  // updates old.
  paper_turn_ = static_cast<std::uint8_t>(paper_turn_ + 1 < kFingerCount ? paper_turn_ + 1 : 0);
  readout_turn_ =
      static_cast<std::uint8_t>(readout_turn_ + 1 < kFingerCount ? readout_turn_ + 1 : 0);
  bool contact = false, fit_asked = false;
  for (int i = 0; i < kFingerCount; ++i) {
    FingerSensing& f = fingers_[i];
    f.background_ = true;
    f.paper_turn_ = i == paper_turn_;
    f.paper_method_ = paper_method_;
    f.finger_index_ = static_cast<std::uint8_t>(i);
    f.update(tables, derived_, drive_, adc_codes[i], time_us);
    contact = contact || f.out_.contact;
    fit_asked = fit_asked || f.fit_pending_ || f.readout_wanted_ >= 0;
  }
  // Every job is for a finger in contact; most updates ask for none.
  if (contact && (fit_asked || (!sweep_job_.busy && !drive_.moving()))) ask_for_work(tables);
}

void GripperSensing::take_results(const SensingTables& tables) {
  // A result is taken in at its due update exactly, whenever the background
  // finished it (docs/sensing.md §8); one not finished by then is taken at
  // the first update after it finishes, and counted.
  FitJob& job = fit_job_;
  if (job.work != FitWork::kNone && reached(job.due)) {
    if (!job.done) {
      if (updates_ == job.due) ++late_results_;
    } else {
      FingerSensing& f = fingers_[job.finger];
      if (f.generation_ == job.generation) {
        if (job.work == FitWork::kReadout) {
          f.take_readout(job.readout);
        } else if (job.fitted) {
          f.take_location_fit(job.fit);
          f.take_readout(job.readout);
        }
      }
      job.work = FitWork::kNone;
    }
  }
  SweepJob& sweep = sweep_job_;
  if (sweep.busy && reached(sweep.due)) {
    if (!sweep.done) {
      if (updates_ == sweep.due) ++late_results_;
    } else {
      FingerSensing& f = fingers_[sweep.finger];
      if (f.generation_ == sweep.generation) f.take_object_sweep(tables, sweep.sweep);
      sweep.busy = false;
    }
  }
}

void GripperSensing::ask_for_work(const SensingTables& tables) {
  // One location fit or read-out at a time: a fit a new level asks for
  // first (the fingers in order), then a read-out for an interval the
  // signal has moved into. Each finger's levels are tens of ticks apart, so
  // a fit waits at most a few updates for another finger's.
  FitJob& job = fit_job_;
  if (job.work == FitWork::kNone) {
    for (int i = 0; i < kFingerCount; ++i) {
      FingerSensing& f = fingers_[i];
      if (!f.wants_location_fit(&job.location)) continue;
      job.work = FitWork::kLocationFit;
      job.finger = static_cast<std::uint8_t>(i);
      job.below = static_cast<std::int8_t>(
          f.interval_from(tables, derived_, f.readout_.below < 0 ? 0 : f.readout_.below));
      break;
    }
    // The read-outs from a finger that turns every update: one finger's
    // signal chattering across a level would otherwise keep another's
    // waiting, and three asking at once would be served in one order.
    for (int n = 0, i = readout_turn_; n < kFingerCount && job.work == FitWork::kNone;
         ++n, i = i + 1 < kFingerCount ? i + 1 : 0) {
      FingerSensing& f = fingers_[i];
      if (!f.out_.contact || !f.fitted_ || f.readout_wanted_ < 0) continue;
      job.work = FitWork::kReadout;
      job.finger = static_cast<std::uint8_t>(i);
      job.below = f.readout_wanted_;
      job.fit.hypotheses = f.hypotheses_;  // the read-out's, in the fit's place
    }
    if (job.work != FitWork::kNone) {
      job.generation = fingers_[job.finger].generation_;
      job.due = updates_ + kFitLatencyUpdates;
      job.pairs_done = job.work != FitWork::kLocationFit;
      job.done = false;
      job.fitted = false;
    }
  }
  // The object sweeps, one finger at a time in turn.
  SweepJob& sweep = sweep_job_;
  for (int n = 0, i = object_turn_; n < kFingerCount && !sweep.busy;
       ++n, i = i + 1 < kFingerCount ? i + 1 : 0) {
    FingerSensing& f = fingers_[i];
    if (!f.wants_object_sweep(tables, drive_.moving())) continue;
    sweep.busy = true;
    sweep.done = false;
    sweep.finger = static_cast<std::uint8_t>(i);
    sweep.generation = f.generation_;
    sweep.due = updates_ + kObjectSweepLatencyUpdates;
    sweep.sweep.start(f.levels_seen_);
    object_turn_ = static_cast<std::uint8_t>(i + 1 < kFingerCount ? i + 1 : 0);
  }
}

BackgroundStep GripperSensing::background_step(const SensingTables& tables) {
  BackgroundStep step;
  if (derived_for_ != &tables) return step;  // the jobs are for the tables of the updates
  FitJob& job = fit_job_;
  if (job.work != FitWork::kNone && !job.done) {
    step.work = job.work;
    if (!job.pairs_done) {
      job.pairs_done = !job.location.step(tables, fingers_[job.finger].level_phi_);
      return step;
    }
    if (job.work == FitWork::kLocationFit) {
      job.fitted = job.location.finish(tables, derived_.level_sigma_counts, &job.fit);
      if (job.fitted)
        FingerSensing::build_readout(tables, derived_, job.fit.hypotheses, job.below, &job.readout);
    } else {
      FingerSensing::build_readout(tables, derived_, job.fit.hypotheses, job.below, &job.readout);
    }
    job.done = true;
    step.finished = true;
    return step;
  }
  SweepJob& sweep = sweep_job_;
  if (sweep.busy && !sweep.done) {
    step.work = FitWork::kObjectSweep;
    sweep.done = sweep.sweep.step(tables, fingers_[sweep.finger].level_phi_);
    step.finished = sweep.done;
  }
  return step;
}

bool GripperSensing::background_waiting() const {
  return (fit_job_.work != FitWork::kNone && !fit_job_.done) ||
         (sweep_job_.busy && !sweep_job_.done);
}

}  // namespace ropegrip::sensing
