// Hand-made sensing tables for the tests: three columns whose rope signal
// is linear in the turn, three paper nodes, a linear linkage.
#pragma once

#include <cmath>

#include "ropegrip/sensing/sensing_tables.hpp"

namespace ropegrip::sensing::testing {

// Column j: the rope signal rises at kSlope[j] counts per rad of turn, the
// force is signal / kCountsPerN[j], the contact rolls 0.05 mm per count.
inline constexpr float kSlope[3] = {400.0f, 800.0f, 1600.0f};
inline constexpr float kCountsPerN[3] = {10.0f, 15.0f, 20.0f};
inline constexpr float kAnglePerMm = 0.01f;  // linkage: rad of finger turn per mm of sleeve

// Column j's rotation, force and position at every level of t: signal
// linear in the turn (kSlope[j]), force signal / kCountsPerN[j], the
// contact rolling 0.05 mm per count from column_s_mm[j].
inline void fill_synthetic_columns(SensingTables& t) {
  for (int j = 0; j < t.column_count; ++j) {
    t.column_levels[j] = static_cast<std::uint8_t>(t.level_count);
    for (int k = 0; k < t.level_count; ++k) {
      const float m = t.level_counts[k];
      t.rotation[j][k] = static_cast<std::int16_t>(std::lround(m / kSlope[j] / kRotationScale));
      t.force[j][k] = static_cast<std::int16_t>(std::lround(m / kCountsPerN[j] / kForceScale));
      t.position[j][k] =
          static_cast<std::int16_t>(std::lround((t.column_s_mm[j] - 0.05f * m) / kPositionScale));
    }
  }
}

inline SensingTables synthetic_tables() {
  SensingTables t;
  t.microsteps_per_mm = 400.0f;
  t.backlash_mm = 0.05f;
  t.linkage_points = kMaxLinkagePoints;
  t.linkage_travel_step_mm = 27.0f / (kMaxLinkagePoints - 1);
  for (int k = 0; k < kMaxLinkagePoints; ++k)
    t.finger_angle_rad[k] = kAnglePerMm * t.linkage_travel_step_mm * static_cast<float>(k);
  t.counts_per_rope_mm = 100.0f;
  t.adc_modulus = 4096;
  t.noise_counts = 0.58f;
  t.detect_threshold_counts = 3.0f;
  t.detect_consecutive = 3;
  t.baseline_readings = 200;
  t.completion_readings = 50;
  t.smoothing_readings = 20.0f;  // the generator's default
  t.tip_x_mm = 30.0f;
  t.tip_y_mm = 120.0f;
  t.node_count = 3;
  t.prior_node_index = 1;
  for (int i = 0; i < 3; ++i) {
    PaperNode& n = t.nodes[i];
    n.node_id = static_cast<std::int16_t>(11 + i);
    n.s_mm = 20.0f + 20.0f * static_cast<float>(i);
    n.distance_to_tip_mm = n.s_mm;
    n.k_i9_n_per_mm = 2.0f + 2.0f * static_cast<float>(i);
    n.rope_mm_per_n = kCountsPerN[i] / t.counts_per_rope_mm;
    n.tip_dx_mm_per_n = 1.0f / n.k_i9_n_per_mm;
    n.tip_dy_mm_per_n = 0.0f;
    n.tip_rotation_rad_per_n = -0.01f;
  }
  t.table_diameter_mm = 90.0f;
  t.flank_length_mm = 100.0f;
  t.column_count = 3;
  t.level_count = 10;
  t.rope_sign = 1;
  for (int k = 0; k < 10; ++k) t.level_counts[k] = 4.5f * std::pow(1.45f, static_cast<float>(k));
  for (int j = 0; j < 3; ++j) t.column_s_mm[j] = 20.0f + 20.0f * static_cast<float>(j);
  fill_synthetic_columns(t);
  return t;
}

}  // namespace ropegrip::sensing::testing
