// The paper's experiment (§4.2) on the digital twin (DESIGN.md §7): grasps of
// several diameters with first contact at several nodes, three fingers each,
// scored for both sensing methods against the twin's hidden truth.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "ropegrip/model/gripper_config.hpp"
#include "ropegrip/sensing/finger_sensing.hpp"
#include "ropegrip/sensing/sensing_tables.hpp"
#include "ropegrip/twin/gripper_twin.hpp"

namespace ropegrip::experiment {

struct ExperimentOptions {
  std::vector<double> diameters_mm{80.0, 90.0, 100.0};
  std::vector<int> nodes{11, 13, 14};
  double modulus_error = 0.0;        // twin E = config E · (1 + modulus_error)
  double pulley_radius_error = 0.0;  // twin pulley radius = config's · (1 + error)
  std::uint64_t seed = 1;
  double final_force_n = 0.0;              // > 0: overrides grasp.final_force_n
  double noise_lsb = -1.0;                 // >= 0: overrides sensor.noise_lsb (the twin's)
  double object_stiffness_n_per_mm = 0.0;  // 0: rigid
  int threads = 2;
  // calibration::calibrate_experiment: also fit the rope's pulley radius.
  bool calibrate_pulley_radius = false;
  // > 0: the estimator's tables for a rigid circle of this diameter (else
  // sensing::TableOptions' 90 mm), e.g. the object's own (docs/sensing.md §6).
  double table_diameter_mm = 0.0;
  // Every case (and the calibration's grasps) with the same gripper: its
  // fingers' hidden departures drawn once, from gripper_seed(seed), as a lab
  // runs the paper's nine grasps with one gripper. Off: each case draws its
  // own (the default, and what the published figures use).
  bool one_gripper = false;
};

// The twin's gripper seed of a one-gripper experiment with this seed (no
// case's own seed).
std::uint64_t gripper_seed(std::uint64_t seed);

// What the estimator said at one tick, per finger, for both methods.
struct EstimateSample {
  sensing::GraspMoment moment = sensing::GraspMoment::kInitial;
  bool contact = false;
  sensing::ContactEstimate paper;
  sensing::ContactEstimate model;
  sensing::ObjectEstimate object;
};

using GraspEstimates = std::vector<std::array<EstimateSample, twin::kFingerCount>>;

// Runs the MCU's sensing on a recorded grasp. It reads only what the MCU
// reads: time, the microstep count and the ADC codes of each tick.
GraspEstimates estimate_grasp(const sensing::SensingTables& tables, const twin::GraspRun& run);

struct MethodScore {
  double mean_rel_error = 0.0;              // |F̂ − F| / F over samples with F > 5 % of the peak
  std::array<double, 3> stage_rel_error{};  // F below 1/3, 1/3–2/3, above 2/3 of the peak
  double rms_error_n = 0.0;
  double max_error_n = 0.0;
  double node_hit_rate = 0.0;    // estimated node == node nearest the true contact
  double location_rms_mm = 0.0;  // estimated − true contact position
  long samples = 0;
};

// Two ways to score a grasp's force. Per finger (the and
// DESIGN.md §7's): each finger's estimate against its own true force, the
// stricter. The paper's (its Figs. 7c–9c and its 2.3 %): the three
// fingers' mean estimate against their mean true force, where errors of
// opposite sign between fingers cancel; node hit and location do not apply
// there and stay 0.

// Sums from which MethodScore is formed, so cases pool into the overall.
struct ScoreSums {
  double rel = 0.0, sq = 0.0, max_abs = 0.0, loc_sq = 0.0;
  std::array<double, 3> stage_rel{};
  std::array<long, 3> stage_n{};
  long n = 0, hits = 0;
  void add(const ScoreSums& other);
  MethodScore score() const;
};

struct CaseResult {
  double diameter_mm = 0.0;
  int node = 0;
  double contact_s_mm = 0.0;
  ScoreSums paper, model;                  // per finger
  ScoreSums paper_average, model_average;  // the paper's measure
  twin::GraspRun run;
  GraspEstimates estimates;
};

struct ExperimentResult {
  std::vector<CaseResult> cases;
  ScoreSums paper, model;
  ScoreSums paper_average, model_average;
  sensing::SensingTables tables;
  double tables_seconds = 0.0;
  double grasps_seconds = 0.0;
};

// The peak over the grasp of the three fingers' mean true force (the
// paper's measure scores samples above 5 % of it; Figs. 8 and 9 too).
double mean_true_force_peak_n(const twin::GraspRun& run);

// Scores one grasp (all three fingers) for both methods, per finger and,
// where the *_average sums are given, by the paper's measure.
void score_grasp(const sensing::SensingTables& tables, const twin::GraspRun& run,
                 const GraspEstimates& estimates, ScoreSums* paper, ScoreSums* model,
                 ScoreSums* paper_average = nullptr, ScoreSums* model_average = nullptr);

// `progress(done, total)` is called after each case (from worker threads,
// serialised). Throws std::invalid_argument for options out of range.
ExperimentResult run_experiment(const model::GripperConfig& config,
                                const ExperimentOptions& options,
                                const std::function<void(int, int)>& progress = {});

}  // namespace ropegrip::experiment
