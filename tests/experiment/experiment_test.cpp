// The whole chain on short twin grasps: the estimator sees only the MCU's
// signals (the wall of DESIGN.md §2.3), finds the contact, and both methods
// are scored against the twin's truth.
#include "ropegrip/experiment/experiment.hpp"

#include <gtest/gtest.h>

#include <cstdio>

#include "ropegrip/model/gripper_config.hpp"
#include "ropegrip/sensing/offline/table_generator.hpp"

namespace ropegrip::experiment {
namespace {

model::GripperConfig short_config() {
  model::GripperConfig c = model::load_preset("paper");
  c.twin.mesh = model::MeshRefinement::uniform(2);  // coarse and fast; the chain is the same
  c.grasp.final_force_n = 4.0;
  c.grasp.hold_s = 0.05;
  return c;
}

const sensing::SensingTables& tables() {
  static const sensing::SensingTables t = [] {
    sensing::TableOptions o;
    o.columns = 16;
    return sensing::build_sensing_tables(short_config(), o);
  }();
  return t;
}

const twin::GraspRun& grasp_run() {
  static const twin::GraspRun run = [] {
    twin::GraspCase g;
    g.diameter_mm = 90.0;
    g.contact_node = 13;
    g.seed = 5;
    return twin::simulate_grasp(short_config(), g);
  }();
  return run;
}

bool same(const sensing::ContactEstimate& a, const sensing::ContactEstimate& b) {
  return a.force_n == b.force_n && a.position_s_mm == b.position_s_mm && a.node_id == b.node_id &&
         a.confidence == b.confidence && a.flags == b.flags;
}

TEST(Experiment, TheEstimatorCannotSeeTheTwinsHiddenState) {
  const GraspEstimates honest = estimate_grasp(tables(), grasp_run());
  // Same sensor streams, every hidden value replaced.
  twin::GraspRun swapped = grasp_run();
  for (twin::TwinSample& s : swapped.samples) {
    s.sleeve_travel_mm = -1.0;
    for (twin::FingerSample& f : s.fingers) {
      f.rope_change_mm = 123.0;
      f.angle_rad = -7.0;
      f.true_force_n = 99.0;
      f.true_position_s_mm = 42.0;
      f.reference_force_n = -5.0;
      f.in_contact = !f.in_contact;
    }
  }
  for (twin::FingerTruth& t : swapped.truths) t = twin::FingerTruth{1.0, 2.0, 3.0};
  swapped.first_contact_tick = 0;
  swapped.contact_s_mm = 0.0;
  const GraspEstimates blind = estimate_grasp(tables(), swapped);
  ASSERT_EQ(honest.size(), blind.size());
  for (size_t k = 0; k < honest.size(); ++k) {
    for (size_t i = 0; i < 3; ++i) {
      ASSERT_TRUE(same(honest[k][i].model, blind[k][i].model)) << "tick " << k;
      ASSERT_TRUE(same(honest[k][i].paper, blind[k][i].paper)) << "tick " << k;
    }
  }
  // And a changed sensor stream does change the output (the test can fail).
  twin::GraspRun noisy = grasp_run();
  for (twin::TwinSample& s : noisy.samples) s.fingers[0].adc_code += s.microsteps % 3;
  const GraspEstimates changed = estimate_grasp(tables(), noisy);
  bool differs = false;
  for (size_t k = 0; k < honest.size(); ++k)
    differs = differs || !same(honest[k][0].model, changed[k][0].model);
  EXPECT_TRUE(differs);
}

TEST(Experiment, ContactIsFoundNearTheTwinsFirstContact) {
  const GraspEstimates e = estimate_grasp(tables(), grasp_run());
  for (size_t i = 0; i < 3; ++i) {
    long twin_tick = -1, detected = -1;
    for (size_t k = 0; k < e.size(); ++k) {
      if (twin_tick < 0 && grasp_run().samples[k].fingers[i].in_contact)
        twin_tick = static_cast<long>(k);
      if (detected < 0 && e[k][i].contact) detected = static_cast<long>(k);
    }
    ASSERT_GE(twin_tick, 0);
    ASSERT_GE(detected, twin_tick) << "finger " << i;
    // Three counts of rope take a few tens of ticks at the closing speed.
    EXPECT_LE(detected - twin_tick, 60) << "finger " << i;
    EXPECT_EQ(e.back()[i].moment, sensing::GraspMoment::kComplete);
  }
}

TEST(Experiment, ModelMethodTracksTheTrueForceAndPositionAndBeatsThePaper) {
  const GraspEstimates e = estimate_grasp(tables(), grasp_run());
  ScoreSums paper, model;
  score_grasp(tables(), grasp_run(), e, &paper, &model);
  const MethodScore m = model.score();
  const MethodScore p = paper.score();
  ASSERT_GT(m.samples, 300);
  EXPECT_EQ(m.samples, p.samples);
  EXPECT_LT(m.mean_rel_error, 0.06);
  EXPECT_LT(m.location_rms_mm, 3.0);
  EXPECT_LT(m.mean_rel_error, p.mean_rel_error);
  // The hold: the final estimate within 4 % of the truth on every finger.
  for (size_t i = 0; i < 3; ++i) {
    const double truth = grasp_run().samples.back().fingers[i].true_force_n;
    EXPECT_NEAR(e.back()[i].model.force_n, truth, 0.04 * truth) << "finger " << i;
  }
}

// The paper's nine cases on the default gripper (the README's main job):
// the model method's figures stay near what docs/sensing.md §6 reports
// (2.26 % per finger, 1.29 % by the paper's measure, location 1.40 mm on
// 2026-12-22), within a tenth of them, and the location within its 2 mm
// target. A fit fed level turns from the wrong origin read 3.09 % and
// 2.04 mm (a review's mutation), which no other test saw.
TEST(Experiment, ThePapersNineCasesKeepTheirFigures) {
  const model::GripperConfig config = model::load_preset("paper");
  const ExperimentResult r = run_experiment(config, ExperimentOptions{});
  ASSERT_EQ(r.cases.size(), 9u);
  const MethodScore m = r.model.score();
  const MethodScore p = r.paper.score();
  const MethodScore average = r.model_average.score();
  std::printf("model %.2f %% (paper's measure %.2f %%), location %.2f mm; paper %.2f %%\n",
              100.0 * m.mean_rel_error, 100.0 * average.mean_rel_error, m.location_rms_mm,
              100.0 * p.mean_rel_error);
  EXPECT_LT(m.mean_rel_error, 0.025);
  EXPECT_LT(average.mean_rel_error, 0.0142);
  EXPECT_LT(m.location_rms_mm, 1.54);
  EXPECT_GT(p.mean_rel_error, 10.0 * m.mean_rel_error);
}

TEST(Experiment, ScoresPoolCasesByTheirSamples) {
  ScoreSums a, b;
  a.n = 2;
  a.rel = 0.2;
  a.hits = 2;
  a.max_abs = 0.3;
  b.n = 2;
  b.rel = 0.0;
  b.hits = 0;
  b.max_abs = 0.1;
  a.add(b);
  const MethodScore s = a.score();
  EXPECT_DOUBLE_EQ(s.mean_rel_error, 0.05);
  EXPECT_DOUBLE_EQ(s.node_hit_rate, 0.5);
  EXPECT_DOUBLE_EQ(s.max_error_n, 0.3);
}

// Synthetic: the model method's finger 1 reads 10 % high, finger 2 10 % low,
// finger 3 right, and finger 3 is out of contact at tick 2; the paper
// method reads 20 % high on every finger. Tick 0 is under 5 % of the mean's
// peak and not scored.
TEST(Experiment, ThePapersMeasureScoresTheThreeFingersMean) {
  twin::GraspRun run;
  GraspEstimates estimates;
  const double forces[] = {0.1, 0.4, 1.0, 2.0, 4.0};
  for (size_t k = 0; k < 5; ++k) {
    twin::TwinSample s;
    std::array<EstimateSample, twin::kFingerCount> row;
    for (size_t i = 0; i < 3; ++i) {
      s.fingers[i].true_force_n = forces[k];
      row[i].contact = !(i == 2 && k == 2);
      const double scale = i == 0 ? 1.1 : (i == 1 ? 0.9 : 1.0);
      row[i].model.force_n = static_cast<float>(forces[k] * scale);
      row[i].paper.force_n = static_cast<float>(forces[k] * 1.2);
    }
    run.samples.push_back(s);
    estimates.push_back(row);
  }
  ScoreSums paper, model, paper_average, model_average;
  score_grasp(tables(), run, estimates, &paper, &model, &paper_average, &model_average);
  const MethodScore m = model_average.score();
  ASSERT_EQ(m.samples, 4);  // 0.1 N is under 5 % of 4 N
  // Tick 2: (1.1 + 0.9 + 0) / 3 against 1; the others: the ±10 % cancel.
  EXPECT_NEAR(m.mean_rel_error, (1.0 / 3.0) / 4.0, 1e-6);
  EXPECT_NEAR(m.max_error_n, 1.0 / 3.0, 1e-6);
  EXPECT_EQ(m.node_hit_rate, 0.0);
  // The paper method: 20 % everywhere but tick 2, (1.2 + 1.2 + 0) / 3 = 0.8.
  const MethodScore p = paper_average.score();
  ASSERT_EQ(p.samples, 4);
  EXPECT_NEAR(p.mean_rel_error, (0.2 + 0.2 + 0.2 + 0.2) / 4.0, 1e-6);
  // Per finger the model method's ±10 % do not cancel.
  EXPECT_GT(model.score().mean_rel_error, 0.06);
}

TEST(Experiment, OptionsOutOfRangeAreNamed) {
  ExperimentOptions o;
  o.nodes.clear();
  EXPECT_THROW(run_experiment(short_config(), o), std::invalid_argument);
  o = ExperimentOptions{};
  o.threads = 0;
  EXPECT_THROW(run_experiment(short_config(), o), std::invalid_argument);
}

}  // namespace
}  // namespace ropegrip::experiment
