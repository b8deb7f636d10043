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
    const bool reference_free = o.object_stiffness_n_per_mm > 0.0;
    for (const std::string& path : o.logs) {
      grasps.push_back(calibration::read_grasp_csv(path, reference_free
                                                             ? calibration::Reference::kOptional
                                                             : calibration::Reference::kRequired));
    }
    fit = reference_free ? calibration::fit_modulus_known_stiffness(
                               config, grasps, o.object_stiffness_n_per_mm, o.threads)
                         : calibration::fit_modulus(config, grasps, o.threads);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  if (!o.out_path.empty()) {
    std::string text;
    if (o.source.config_path.empty()) {
      text = std::string(model::preset_text(o.source.preset_name));
    } else {
      std::ifstream in(o.source.config_path);
      std::ostringstream buffer;
      buffer << in.rdbuf();
      text = buffer.str();
    }
    std::string calibrated;
    try {
      calibrated = calibration::calibrated_config_text(text, config.source, fit);
    } catch (const std::invalid_argument& e) {
      throw UsageError(e.what());
    }
    std::ofstream out(o.out_path);
    out << calibrated;
    if (!out) throw UsageError("--out " + o.out_path + ": cannot write the file");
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
    if (fit.object_stiffness_n_per_mm > 0.0)
      doc["object_stiffness_n_per_mm"] = fit.object_stiffness_n_per_mm;
    if (!o.out_path.empty()) doc["out"] = o.out_path;
    std::cout << doc.dump(2) << "\n";
    return 0;
  }
  if (fit.object_stiffness_n_per_mm > 0.0) {
    std::printf(
        "ropegrip calibrate: %s, %zu grasps of a %g N/mm object, %ld finger estimates of its "
        "compliance (reference-free)\n",
        config.source.c_str(), grasps.size(), fit.object_stiffness_n_per_mm, fit.samples);
  } else {
    std::printf(
        "ropegrip calibrate: %s, %zu grasps, %ld samples (reference above 5 %% of its peak)\n",
        config.source.c_str(), grasps.size(), fit.samples);
  }
  std::printf(
      "TPU modulus: %.3f MPa -> %.3f MPa (factor %.4f, standard error %.4f, %d iterations)\n",
      config.material.youngs_modulus_mpa, fit.modulus_mpa, fit.factor, fit.factor_stderr,
      fit.iterations);
  std::printf("per finger and grasp:");
  for (double a : fit.finger_factors) std::printf(" %.4f", a);
  std::printf("\n");
  if (std::isfinite(fit.rms_residual_before_n)) {
    std::printf(
        "reference - model estimate: RMS %.3f N -> %.3f N, mean relative %.2f %% -> %.2f %%\n",
        fit.rms_residual_before_n, fit.rms_residual_after_n, 100.0 * fit.mean_rel_before,
        100.0 * fit.mean_rel_after);
  } else {
    std::printf("no reference force in the logs: no residuals to show\n");
  }
  std::printf(
      "sensor offsets need no fit (each grasp's free baseline removes them); rope slack is not "
      "fitted\n");
  if (!o.out_path.empty()) std::printf("wrote %s\n", o.out_path.c_str());
  return 0;
}

}  // namespace ropegrip::cli
