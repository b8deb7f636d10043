#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "commands.hpp"
#include "ropegrip/experiment/experiment.hpp"
#include "ropegrip/model/angles.hpp"
#include "ropegrip/sensing/offline/table_generator.hpp"
#include "ropegrip/twin/gripper_twin.hpp"

namespace ropegrip::cli {
namespace {

void write_csv(const std::string& path, const twin::GraspRun& run) {
  std::ostringstream out;
  out << "time_s,microsteps,sleeve_travel_mm";
  for (int i = 1; i <= twin::kFingerCount; ++i) {
    out << ",f" << i << "_angle_deg,f" << i << "_adc_code,f" << i << "_rope_change_mm,f" << i
        << "_true_force_n,f" << i << "_true_position_s_mm,f" << i << "_reference_force_n,f" << i
        << "_in_contact";
  }
  out << "\n";
  char line[256];
  for (const twin::TwinSample& s : run.samples) {
    std::snprintf(line, sizeof line, "%.4f,%ld,%.6f", s.time_s, s.microsteps, s.sleeve_travel_mm);
    out << line;
    for (const twin::FingerSample& f : s.fingers) {
      std::snprintf(line, sizeof line, ",%.6f,%u,%.6f,%.6f,%.4f,%.6f,%d",
                    model::rad_to_deg(f.angle_rad), f.adc_code, f.rope_change_mm, f.true_force_n,
                    f.true_position_s_mm, f.reference_force_n, f.in_contact ? 1 : 0);
      out << line;
    }
    out << "\n";
  }
  write_output_file("--out", path, out.str());
}

}  // namespace

int run_simulate(const SimulateOptions& o) {
  const model::GripperConfig config = o.source.load();
  twin::GraspCase grasp;
  grasp.diameter_mm = o.diameter_mm;
  grasp.contact_node = o.contact_node;
  grasp.seed = o.seed;
  grasp.gripper_seed = o.gripper_seed;
  grasp.modulus_error = o.modulus_error;
  grasp.pulley_radius_error = o.pulley_radius_error;
  grasp.object_stiffness_n_per_mm = o.object_stiffness_n_per_mm;
  const auto start = std::chrono::steady_clock::now();
  twin::GraspRun run;
  try {
    run = twin::simulate_grasp(config, grasp, o.threads);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!o.csv_path.empty()) write_csv(o.csv_path, run);

  const double dt = 1.0 / config.grasp.control_rate_hz;
  nlohmann::json j;
  j["source"] = config.source;
  j["case"] = {{"diameter_mm", o.diameter_mm},
               {"contact_node", o.contact_node},
               {"contact_s_mm", run.contact_s_mm},
               {"seed", o.seed},
               {"modulus_error", o.modulus_error},
               {"pulley_radius_error", o.pulley_radius_error},
               {"object_stiffness_n_per_mm", o.object_stiffness_n_per_mm}};
  j["object"] = {{"centre_height_mm", run.placement.centre_height_mm},
                 {"contact_angle_deg", model::rad_to_deg(run.placement.contact_angle_rad)},
                 {"contact_travel_mm", run.placement.contact_travel_mm}};
  j["ticks"] = run.samples.size();
  j["first_contact_s"] = run.first_contact_tick >= 0 ? run.first_contact_tick * dt : -1.0;
  j["force_reached_s"] = run.force_reached_tick >= 0 ? run.force_reached_tick * dt : -1.0;
  j["newton_iterations"] = run.newton_iterations;
  j["wall_time_s"] = wall_s;
  nlohmann::json fingers = nlohmann::json::array();
  const twin::TwinSample& last = run.samples.back();
  for (int i = 0; i < twin::kFingerCount; ++i) {
    const twin::FingerSample& f = last.fingers[static_cast<size_t>(i)];
    double peak = 0.0;
    for (const auto& s : run.samples)
      peak = std::max(peak, s.fingers[static_cast<size_t>(i)].true_force_n);
    const twin::FingerTruth& t = run.truths[static_cast<size_t>(i)];
    fingers.push_back({{"finger", i + 1},
                       {"final_force_n", f.true_force_n},
                       {"peak_force_n", peak},
                       {"final_position_s_mm", f.true_position_s_mm},
                       {"final_rope_change_mm", f.rope_change_mm},
                       {"final_adc_code", f.adc_code},
                       {"final_angle_deg", model::rad_to_deg(f.angle_rad)},
                       {"hidden",
                        {{"modulus_mpa", t.modulus_mpa},
                         {"pivot_radius_mm", t.pivot_radius_mm},
                         {"sensor_offset_counts", t.sensor_offset_counts},
                         {"pulley_radius_mm", t.pulley_radius_mm}}}});
  }
  j["fingers"] = fingers;
  if (o.estimate) {
    // What the firmware would say: its sensing replayed on the grasp's
    // microsteps and ADC codes, with tables built from the config alone.
    sensing::TableOptions table_options;
    if (o.table_diameter_mm > 0.0) table_options.table_diameter_mm = o.table_diameter_mm;
    sensing::SensingTables tables;
    try {
      tables = sensing::build_sensing_tables(config, table_options);
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("--table-diameter-mm: ") + e.what());
    }
    const experiment::GraspEstimates estimates = experiment::estimate_grasp(tables, run);
    nlohmann::json est = nlohmann::json::array();
    sensing::ObjectEstimate per_finger[twin::kFingerCount];
    for (int i = 0; i < twin::kFingerCount; ++i) {
      const experiment::EstimateSample& e = estimates.back()[static_cast<size_t>(i)];
      per_finger[i] = e.object;
      est.push_back(
          {{"finger", i + 1},
           {"contact", e.contact},
           {"force_n", e.model.force_n},
           {"position_s_mm", e.model.position_s_mm},
           {"node", e.model.node_id},
           {"object_levels", e.object.levels},
           {"object_compliance_mm_per_n", e.object.compliance_mm_per_n},
           {"object_compliance_sigma_mm_per_n", e.object.sigma_mm_per_n},
           {"object_total_sigma_mm_per_n", sensing::object_total_sigma_mm_per_n(e.object)},
           {"object_stiffness_n_per_mm", sensing::object_stiffness_n_per_mm(e.object)}});
    }
    j["estimate"] = est;
    // The object as the studio shows it: the fingers combined.
    const sensing::ObjectEstimate object =
        sensing::combine_object_estimates(per_finger, twin::kFingerCount);
    j["estimate_object"] = {
        {"levels", object.levels},
        {"compliance_mm_per_n", object.compliance_mm_per_n},
        {"compliance_sigma_mm_per_n", object.sigma_mm_per_n},
        {"total_sigma_mm_per_n", sensing::object_total_sigma_mm_per_n(object)},
        {"stiffness_n_per_mm", sensing::object_stiffness_n_per_mm(object)},
        {"stiffer_than_n_per_mm", sensing::object_stiffer_than_n_per_mm(object)}};
  }
  if (o.json) {
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  std::printf(
      "ropegrip simulate: %s, %.1f mm object, first contact at node %d (s = %.2f mm), "
      "seed %llu\n",
      config.source.c_str(), o.diameter_mm, o.contact_node, run.contact_s_mm,
      static_cast<unsigned long long>(o.seed));
  std::printf(
      "object centre %.3f mm up the axis; first contact at a finger angle of %.2f deg, "
      "%.3f mm of sleeve travel\n",
      run.placement.centre_height_mm, model::rad_to_deg(run.placement.contact_angle_rad),
      run.placement.contact_travel_mm);
  std::printf(
      "%zu ticks (%.3f s): first contact at %.3f s, %.1f N reached at %.3f s; "
      "%d Newton iterations, %.3f s wall\n",
      run.samples.size(), run.samples.size() * dt, j["first_contact_s"].get<double>(),
      config.grasp.final_force_n, j["force_reached_s"].get<double>(), run.newton_iterations,
      wall_s);
  std::printf("  %6s %13s %12s %12s %15s %10s\n", "finger", "final_force_n", "peak_force_n",
              "position_mm", "rope_change_mm", "adc_code");
  for (const auto& f : fingers) {
    std::printf("  %6d %13.4f %12.4f %12.3f %15.5f %10u\n", f["finger"].get<int>(),
                f["final_force_n"].get<double>(), f["peak_force_n"].get<double>(),
                f["final_position_s_mm"].get<double>(), f["final_rope_change_mm"].get<double>(),
                f["final_adc_code"].get<unsigned>());
  }
  if (o.estimate) {
    std::printf("the firmware's sensing (model method) at the last tick:\n");
    std::printf("  %6s %10s %12s %5s %26s %22s\n", "finger", "force_n", "position_mm", "node",
                "object_compliance_mm_per_n", "object_stiffness_n_per_mm");
    for (const auto& e : j["estimate"]) {
      const float k = e["object_stiffness_n_per_mm"].get<float>();
      char stiffness[64];
      if (e["object_levels"].get<int>() == 0) {
        std::snprintf(stiffness, sizeof stiffness, "(not yet)");
      } else if (k > 0.0f) {
        std::snprintf(stiffness, sizeof stiffness, "%.2f", static_cast<double>(k));
      } else {
        std::snprintf(stiffness, sizeof stiffness, "rigid");
      }
      char compliance[64];
      std::snprintf(compliance, sizeof compliance, "%.4f +- %.4f",
                    e["object_compliance_mm_per_n"].get<double>(),
                    e["object_compliance_sigma_mm_per_n"].get<double>());
      std::printf("  %6d %10.4f %12.3f %5d %26s %22s\n", e["finger"].get<int>(),
                  e["force_n"].get<double>(), e["position_s_mm"].get<double>(),
                  e["node"].get<int>(), compliance, stiffness);
    }
    const nlohmann::json& object = j["estimate_object"];
    if (object["levels"].get<int>() > 0) {
      const double k = object["stiffness_n_per_mm"].get<double>();
      const double c = object["compliance_mm_per_n"].get<double>();
      const double sigma = object["total_sigma_mm_per_n"].get<double>();
      if (k > 0.0) {
        std::printf("  the object (fingers combined): %.4f +- %.4f mm/N, %.2f N/mm\n", c, sigma, k);
      } else {
        std::printf(
            "  the object (fingers combined): %.4f +- %.4f mm/N, rigid (stiffer than %.0f N/mm)\n",
            c, sigma, object["stiffer_than_n_per_mm"].get<double>());
      }
    }
  }
  if (!o.csv_path.empty()) std::printf("wrote %s\n", o.csv_path.c_str());
  return 0;
}

}  // namespace ropegrip::cli
