// Calibration of the estimator's gripper config from recorded grasps with a
// reference force (issue 8 item 1; docs/calibration.md): printed TPU spans
// 24–250 MPa, so the config's modulus is the largest error a user meets.
// For a given deformed shape every internal force of a linear-elastic frame
// is proportional to E, so the reference force over the model's estimate
// is the modulus factor, to the rope tension's share (refined by iterating).
#pragma once

#include <array>
#include <string>
#include <vector>

#include "ropegrip/experiment/experiment.hpp"
#include "ropegrip/model/gripper_config.hpp"
#include "ropegrip/sensing/offline/table_generator.hpp"
#include "ropegrip/twin/gripper_twin.hpp"

namespace ropegrip::calibration {

// One recorded grasp: what the MCU saw each tick (time, microsteps, ADC
// codes, in `run`; the twin's truth fields stay 0) and the object's
// reference force sensor per finger.
struct RecordedGrasp {
  std::string source;  // file name, for messages
  twin::GraspRun run;
  std::vector<std::array<double, twin::kFingerCount>> reference_force_n;
};

// Whether a grasp log must carry a reference force (the reference-free fit
// reads logs without one: a real board's studio recording has no plant_truth).
enum class Reference { kRequired, kOptional };

// Reads a grasp CSV: `ropegrip simulate --out`, `ropegrip experiment --out`
// or a studio recording. Needs the columns time_s, microsteps, fK_adc_code
// and fK_reference_force_n (K = 1, 2, 3); others are ignored, and so are
// lines starting with '#'. Throws std::invalid_argument naming the file,
// line, column and value on any defect. With Reference::kOptional a log
// without reference forces is read too (they are NaN).
RecordedGrasp read_grasp_csv(const std::string& path, Reference reference = Reference::kRequired);

// A twin run cut down to what a user records (the MCU's signals and the
// reference sensor); the truth is dropped.
RecordedGrasp recorded_grasp(const twin::GraspRun& run, const std::string& source);

struct ModulusFit {
  double factor = 1.0;                 // E_fit / E_config
  double factor_stderr = 0.0;          // standard error, from the spread of the per-finger factors
  double modulus_mpa = 0.0;            // the fitted E
  std::vector<double> finger_factors;  // one per grasp × finger, the last iteration
  long samples = 0;                    // used in the fit (reference above 5 % of its peak)
  double rms_residual_before_n = 0.0;  // reference − estimate, with the config's E
  double rms_residual_after_n = 0.0;   // … with the fitted E
  double mean_rel_before = 0.0;        // |estimate − reference| / reference
  double mean_rel_after = 0.0;
  int iterations = 0;
  // > 0: the reference-free fit, against an object of this contact stiffness.
  double object_stiffness_n_per_mm = 0.0;
  // The rope's effective radius on the pulley (fitted with a reference force
  // when asked; docs/calibration.md "The pulley radius"): else factor 1.
  bool pulley_radius_fitted = false;
  double pulley_radius_factor = 1.0;  // r_fit / r_config
  double pulley_radius_factor_stderr = 0.0;
  double pulley_radius_mm = 0.0;  // the fitted r (the config's when not fitted)
  // False for the known-diameter fit: it says nothing of E (factor stays 1).
  bool modulus_fitted = true;
  double object_diameter_mm = 0.0;  // > 0: the known-diameter fit, rigid objects of this size
  // Each finger's own modulus (fit_finger_factors: one gripper's grasps):
  // material.finger_modulus_factors for the calibrated config, and their
  // standard errors. Else fit_modulus leaves the config's, unfitted.
  bool per_finger_fitted = false;
  std::array<double, twin::kFingerCount> finger_modulus_factors{1.0, 1.0, 1.0};
  std::array<double, twin::kFingerCount> finger_modulus_factors_stderr{};
};

// Least-squares fit of the TPU modulus: estimates each grasp with tables
// built from the config at the current E, fits F_ref ≈ a · F̂, scales E by a,
// and repeats until a changes by less than 10⁻⁴ (at most 5 times). Throws
// std::invalid_argument without usable samples.
// `table_options` sets the tables' resolution (its threads are `threads`).
// With `fit_pulley_radius`, each iteration also searches the rope's
// effective pulley radius r: the factor b = r / r_config that leaves the
// least residual after the modulus's scale, Σ (F_ref − a·F̂(b))², golden
// section on 0.8 … 1.25 (then ±3 % about the last b), on the tables read
// through b (sensing::with_pulley_radius_factor). A wrong r puts the rope's
// levels at the wrong turns, hence the contact in the wrong place and a
// force error that no single scale removes.
// With `fit_per_finger` (grasps of one gripper), each finger's own modulus
// after that (fit_finger_factors, on the fit's last tables), and the
// residuals "after" are those with the fingers' factors.
ModulusFit fit_modulus(const model::GripperConfig& config, const std::vector<RecordedGrasp>& grasps,
                       int threads = 2, sensing::TableOptions table_options = {},
                       bool fit_pulley_radius = false, bool fit_per_finger = false);

// After the modulus (docs/calibration.md "One gripper, finger by finger"):
// with `tables` (built at the fitted modulus and pulley radius; their force
// corrections are the factors the fit starts from), each finger's
// Σ F_ref / Σ F̂ over all the grasps, the fit's sample rule;
// fit->finger_modulus_factors become the starting factors times these, with
// the standard error of each finger's per-grasp ratios. The grasps must be
// of one gripper (the same three fingers), at least two. Throws
// std::invalid_argument for fewer grasps, a finger with no samples or a
// factor outside 0.5 … 2.
void fit_finger_factors(const sensing::SensingTables& tables,
                        const std::vector<RecordedGrasp>& grasps, ModulusFit* fit);

// Reference-free (docs/calibration.md "Without a force sensor"): grasps of
// an object of known contact stiffness k, each held still in contact. The
// object fit's compliance C (docs/sensing.md §7) reads the give, which is
// geometric, against the table's force, which scales with E: with tables at
// E, C_fit = C_true · E_true / E, so the factor is C_fit · k. Iterated
// (tables rebuilt at the new E) until it changes by less than 10⁻³, at most
// 5 times. The fingers' estimates are combined by inverse variance;
// factor_stderr is the larger of that and the spread of the per-finger
// factors. `samples` counts the finger estimates used. With reference
// forces in every grasp the residual fields are filled as by fit_modulus,
// else NaN. Throws std::invalid_argument if no finger has an estimate or k
// is not positive and finite.
ModulusFit fit_modulus_known_stiffness(const model::GripperConfig& config,
                                       const std::vector<RecordedGrasp>& grasps,
                                       double object_stiffness_n_per_mm, int threads = 2,
                                       sensing::TableOptions table_options = {});

// Reference-free, the rope's pulley radius alone (docs/calibration.md "A
// rigid object of known diameter"): grasps of a rigid object of diameter D,
// each held still in contact, estimated with tables built for D. A rigid
// object gives way by nothing, so the object fit's compliance C must come
// out at 0; a wrong radius puts the rope's levels at the wrong turns and C
// away from 0 (about 0.01 mm/N per 1 % of radius), whatever the modulus
// (the turn at a level is geometric). b = r / r_config is the root of the
// fingers' combined C(b) on 0.8 … 1.25 (bisection to 10⁻⁴); its standard
// error is C's over the slope dC/db. Throws std::invalid_argument if no
// finger has an estimate, D is not a positive finite diameter, or C has no
// root in the range.
ModulusFit fit_pulley_known_diameter(const model::GripperConfig& config,
                                     const std::vector<RecordedGrasp>& grasps,
                                     double object_diameter_mm, int threads = 2,
                                     sensing::TableOptions table_options = {});

// The fit in a few lines, as `ropegrip calibrate` prints it and the studio's
// calibration dialog shows it (config: the one the fit started from).
std::string describe_fit(const ModulusFit& fit, const model::GripperConfig& config,
                         std::size_t grasps);

// `config_text` (the TOML the config came from) with material.youngs_modulus_mpa
// set to `modulus_mpa` and a comment on how it was found; comments and the
// other keys stay as they were. The result is parsed back and checked.
std::string calibrated_config_text(const std::string& config_text, const std::string& source,
                                   const ModulusFit& fit);

// `ropegrip experiment --calibrate`: a separate set of calibration grasps on
// the same twin (diameters 85 and 95 mm × first contact at nodes 12, 13, 14,
// other seeds), the modulus fitted on them, and the experiment's grasps
// estimated and scored again with tables from the calibrated config.
struct CalibratedExperiment {
  ModulusFit fit;
  std::vector<double> calibration_diameters_mm{85.0, 95.0};
  std::vector<int> calibration_nodes{12, 13, 14};
  std::vector<experiment::ScoreSums> paper, model;  // per case, as result.cases
  experiment::ScoreSums paper_overall, model_overall;
  // The paper's measure (experiment.hpp), likewise.
  std::vector<experiment::ScoreSums> paper_average, model_average;
  experiment::ScoreSums paper_average_overall, model_average_overall;
  // One gripper (ExperimentOptions::one_gripper): fit.finger_modulus_factors
  // are fitted too (fit_finger_factors) and the rescored experiment's
  // tables carry them.
  double seconds = 0.0;
};
CalibratedExperiment calibrate_experiment(const model::GripperConfig& config,
                                          const experiment::ExperimentOptions& options,
                                          const experiment::ExperimentResult& uncalibrated);

}  // namespace ropegrip::calibration
