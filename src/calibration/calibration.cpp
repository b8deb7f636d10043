#include "ropegrip/calibration/calibration.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>

#include "ropegrip/experiment/experiment.hpp"
#include "ropegrip/sensing/offline/table_generator.hpp"

namespace ropegrip::calibration {
namespace {

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) out.push_back(cell);
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

struct Where {
  const std::string& path;
  long line;
};

[[noreturn]] void fail(const Where& w, const std::string& column, const std::string& message) {
  throw std::invalid_argument(w.path + " line " + std::to_string(w.line) +
                              (column.empty() ? "" : ", column " + column) + ": " + message);
}

double number(const Where& w, const std::string& column, const std::string& text) {
  try {
    std::size_t used = 0;
    const double v = std::stod(text, &used);
    if (used == text.size() && std::isfinite(v)) return v;
  } catch (const std::exception&) {
  }
  fail(w, column, "'" + text + "' is not a finite number");
}

}  // namespace

namespace {

int find_column(const std::vector<std::string>& header, const std::string& name, const Where& w) {
  const auto it = std::find(header.begin(), header.end(), name);
  if (it == header.end()) fail(w, "", "no column '" + name + "' in the header");
  return static_cast<int>(it - header.begin());
}

bool has_column(const std::vector<std::string>& header, const std::string& name) {
  return std::find(header.begin(), header.end(), name) != header.end();
}

std::uint32_t adc_code(const Where& w, const std::string& column, const std::string& text) {
  const double code = number(w, column, text);
  if (code != std::floor(code) || code < 0.0 || code > 65535.0)
    fail(w, column, "'" + text + "' is not an ADC code 0 … 65535");
  return static_cast<std::uint32_t>(code);
}

long whole_microsteps(const Where& w, const std::string& text) {
  const double steps = number(w, "microsteps", text);
  if (steps != std::floor(steps) || std::fabs(steps) > 1e9)
    fail(w, "microsteps", "'" + text + "' is not a whole number of microsteps");
  return static_cast<long>(steps);
}

}  // namespace

namespace {
std::array<double, twin::kFingerCount> no_reference() {
  std::array<double, twin::kFingerCount> r;
  r.fill(std::numeric_limits<double>::quiet_NaN());
  return r;
}
}  // namespace

