// Calibration of the modulus (issue 8 item 1): a twin 15 % stiffer than the
// config is recovered, and the model method's error comes back to that of
// the exact config; the config is rewritten without losing its comments.
#include "ropegrip/calibration/calibration.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <string>

#include "ropegrip/experiment/experiment.hpp"

namespace ropegrip::calibration {
namespace {

TEST(Calibration, AModulusFifteenPercentOffIsRecoveredAndTheErrorIsBackToTheExactConfigs) {
  const model::GripperConfig config = model::load_preset("paper");
  experiment::ExperimentOptions o;
  // The paper's nine cases (the acceptance is on the experiment).
  o.modulus_error = 0.15;
  const experiment::ExperimentResult off = experiment::run_experiment(config, o);
  const CalibratedExperiment cal = calibrate_experiment(config, o, off);
  o.modulus_error = 0.0;
  const experiment::ExperimentResult exact = experiment::run_experiment(config, o);

  const double before = off.model.score().mean_rel_error;
  const double after = cal.model_overall.score().mean_rel_error;
  const double exact_error = exact.model.score().mean_rel_error;
  std::printf(
      "modulus factor %.4f +- %.4f (twin 1.15); model error %.2f %% -> %.2f %% (exact "
      "config %.2f %%)\n",
      cal.fit.factor, cal.fit.factor_stderr, 100.0 * before, 100.0 * after, 100.0 * exact_error);
  EXPECT_NEAR(cal.fit.factor, 1.15, 0.02 * 1.15);
  EXPECT_GT(cal.fit.factor_stderr, 0.0);
  EXPECT_GT(before, 0.08);
  EXPECT_LE(after, exact_error + 0.005);
  EXPECT_EQ(cal.model.size(), off.cases.size());
}

TEST(Calibration, APulleyRadiusOffIsFittedWithTheModulus) {
  // The twin's TPU 15 % stiffer and its rope 5 % further out on the pulley:
  // the modulus alone takes up part of the rope's error (docs/calibration.md
  // "The pulley radius").
  const model::GripperConfig config = model::load_preset("paper");
  experiment::ExperimentOptions o;
  o.modulus_error = 0.15;
  o.pulley_radius_error = 0.05;
  const experiment::ExperimentResult off = experiment::run_experiment(config, o);
  o.calibrate_pulley_radius = true;
  const CalibratedExperiment both = calibrate_experiment(config, o, off);
  o.calibrate_pulley_radius = false;
  const CalibratedExperiment modulus_only = calibrate_experiment(config, o, off);
  o.modulus_error = 0.0;
  o.pulley_radius_error = 0.0;
  const experiment::ExperimentResult exact = experiment::run_experiment(config, o);

  const double exact_error = exact.model.score().mean_rel_error;
  const double after = both.model_overall.score().mean_rel_error;
  std::printf(
      "modulus %.4f +- %.4f (twin 1.15), pulley radius %.4f +- %.4f (twin 1.05); model error "
      "%.2f %% -> %.2f %% (modulus alone: %.4f, %.2f %%; exact config %.2f %%)\n",
      both.fit.factor, both.fit.factor_stderr, both.fit.pulley_radius_factor,
      both.fit.pulley_radius_factor_stderr, 100.0 * off.model.score().mean_rel_error, 100.0 * after,
      modulus_only.fit.factor, 100.0 * modulus_only.model_overall.score().mean_rel_error,
      100.0 * exact_error);
  EXPECT_TRUE(both.fit.pulley_radius_fitted);
  EXPECT_NEAR(both.fit.factor, 1.15, 0.02 * 1.15);
  EXPECT_NEAR(both.fit.pulley_radius_factor, 1.05, 0.02 * 1.05);
  EXPECT_NEAR(both.fit.pulley_radius_mm, 1.05 * config.rope.pulley_radius_mm,
              0.02 * 1.05 * config.rope.pulley_radius_mm);
  EXPECT_GT(both.fit.pulley_radius_factor_stderr, 0.0);
  EXPECT_LT(both.fit.pulley_radius_factor_stderr, 0.05);
  EXPECT_LE(after, exact_error + 0.005);
  // The modulus alone lands further off, and so does its error.
  EXPECT_FALSE(modulus_only.fit.pulley_radius_fitted);
  EXPECT_GT(std::fabs(modulus_only.fit.factor - 1.15), 2.0 * std::fabs(both.fit.factor - 1.15));
  EXPECT_GT(modulus_only.model_overall.score().mean_rel_error, after + 0.005);
}

TEST(Calibration, OneGripperIsCalibratedFingerByFinger) {
  // One gripper for all cases and the calibration's grasps: each finger's
  // hidden modulus (2 % spread) is the same everywhere, so each finger's
  // scale can be fitted and carried by the tables (docs/calibration.md).
  const model::GripperConfig config = model::load_preset("paper");
  experiment::ExperimentOptions o;
  o.one_gripper = true;
  o.diameters_mm = {90.0};
  o.nodes = {13, 14};
  const experiment::ExperimentResult off = experiment::run_experiment(config, o);
  const CalibratedExperiment cal = calibrate_experiment(config, o, off);
  ASSERT_TRUE(cal.fit.per_finger_fitted);
  const twin::GraspRun& run = off.cases[0].run;
  for (std::size_t f = 0; f < twin::kFingerCount; ++f) {
    // The same fingers in both cases.
    EXPECT_EQ(run.truths[f].modulus_mpa, off.cases[1].run.truths[f].modulus_mpa);
    // Force ∝ E for the same shape: the scale is the finger's modulus over
    // the fitted one, within the fit's own scatter.
    const double truth = run.truths[f].modulus_mpa / cal.fit.modulus_mpa;
    std::printf("finger %zu: factor %.4f +- %.4f, modulus ratio %.4f\n", f + 1,
                cal.fit.finger_modulus_factors[f], cal.fit.finger_modulus_factors_stderr[f], truth);
    EXPECT_NEAR(cal.fit.finger_modulus_factors[f], truth, 0.006) << "finger " << f + 1;
    EXPECT_GT(cal.fit.finger_modulus_factors_stderr[f], 0.0);
  }
  // The fingers differ by more than the fit resolves, so the rescored error
  // is lower than the uncalibrated one.
  EXPECT_LT(cal.model_overall.score().mean_rel_error, off.model.score().mean_rel_error - 0.003);
  // Without one gripper the calibration stays global.
  o.one_gripper = false;
  const experiment::ExperimentResult each = experiment::run_experiment(config, o);
  EXPECT_NE(each.cases[0].run.truths[0].modulus_mpa, each.cases[1].run.truths[0].modulus_mpa);
  EXPECT_FALSE(calibrate_experiment(config, o, each).fit.per_finger_fitted);
}

// A twin grasp as a real board's log has it: no reference force.
RecordedGrasp without_reference(const twin::GraspRun& run, const std::string& source) {
  RecordedGrasp r = recorded_grasp(run, source);
  for (auto& row : r.reference_force_n) row.fill(std::numeric_limits<double>::quiet_NaN());
  return r;
}

// A coarse twin (two elements per segment) and coarse tables: quick enough
// for the sanitizer build.
struct CoarseCase {
  model::GripperConfig config;
  std::vector<RecordedGrasp> grasps;
  sensing::TableOptions tables;
};

CoarseCase coarse_case(double modulus_error, double pulley_radius_error) {
  CoarseCase c{model::load_preset("paper"), {}, {}};
  c.config.twin.mesh = model::MeshRefinement::uniform(2);
  for (int node : {12, 14}) {
    twin::GraspCase g;
    g.diameter_mm = 90.0;
    g.contact_node = node;
    g.seed = 7;
    g.modulus_error = modulus_error;
    g.pulley_radius_error = pulley_radius_error;
    c.grasps.push_back(recorded_grasp(twin::simulate_grasp(c.config, g), "coarse"));
  }
  c.tables.columns = 10;
  c.tables.levels = 12;
  c.tables.elements_per_segment = 2;
  return c;
}

// The calibrated rescoring builds its tables for the config, so an
// experiment run on other tables is refused, not silently compared.
TEST(Calibration, AnExperimentOnOtherTablesIsRefused) {
  experiment::ExperimentOptions o;
  o.table_diameter_mm = 80.0;
  try {
    calibrate_experiment(model::load_preset("paper"), o, experiment::ExperimentResult{});
    FAIL() << "expected invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("table diameter (80"), std::string::npos) << e.what();
  }
}

TEST(Calibration, TheFitLoopConvergesOnCoarseTables) {
  // The fit's whole loop (estimate, scale, rebuild), in the sanitizer build
  // too, where the nine-case acceptance test above is left out
  // (CMakePresets.json, host-asan).
  const CoarseCase c = coarse_case(0.15, 0.0);
  const ModulusFit fit = fit_modulus(c.config, c.grasps, 2, c.tables);
  EXPECT_NEAR(fit.factor, 1.15, 0.05 * 1.15);
  EXPECT_LE(fit.iterations, 5);
  EXPECT_EQ(fit.finger_factors.size(), 6u);
  EXPECT_LT(fit.mean_rel_after, fit.mean_rel_before);
}

TEST(Calibration, APulleyRadiusBeyondTheSearchIsNamedNotClamped) {
  // The rope 40 % further out than the config says: outside 0.8 … 1.25.
  const CoarseCase c = coarse_case(0.0, 0.4);
  try {
    fit_modulus(c.config, c.grasps, 2, c.tables, true);
    ADD_FAILURE() << "a radius 40 % off was fitted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("pulley radius factor ran to the search's edge"),
              std::string::npos)
        << e.what();
  }
}

TEST(Calibration, GraspsWithNoObjectEstimateAreNamedByBothReferenceFreeFits) {
  // A log in which the finger never touches anything.
  RecordedGrasp still;
  still.source = "still";
  for (int k = 0; k < 400; ++k) {
    twin::TwinSample s;
    s.time_s = 0.001 * k;
    for (auto& f : s.fingers) f.adc_code = 2048;
    still.run.samples.push_back(s);
    still.reference_force_n.push_back({0.0, 0.0, 0.0});
  }
  const CoarseCase c = coarse_case(0.0, 0.0);
  const auto message = [](const auto& fit) {
    try {
      fit();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::vector<RecordedGrasp> grasps{still};
  EXPECT_NE(message([&] {
              fit_pulley_known_diameter(c.config, grasps, 90.0, 2, c.tables);
            }).find("no finger of the 1 grasps has an object estimate"),
            std::string::npos);
  EXPECT_NE(message([&] {
              fit_modulus_known_stiffness(c.config, grasps, 2.0, 2, c.tables);
            }).find("no finger of the 1 grasps has an object estimate"),
            std::string::npos);
}

TEST(Calibration, ARigidObjectOfKnownDiameterGivesThePulleyRadiusWithoutAForceSensor) {
  // The twin's rope 5 % further out and its TPU 15 % stiffer; the logs carry
  // no reference force. The radius comes out; the modulus is left alone.
  const model::GripperConfig config = model::load_preset("paper");
  std::vector<RecordedGrasp> grasps;
  std::uint64_t seed = 21;
  for (int node : {12, 13, 14}) {
    twin::GraspCase g;
    g.diameter_mm = 90.0;
    g.contact_node = node;
    g.seed = seed++;
    g.modulus_error = 0.15;
    g.pulley_radius_error = 0.05;
    grasps.push_back(without_reference(twin::simulate_grasp(config, g), "rigid 90 mm"));
  }
  const ModulusFit fit = fit_pulley_known_diameter(config, grasps, 90.0);
  std::printf("pulley radius factor %.4f +- %.4f (twin 1.05), %ld finger estimates\n",
              fit.pulley_radius_factor, fit.pulley_radius_factor_stderr, fit.samples);
  EXPECT_NEAR(fit.pulley_radius_factor, 1.05, 0.01);
  EXPECT_GT(fit.pulley_radius_factor_stderr, 0.0);
  EXPECT_LT(fit.pulley_radius_factor_stderr, 0.02);
  EXPECT_EQ(fit.samples, 9);
  EXPECT_FALSE(fit.modulus_fitted);
  EXPECT_EQ(fit.modulus_mpa, config.material.youngs_modulus_mpa);
  const std::string said = describe_fit(fit, config, grasps.size());
  EXPECT_NE(said.find("grasps of a rigid 90 mm object"), std::string::npos) << said;
  EXPECT_NE(said.find("TPU modulus: 35.000 MPa, not fitted"), std::string::npos) << said;
  // The config: the radius rewritten, the modulus as it was.
  const std::string text =
      calibrated_config_text(std::string(model::preset_text("paper")), "preset:paper", fit);
  const model::GripperConfig out = model::parse_gripper_config(text, "t");
  EXPECT_NEAR(out.rope.pulley_radius_mm, fit.pulley_radius_mm, 1e-4);
  EXPECT_EQ(out.material.youngs_modulus_mpa, config.material.youngs_modulus_mpa);
  EXPECT_NE(text.find("--object-diameter-mm`"), std::string::npos);
  // A diameter that is none is named.
  EXPECT_THROW(fit_pulley_known_diameter(config, grasps, -1.0), std::invalid_argument);
}

TEST(Calibration, TheConfigTextKeepsItsCommentsAndRefusesAMissingKey) {
  ModulusFit fit;
  fit.factor = 1.2;
  fit.modulus_mpa = 42.0;
  fit.finger_factors = {1.19, 1.21};
  const std::string text(model::preset_text("paper"));
  const std::string out = calibrated_config_text(text, "preset:paper", fit);
  EXPECT_EQ(model::parse_gripper_config(out, "t").material.youngs_modulus_mpa, 42.0);
  EXPECT_NE(out.find("# Printed TPU spans"), std::string::npos);
  EXPECT_NE(out.find("1.2000 x the previous value"), std::string::npos);
  // With the pulley radius fitted, the rope's key is rewritten too.
  ModulusFit with_pulley = fit;
  with_pulley.pulley_radius_fitted = true;
  with_pulley.pulley_radius_factor = 1.05;
  with_pulley.pulley_radius_mm = 6.3;
  const std::string both = calibrated_config_text(text, "preset:paper", with_pulley);
  const model::GripperConfig parsed = model::parse_gripper_config(both, "t");
  EXPECT_EQ(parsed.rope.pulley_radius_mm, 6.3);
  EXPECT_EQ(parsed.material.youngs_modulus_mpa, 42.0);
  EXPECT_NE(both.find("--fit-pulley-radius`: 1.0500 x the previous value"), std::string::npos);
  EXPECT_EQ(calibrated_config_text(text, "preset:paper", fit).find("pulley_radius_mm = 6.3"),
            std::string::npos);
  // However the key is written, its value is replaced in place and the rest
  // is kept: here the finger factors as an array over several lines with a
  // comment, and the modulus with a comment after it.
  std::string spread(text);
  const std::string factors_line = "finger_modulus_factors = [1.0, 1.0, 1.0]";
  const std::size_t at = spread.find(factors_line);
  ASSERT_NE(at, std::string::npos);
  spread.replace(at, factors_line.size(),
                 "finger_modulus_factors = [\n  1.0,  # the left finger\n  1.0,\n  1.0,\n]");
  const std::string modulus_line = "youngs_modulus_mpa = 35.0";
  const std::size_t m = spread.find(modulus_line);
  ASSERT_NE(m, std::string::npos);
  spread.insert(m + modulus_line.size(), "  # datasheet");
  ModulusFit per_finger = fit;
  per_finger.per_finger_fitted = true;
  per_finger.finger_modulus_factors = {0.99, 1.02, 1.0};
  per_finger.finger_modulus_factors_stderr = {0.01, 0.01, 0.01};
  const std::string edited = calibrated_config_text(spread, "mine.toml", per_finger);
  const model::GripperConfig edited_config = model::parse_gripper_config(edited, "t");
  EXPECT_EQ(edited_config.material.youngs_modulus_mpa, 42.0);
  EXPECT_EQ(edited_config.material.finger_modulus_factors[1], 1.02);
  EXPECT_NE(edited.find("youngs_modulus_mpa = 42.0000  # datasheet"), std::string::npos);
  EXPECT_NE(edited.find("finger_modulus_factors = [0.9900, 1.0200, 1.0000]\n"), std::string::npos);
  EXPECT_EQ(edited.find("the left finger"), std::string::npos);  // it was inside the old value
  // A key that is not there is named, and nothing is returned.
  const std::string no_modulus = "[material]\nfinger_modulus_factors = [1.0, 1.0, 1.0]\n";
  EXPECT_THROW(
      {
        try {
          calibrated_config_text(no_modulus, "mine.toml", fit);
        } catch (const std::invalid_argument& e) {
          EXPECT_EQ(std::string(e.what()), "mine.toml: no key material.youngs_modulus_mpa to set");
          throw;
        }
      },
      std::invalid_argument);
}

TEST(Calibration, GraspLogsAreReadByColumnNameAndDefectsAreNamed) {
  const std::string dir = ::testing::TempDir();
  const std::string header =
      "# recorded by a test\ntime_s,microsteps,f1_adc_code,f1_reference_force_n,f2_adc_code,"
      "f2_reference_force_n,f3_adc_code,f3_reference_force_n,extra\n";
  std::string rows;
  for (int k = 0; k < 12; ++k)
    rows +=
        std::to_string(0.001 * k) + "," + std::to_string(4 * k) + ",2048,0.5,2049,0.25,2050,0,x\n";
  const auto write = [&](const std::string& name, const std::string& text) {
    const std::string path = dir + "/" + name;
    std::ofstream(path) << text;
    return path;
  };
  const RecordedGrasp g = read_grasp_csv(write("ok.csv", header + rows));
  ASSERT_EQ(g.run.samples.size(), 12u);
  EXPECT_EQ(g.run.samples[3].microsteps, 12);
  EXPECT_EQ(g.run.samples[3].fingers[1].adc_code, 2049u);
  EXPECT_EQ(g.reference_force_n[3][1], 0.25);
  EXPECT_EQ(g.run.samples[3].fingers[1].true_force_n, 0.0);  // nothing of the truth

  const auto message = [&](const std::string& name, const std::string& text) {
    try {
      read_grasp_csv(write(name, text));
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message("short.csv", header + rows.substr(0, rows.find('\n') + 1)).find("1 samples"),
            std::string::npos);
  EXPECT_NE(message("cells.csv", header + "0,0,1\n").find("cells.csv line 3: 3 cells"),
            std::string::npos);
  EXPECT_NE(message("time.csv", header + "0.1,0,1,0,1,0,1,0,x\n0.1,0,1,0,1,0,1,0,x\n")
                .find("line 4, column time_s: time does not increase"),
            std::string::npos);
  EXPECT_NE(message("code.csv", header + "0,0,70000,0,1,0,1,0,x\n")
                .find("column f1_adc_code: '70000' is not an ADC code"),
            std::string::npos);
  EXPECT_NE(message("steps.csv", header + "0,1.5,1,0,1,0,1,0,x\n").find("microsteps"),
            std::string::npos);
  EXPECT_NE(message("empty.csv", "").find("empty file"), std::string::npos);
}

TEST(Calibration, StudioRecordingsArePairedTelemetryAndTruthAtEveryTick) {
  const std::string dir = ::testing::TempDir();
  std::string header =
      "# ropegrip studio recording\nhost_time_s,kind,sequence,time_us,state,microsteps";
  for (int k = 0; k < 3; ++k) header += ",f" + std::to_string(k) + "_adc_code";
  for (int k = 0; k < 3; ++k) header += ",t" + std::to_string(k) + "_reference_force_n";
  header += ",event_kind\n";
  const auto rows = [](int step_us, bool truth) {
    std::string r;
    for (int k = 0; k < 12; ++k) {
      const std::string t = std::to_string(1000000 + step_us * k);
      r += "0.1,telemetry," + std::to_string(2 * k) + "," + t + ",1," + std::to_string(4 * k) +
           ",2048,2049,2050,,,,\n";
      if (truth)
        r += "0.1,plant_truth," + std::to_string(2 * k + 1) + "," + t + ",,,,,,0.5,0.25,0,\n";
      if (k == 5) r += "0.1,event,99," + t + ",,,,,,,,,0\n";
    }
    return r;
  };
  const auto write = [&](const std::string& name, const std::string& text) {
    const std::string path = dir + "/" + name;
    std::ofstream(path) << text;
    return path;
  };
  const RecordedGrasp g = read_grasp_csv(write("studio.csv", header + rows(1000, true)));
  ASSERT_EQ(g.run.samples.size(), 12u);
  EXPECT_DOUBLE_EQ(g.run.samples[3].time_s, 1.003);
  EXPECT_EQ(g.run.samples[3].microsteps, 12);
  EXPECT_EQ(g.run.samples[3].fingers[2].adc_code, 2050u);
  EXPECT_EQ(g.reference_force_n[3][1], 0.25);
  const auto message = [&](const std::string& name, const std::string& text) {
    try {
      read_grasp_csv(write(name, text));
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message("every10.csv", header + rows(10000, true))
                .find("10000 µs after the last: calibration needs a frame every 1 ms"),
            std::string::npos);
  EXPECT_NE(message("board.csv", header + rows(1000, false)).find("no plant_truth rows"),
            std::string::npos);
  // Reference-free, a real board's recording (no plant_truth) reads as it is.
  const RecordedGrasp board =
      read_grasp_csv(write("board2.csv", header + rows(1000, false)), Reference::kOptional);
  ASSERT_EQ(board.run.samples.size(), 12u);
  EXPECT_EQ(board.run.samples[11].microsteps, 44);
  EXPECT_TRUE(std::isnan(board.reference_force_n[3][1]));
  // And a simulate-style log without the reference columns.
  const std::string plain = "time_s,microsteps,f1_adc_code,f2_adc_code,f3_adc_code\n" + [] {
    std::string r;
    for (int k = 0; k < 12; ++k)
      r += std::to_string(0.001 * k) + "," + std::to_string(k) + ",2048,2049,2050\n";
    return r;
  }();
  EXPECT_NE(message("plain.csv", plain).find("f1_reference_force_n"), std::string::npos);
  EXPECT_EQ(read_grasp_csv(write("plain2.csv", plain), Reference::kOptional).run.samples.size(),
            12u);
}

TEST(Calibration, WithoutAForceSensorAnObjectOfKnownStiffnessGivesTheModulus) {
  // Reference-free (docs/calibration.md): three grasps of a 2 N/mm object
  // on a twin 15 % stiffer than the config, the reference forces dropped.
  const model::GripperConfig config = model::load_preset("paper");
  std::vector<RecordedGrasp> grasps;
  int i = 0;
  for (const auto& [diameter, node] : {std::pair{85.0, 12}, {90.0, 13}, {95.0, 14}}) {
    twin::GraspCase g;
    g.diameter_mm = diameter;
    g.contact_node = node;
    g.seed = static_cast<std::uint64_t>(21 + i++);
    g.modulus_error = 0.15;
    g.object_stiffness_n_per_mm = 2.0;
    grasps.push_back(without_reference(twin::simulate_grasp(config, g), "known stiffness"));
  }
  const ModulusFit fit = fit_modulus_known_stiffness(config, grasps, 2.0);
  std::printf("reference-free: factor %.4f +- %.4f (twin 1.15), %d iterations\n", fit.factor,
              fit.factor_stderr, fit.iterations);
  EXPECT_NEAR(fit.factor, 1.15, 0.05 * 1.15);
  EXPECT_GT(fit.factor_stderr, 0.0);
  EXPECT_LT(std::fabs(fit.factor - 1.15), 3.0 * fit.factor_stderr);
  EXPECT_EQ(fit.samples, 9);
  EXPECT_EQ(fit.object_stiffness_n_per_mm, 2.0);
  EXPECT_TRUE(std::isnan(fit.mean_rel_after));  // no reference: no residuals
  // The written config says how it was found.
  const std::string text =
      calibrated_config_text(std::string(model::preset_text("paper")), "preset:paper", fit);
  EXPECT_NE(text.find("--object-stiffness-n-per-mm 2"), std::string::npos);
}

TEST(Calibration, TheReferenceFreeFitRefusesWhatCannotCalibrate) {
  model::GripperConfig config = model::load_preset("paper");
  config.twin.mesh = model::MeshRefinement::uniform(2);
  twin::GraspCase g;
  g.diameter_mm = 90.0;
  g.contact_node = 13;
  const std::vector<RecordedGrasp> rigid = {
      recorded_grasp(twin::simulate_grasp(config, g), "rigid")};
  sensing::TableOptions coarse;
  coarse.columns = 10;
  coarse.levels = 12;
  coarse.elements_per_segment = 2;
  const auto message = [&](double k, const std::vector<RecordedGrasp>& grasps) {
    try {
      fit_modulus_known_stiffness(config, grasps, k, 2, coarse);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(0.0, rigid).find("expected a positive, finite stiffness"), std::string::npos);
  EXPECT_NE(message(std::numeric_limits<double>::infinity(), rigid).find("positive, finite"),
            std::string::npos);
  EXPECT_NE(message(2.0, {}).find("no grasps"), std::string::npos);
  // A grasp cut before it holds: no finger has an estimate.
  std::vector<RecordedGrasp> cut = rigid;
  cut[0].run.samples.resize(cut[0].run.samples.size() / 2);
  cut[0].reference_force_n.resize(cut[0].run.samples.size());
  const std::string no_estimate = message(2.0, cut);
  EXPECT_TRUE(no_estimate.find("no finger") != std::string::npos ||
              no_estimate.find("rigid") != std::string::npos)
      << no_estimate;
  EXPECT_NE(message(2.0, rigid).find("reads as rigid"), std::string::npos) << message(2.0, rigid);
}

}  // namespace
}  // namespace ropegrip::calibration
