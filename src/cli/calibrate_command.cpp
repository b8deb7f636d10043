// `ropegrip calibrate LOG.csv …`: the TPU modulus fitted to recorded grasps
// with a reference force, and the config rewritten with it (docs/calibration.md).
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "commands.hpp"
#include "ropegrip/calibration/calibration.hpp"

namespace ropegrip::cli {

int run_calibrate(const CalibrateOptions& o) {
  const model::GripperConfig config = o.source.load();
  std::vector<calibration::RecordedGrasp> grasps;
  calibration::ModulusFit fit;
  try {
    const bool reference_free = o.object_stiffness_n_per_mm > 0.0 || o.object_diameter_mm > 0.0;
    for (std::size_t i = 0; i < o.logs.size(); ++i) {
      // The same log twice would count its samples twice.
      for (std::size_t j = 0; j < i; ++j) {
        std::error_code ec;
        if (o.logs[i] == o.logs[j] || std::filesystem::equivalent(o.logs[i], o.logs[j], ec))
          throw UsageError("logs: " + o.logs[i] + " is given twice (as " + o.logs[j] +
                           "); expected each grasp once");
      }
    }
    for (const std::string& path : o.logs) {
      grasps.push_back(calibration::read_grasp_csv(path, reference_free
                                                             ? calibration::Reference::kOptional
                                                             : calibration::Reference::kRequired));
    }
    if (o.object_diameter_mm > 0.0) {
      fit = calibration::fit_pulley_known_diameter(config, grasps, o.object_diameter_mm, o.threads);
    } else if (o.object_stiffness_n_per_mm > 0.0) {
      fit = calibration::fit_modulus_known_stiffness(config, grasps, o.object_stiffness_n_per_mm,
                                                     o.threads);
    } else {
      fit = calibration::fit_modulus(config, grasps, o.threads, {}, o.fit_pulley_radius,
                                     o.per_finger);
    }
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  if (!o.out_path.empty()) {
    std::string text;
    if (o.source.config_path.empty()) {
      text = std::string(model::preset_text(o.source.preset_name));
    } else {
      text = model::read_config_text(o.source.config_path);
    }
    std::string calibrated;
    try {
      calibrated = calibration::calibrated_config_text(text, config.source, fit);
    } catch (const std::invalid_argument& e) {
      throw UsageError(e.what());
    }
    write_output_file("--out", o.out_path, calibrated);
  }
  if (o.json) {
    nlohmann::json doc = {{"config", config.source},
                          {"logs", o.logs},
                          {"config_modulus_mpa", config.material.youngs_modulus_mpa},
                          {"modulus_mpa", fit.modulus_mpa},
                          {"modulus_factor", fit.factor},
                          {"modulus_factor_stderr", fit.factor_stderr},
                          {"finger_factors", fit.finger_factors},
                          {"samples", fit.samples},
                          {"iterations", fit.iterations},
                          {"rms_residual_before_n", fit.rms_residual_before_n},
                          {"rms_residual_after_n", fit.rms_residual_after_n},
                          {"mean_rel_error_before", fit.mean_rel_before},
                          {"mean_rel_error_after", fit.mean_rel_after}};
    // JSON has no NaN: no reference force, no residuals.
    for (const char* key : {"rms_residual_before_n", "rms_residual_after_n",
                            "mean_rel_error_before", "mean_rel_error_after"}) {
      if (!std::isfinite(doc[key].get<double>())) doc[key] = nullptr;
    }
    if (fit.pulley_radius_fitted) {
      doc["config_pulley_radius_mm"] = config.rope.pulley_radius_mm;
      doc["pulley_radius_mm"] = fit.pulley_radius_mm;
      doc["pulley_radius_factor"] = fit.pulley_radius_factor;
      doc["pulley_radius_factor_stderr"] = fit.pulley_radius_factor_stderr;
      if (!std::isfinite(fit.pulley_radius_factor_stderr))
        doc["pulley_radius_factor_stderr"] = nullptr;
    }
    doc["modulus_fitted"] = fit.modulus_fitted;
    doc["per_finger_fitted"] = fit.per_finger_fitted;
    doc["finger_modulus_factors"] = fit.finger_modulus_factors;
    doc["finger_modulus_factors_stderr"] = fit.finger_modulus_factors_stderr;
    if (fit.object_diameter_mm > 0.0) doc["object_diameter_mm"] = fit.object_diameter_mm;
    if (fit.object_stiffness_n_per_mm > 0.0)
      doc["object_stiffness_n_per_mm"] = fit.object_stiffness_n_per_mm;
    if (!o.out_path.empty()) doc["out"] = o.out_path;
    std::cout << doc.dump(2) << "\n";
    return 0;
  }
  std::fputs(calibration::describe_fit(fit, config, grasps.size()).c_str(), stdout);
  if (!o.out_path.empty()) std::printf("wrote %s\n", o.out_path.c_str());
  return 0;
}

}  // namespace ropegrip::cli