RecordedGrasp read_grasp_csv(const std::string& path, Reference reference) {
  const bool optional = reference == Reference::kOptional;
  std::ifstream in(path);
  if (!in) throw std::invalid_argument(path + ": cannot read the file");
  RecordedGrasp g;
  g.source = path;
  std::string line;
  long line_no = 0;
  std::vector<std::string> header;
  // A studio recording has a row per frame (telemetry, then its plant_truth);
  // the other logs a row per control tick.
  bool studio = false;
  int col_time = -1, col_steps = -1, col_kind = -1;
  std::array<int, twin::kFingerCount> col_adc{-1, -1, -1}, col_ref{-1, -1, -1};
  double last_time = -1.0;
  bool pending = false;  // studio: a telemetry row waiting for its plant_truth
  long pending_time_us = 0;
  twin::TwinSample sample;
  long telemetry_rows = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    const std::vector<std::string> cells = split_csv(line);
    const Where w{path, line_no};
    if (header.empty()) {
      header = cells;
      studio = has_column(header, "kind") && has_column(header, "time_us");
      col_time = find_column(header, studio ? "time_us" : "time_s", w);
      col_steps = find_column(header, "microsteps", w);
      if (studio) col_kind = find_column(header, "kind", w);
      for (int i = 0; i < twin::kFingerCount; ++i) {
        const auto f = static_cast<std::size_t>(i);
        // The studio numbers fingers from 0 and puts the truth under t0_ … t2_.
        const std::string k = std::to_string(studio ? i : i + 1);
        col_adc[f] = find_column(header, "f" + k + "_adc_code", w);
        const std::string ref = (studio ? "t" : "f") + k + "_reference_force_n";
        col_ref[f] = optional && !has_column(header, ref) ? -1 : find_column(header, ref, w);
      }
      continue;
    }
    if (cells.size() != header.size()) {
      fail(
          w, "",
          std::to_string(cells.size()) + " cells, the header has " + std::to_string(header.size()));
    }
    const auto cell = [&](int c) -> const std::string& {
      return cells[static_cast<std::size_t>(c)];
    };
    if (studio) {
      const std::string& kind = cell(col_kind);
      if (kind == "telemetry") {
        ++telemetry_rows;
        const double t_us = number(w, "time_us", cell(col_time));
        if (pending && optional) {
          // No plant_truth (a real board): the telemetry alone.
          g.run.samples.push_back(sample);
          g.reference_force_n.push_back(no_reference());
        } else if (pending && g.run.samples.empty()) {
          break;  // no reference at all: said below
        } else if (pending) {
          fail(w, "kind", "the telemetry before this row has no plant_truth (a lost frame?)");
        }
        sample = twin::TwinSample{};
        sample.time_s = 1e-6 * t_us;
        if (!(sample.time_s > last_time)) fail(w, "time_us", "time does not increase");
        // The sensing runs once per 1 ms control tick: it needs every tick.
        if (last_time >= 0.0 && std::fabs(sample.time_s - last_time - 1e-3) > 1e-6) {
          fail(w, "time_us",
               "telemetry " + std::to_string(std::lround(1e6 * (sample.time_s - last_time))) +
                   " µs after the last: calibration needs a frame every 1 ms control tick "
                   "(record with telemetry every 1 tick)");
        }
        last_time = sample.time_s;
        sample.microsteps = whole_microsteps(w, cell(col_steps));
        for (int i = 0; i < twin::kFingerCount; ++i) {
          const auto f = static_cast<std::size_t>(i);
          sample.fingers[f].adc_code =
              adc_code(w, "f" + std::to_string(i) + "_adc_code", cell(col_adc[f]));
        }
        pending = true;
        pending_time_us = std::lround(t_us);
      } else if (kind == "plant_truth" && pending) {
        if (std::lround(number(w, "time_us", cell(col_time))) != pending_time_us)
          fail(w, "time_us", "a plant_truth row whose time is not its telemetry's");
        std::array<double, twin::kFingerCount> ref{};
        for (int i = 0; i < twin::kFingerCount; ++i) {
          const auto f = static_cast<std::size_t>(i);
          ref[f] = col_ref[f] < 0 ? std::numeric_limits<double>::quiet_NaN()
                                  : number(w, "t" + std::to_string(i) + "_reference_force_n",
                                           cell(col_ref[f]));
        }
        g.run.samples.push_back(sample);
        g.reference_force_n.push_back(ref);
        pending = false;
      }
      continue;  // events and the rest carry nothing the fit uses
    }
    twin::TwinSample s;
    s.time_s = number(w, "time_s", cell(col_time));
    if (!(s.time_s > last_time)) fail(w, "time_s", "time does not increase");
    last_time = s.time_s;
    s.microsteps = whole_microsteps(w, cell(col_steps));
    std::array<double, twin::kFingerCount> ref{};
    for (int i = 0; i < twin::kFingerCount; ++i) {
      const auto f = static_cast<std::size_t>(i);
      const std::string name = "f" + std::to_string(i + 1) + "_";
      s.fingers[f].adc_code = adc_code(w, name + "adc_code", cell(col_adc[f]));
      ref[f] = col_ref[f] < 0 ? std::numeric_limits<double>::quiet_NaN()
                              : number(w, name + "reference_force_n", cell(col_ref[f]));
    }
    g.run.samples.push_back(s);
    g.reference_force_n.push_back(ref);
  }
  if (header.empty()) throw std::invalid_argument(path + ": empty file, no header");
  if (optional && pending) {
    g.run.samples.push_back(sample);
    g.reference_force_n.push_back(no_reference());
  }
  if (!optional && studio && telemetry_rows > 0 && g.run.samples.empty()) {
    throw std::invalid_argument(path +
                                ": telemetry but no plant_truth rows, so no reference force (a "
                                "real board's recording needs the object's force sensor logged "
                                "as fK_reference_force_n, see docs/calibration.md)");
  }
  if (g.run.samples.size() < 10)
    throw std::invalid_argument(path + ": " + std::to_string(g.run.samples.size()) +
                                " samples, expected a whole grasp");
  return g;
}

RecordedGrasp recorded_grasp(const twin::GraspRun& run, const std::string& source) {
  RecordedGrasp g;
  g.source = source;
  for (const twin::TwinSample& in : run.samples) {
    twin::TwinSample s;
    s.time_s = in.time_s;
    s.microsteps = in.microsteps;
    std::array<double, twin::kFingerCount> ref{};
    for (std::size_t i = 0; i < twin::kFingerCount; ++i) {
      s.fingers[i].adc_code = in.fingers[i].adc_code;
      ref[i] = in.fingers[i].reference_force_n;
    }
    g.run.samples.push_back(s);
    g.reference_force_n.push_back(ref);
  }
  return g;
}

