#include "ropegrip/experiment/experiment.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "ropegrip/sensing/offline/table_generator.hpp"

namespace ropegrip::experiment {
namespace {

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

int nearest_node_id(const sensing::SensingTables& t, double s_mm) {
  int best = t.nodes[0].node_id;
  double best_d = 1e300;
  for (int i = 0; i < t.node_count; ++i) {
    const double d = std::abs(t.nodes[i].s_mm - s_mm);
    if (d < best_d) {
      best_d = d;
      best = t.nodes[i].node_id;
    }
  }
  return best;
}

void add_sample(ScoreSums* sums, double truth_n, double peak_n, double estimate_n, bool hit,
                double location_error_mm) {
  const double abs_error = std::abs(estimate_n - truth_n);
  const double rel = abs_error / truth_n;
  sums->rel += rel;
  sums->sq += abs_error * abs_error;
  sums->max_abs = std::max(sums->max_abs, abs_error);
  sums->loc_sq += location_error_mm * location_error_mm;
  sums->hits += hit ? 1 : 0;
  ++sums->n;
  const int stage = truth_n < peak_n / 3.0 ? 0 : (truth_n < 2.0 * peak_n / 3.0 ? 1 : 2);
  sums->stage_rel[static_cast<size_t>(stage)] += rel;
  ++sums->stage_n[static_cast<size_t>(stage)];
}

}  // namespace

void ScoreSums::add(const ScoreSums& o) {
  rel += o.rel;
  sq += o.sq;
  max_abs = std::max(max_abs, o.max_abs);
  loc_sq += o.loc_sq;
  n += o.n;
  hits += o.hits;
  for (size_t k = 0; k < 3; ++k) {
    stage_rel[k] += o.stage_rel[k];
    stage_n[k] += o.stage_n[k];
  }
}

MethodScore ScoreSums::score() const {
  MethodScore s;
  s.samples = n;
  if (n == 0) return s;
  const double count = static_cast<double>(n);
  s.mean_rel_error = rel / count;
  for (size_t k = 0; k < 3; ++k)
    s.stage_rel_error[k] = stage_n[k] > 0 ? stage_rel[k] / static_cast<double>(stage_n[k]) : 0.0;
  s.rms_error_n = std::sqrt(sq / count);
  s.max_error_n = max_abs;
  s.node_hit_rate = static_cast<double>(hits) / count;
  s.location_rms_mm = std::sqrt(loc_sq / count);
  return s;
}

std::uint64_t gripper_seed(std::uint64_t seed) {
  return seed ^ 0x9E3779B97F4A7C15ull;
}

GraspEstimates estimate_grasp(const sensing::SensingTables& tables, const twin::GraspRun& run) {
  // The wall of DESIGN.md §2.3: only time, microsteps and ADC codes cross it.
  sensing::GripperSensing sensing;
  GraspEstimates out;
  out.reserve(run.samples.size());
  for (const twin::TwinSample& s : run.samples) {
    std::uint16_t codes[sensing::kFingerCount];
    for (int i = 0; i < sensing::kFingerCount; ++i)
      codes[i] = static_cast<std::uint16_t>(s.fingers[static_cast<size_t>(i)].adc_code);
    const auto time_us = static_cast<std::uint32_t>(std::llround(s.time_s * 1e6));
    sensing.update(tables, static_cast<std::int32_t>(s.microsteps), codes, time_us);
    sensing.finish_background(tables);  // as the firmware's ports do (docs/sensing.md §8)
    std::array<EstimateSample, twin::kFingerCount> row;
    for (int i = 0; i < sensing::kFingerCount; ++i) {
      const sensing::FingerReadout& r = sensing.finger(i);
      row[static_cast<size_t>(i)] = EstimateSample{r.moment, r.contact, r.paper, r.model, r.object};
    }
    out.push_back(row);
  }
  return out;
}

double mean_true_force_peak_n(const twin::GraspRun& run) {
  double peak = 0.0;
  for (const twin::TwinSample& s : run.samples) {
    double mean = 0.0;
    for (const twin::FingerSample& f : s.fingers) mean += f.true_force_n / twin::kFingerCount;
    peak = std::max(peak, mean);
  }
  return peak;
}

void score_grasp(const sensing::SensingTables& tables, const twin::GraspRun& run,
                 const GraspEstimates& estimates, ScoreSums* paper, ScoreSums* model,
                 ScoreSums* paper_average, ScoreSums* model_average) {
  if (paper_average != nullptr || model_average != nullptr) {
    // The paper's measure: a finger out of contact estimates 0 N, as the
    // per-finger score has it.
    const double peak = mean_true_force_peak_n(run);
    for (size_t k = 0; k < run.samples.size(); ++k) {
      double truth = 0.0, paper_n = 0.0, model_n = 0.0;
      for (size_t f = 0; f < twin::kFingerCount; ++f) {
        const EstimateSample& e = estimates[k][f];
        truth += run.samples[k].fingers[f].true_force_n / twin::kFingerCount;
        paper_n += (e.contact ? e.paper.force_n : 0.0) / twin::kFingerCount;
        model_n += (e.contact ? e.model.force_n : 0.0) / twin::kFingerCount;
      }
      if (!(truth > 0.05 * peak)) continue;
      if (paper_average != nullptr) add_sample(paper_average, truth, peak, paper_n, false, 0.0);
      if (model_average != nullptr) add_sample(model_average, truth, peak, model_n, false, 0.0);
    }
  }
  for (int i = 0; i < twin::kFingerCount; ++i) {
    const auto f = static_cast<size_t>(i);
    double peak = 0.0;
    for (const twin::TwinSample& s : run.samples) peak = std::max(peak, s.fingers[f].true_force_n);
    for (size_t k = 0; k < run.samples.size(); ++k) {
      const twin::FingerSample& truth = run.samples[k].fingers[f];
      // DESIGN.md §7: samples with force above 5 % of the peak.
      if (!(truth.true_force_n > 0.05 * peak)) continue;
      const EstimateSample& e = estimates[k][f];
      const int true_node = nearest_node_id(tables, truth.true_position_s_mm);
      add_sample(
          paper, truth.true_force_n, peak, e.contact ? e.paper.force_n : 0.0,
          e.contact && e.paper.node_id == true_node,
          e.contact ? e.paper.position_s_mm - truth.true_position_s_mm : truth.true_position_s_mm);
      add_sample(
          model, truth.true_force_n, peak, e.contact ? e.model.force_n : 0.0,
          e.contact && e.model.node_id == true_node,
          e.contact ? e.model.position_s_mm - truth.true_position_s_mm : truth.true_position_s_mm);
    }
  }
}

ExperimentResult run_experiment(const model::GripperConfig& config, const ExperimentOptions& o,
                                const std::function<void(int, int)>& progress) {
  if (o.diameters_mm.empty()) throw std::invalid_argument("--diameters-mm: expected at least one");
  if (o.nodes.empty()) throw std::invalid_argument("--nodes: expected at least one node");
  if (o.threads < 1 || o.threads > 64)
    throw std::invalid_argument("threads " + std::to_string(o.threads) + ": expected 1 to 64");
  model::GripperConfig estimator_config = config;
  if (o.final_force_n > 0.0) estimator_config.grasp.final_force_n = o.final_force_n;
  if (o.noise_lsb >= 0.0) estimator_config.sensor.noise_lsb = o.noise_lsb;
  ExperimentResult result;
  const auto t0 = std::chrono::steady_clock::now();
  sensing::TableOptions table_options;
  table_options.threads = o.threads;
  if (o.table_diameter_mm > 0.0) table_options.table_diameter_mm = o.table_diameter_mm;
  // A circle the fingers cannot tabulate is an invalid_argument that names
  // the table diameter.
  result.tables = sensing::build_sensing_tables(estimator_config, table_options);
  result.tables_seconds = seconds_since(t0);

  for (double d : o.diameters_mm) {
    for (int node : o.nodes) {
      CaseResult c;
      c.diameter_mm = d;
      c.node = node;
      result.cases.push_back(std::move(c));
    }
  }
  const auto t1 = std::chrono::steady_clock::now();
  std::atomic<size_t> next{0};
  std::mutex lock;
  int done = 0;
  std::string failure;
  bool failure_is_input = false;
  bool failure_is_grasp = false;
  auto work = [&] {
    for (size_t k = next++; k < result.cases.size(); k = next++) {
      CaseResult& c = result.cases[k];
      twin::GraspCase grasp;
      grasp.diameter_mm = c.diameter_mm;
      grasp.contact_node = c.node;
      // Each case its own noise (and, but for one gripper, its own hidden
      // departures), reproducible from the seed.
      grasp.seed = o.seed * 1000003ull + k;
      if (o.one_gripper) grasp.gripper_seed = gripper_seed(o.seed);
      grasp.modulus_error = o.modulus_error;
      grasp.pulley_radius_error = o.pulley_radius_error;
      grasp.object_stiffness_n_per_mm = o.object_stiffness_n_per_mm;
      try {
        c.run = twin::simulate_grasp(estimator_config, grasp);
        c.contact_s_mm = c.run.contact_s_mm;
        c.estimates = estimate_grasp(result.tables, c.run);
        score_grasp(result.tables, c.run, c.estimates, &c.paper, &c.model, &c.paper_average,
                    &c.model_average);
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> g(lock);
        if (failure.empty()) {
          failure_is_input = dynamic_cast<const std::invalid_argument*>(&e) != nullptr;
          failure_is_grasp = dynamic_cast<const twin::GraspFailure*>(&e) != nullptr;
          char diameter[32];
          std::snprintf(diameter, sizeof diameter, "%g", c.diameter_mm);
          failure = std::string("case D = ") + diameter + " mm, node " + std::to_string(c.node) +
                    ": " + e.what();
        }
      }
      std::lock_guard<std::mutex> g(lock);
      ++done;
      if (progress) progress(done, static_cast<int>(result.cases.size()));
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < o.threads; ++t) pool.emplace_back(work);
  work();
  for (std::thread& th : pool) th.join();
  if (!failure.empty()) {
    if (failure_is_input) throw std::invalid_argument(failure);
    if (failure_is_grasp) throw twin::GraspFailure(failure);
    throw std::runtime_error(failure);
  }
  result.grasps_seconds = seconds_since(t1);
  for (const CaseResult& c : result.cases) {
    result.paper.add(c.paper);
    result.model.add(c.model);
    result.paper_average.add(c.paper_average);
    result.model_average.add(c.model_average);
  }
  return result;
}

}  // namespace ropegrip::experiment
