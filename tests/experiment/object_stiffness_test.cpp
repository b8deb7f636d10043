// The object-stiffness estimate (docs/sensing.md §7) on full twin grasps of
// compliant objects: the firmware's sensing, replayed on what the MCU reads,
// against the twin's series spring of known stiffness.
#include <gtest/gtest.h>

#include <array>
#include <cmath>

#include "ropegrip/experiment/experiment.hpp"
#include "ropegrip/sensing/offline/table_generator.hpp"

namespace ropegrip::experiment {
namespace {

const model::GripperConfig& config() {
  static const model::GripperConfig c = model::load_preset("paper");
  return c;
}

const sensing::SensingTables& tables() {
  static const sensing::SensingTables t = sensing::build_sensing_tables(config());
  return t;
}

// The last tick's estimate per finger and for the object (all fingers).
struct ObjectResult {
  std::array<sensing::ObjectEstimate, twin::kFingerCount> fingers;
  sensing::ObjectEstimate object;
};

ObjectResult estimate(double stiffness_n_per_mm) {
  twin::GraspCase g;
  g.diameter_mm = 90.0;
  g.contact_node = 13;
  g.seed = 3;
  g.object_stiffness_n_per_mm = stiffness_n_per_mm;
  const twin::GraspRun run = twin::simulate_grasp(config(), g);
  const GraspEstimates e = estimate_grasp(tables(), run);
  ObjectResult r;
  for (int i = 0; i < twin::kFingerCount; ++i)
    r.fingers[static_cast<size_t>(i)] = e.back()[static_cast<size_t>(i)].object;
  r.object = sensing::combine_object_estimates(r.fingers.data(), twin::kFingerCount);
  return r;
}

TEST(ObjectStiffness, ARigidObjectReadsAsRigid) {
  const ObjectResult r = estimate(0.0);
  for (const sensing::ObjectEstimate& f : r.fingers) {
    ASSERT_GT(f.levels, 4);
    EXPECT_LT(std::fabs(f.compliance_mm_per_n), 0.01f);  // 1 mm of give at 100 N
    EXPECT_LT(std::fabs(f.compliance_mm_per_n), 3.0f * f.sigma_mm_per_n + 1e-3f);
  }
  EXPECT_EQ(sensing::object_stiffness_n_per_mm(r.object), 0.0f);  // "rigid"
}

TEST(ObjectStiffness, SoftObjectsWithinTenPercentAndFirmOnesToldApart) {
  const ObjectResult soft = estimate(2.0);
  const ObjectResult medium = estimate(5.0);
  const ObjectResult firm = estimate(20.0);
  EXPECT_NEAR(sensing::object_stiffness_n_per_mm(soft.object), 2.0, 0.2);
  EXPECT_NEAR(sensing::object_stiffness_n_per_mm(medium.object), 5.0, 0.5);
  // 20 N/mm gives 0.5 mm at 10 N against ~16 mm of finger deflection: the
  // estimate's scatter is about 10 % of it (docs/sensing.md §7).
  const float k_firm = sensing::object_stiffness_n_per_mm(firm.object);
  EXPECT_NEAR(k_firm, 20.0, 4.0);
  EXPECT_GT(k_firm, 2.0f * sensing::object_stiffness_n_per_mm(medium.object));
  for (const sensing::ObjectEstimate& f : soft.fingers)
    EXPECT_NEAR(f.compliance_mm_per_n, 0.5, 0.05);
  for (const sensing::ObjectEstimate& f : medium.fingers)
    EXPECT_NEAR(f.compliance_mm_per_n, 0.2, 0.03);
}

TEST(ObjectStiffness, JudgedAgainstTheModelsErrorAsWellAsItsScatter) {
  // A rigid object read 0.009 ± 0.0035 mm/N in a CI run (2.6 standard
  // errors of scatter): within the model's error, so rigid.
  EXPECT_EQ(sensing::object_stiffness_n_per_mm({9, 0.009f, 0.0035f}), 0.0f);
  // The largest rigid reading of the grid in docs/sensing.md §7.
  EXPECT_EQ(sensing::object_stiffness_n_per_mm({9, 0.0301f, 0.0043f}), 0.0f);
  // 20 N/mm and 5 N/mm are resolved.
  EXPECT_NEAR(sensing::object_stiffness_n_per_mm({9, 0.05f, 0.004f}), 20.0, 1e-3);
  EXPECT_NEAR(sensing::object_stiffness_n_per_mm({9, 0.2f, 0.01f}), 5.0, 1e-4);
  // The whole standard error: scatter, floor and relative part in quadrature.
  EXPECT_NEAR(sensing::object_total_sigma_mm_per_n({9, 0.2f, 0.01f}),
              std::sqrt(0.01 * 0.01 + 0.015 * 0.015 + 0.016 * 0.016), 1e-6);
  EXPECT_NEAR(sensing::object_total_sigma_mm_per_n({9, 0.0f, 0.0f}), 0.015, 1e-7);
}

TEST(ObjectStiffness, CombiningWeighsByTheInverseVariance) {
  sensing::ObjectEstimate e[3];
  e[0] = {6, 0.10f, 0.01f};
  e[1] = {8, 0.20f, 0.02f};
  e[2] = {};  // no estimate yet: left out
  const sensing::ObjectEstimate c = sensing::combine_object_estimates(e, 3);
  EXPECT_EQ(c.levels, 6);
  EXPECT_NEAR(c.compliance_mm_per_n, (0.10 * 10000 + 0.20 * 2500) / 12500, 1e-6);
  EXPECT_NEAR(c.sigma_mm_per_n, 1.0 / std::sqrt(12500.0), 1e-6);
  EXPECT_EQ(sensing::combine_object_estimates(e + 2, 1).levels, 0);
  EXPECT_EQ(sensing::object_stiffness_n_per_mm(sensing::ObjectEstimate{}), 0.0f);
  EXPECT_NEAR(sensing::object_stiffness_n_per_mm(c), 1.0 / c.compliance_mm_per_n, 1e-3);
}

}  // namespace
}  // namespace ropegrip::experiment