namespace {

struct Pass {
  double sum_r = 0.0, sum_f = 0.0;  // the fit: Σ F_ref / Σ F̂
  double sum_rf = 0.0, sum_ff = 0.0, sum_rr = 0.0;
  double sq_residual = 0.0, rel = 0.0;
  long n = 0;
  std::vector<double> finger_factors;  // Σ F_ref / Σ F̂ per grasp and finger
  // Per finger over all grasps, and its per-grasp ratios (fit_finger_factors).
  std::array<double, twin::kFingerCount> finger_sum_r{}, finger_sum_f{};
  std::array<std::vector<double>, twin::kFingerCount> finger_ratios;
};

// Standard error of the mean of per-finger factors (0 for fewer than two).
double mean_stderr(const std::vector<double>& factors) {
  const double m = static_cast<double>(factors.size());
  if (m < 2.0) return 0.0;
  double mean = 0.0, var = 0.0;
  for (double a : factors) mean += a / m;
  for (double a : factors) var += (a - mean) * (a - mean) / (m - 1.0);
  return std::sqrt(var / m);
}

// One estimate of every grasp with `tables`.
Pass estimate_all(const sensing::SensingTables& tables, const std::vector<RecordedGrasp>& grasps) {
  Pass p;
  for (const RecordedGrasp& g : grasps) {
    const experiment::GraspEstimates est = experiment::estimate_grasp(tables, g.run);
    for (int i = 0; i < twin::kFingerCount; ++i) {
      const auto f = static_cast<std::size_t>(i);
      double peak = 0.0;
      for (const auto& r : g.reference_force_n) peak = std::max(peak, r[f]);
      double rf = 0.0, ff = 0.0, r_sum = 0.0, f_sum = 0.0;
      for (std::size_t k = 0; k < g.run.samples.size(); ++k) {
        const double ref = g.reference_force_n[k][f];
        const experiment::EstimateSample& e = est[k][f];
        // The experiment's sample rule: reference above 5 % of its peak, in contact.
        if (!(ref > 0.05 * peak) || !e.contact) continue;
        const double fh = e.model.force_n;
        rf += ref * fh;
        ff += fh * fh;
        r_sum += ref;
        f_sum += fh;
        p.sum_rr += ref * ref;
        p.sq_residual += (ref - fh) * (ref - fh);
        p.rel += std::fabs(fh - ref) / ref;
        ++p.n;
      }
      p.sum_rf += rf;
      p.sum_ff += ff;
      p.sum_r += r_sum;
      p.sum_f += f_sum;
      p.finger_sum_r[f] += r_sum;
      p.finger_sum_f[f] += f_sum;
      if (f_sum > 0.0) {
        p.finger_factors.push_back(r_sum / f_sum);
        p.finger_ratios[f].push_back(r_sum / f_sum);
      }
    }
  }
  return p;
}

// fit_finger_factors on a pass already estimated with `tables`.
void finger_factors_from(const Pass& pass, const sensing::SensingTables& tables, std::size_t grasps,
                         ModulusFit* fit) {
  if (grasps < 2) {
    throw std::invalid_argument(
        "per-finger calibration: " + std::to_string(grasps) +
        " grasp given, expected at least two (one gives no standard error of a finger's factor)");
  }
  for (std::size_t f = 0; f < twin::kFingerCount; ++f) {
    if (!(pass.finger_sum_f[f] > 0.0)) {
      throw std::invalid_argument("per-finger calibration: finger " + std::to_string(f + 1) +
                                  " has no samples in contact with a reference force");
    }
    // The factor the tables already read this finger with.
    const double base = 1.0 + static_cast<double>(tables.finger_force_correction[f]);
    const double factor = base * pass.finger_sum_r[f] / pass.finger_sum_f[f];
    if (!(factor >= 0.5 && factor <= 2.0)) {
      throw std::invalid_argument("per-finger calibration: finger " + std::to_string(f + 1) +
                                  "'s modulus factor " + std::to_string(factor) +
                                  " is outside 0.5 ... 2 (expected a few per cent from 1): its "
                                  "logs are not of this gripper's finger");
    }
    fit->finger_modulus_factors[f] = factor;
    fit->finger_modulus_factors_stderr[f] = base * mean_stderr(pass.finger_ratios[f]);
  }
  fit->per_finger_fitted = true;
}

}  // namespace

namespace {

// Σ (F_ref − a·F̂)² at the best a for this pass (a = Σ F_ref / Σ F̂, the fit's
// own rule).
double scaled_residual(const Pass& p) {
  const double a = p.sum_f > 0.0 ? p.sum_r / p.sum_f : 1.0;
  return p.sum_rr - 2.0 * a * p.sum_rf + a * a * p.sum_ff;
}

void require_samples(const Pass& pass) {
  if (pass.n < 50 || pass.sum_ff <= 0.0) {
    throw std::invalid_argument("calibration: " + std::to_string(pass.n) +
                                " samples in contact above 5 % of the reference peak, "
                                "expected at least 50 (grasps without contact?)");
  }
}

// Golden-section search of the pulley radius factor on [lo, hi] for the
// least scaled residual, to 2·10⁻⁴ in the factor.
double search_pulley_factor(const sensing::SensingTables& tables,
                            const std::vector<RecordedGrasp>& grasps, double lo, double hi) {
  const double ratio = 0.5 * (std::sqrt(5.0) - 1.0);
  auto cost = [&](double b) {
    return scaled_residual(estimate_all(sensing::with_pulley_radius_factor(tables, b), grasps));
  };
  double x1 = hi - ratio * (hi - lo), x2 = lo + ratio * (hi - lo);
  double c1 = cost(x1), c2 = cost(x2);
  while (hi - lo > 2e-4) {
    if (c1 <= c2) {
      hi = x2;
      x2 = x1;
      c2 = c1;
      x1 = hi - ratio * (hi - lo);
      c1 = cost(x1);
    } else {
      lo = x1;
      x1 = x2;
      c1 = c2;
      x2 = lo + ratio * (hi - lo);
      c2 = cost(x2);
    }
  }
  return c1 <= c2 ? x1 : x2;
}

// Standard error of the pulley factor from the residual's curvature about
// the fit, 2·R_min / ((m − 2)·R''), with m the finger grasps: the samples of
// one finger's grasp are correlated in time, so each grasp counts as one
// observation, not its hundreds of ticks. R'' by central differences over
// ±1 %, wide enough to step over the estimate's discrete jumps.
double pulley_stderr(const sensing::SensingTables& tables, const std::vector<RecordedGrasp>& grasps,
                     double pulley) {
  const double h = 0.01;
  const Pass mid = estimate_all(sensing::with_pulley_radius_factor(tables, pulley), grasps);
  const double r0 = scaled_residual(mid);
  const double rm =
      scaled_residual(estimate_all(sensing::with_pulley_radius_factor(tables, pulley - h), grasps));
  const double rp =
      scaled_residual(estimate_all(sensing::with_pulley_radius_factor(tables, pulley + h), grasps));
  const double curvature = (rp - 2.0 * r0 + rm) / (h * h);
  const double m = static_cast<double>(mid.finger_factors.size());
  if (!(curvature > 0.0) || m < 3.0) return std::numeric_limits<double>::quiet_NaN();
  return std::sqrt(2.0 * r0 / ((m - 2.0) * curvature));
}

}  // namespace

