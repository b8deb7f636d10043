#include "ropegrip/sensing/finger_sensing.hpp"

#include <cmath>
#include <limits>

namespace ropegrip::sensing {
namespace {

constexpr float kInfinity = std::numeric_limits<float>::infinity();
// The paper's law of sines divides by sin(A_bc/2): below this top rotation the
// node is not yet decided (docs/sensing.md §3).
constexpr float kPaperMinTurnRad = 0.3f * 3.14159265f / 180.0f;
// A location fit this uncertain is flagged as not observable.
constexpr float kUnobservableSigmaMm = 3.0f;

float clampf(float v, float lo, float hi) {
  return v < lo ? lo : (v > hi ? hi : v);
}

float lerp(float a, float b, float t) {
  return a + (b - a) * t;
}

// Signed difference of two wrapped ADC codes, in (−modulus/2, modulus/2].
float code_difference(std::uint16_t code, std::uint16_t reference, std::uint16_t modulus) {
  // A code at or beyond the modulus (a 16-bit word from a 12-bit ADC) is the
  // same angle as its remainder.
  std::int32_t d =
      static_cast<std::int32_t>(code % modulus) - static_cast<std::int32_t>(reference % modulus);
  const std::int32_t m = modulus;
  if (d > m / 2) d -= m;
  if (d <= -m / 2) d += m;
  return static_cast<float>(d);
}

// Force and current contact position of column j at signal level m (counts,
// positive when pressed); *beyond set if m is past the column's last level.
void column_response(const SensingTables& t, int j, float m, float* force_n, float* position_mm,
                     bool* beyond) {
  const int levels = t.column_levels[j];
  if (levels == 0) {
    *force_n = 0.0f;
    *position_mm = t.column_s_mm[j];
    *beyond = true;
    return;
  }
  int k = 0;
  while (k < levels && t.level_counts[k] <= m) ++k;
  const std::int16_t* f = t.force[j];
  const std::int16_t* p = t.position[j];
  if (k == 0) {  // below the first level: force ∝ signal, position as at the first level
    *force_n = kForceScale * f[0] * (m > 0.0f ? m / t.level_counts[0] : 0.0f);
    *position_mm = kPositionScale * p[0];
    return;
  }
  if (k == levels) {
    // Past the table: straight on along the last segment (a quadratic would
    // run away), never below zero; flagged.
    *beyond = true;
    if (levels == 1) {
      *force_n = kForceScale * f[0] * m / t.level_counts[0];
      *position_mm = kPositionScale * p[0];
      return;
    }
    const float u = (m - t.level_counts[levels - 2]) /
                    (t.level_counts[levels - 1] - t.level_counts[levels - 2]);
    const float force = kForceScale * lerp(f[levels - 2], f[levels - 1], u);
    *force_n = force > 0.0f ? force : 0.0f;
    *position_mm = kPositionScale * p[levels - 1];
    return;
  }
  // Quadratic through three levels (k−2 … k, or k−1 … k+1): along a column
  // the contact rolls, so force and position bend between levels.
  int a = k - 1;
  if (a + 2 >= levels) a = levels - 3;
  if (a < 0) a = 0;
  if (levels < 3) {
    const float u = (m - t.level_counts[k - 1]) / (t.level_counts[k] - t.level_counts[k - 1]);
    *force_n = kForceScale * lerp(f[k - 1], f[k], u);
    *position_mm = kPositionScale * lerp(p[k - 1], p[k], u);
    return;
  }
  const float x0 = t.level_counts[a], x1 = t.level_counts[a + 1], x2 = t.level_counts[a + 2];
  const float w0 = (m - x1) * (m - x2) / ((x0 - x1) * (x0 - x2));
  const float w1 = (m - x0) * (m - x2) / ((x1 - x0) * (x1 - x2));
  const float w2 = (m - x0) * (m - x1) / ((x2 - x0) * (x2 - x1));
  *force_n = kForceScale * (w0 * f[a] + w1 * f[a + 1] + w2 * f[a + 2]);
  *position_mm = kPositionScale * (w0 * p[a] + w1 * p[a + 1] + w2 * p[a + 2]);
}

int nearest_node(const SensingTables& t, float s_mm) {
  int best = 0;
  float best_d = kInfinity;
  for (int i = 0; i < t.node_count; ++i) {
    const float d = std::fabs(t.nodes[i].s_mm - s_mm);
    if (d < best_d) {
      best_d = d;
      best = i;
    }
  }
  return best;
}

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

float finger_angle_for_travel(const SensingTables& t, float travel_mm) {
  // Quadratic through the three nearest points: a straight chord's error
  // (~h²ψ''/8) would be a visible fraction of the small turns between the
  // first rope levels, which locate the contact (docs/sensing.md §4).
  const int last = t.linkage_points - 1;
  const float k = clampf(travel_mm / t.linkage_travel_step_mm, 0.0f, static_cast<float>(last));
  int i = static_cast<int>(k + 0.5f);
  if (i < 1) i = 1;
  if (i > last - 1) i = last - 1;
  const float u = k - static_cast<float>(i);
  const float a = t.finger_angle_rad[i - 1], b = t.finger_angle_rad[i],
              c = t.finger_angle_rad[i + 1];
  return b + 0.5f * u * (c - a) + 0.5f * u * u * (c - 2.0f * b + a);
}

void DriveTracker::reset() {
  *this = DriveTracker{};
}

float DriveTracker::update(const SensingTables& t, std::int32_t microsteps) {
  const float travel = static_cast<float>(microsteps) / t.microsteps_per_mm;
  if (!started_) {
    // As after an opening move: the links sit where the sleeve is, with the
    // whole play to take up before closing moves them (the twin's Backlash).
    started_ = true;
    link_travel_mm_ = travel;
    last_microsteps_ = microsteps;
  }
  moving_ = microsteps != last_microsteps_;
  has_moved_ = has_moved_ || moving_;
  last_microsteps_ = microsteps;
  if (travel > link_travel_mm_ + t.backlash_mm) link_travel_mm_ = travel - t.backlash_mm;
  if (travel < link_travel_mm_) link_travel_mm_ = travel;
  angle_rad_ = finger_angle_for_travel(t, link_travel_mm_);
  return angle_rad_;
}

void FingerSensing::reset() {
  *this = FingerSensing{};
}

void FingerSensing::start_contact(const SensingTables& t, float angle, std::uint32_t time_us) {
  out_.contact = true;
  out_.moment = GraspMoment::kContact;
  out_.contact_time_us = time_us;
  out_.complete_time_us = 0;
  contact_angle_ = angle;
  wide_ = LineSmoother{};
  narrow_ = LineSmoother{};
  smoothed_ = slope_ = 0.0f;
  last_angle_ = angle;
  last_smoothed_ = 0.0f;
  levels_seen_ = 0;
  fitted_ = false;
  fit_levels_ = 0;
  outliers_ = 0;
  column_ = column_of_s(t, t.nodes[t.prior_node_index].s_mm);
  paper_node_ = t.prior_node_index;
  sigma_s_mm_ = 0.0f;
  fit_chi_ = 0.0f;
  still_ = 0;
}

void LineSmoother::add(float x, float y, float window_readings) {
  weight = weight * (1.0f - 1.0f / window_readings) + 1.0f;
  const float a = 1.0f / weight;
  const float dx = x - mean_x;
  const float dy = y - mean_y;
  mean_x += a * dx;
  mean_y += a * dy;
  cxx = (1.0f - a) * (cxx + a * dx * dx);
  cxy = (1.0f - a) * (cxy + a * dx * dy);
}

void FingerSensing::smooth(const SensingTables& t, float angle, float counts) {
  // A line read at its newest end misses a curved signal by −y''·(W·Δx)²
  // (W readings of Δx each; docs/sensing.md §1): enough to move the level
  // crossings that locate the contact. Two windows, W and W/2, cancel that
  // term (Richardson): y ≈ (4·ŷ(W/2) − ŷ(W)) / 3.
  const float x = angle - contact_angle_;
  const float y = static_cast<float>(t.rope_sign) * counts;
  // Glitch gate: a reading far off the line's prediction is held back for up
  // to three readings in a row (a spike), accepted after that (a real step).
  // Unchecked, one spike would latch a false level crossing for the grasp.
  if (wide_.weight >= 4.0f) {
    const float predicted = (4.0f * narrow_.at(x) - wide_.at(x)) / 3.0f;
    const float gate = 8.0f * t.noise_counts + 6.0f;
    if (std::fabs(y - predicted) > gate && outliers_ < 3) {
      ++outliers_;
      return;
    }
  }
  outliers_ = 0;
  wide_.add(x, y, t.smoothing_readings);
  narrow_.add(x, y, 0.5f * t.smoothing_readings);
  slope_ = wide_.slope();
  smoothed_ = (4.0f * narrow_.at(x) - wide_.at(x)) / 3.0f;
}

void FingerSensing::record_levels(const SensingTables& t, float angle) {
  bool crossed = false;
  // A line through fewer readings is mostly noise: no crossings from it.
  while (wide_.weight >= 4.0f && levels_seen_ < t.level_count &&
         smoothed_ >= t.level_counts[levels_seen_]) {
    const float level = t.level_counts[levels_seen_];
    float a = angle;
    if (smoothed_ > last_smoothed_) {
      const float u = clampf((level - last_smoothed_) / (smoothed_ - last_smoothed_), 0.0f, 1.0f);
      a = lerp(last_angle_, angle, u);
    }
    level_angle_[levels_seen_++] = a;
    crossed = true;
  }
  last_angle_ = angle;
  last_smoothed_ = smoothed_;
  if (crossed && levels_seen_ >= 2) fit_location(t);
}

void FingerSensing::fit_location(const SensingTables& t) {
  // Each column predicts the turn since contact at which every level is
  // reached; the contact angle is an unknown offset. Between columns j and
  // j+1 the prediction is interpolated linearly in u (as the force is), so
  // for each neighbouring pair the best u and offset are a straight-line
  // least-squares fit in closed form (docs/sensing.md §4).
  const int n = levels_seen_;
  // Past the levels the fitted pair reaches, fewer columns could compete and
  // the fit would be pushed onto far ones: the location stays as found.
  if (fitted_ && n > fit_levels_) return;
  const float inv_n = 1.0f / static_cast<float>(n);
  float best_sse = kInfinity;
  float best_u = 0.0f;
  float best_spread = 0.0f;
  int best_j = -1;
  // Into local arrays: a level no pair reaches leaves the last fit in place.
  float hyp_sse[kHypotheses];
  float hyp_column[kHypotheses];
  int count = 0;
  for (int j = 0; j + 1 < t.column_count; ++j) {
    if (t.column_levels[j] < n || t.column_levels[j + 1] < n) continue;
    // e_k = φ_k − rot_j,k and Δ_k = rot_j+1,k − rot_j,k: fit e = φ₀ + u·Δ.
    float me = 0.0f, md = 0.0f;
    for (int k = 0; k < n; ++k) {
      me += level_angle_[k] - kRotationScale * t.rotation[j][k];
      md += kRotationScale * (t.rotation[j + 1][k] - t.rotation[j][k]);
    }
    me *= inv_n;
    md *= inv_n;
    float sdd = 0.0f, sde = 0.0f, see = 0.0f;
    for (int k = 0; k < n; ++k) {
      const float e = level_angle_[k] - kRotationScale * t.rotation[j][k] - me;
      const float d = kRotationScale * (t.rotation[j + 1][k] - t.rotation[j][k]) - md;
      sdd += d * d;
      sde += d * e;
      see += e * e;
    }
    float u = sdd > 0.0f ? sde / sdd : 0.0f;
    u = clampf(u, 0.0f, 1.0f);
    const float sse = see - 2.0f * u * sde + u * u * sdd;
    // Keep the kHypotheses smallest, sorted (insertion into a tiny array).
    int at = count < kHypotheses ? count++ : kHypotheses;
    while (at > 0 && hyp_sse[at - 1] > sse) {
      if (at < kHypotheses) {
        hyp_sse[at] = hyp_sse[at - 1];
        hyp_column[at] = hyp_column[at - 1];
      }
      --at;
    }
    if (at < kHypotheses) {
      hyp_sse[at] = sse;
      hyp_column[at] = static_cast<float>(j) + u;
    }
    if (sse < best_sse) {
      best_sse = sse;
      best_u = u;
      best_spread = sdd;
      best_j = j;
    }
  }
  if (best_j < 0) return;  // every pair saturates before this level
  column_ = static_cast<float>(best_j) + best_u;
  const std::uint8_t a = t.column_levels[best_j], b = t.column_levels[best_j + 1];
  fit_levels_ = a < b ? a : b;
  // Expected scatter of a level's angle: the smoothed signal's noise over
  // the slope; the fit's own residual if that is larger.
  const float sigma_counts = t.noise_counts * std::sqrt(2.0f / t.smoothing_readings) + 0.05f;
  const float slope = std::fabs(slope_) > 1.0f ? std::fabs(slope_) : 1.0f;
  const float sigma_level = sigma_counts / slope;
  const float dof = n > 2 ? static_cast<float>(n - 2) : 1.0f;
  const float residual = std::sqrt((best_sse > 0.0f ? best_sse : 0.0f) / dof);
  fit_chi_ = residual / sigma_level;
  const float sigma_phi = residual > sigma_level ? residual : sigma_level;
  const float spacing = t.column_s_mm[best_j + 1] - t.column_s_mm[best_j];
  sigma_s_mm_ = best_spread > 0.0f ? spacing * sigma_phi / std::sqrt(best_spread) : kInfinity;
  hypotheses_ = static_cast<std::uint8_t>(count);
  for (int h = 0; h < count; ++h) {
    hyp_column_[h] = hyp_column[h];
    hyp_weight_[h] = std::exp(-(hyp_sse[h] - hyp_sse[0]) / (2.0f * sigma_phi * sigma_phi));
  }
  fitted_ = true;
}

void FingerSensing::estimate_model(const SensingTables& t) {
  ContactEstimate& e = out_.model;
  e.flags = fitted_ ? kFlagNone : kFlagLocationPending;
  // Before the fit (a few readings after contact) every column is as
  // likely: their mean force errs less than any single guess.
  const int count = fitted_ ? hypotheses_ : t.column_count;
  float force = 0.0f, position = 0.0f, total = 0.0f;
  for (int h = 0; h < count; ++h) {
    const float c = clampf(fitted_ ? hyp_column_[h] : static_cast<float>(h), 0.0f,
                           static_cast<float>(t.column_count - 1));
    const float w = fitted_ ? hyp_weight_[h] : 1.0f;
    if (fitted_ && h > 0 && w < 1e-3f) break;  // sorted: the rest weigh even less
    int j = static_cast<int>(c);
    if (j >= t.column_count - 1) j = t.column_count - 2;
    const float u = c - static_cast<float>(j);
    float f0 = 0.0f, p0 = 0.0f, f1 = 0.0f, p1 = 0.0f;
    bool beyond0 = false, beyond1 = false;
    column_response(t, j, smoothed_, &f0, &p0, &beyond0);
    column_response(t, j + 1, smoothed_, &f1, &p1, &beyond1);
    if (h == 0 && ((u < 1.0f && beyond0) || (u > 0.0f && beyond1))) e.flags |= kFlagBeyondTable;
    force += w * lerp(f0, f1, u);
    if (fitted_ ? h == 0 : h == static_cast<int>(column_ + 0.5f)) position = lerp(p0, p1, u);
    total += w;
  }
  e.force_n = total > 0.0f ? force / total : 0.0f;
  e.position_s_mm = position;
  e.first_contact_s_mm = column_s(t, column_);
  e.node_id = t.nodes[nearest_node(t, e.position_s_mm)].node_id;
  if (!fitted_) {
    e.confidence = 0.0f;
    return;
  }
  if (!(sigma_s_mm_ <= kUnobservableSigmaMm)) e.flags |= kFlagNotObservable;
  if (levels_seen_ >= 3 && fit_chi_ > 5.0f) e.flags |= kFlagPoorFit;
  const float location = std::isfinite(sigma_s_mm_) ? std::exp(-0.5f * sigma_s_mm_) : 0.0f;
  const float fit = fit_chi_ > 3.0f ? 3.0f / fit_chi_ : 1.0f;
  e.confidence = location * fit;
}

void FingerSensing::estimate_paper(const SensingTables& t, float angle) {
  // Eq. 7 with the rigid-top reading of Fig. 4: between moments b and c the
  // part of the finger beyond the contact turns about the (held) contact
  // point, so the tip's chord S_bc and the top's turn A_bc give the
  // contact's distance from the tip, FD = S_bc / (2 sin(A_bc/2)). Each node
  // hypothesis i turns the rope signal into its own tip motion through the
  // linear model; the node whose FD matches its own distance is taken, and
  // F = k_i9 · s_i9 (Eq. 6). Derivation: docs/sensing.md §3.
  ContactEstimate& e = out_.paper;
  const float turn = angle - contact_angle_;
  const float rope_mm = static_cast<float>(t.rope_sign) * smoothed_ / t.counts_per_rope_mm;
  const float c = std::cos(turn);
  const float s = std::sin(turn);
  float best_mismatch = kInfinity;
  int best = -1;
  bool decided = false;
  for (int i = 0; i < t.node_count; ++i) {
    const PaperNode& n = t.nodes[i];
    const float force = rope_mm / n.rope_mm_per_n;
    if (!(force > 0.0f)) continue;
    const float ux = t.tip_x_mm + force * n.tip_dx_mm_per_n;
    const float uy = t.tip_y_mm + force * n.tip_dy_mm_per_n;
    // The base turns by −turn in the finger frame at moment b.
    const float dx = c * ux + s * uy - t.tip_x_mm;
    const float dy = -s * ux + c * uy - t.tip_y_mm;
    const float chord = std::sqrt(dx * dx + dy * dy);
    const float top_turn = std::fabs(force * n.tip_rotation_rad_per_n - turn);
    if (top_turn < kPaperMinTurnRad) continue;
    decided = true;
    const float fd = chord / (2.0f * std::sin(0.5f * top_turn));
    const float mismatch = std::fabs(fd - n.distance_to_tip_mm);
    if (mismatch < best_mismatch) {
      best_mismatch = mismatch;
      best = i;
    }
  }
  e.flags = kFlagNone;
  if (decided && best >= 0) {
    paper_node_ = static_cast<std::uint8_t>(best);
    const float spacing = t.node_count > 1 ? (t.nodes[t.node_count - 1].s_mm - t.nodes[0].s_mm) /
                                                 static_cast<float>(t.node_count - 1)
                                           : 10.0f;
    e.confidence = std::exp(-best_mismatch / spacing);
  } else {
    e.flags |= kFlagLocationPending;
    e.confidence = 0.0f;
  }
  const PaperNode& n = t.nodes[paper_node_];
  const float force = rope_mm / n.rope_mm_per_n;
  const float tip_x = force * n.tip_dx_mm_per_n;
  const float tip_y = force * n.tip_dy_mm_per_n;
  const float s_i9 = std::sqrt(tip_x * tip_x + tip_y * tip_y);
  e.force_n = force > 0.0f ? n.k_i9_n_per_mm * s_i9 : 0.0f;
  e.position_s_mm = n.s_mm;
  e.first_contact_s_mm = n.s_mm;
  e.node_id = n.node_id;
}

const FingerReadout& FingerSensing::update(const SensingTables& t, const DriveTracker& drive,
                                           std::uint16_t adc_code, std::uint32_t time_us) {
  if (!has_first_) {
    has_first_ = true;
    first_code_ = adc_code;
  }
  const float code = code_difference(adc_code, first_code_, t.adc_modulus);
  const float angle = drive.finger_angle_rad();
  if (!drive.has_moved()) {
    // Moment a: the baseline is the mean of the readings before the drive moves.
    out_.moment = GraspMoment::kInitial;
    if (baseline_n_ < t.baseline_readings) {
      ++baseline_n_;
      baseline_ += (code - baseline_) / static_cast<float>(baseline_n_);
    }
    out_.rope_counts = code - baseline_;
    return out_;
  }
  const float counts = code - baseline_;
  if (!out_.contact) {
    out_.moment = GraspMoment::kApproach;
    out_.rope_counts = counts;
    // Moment b: the rope leaves its free baseline for several readings in a
    // row (one noisy reading or a backlash jolt does not start a contact).
    // Pressing moves the rope one way (rope_sign); a departure the other way
    // is no press, and detecting it would flap against the release below.
    if (static_cast<float>(t.rope_sign) * counts >= t.detect_threshold_counts) {
      if (beyond_ == 0) {
        beyond_angle_ = angle;
        beyond_time_us_ = time_us;
      }
      if (++beyond_ >= t.detect_consecutive) {
        start_contact(t, beyond_angle_, beyond_time_us_);
        beyond_ = 0;
      } else {
        return out_;
      }
    } else {
      beyond_ = 0;
      return out_;
    }
  }
  smooth(t, angle, counts);
  record_levels(t, angle);
  out_.rope_counts = static_cast<float>(t.rope_sign) * smoothed_;
  out_.turn_since_contact_rad = angle - contact_angle_;
  // Moment c: the drive has held still long enough for the signal to settle.
  still_ = drive.moving() ? 0 : static_cast<std::uint16_t>(still_ < 65535 ? still_ + 1 : still_);
  if (still_ >= t.completion_readings && out_.moment == GraspMoment::kContact) {
    out_.moment = GraspMoment::kComplete;
    out_.complete_time_us = time_us;
  } else if (drive.moving() && out_.moment == GraspMoment::kComplete) {
    out_.moment = GraspMoment::kContact;
  }
  estimate_model(t);
  estimate_paper(t, angle);
  // Release: the smoothed signal is back near the baseline.
  if (smoothed_ < 0.5f * t.detect_threshold_counts && drive.moving()) {
    if (++inside_ >= t.detect_consecutive) {
      out_.contact = false;
      out_.moment = GraspMoment::kApproach;
      out_.model = ContactEstimate{};
      out_.paper = ContactEstimate{};
      inside_ = 0;
    }
  } else {
    inside_ = 0;
  }
  return out_;
}

void GripperSensing::reset() {
  drive_.reset();
  for (FingerSensing& f : fingers_) f.reset();
}

void GripperSensing::update(const SensingTables& tables, std::int32_t microsteps,
                            const std::uint16_t (&adc_codes)[kFingerCount], std::uint32_t time_us) {
  drive_.update(tables, microsteps);
  for (int i = 0; i < kFingerCount; ++i) fingers_[i].update(tables, drive_, adc_codes[i], time_us);
}

}  // namespace ropegrip::sensing
