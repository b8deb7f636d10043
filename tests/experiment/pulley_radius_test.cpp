// A twin whose rope sits on the pulley at another radius than the config's
// (the rope's thickness, its seat in the groove): the sensor turns less per
// mm of rope. Tables read through the radius factor
// (sensing::with_pulley_radius_factor, what the calibration searches with)
// must score a grasp as tables rebuilt at that radius do.
#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "ropegrip/experiment/experiment.hpp"
#include "ropegrip/sensing/offline/table_generator.hpp"

namespace ropegrip::experiment {
namespace {

MethodScore score(const sensing::SensingTables& tables, const twin::GraspRun& run) {
  const GraspEstimates e = estimate_grasp(tables, run);
  ScoreSums paper, model;
  score_grasp(tables, run, e, &paper, &model);
  return model.score();
}

TEST(PulleyRadius, TablesReadThroughTheFactorScoreAsTablesRebuiltAtThatRadius) {
  const model::GripperConfig config = model::load_preset("paper");
  constexpr double kError = 0.06;
  twin::GraspCase g;
  g.diameter_mm = 90.0;
  g.contact_node = 13;
  g.seed = 3;
  g.pulley_radius_error = kError;
  const twin::GraspRun run = twin::simulate_grasp(config, g);

  const sensing::SensingTables nominal = sensing::build_sensing_tables(config);
  const sensing::SensingTables read_through =
      sensing::with_pulley_radius_factor(nominal, 1.0 + kError);
  model::GripperConfig at_radius = config;
  at_radius.rope.pulley_radius_mm *= 1.0 + kError;
  const sensing::SensingTables rebuilt = sensing::build_sensing_tables(at_radius);

  EXPECT_FLOAT_EQ(read_through.counts_per_rope_mm, rebuilt.counts_per_rope_mm);
  EXPECT_FLOAT_EQ(read_through.level_counts[3], nominal.level_counts[3] / (1.0f + kError));
  const MethodScore wrong = score(nominal, run);
  const MethodScore through = score(read_through, run);
  const MethodScore right = score(rebuilt, run);
  std::printf(
      "model method, pulley radius 6 %% off: nominal tables %.2f %%, read through %.2f %%, "
      "rebuilt %.2f %%\n",
      100.0 * wrong.mean_rel_error, 100.0 * through.mean_rel_error, 100.0 * right.mean_rel_error);
  EXPECT_GT(wrong.mean_rel_error, through.mean_rel_error + 0.02);
  EXPECT_NEAR(through.mean_rel_error, right.mean_rel_error, 0.005);
  EXPECT_LT(through.mean_rel_error, 0.04);
}

TEST(PulleyRadius, AFactorOutOfRangeIsNamed) {
  sensing::TableOptions coarse;  // quick, for the sanitizer build too
  coarse.columns = 10;
  coarse.levels = 12;
  coarse.elements_per_segment = 2;
  const sensing::SensingTables t =
      sensing::build_sensing_tables(model::load_preset("paper"), coarse);
  for (double bad : {0.0, 0.4, 2.5, -1.0}) {
    try {
      sensing::with_pulley_radius_factor(t, bad);
      ADD_FAILURE() << bad << " was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("pulley radius factor"), std::string::npos);
      EXPECT_NE(std::string(e.what()).find("expected 0.5 … 2"), std::string::npos);
    }
  }
  twin::GraspCase g;
  g.pulley_radius_error = 0.7;
  try {
    twin::simulate_grasp(model::load_preset("paper"), g);
    ADD_FAILURE() << "a 70 % pulley radius error was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("pulley radius error 0.700"), std::string::npos);
  }
}

}  // namespace
}  // namespace ropegrip::experiment