ModulusFit fit_modulus(const model::GripperConfig& config, const std::vector<RecordedGrasp>& grasps,
                       int threads, sensing::TableOptions table_options, bool fit_pulley_radius,
                       bool fit_per_finger) {
  table_options.threads = threads;
  if (grasps.empty()) throw std::invalid_argument("calibration: no grasps given");
  ModulusFit fit;
  fit.finger_modulus_factors = config.material.finger_modulus_factors;
  model::GripperConfig current = config;
  const double e0 = config.material.youngs_modulus_mpa;
  double factor = 1.0;
  double pulley = 1.0;
  Pass pass;
  for (int it = 0; it < 5; ++it) {
    current.material.youngs_modulus_mpa = e0 * factor;
    const sensing::SensingTables tables = sensing::build_sensing_tables(current, table_options);
    if (it == 0) {
      pass = estimate_all(tables, grasps);
      require_samples(pass);
      fit.rms_residual_before_n = std::sqrt(pass.sq_residual / static_cast<double>(pass.n));
      fit.mean_rel_before = pass.rel / static_cast<double>(pass.n);
    }
    double pulley_step = 1.0;
    if (fit_pulley_radius) {
      const double found = it == 0
                               ? search_pulley_factor(tables, grasps, 0.8, 1.25)
                               : search_pulley_factor(tables, grasps, pulley * 0.97, pulley * 1.03);
      // At the search's edge the grasps do not bound the radius: no
      // silent clamp.
      if (it == 0 && (found < 0.801 || found > 1.249)) {
        throw std::invalid_argument(
            "calibration: the pulley radius factor ran to the search's edge (" +
            std::to_string(found) +
            ", searched 0.8 … 1.25): the rope's radius is more than 20 % off the config's, or "
            "these grasps do not determine it (fit the modulus alone)");
      }
      pulley_step = found / pulley;
      pulley = found;
    }
    if (it > 0 || fit_pulley_radius)
      pass = estimate_all(sensing::with_pulley_radius_factor(tables, pulley), grasps);
    require_samples(pass);
    // The ratio of the sums, not the least-squares slope Σ F_ref F̂ / Σ F̂²:
    // the estimate's own scatter would bias that slope low (errors in
    // variables); zero-mean errors in either force leave the ratio alone.
    const double step = pass.sum_r / pass.sum_f;
    fit.iterations = it + 1;
    factor *= step;
    if (std::fabs(step - 1.0) < 1e-4 && std::fabs(pulley_step - 1.0) < 5e-4) break;
  }
  // The residuals after the last scale step, from the last estimate.
  current.material.youngs_modulus_mpa = e0 * factor;
  const sensing::SensingTables tables = sensing::with_pulley_radius_factor(
      sensing::build_sensing_tables(current, table_options), pulley);
  pass = estimate_all(tables, grasps);
  fit.factor = factor;
  fit.modulus_mpa = e0 * factor;
  fit.samples = pass.n;
  fit.rms_residual_after_n = std::sqrt(pass.sq_residual / static_cast<double>(pass.n));
  fit.mean_rel_after = pass.rel / static_cast<double>(pass.n);
  // Each finger factor relative to the fit, scaled back to the config's E.
  fit.finger_factors.clear();
  for (double a : pass.finger_factors) fit.finger_factors.push_back(a * factor);
  fit.factor_stderr = mean_stderr(fit.finger_factors);
  fit.pulley_radius_fitted = fit_pulley_radius;
  fit.pulley_radius_factor = pulley;
  fit.pulley_radius_mm = config.rope.pulley_radius_mm * pulley;
  if (fit_pulley_radius) fit.pulley_radius_factor_stderr = pulley_stderr(tables, grasps, pulley);
  if (fit_per_finger) {
    finger_factors_from(pass, tables, grasps.size(), &fit);  // `pass` is these tables'
    // The residuals after every fit: the tables with each finger's factor.
    sensing::SensingTables corrected = tables;
    for (int i = 0; i < twin::kFingerCount; ++i) {
      corrected.finger_force_correction[i] =
          static_cast<float>(fit.finger_modulus_factors[static_cast<std::size_t>(i)] - 1.0);
    }
    const Pass after = estimate_all(corrected, grasps);
    fit.rms_residual_after_n = std::sqrt(after.sq_residual / static_cast<double>(after.n));
    fit.mean_rel_after = after.rel / static_cast<double>(after.n);
  }
  return fit;
}

