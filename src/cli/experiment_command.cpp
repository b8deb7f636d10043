// `ropegrip experiment`: the paper's §4.2 on the twin, both methods, a table
// like the paper's (DESIGN.md §7), JSON, per-grasp CSV and the figures.
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "commands.hpp"
#include "ropegrip/calibration/calibration.hpp"
#include "ropegrip/experiment/experiment.hpp"
#include "ropegrip/model/angles.hpp"
#include "ropegrip/sensing/offline/table_generator.hpp"

namespace ropegrip::cli {
namespace {

using experiment::CaseResult;
using experiment::MethodScore;
using nlohmann::json;

json score_json(const MethodScore& s) {
  return {{"mean_rel_error", s.mean_rel_error},
          {"stage_rel_error", {s.stage_rel_error[0], s.stage_rel_error[1], s.stage_rel_error[2]}},
          {"rms_error_n", s.rms_error_n},
          {"max_error_n", s.max_error_n},
          {"node_hit_rate", s.node_hit_rate},
          {"location_rms_mm", s.location_rms_mm},
          {"samples", s.samples}};
}

// The force figures of a score by the paper's measure (node hit and location
// do not apply to a three-finger mean).
json average_json(const MethodScore& s) {
  return {{"mean_rel_error", s.mean_rel_error},
          {"stage_rel_error", {s.stage_rel_error[0], s.stage_rel_error[1], s.stage_rel_error[2]}},
          {"rms_error_n", s.rms_error_n},
          {"max_error_n", s.max_error_n},
          {"samples", s.samples}};
}

// `average`: the same method's mean error by the paper's measure.
void print_row(const char* label, const char* method, const MethodScore& s,
               const MethodScore& average) {
  std::printf("%-14s %-7s %7.2f %7.2f %7.2f %7.2f %8.3f %8.3f %7.1f %8.2f %7.2f\n", label, method,
              100.0 * s.mean_rel_error, 100.0 * s.stage_rel_error[0], 100.0 * s.stage_rel_error[1],
              100.0 * s.stage_rel_error[2], s.rms_error_n, s.max_error_n, 100.0 * s.node_hit_rate,
              s.location_rms_mm, 100.0 * average.mean_rel_error);
}

void write_case_csv(const std::filesystem::path& path, const CaseResult& c) {
  std::ostringstream out;
  out << "# ropegrip experiment case: diameter_mm=" << c.diameter_mm << " node=" << c.node
      << " contact_s_mm=" << c.contact_s_mm << "\n";
  out << "time_s,microsteps,sleeve_travel_mm";
  for (int i = 1; i <= twin::kFingerCount; ++i) {
    out << ",f" << i << "_adc_code,f" << i << "_true_force_n,f" << i << "_reference_force_n,f" << i
        << "_true_position_s_mm,f" << i << "_moment,f" << i << "_model_force_n,f" << i
        << "_model_position_s_mm,f" << i << "_model_first_contact_s_mm,f" << i << "_model_node,f"
        << i << "_model_confidence,f" << i << "_model_flags,f" << i << "_paper_force_n,f" << i
        << "_paper_node";
  }
  out << "\n";
  char line[512];
  for (size_t k = 0; k < c.run.samples.size(); ++k) {
    const twin::TwinSample& s = c.run.samples[k];
    std::snprintf(line, sizeof line, "%.4f,%ld,%.6f", s.time_s, s.microsteps, s.sleeve_travel_mm);
    out << line;
    for (size_t i = 0; i < twin::kFingerCount; ++i) {
      const twin::FingerSample& f = s.fingers[i];
      const experiment::EstimateSample& e = c.estimates[k][i];
      std::snprintf(line, sizeof line, ",%u,%.5f,%.5f,%.3f,%s,%.5f,%.3f,%.3f,%d,%.3f,%u,%.5f,%d",
                    f.adc_code, f.true_force_n, f.reference_force_n, f.true_position_s_mm,
                    sensing::to_string(e.moment), e.contact ? e.model.force_n : 0.0f,
                    e.contact ? e.model.position_s_mm : 0.0f,
                    e.contact ? e.model.first_contact_s_mm : 0.0f, e.contact ? e.model.node_id : 0,
                    e.model.confidence, static_cast<unsigned>(e.model.flags),
                    e.contact ? e.paper.force_n : 0.0f, e.contact ? e.paper.node_id : 0);
      out << line;
    }
    out << "\n";
  }
  write_output_file("--out", path.string(), out.str());
}

}  // namespace

int run_experiment(const ExperimentOptions& o) {
  const model::GripperConfig config = o.source.load();
  experiment::ExperimentOptions options;
  options.diameters_mm = o.diameters_mm;
  options.nodes = o.nodes;
  options.modulus_error = o.modulus_error;
  options.pulley_radius_error = o.pulley_radius_error;
  options.seed = o.seed;
  options.final_force_n = o.final_force_n;
  options.noise_lsb = o.noise_lsb;
  options.object_stiffness_n_per_mm = o.object_stiffness_n_per_mm;
  options.threads = o.threads;
  options.calibrate_pulley_radius = o.fit_pulley_radius;
  options.table_diameter_mm = o.table_diameter_mm;
  options.one_gripper = o.one_gripper;
  const model::FingerGeometry geometry = model::build_finger_geometry(config);
  for (int node : o.nodes) {
    if (!geometry.is_contact_node(node)) {
      throw UsageError("--nodes: node " + std::to_string(node) +
                       " is not on the contact flank: expected a node from " +
                       std::to_string(geometry.tip_node + 1) + " to " +
                       std::to_string(geometry.contact_foot_node - 1));
    }
  }
  for (size_t i = 0; i < o.diameters_mm.size(); ++i) {
    const double d = o.diameters_mm[i];
    if (!(d > 0.0) || !std::isfinite(d))
      throw UsageError("--diameters-mm: " + std::to_string(d) + ": expected positive diameters");
    for (size_t k = 0; k < i; ++k) {
      // Each case writes files named by its diameter (0.1 mm) and node.
      if (std::abs(o.diameters_mm[k] - d) < 0.05)
        throw UsageError(
            "--diameters-mm: " + std::to_string(d) +
            " repeats an earlier diameter: expected each diameter once (0.1 mm apart)");
    }
  }
  for (size_t i = 0; i < o.nodes.size(); ++i) {
    for (size_t k = 0; k < i; ++k) {
      if (o.nodes[k] == o.nodes[i])
        throw UsageError("--nodes: node " + std::to_string(o.nodes[i]) +
                         " repeats: expected each node once");
    }
  }
  if (!(o.modulus_error > -0.9 && o.modulus_error < 10.0))
    throw UsageError("--modulus-error " + std::to_string(o.modulus_error) +
                     ": expected a fraction in (-0.9, 10)");
  if (!(o.pulley_radius_error > -0.5 && o.pulley_radius_error < 0.5))
    throw UsageError("--pulley-radius-error " + std::to_string(o.pulley_radius_error) +
                     ": expected a fraction in (-0.5, 0.5)");
  std::filesystem::path out_dir;
  if (!o.out_dir.empty()) {
    out_dir = o.out_dir;
    std::error_code ec;
    std::filesystem::create_directories(out_dir, ec);
    if (ec || !std::filesystem::is_directory(out_dir))
      throw UsageError("--out " + o.out_dir + ": cannot create the directory (" + ec.message() +
                       ")");
  }
  const bool tty = isatty(STDERR_FILENO) != 0;
  const auto start = std::chrono::steady_clock::now();
  auto progress = [&](int done, int total) {
    if (!tty || o.json) return;
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const double left = done > 0 ? elapsed / done * (total - done) : 0.0;
    std::fprintf(stderr, "\rexperiment: %d/%d grasps, %.0f s left   ", done, total, left);
    if (done == total) std::fprintf(stderr, "\n");
  };
  experiment::ExperimentResult r;
  try {
    r = experiment::run_experiment(config, options, progress);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  const MethodScore paper = r.paper.score();
  const MethodScore model = r.model.score();
  std::optional<calibration::CalibratedExperiment> cal;
  if (o.calibrate) {
    if (tty && !o.json)
      std::fprintf(stderr, "experiment: calibrating on a separate set of grasps\n");
    cal = calibration::calibrate_experiment(config, options, r);
  }

  if (!out_dir.empty()) {
    for (const CaseResult& c : r.cases) {
      char name[64];
      std::snprintf(name, sizeof name, "grasp_d%g_n%d.csv", std::round(10.0 * c.diameter_mm) / 10.0,
                    c.node);
      write_case_csv(out_dir / name, c);
    }
    write_experiment_figures(out_dir, r);
  }

  if (o.json) {
    json cases = json::array();
    for (size_t k = 0; k < r.cases.size(); ++k) {
      const CaseResult& c = r.cases[k];
      struct Method {
        const char* name;
        const experiment::ScoreSums* per_finger;
        const experiment::ScoreSums* average;
      };
      std::vector<Method> methods{{"paper", &c.paper, &c.paper_average},
                                  {"model", &c.model, &c.model_average}};
      if (cal) {
        methods.push_back({"paper_calibrated", &cal->paper[k], &cal->paper_average[k]});
        methods.push_back({"model_calibrated", &cal->model[k], &cal->model_average[k]});
      }
      for (const auto& [method, sums, average] : methods) {
        json row = score_json(sums->score());
        row["finger_average"] = average_json(average->score());
        row["diameter_mm"] = c.diameter_mm;
        row["node"] = c.node;
        row["method"] = method;
        cases.push_back(row);
      }
    }
    json doc = {
        {"config", config.source},
        {"modulus_error", o.modulus_error},
        {"pulley_radius_error", o.pulley_radius_error},
        {"seed", o.seed},
        {"one_gripper", o.one_gripper},
        {"table_diameter_mm", o.table_diameter_mm > 0.0
                                  ? o.table_diameter_mm
                                  : sensing::TableOptions{}.table_diameter_mm},
        {"final_force_n", o.final_force_n > 0.0 ? o.final_force_n : config.grasp.final_force_n},
        {"cases", cases},
        {"overall",
         {{"paper", score_json(paper)},
          {"model", score_json(model)},
          {"finger_average",
           {{"paper", average_json(r.paper_average.score())},
            {"model", average_json(r.model_average.score())}}}}},
        {"tables_seconds", r.tables_seconds},
        {"grasps_seconds", r.grasps_seconds}};
    if (cal) {
      doc["overall"]["paper_calibrated"] = score_json(cal->paper_overall.score());
      doc["overall"]["model_calibrated"] = score_json(cal->model_overall.score());
      doc["overall"]["finger_average"]["paper_calibrated"] =
          average_json(cal->paper_average_overall.score());
      doc["overall"]["finger_average"]["model_calibrated"] =
          average_json(cal->model_average_overall.score());
      doc["calibration"] = {
          {"modulus_factor", cal->fit.factor},
          {"modulus_factor_stderr", cal->fit.factor_stderr},
          {"modulus_mpa", cal->fit.modulus_mpa},
          {"config_modulus_mpa", config.material.youngs_modulus_mpa},
          {"diameters_mm", cal->calibration_diameters_mm},
          {"nodes", cal->calibration_nodes},
          {"pulley_radius_fitted", cal->fit.pulley_radius_fitted},
          {"pulley_radius_factor", cal->fit.pulley_radius_factor},
          {"pulley_radius_mm", cal->fit.pulley_radius_mm},
          {"samples", cal->fit.samples},
          {"per_finger_fitted", cal->fit.per_finger_fitted},
          {"finger_modulus_factors", cal->fit.finger_modulus_factors},
          {"finger_modulus_factors_stderr", cal->fit.finger_modulus_factors_stderr},
          {"iterations", cal->fit.iterations},
          {"seconds", cal->seconds}};
    }
    std::cout << doc.dump(2) << "\n";
    return 0;
  }
  std::printf(
      "ropegrip experiment: %s, modulus error %+.1f %%, pulley radius error %+.1f %%, seed %llu, "
      "%zu grasps x 3 fingers%s; tables for a %.1f mm circle\n",
      config.source.c_str(), 100.0 * o.modulus_error, 100.0 * o.pulley_radius_error,
      static_cast<unsigned long long>(o.seed), r.cases.size(),
      o.one_gripper ? " (one gripper)" : "", static_cast<double>(r.tables.table_diameter_mm));
  std::printf(
      "force errors over samples above 5 %% of each finger's peak, against the twin's "
      "true force;\navg%%: the paper's measure (its Figs. 7c-9c), the three fingers' mean "
      "estimate against their mean true force\n\n");
  std::printf("%-14s %-7s %7s %7s %7s %7s %8s %8s %7s %8s %7s\n", "case", "method", "mean%",
              "init%", "mid%", "end%", "rms_N", "max_N", "node%", "loc_mm", "avg%");
  for (const CaseResult& c : r.cases) {
    char label[32];
    std::snprintf(label, sizeof label, "D%.0f node %d", c.diameter_mm, c.node);
    print_row(label, "paper", c.paper.score(), c.paper_average.score());
    print_row(label, "model", c.model.score(), c.model_average.score());
    if (cal) {
      const size_t k = static_cast<size_t>(&c - r.cases.data());
      print_row(label, "paper+c", cal->paper[k].score(), cal->paper_average[k].score());
      print_row(label, "model+c", cal->model[k].score(), cal->model_average[k].score());
    }
  }
  std::printf("\n");
  print_row("overall", "paper", paper, r.paper_average.score());
  print_row("overall", "model", model, r.model_average.score());
  if (cal) {
    print_row("overall", "paper+c", cal->paper_overall.score(), cal->paper_average_overall.score());
    print_row("overall", "model+c", cal->model_overall.score(), cal->model_average_overall.score());
    std::printf(
        "\n+c: calibrated on %zu other grasps (D 85/95 mm, nodes 12/13/14): modulus %.3f MPa = "
        "%.4f +- %.4f x the config's %.3f MPa (%.1f s)\n",
        cal->calibration_diameters_mm.size() * cal->calibration_nodes.size(), cal->fit.modulus_mpa,
        cal->fit.factor, cal->fit.factor_stderr, config.material.youngs_modulus_mpa, cal->seconds);
    if (cal->fit.pulley_radius_fitted) {
      std::printf("    pulley radius %.4f mm = %.4f +- %.4f x the config's %.4f mm\n",
                  cal->fit.pulley_radius_mm, cal->fit.pulley_radius_factor,
                  cal->fit.pulley_radius_factor_stderr, config.rope.pulley_radius_mm);
    }
    if (cal->fit.per_finger_fitted) {
      std::printf("    and each finger's modulus over it (one gripper):");
      for (int i = 0; i < twin::kFingerCount; ++i) {
        const auto f = static_cast<std::size_t>(i);
        std::printf(" %d: %.4f +- %.4f", i + 1, cal->fit.finger_modulus_factors[f],
                    cal->fit.finger_modulus_factors_stderr[f]);
      }
      std::printf("\n");
    }
  }
  std::printf("\ntables %.1f s, grasps %.1f s (%d threads)\n", r.tables_seconds, r.grasps_seconds,
              o.threads);
  if (!out_dir.empty()) std::printf("wrote %s\n", out_dir.string().c_str());
  return 0;
}

}  // namespace ropegrip::cli