namespace {

bool has_reference(const std::vector<RecordedGrasp>& grasps) {
  for (const RecordedGrasp& g : grasps) {
    if (g.reference_force_n.size() != g.run.samples.size()) return false;
    for (const auto& r : g.reference_force_n)
      for (double v : r)
        if (!std::isfinite(v)) return false;
  }
  return true;
}

// Every finger's last object estimate while in contact, per grasp; throws
// std::invalid_argument if no finger has one.
std::vector<sensing::ObjectEstimate> object_estimates(const sensing::SensingTables& tables,
                                                      const std::vector<RecordedGrasp>& grasps) {
  std::vector<sensing::ObjectEstimate> out;
  for (const RecordedGrasp& g : grasps) {
    const experiment::GraspEstimates est = experiment::estimate_grasp(tables, g.run);
    for (int i = 0; i < twin::kFingerCount; ++i) {
      const auto f = static_cast<std::size_t>(i);
      for (std::size_t k = est.size(); k-- > 0;) {
        if (est[k][f].contact && est[k][f].object.levels > 0) {
          out.push_back(est[k][f].object);
          break;
        }
      }
    }
  }
  if (out.empty()) {
    throw std::invalid_argument(
        "calibration: no finger of the " + std::to_string(grasps.size()) +
        " grasps has an object estimate: each grasp must hold still in contact for a while "
        "(docs/sensing.md §7)");
  }
  return out;
}

}  // namespace

namespace {

// The reference-free fits' inputs: a known property of the object and at
// least one grasp.
void check_reference_free_inputs(const std::vector<RecordedGrasp>& grasps, double value,
                                 const char* property, const char* unit) {
  if (!(value > 0.0) || !std::isfinite(value)) {
    throw std::invalid_argument(std::string("calibration: object ") + property + " " +
                                std::to_string(value) + " " + unit +
                                ": expected a positive, finite " + property);
  }
  if (grasps.empty()) throw std::invalid_argument("calibration: no grasps given");
}

}  // namespace

ModulusFit fit_modulus_known_stiffness(const model::GripperConfig& config,
                                       const std::vector<RecordedGrasp>& grasps,
                                       double object_stiffness_n_per_mm, int threads,
                                       sensing::TableOptions table_options) {
  check_reference_free_inputs(grasps, object_stiffness_n_per_mm, "stiffness", "N/mm");
  table_options.threads = threads;
  const double k = object_stiffness_n_per_mm;
  const double e0 = config.material.youngs_modulus_mpa;
  model::GripperConfig current = config;
  ModulusFit fit;
  double factor = 1.0;
  std::vector<sensing::ObjectEstimate> estimates;
  sensing::ObjectEstimate combined;
  sensing::SensingTables config_tables;  // the first iteration's, for the residual check
  for (int it = 0; it < 5; ++it) {
    current.material.youngs_modulus_mpa = e0 * factor;
    const sensing::SensingTables tables = sensing::build_sensing_tables(current, table_options);
    if (it == 0) config_tables = tables;
    estimates = object_estimates(tables, grasps);
    combined =
        sensing::combine_object_estimates(estimates.data(), static_cast<int>(estimates.size()));
    if (sensing::object_stiffness_n_per_mm(combined) == 0.0f) {
      throw std::invalid_argument(
          "calibration: the object reads as rigid (compliance " +
          std::to_string(combined.compliance_mm_per_n) + " ± " +
          std::to_string(combined.sigma_mm_per_n) +
          " mm/N): a known stiffness calibrates only with an object that clearly gives way "
          "(2-5 N/mm, docs/calibration.md)");
    }
    const double step = static_cast<double>(combined.compliance_mm_per_n) * k;
    fit.iterations = it + 1;
    factor *= step;
    if (!(factor > 0.1 && factor < 10.0)) {
      throw std::invalid_argument(
          "calibration: the modulus factor came out at " + std::to_string(factor) +
          ", outside 0.1 … 10: is the object's stiffness " + std::to_string(k) + " N/mm right?");
    }
    if (std::fabs(step - 1.0) < 1e-3) break;
  }
  fit.factor = factor;
  fit.modulus_mpa = e0 * factor;
  fit.pulley_radius_mm = config.rope.pulley_radius_mm;
  fit.object_stiffness_n_per_mm = k;
  fit.samples = static_cast<long>(estimates.size());
  // Per finger and grasp, from the last tables (at the E before the last step).
  const double scale = factor / (static_cast<double>(combined.compliance_mm_per_n) * k);
  fit.finger_factors.clear();
  for (const sensing::ObjectEstimate& e : estimates)
    fit.finger_factors.push_back(scale * static_cast<double>(e.compliance_mm_per_n) * k);
  fit.factor_stderr = std::max(scale * static_cast<double>(combined.sigma_mm_per_n) * k,
                               mean_stderr(fit.finger_factors));
  fit.rms_residual_before_n = fit.rms_residual_after_n = std::numeric_limits<double>::quiet_NaN();
  fit.mean_rel_before = fit.mean_rel_after = std::numeric_limits<double>::quiet_NaN();
  if (has_reference(grasps)) {
    // A check, where the logs happen to carry a reference force.
    const Pass before = estimate_all(config_tables, grasps);
    current.material.youngs_modulus_mpa = fit.modulus_mpa;
    const Pass after = estimate_all(sensing::build_sensing_tables(current, table_options), grasps);
    if (before.n > 0 && after.n > 0) {
      fit.rms_residual_before_n = std::sqrt(before.sq_residual / static_cast<double>(before.n));
      fit.mean_rel_before = before.rel / static_cast<double>(before.n);
      fit.rms_residual_after_n = std::sqrt(after.sq_residual / static_cast<double>(after.n));
      fit.mean_rel_after = after.rel / static_cast<double>(after.n);
    }
  }
  return fit;
}

ModulusFit fit_pulley_known_diameter(const model::GripperConfig& config,
                                     const std::vector<RecordedGrasp>& grasps,
                                     double object_diameter_mm, int threads,
                                     sensing::TableOptions table_options) {
  check_reference_free_inputs(grasps, object_diameter_mm, "diameter", "mm");
  table_options.threads = threads;
  table_options.table_diameter_mm = object_diameter_mm;
  sensing::SensingTables tables;
  try {
    tables = sensing::build_sensing_tables(config, table_options);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("calibration: object diameter: ") + e.what());
  }
  std::vector<sensing::ObjectEstimate> estimates;
  const auto combined_at = [&](double b) {
    estimates = object_estimates(sensing::with_pulley_radius_factor(tables, b), grasps);
    return sensing::combine_object_estimates(estimates.data(), static_cast<int>(estimates.size()));
  };
  double lo = 0.8, hi = 1.25;
  const double c_lo = combined_at(lo).compliance_mm_per_n;
  const double c_hi = combined_at(hi).compliance_mm_per_n;
  // A rope radius larger than the tables are read through brings the rope's
  // levels late: more turn per level, a positive compliance. C falls with b.
  if (!(c_lo > 0.0 && c_hi < 0.0)) {
    throw std::invalid_argument(
        "calibration: the rigid object's compliance does not cross zero for a pulley radius "
        "factor in 0.8 … 1.25 (" +
        std::to_string(c_lo) + " … " + std::to_string(c_hi) + " mm/N): is the object rigid and " +
        std::to_string(object_diameter_mm) + " mm across?");
  }
  while (hi - lo > 1e-4) {
    const double mid = 0.5 * (lo + hi);
    (combined_at(mid).compliance_mm_per_n > 0.0 ? lo : hi) = mid;
  }
  const double b = 0.5 * (lo + hi);
  const sensing::ObjectEstimate at_b = combined_at(b);
  // The fingers' compliances at b, before the slope's probes replace them.
  std::vector<double> per_finger;
  for (const sensing::ObjectEstimate& e : estimates)
    per_finger.push_back(static_cast<double>(e.compliance_mm_per_n));
  ModulusFit fit;
  fit.modulus_fitted = false;
  fit.factor = 1.0;
  fit.modulus_mpa = config.material.youngs_modulus_mpa;
  fit.object_diameter_mm = object_diameter_mm;
  fit.samples = static_cast<long>(per_finger.size());
  fit.iterations = 1;
  // The slope over ±1 %, and C's error: the larger of its scatter and the
  // spread of the fingers' estimates.
  const double h = 0.01;
  const double slope =  // −dC/db: C falls with b
      (combined_at(b - h).compliance_mm_per_n - combined_at(b + h).compliance_mm_per_n) / (2.0 * h);
  const double sigma_c =
      std::max(static_cast<double>(at_b.sigma_mm_per_n), mean_stderr(per_finger));
  fit.pulley_radius_fitted = true;
  fit.pulley_radius_factor = b;
  fit.pulley_radius_mm = config.rope.pulley_radius_mm * b;
  fit.pulley_radius_factor_stderr =
      slope > 0.0 ? sigma_c / slope : std::numeric_limits<double>::quiet_NaN();
  fit.rms_residual_before_n = fit.rms_residual_after_n = std::numeric_limits<double>::quiet_NaN();
  fit.mean_rel_before = fit.mean_rel_after = std::numeric_limits<double>::quiet_NaN();
  return fit;
}

std::string describe_fit(const ModulusFit& fit, const model::GripperConfig& config,
                         std::size_t grasps) {
  std::ostringstream out;
  char line[320];
  if (fit.object_diameter_mm > 0.0) {
    std::snprintf(line, sizeof line,
                  "ropegrip calibrate: %s, %zu grasps of a rigid %g mm object, %ld finger "
                  "estimates of its compliance (reference-free)\n",
                  config.source.c_str(), grasps, fit.object_diameter_mm, fit.samples);
  } else if (fit.object_stiffness_n_per_mm > 0.0) {
    std::snprintf(line, sizeof line,
                  "ropegrip calibrate: %s, %zu grasps of a %g N/mm object, %ld finger estimates "
                  "of its compliance (reference-free)\n",
                  config.source.c_str(), grasps, fit.object_stiffness_n_per_mm, fit.samples);
  } else {
    std::snprintf(line, sizeof line,
                  "ropegrip calibrate: %s, %zu grasps, %ld samples (reference above 5 %% of its "
                  "peak)\n",
                  config.source.c_str(), grasps, fit.samples);
  }
  out << line;
  if (fit.modulus_fitted) {
    std::snprintf(line, sizeof line,
                  "TPU modulus: %.3f MPa -> %.3f MPa (factor %.4f, standard error %.4f, %d "
                  "iterations)\n",
                  config.material.youngs_modulus_mpa, fit.modulus_mpa, fit.factor,
                  fit.factor_stderr, fit.iterations);
    out << line << "per finger and grasp:";
    for (double a : fit.finger_factors) {
      std::snprintf(line, sizeof line, " %.4f", a);
      out << line;
    }
    out << "\n";
    if (fit.per_finger_fitted) {
      out << "each finger's modulus over it (one gripper, --per-finger):";
      for (std::size_t f = 0; f < twin::kFingerCount; ++f) {
        std::snprintf(line, sizeof line, " %zu: %.4f -> %.4f +- %.4f", f + 1,
                      config.material.finger_modulus_factors[f], fit.finger_modulus_factors[f],
                      fit.finger_modulus_factors_stderr[f]);
        out << line;
      }
      out << "\n";
    }
  } else {
    std::snprintf(line, sizeof line,
                  "TPU modulus: %.3f MPa, not fitted (a rigid object's shape says nothing of E: "
                  "use a reference force or --object-stiffness-n-per-mm)\n",
                  config.material.youngs_modulus_mpa);
    out << line;
  }
  if (std::isfinite(fit.rms_residual_before_n)) {
    std::snprintf(line, sizeof line,
                  "reference - model estimate: RMS %.3f N -> %.3f N, mean relative %.2f %% -> "
                  "%.2f %%\n",
                  fit.rms_residual_before_n, fit.rms_residual_after_n, 100.0 * fit.mean_rel_before,
                  100.0 * fit.mean_rel_after);
    out << line;
  } else {
    out << (fit.object_diameter_mm > 0.0
                ? "no force residuals: this fit uses no reference force\n"
                : "no reference force in the logs: no residuals to show\n");
  }
  if (fit.pulley_radius_fitted) {
    std::snprintf(line, sizeof line,
                  "pulley radius (the rope's effective radius): %.4f mm -> %.4f mm (factor %.4f, "
                  "standard error %.4f)\n",
                  config.rope.pulley_radius_mm, fit.pulley_radius_mm, fit.pulley_radius_factor,
                  fit.pulley_radius_factor_stderr);
    out << line;
  } else {
    out << "pulley radius: as in the config (not fitted; --fit-pulley-radius fits it)\n";
  }
  out << "sensor offsets need no fit (each grasp's free baseline removes them); rope slack is "
         "taken up by the rope's spring (docs/calibration.md)\n";
  return out.str();
}

std::string calibrated_config_text(const std::string& config_text, const std::string& source,
                                   const ModulusFit& fit) {
  char value[64];
  std::snprintf(value, sizeof value, "%.4f", fit.modulus_mpa);
  char note[256];
  if (fit.object_stiffness_n_per_mm > 0.0) {
    std::snprintf(note, sizeof note,
                  "# Calibrated by `ropegrip calibrate --object-stiffness-n-per-mm %g` from %zu "
                  "finger grasps: %.4f x the previous value, standard error %.4f.",
                  fit.object_stiffness_n_per_mm, fit.finger_factors.size(), fit.factor,
                  fit.factor_stderr);
  } else {
    std::snprintf(note, sizeof note,
                  "# Calibrated by `ropegrip calibrate` from %zu finger grasps (%ld samples): "
                  "%.4f x the previous value, standard error %.4f.",
                  fit.finger_factors.size(), fit.samples, fit.factor, fit.factor_stderr);
  }
  // Each value replaced where it stands (docs/calibration.md): the user's
  // layout and comments are kept.
  std::vector<model::ConfigEdit> edits;
  if (fit.modulus_fitted) edits.push_back({"material.youngs_modulus_mpa", value, note});
  if (fit.per_finger_fitted) {
    char factors[128];
    std::snprintf(factors, sizeof factors, "[%.4f, %.4f, %.4f]", fit.finger_modulus_factors[0],
                  fit.finger_modulus_factors[1], fit.finger_modulus_factors[2]);
    char factors_note[256];
    std::snprintf(factors_note, sizeof factors_note,
                  "# Calibrated by `ropegrip calibrate --per-finger`: standard errors %.4f, %.4f, "
                  "%.4f.",
                  fit.finger_modulus_factors_stderr[0], fit.finger_modulus_factors_stderr[1],
                  fit.finger_modulus_factors_stderr[2]);
    edits.push_back({"material.finger_modulus_factors", factors, factors_note});
  }
  char radius[64];
  std::snprintf(radius, sizeof radius, "%.4f", fit.pulley_radius_mm);
  if (fit.pulley_radius_fitted) {
    char radius_note[256];
    std::snprintf(radius_note, sizeof radius_note,
                  "# Calibrated by `ropegrip calibrate %s`: %.4f x the previous value, standard "
                  "error %.4f.",
                  fit.object_diameter_mm > 0.0 ? "--object-diameter-mm" : "--fit-pulley-radius",
                  fit.pulley_radius_factor, fit.pulley_radius_factor_stderr);
    edits.push_back({"rope.pulley_radius_mm", radius, radius_note});
  }
  std::string text;
  try {
    text = model::edit_config_text(config_text, source, edits);
  } catch (const model::ConfigError& e) {
    throw std::invalid_argument(e.what());
  }

  const model::GripperConfig check = model::parse_gripper_config(text, source + " (calibrated)");
  if (fit.modulus_fitted && std::fabs(check.material.youngs_modulus_mpa - std::stod(value)) > 1e-9)
    throw std::logic_error("calibrated config: the modulus did not round-trip");
  if (fit.pulley_radius_fitted && std::fabs(check.rope.pulley_radius_mm - std::stod(radius)) > 1e-9)
    throw std::logic_error("calibrated config: the pulley radius did not round-trip");
  for (std::size_t f = 0; fit.per_finger_fitted && f < twin::kFingerCount; ++f) {
    if (std::fabs(check.material.finger_modulus_factors[f] - fit.finger_modulus_factors[f]) >
        0.6e-4)
      throw std::logic_error("calibrated config: the finger modulus factors did not round-trip");
  }
  return text;
}

void fit_finger_factors(const sensing::SensingTables& tables,
                        const std::vector<RecordedGrasp>& grasps, ModulusFit* fit) {
  finger_factors_from(estimate_all(tables, grasps), tables, grasps.size(), fit);
}

CalibratedExperiment calibrate_experiment(const model::GripperConfig& config,
                                          const experiment::ExperimentOptions& o,
                                          const experiment::ExperimentResult& uncalibrated) {
  if (o.table_diameter_mm > 0.0) {
    // Its tables are the config's own (the firmware's): a rescored
    // experiment on other tables would compare unlike things.
    throw std::invalid_argument(
        "calibrate_experiment: the experiment's table diameter (" +
        std::to_string(o.table_diameter_mm) +
        " mm) must be left at the default: the calibration builds its tables for the config");
  }
  const auto start = std::chrono::steady_clock::now();
  CalibratedExperiment out;
  // The twin as the experiment ran it (the same overrides).
  model::GripperConfig twin_config = config;
  if (o.final_force_n > 0.0) twin_config.grasp.final_force_n = o.final_force_n;
  if (o.noise_lsb >= 0.0) twin_config.sensor.noise_lsb = o.noise_lsb;
  std::vector<RecordedGrasp> grasps;
  std::uint64_t k = 0;
  for (double d : out.calibration_diameters_mm) {
    for (int node : out.calibration_nodes) {
      twin::GraspCase g;
      g.diameter_mm = d;
      g.contact_node = node;
      g.seed = o.seed * 1000003ull + 500000ull + k++;  // not one of the experiment's draws
      if (o.one_gripper) g.gripper_seed = experiment::gripper_seed(o.seed);
      g.modulus_error = o.modulus_error;
      g.pulley_radius_error = o.pulley_radius_error;
      g.object_stiffness_n_per_mm = o.object_stiffness_n_per_mm;
      grasps.push_back(recorded_grasp(
          twin::simulate_grasp(twin_config, g),
          "calibration grasp D" + std::to_string(d) + " node " + std::to_string(node)));
    }
  }
  // One gripper: each finger's own modulus too (the grasps share its fingers).
  out.fit =
      fit_modulus(twin_config, grasps, o.threads, {}, o.calibrate_pulley_radius, o.one_gripper);
  model::GripperConfig calibrated = twin_config;
  calibrated.material.youngs_modulus_mpa = out.fit.modulus_mpa;
  calibrated.rope.pulley_radius_mm = out.fit.pulley_radius_mm;
  sensing::TableOptions options;
  options.threads = o.threads;
  calibrated.material.finger_modulus_factors = out.fit.finger_modulus_factors;
  const sensing::SensingTables tables = sensing::build_sensing_tables(calibrated, options);
  for (const experiment::CaseResult& c : uncalibrated.cases) {
    const experiment::GraspEstimates est = experiment::estimate_grasp(tables, c.run);
    experiment::ScoreSums paper, model, paper_average, model_average;
    experiment::score_grasp(tables, c.run, est, &paper, &model, &paper_average, &model_average);
    out.paper.push_back(paper);
    out.model.push_back(model);
    out.paper_overall.add(paper);
    out.model_overall.add(model);
    out.paper_average.push_back(paper_average);
    out.model_average.push_back(model_average);
    out.paper_average_overall.add(paper_average);
    out.model_average_overall.add(model_average);
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

}  // namespace ropegrip::calibration
