#include "ropegrip/sensing/offline/table_generator.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <type_traits>

#include "ropegrip/model/angles.hpp"
#include "ropegrip/model/drive_train.hpp"
#include "ropegrip/model/finger_model.hpp"
#include "ropegrip/model/sensing_map.hpp"
#include "ropegrip/twin/gripper_twin.hpp"

namespace ropegrip::sensing {
namespace {

// One closing of the nominal finger onto the table's circle, sampled finely.
struct ResponseSample {
  double angle_rad = 0.0;
  double counts = 0.0;  // rope change in ADC counts, unquantised
  double force_n = 0.0;
  double position_s_mm = 0.0;
  double lever_mm = 0.0;  // pivot to the contact force's line
  bool in_contact = false;
};

struct ColumnRun {
  double s_mm = 0.0;
  bool valid = false;
  std::vector<ResponseSample> samples;
};

model::GripperConfig nominal_config(const model::GripperConfig& config, int elements_per_segment) {
  // The design itself: no hidden spread, no sensor noise (the estimator's
  // world, not the twin's).
  model::GripperConfig c = config;
  c.twin.modulus_spread = 0.0;
  c.twin.pivot_spread_mm = 0.0;
  c.twin.sensor_offset_spread_counts = 0.0;
  c.twin.reference_noise_n = 0.0;
  c.sensor.noise_lsb = 0.0;
  // The nominal finger at the config's E: each finger's own modulus is the
  // tables' force correction, not in their responses (else finger 1's
  // factor would be counted twice, and the others' against it).
  c.material.finger_modulus_factors = {1.0, 1.0, 1.0};
  if (elements_per_segment > 0) c.twin.mesh = model::MeshRefinement::uniform(elements_per_segment);
  return c;
}

ColumnRun run_column(const model::GripperConfig& nominal, double diameter_mm, double s_mm,
                     double max_force_n, double counts_per_mm) {
  ColumnRun run;
  run.s_mm = s_mm;
  twin::GraspCase grasp;
  grasp.diameter_mm = diameter_mm;
  grasp.contact_s_mm = s_mm;
  grasp.friction_coefficient = 0.0;
  std::unique_ptr<twin::GripperTwin> twin;
  try {
    twin = std::make_unique<twin::GripperTwin>(nominal, grasp);
  } catch (const std::invalid_argument&) {
    return run;  // the table's circle cannot touch here (out of reach, palm …)
  }
  const double steps_per_mm = model::microsteps_per_mm(nominal.drive);
  const double contact_input_mm = twin->placement().contact_travel_mm + nominal.drive.backlash_mm;
  long microsteps = static_cast<long>(std::floor((contact_input_mm - 0.05) * steps_per_mm));
  const long last = static_cast<long>(std::floor(nominal.linkage.max_travel_mm * steps_per_mm));
  twin->step(0.0, 0);
  double t = 0.0;
  while (microsteps < last) {
    const twin::TwinSample* s = nullptr;
    try {
      s = &twin->step(t, microsteps);
    } catch (const std::runtime_error&) {
      break;  // no equilibrium beyond here: the column ends
    }
    const twin::FingerSample& f = s->fingers[0];
    run.samples.push_back(ResponseSample{f.angle_rad, counts_per_mm * f.rope_change_mm,
                                         f.true_force_n, f.true_position_s_mm, f.force_lever_mm,
                                         f.in_contact});
    if (f.true_force_n >= max_force_n) break;
    // Fine steps near first contact, where the location is decided.
    microsteps += f.true_force_n < 1.0 ? 2 : 6;
    t += 1e-3;
  }
  run.valid = run.samples.size() > 2 && run.samples.back().force_n >= 0.5 * max_force_n;
  return run;
}

// The first crossings of `level` by sign·counts, interpolated between samples.
bool crossing(const std::vector<ResponseSample>& samples, size_t first, int sign, double level,
              size_t* at, ResponseSample* out) {
  for (size_t i = std::max<size_t>(first, 1); i < samples.size(); ++i) {
    const double m1 = sign * samples[i].counts;
    if (m1 < level) continue;
    const ResponseSample& a = samples[i - 1];
    const ResponseSample& b = samples[i];
    const double m0 = sign * a.counts;
    const double u = m1 > m0 ? std::clamp((level - m0) / (m1 - m0), 0.0, 1.0) : 1.0;
    out->angle_rad = a.angle_rad + u * (b.angle_rad - a.angle_rad);
    out->force_n = a.force_n + u * (b.force_n - a.force_n);
    const double la = a.in_contact ? a.lever_mm : b.lever_mm;
    out->lever_mm = la + u * (b.lever_mm - la);
    const double pa = a.in_contact ? a.position_s_mm : b.position_s_mm;
    out->position_s_mm = pa + u * (b.position_s_mm - pa);
    *at = i;
    return true;
  }
  return false;
}

std::int16_t to_fixed(double value, float scale, const char* what, size_t column, int level) {
  const double q = std::round(value / scale);
  if (!(q >= -32767.0 && q <= 32767.0)) {
    throw std::runtime_error(
        std::string("sensing table: ") + what + " " + std::to_string(value) + " at column " +
        std::to_string(column) + ", level " + std::to_string(level) +
        ": expected |value| <= " + std::to_string(32767.0 * scale) + " (the table's 16-bit range)");
  }
  return static_cast<std::int16_t>(q);
}

}  // namespace

SensingTables build_sensing_tables(const model::GripperConfig& config,
                                   const TableOptions& options) {
  if (!(options.table_diameter_mm > 0.0) || !std::isfinite(options.table_diameter_mm))
    throw std::invalid_argument("table diameter " + std::to_string(options.table_diameter_mm) +
                                " mm: expected a positive diameter");
  if (options.columns < 3 || options.columns > kMaxColumns)
    throw std::invalid_argument("table columns " + std::to_string(options.columns) +
                                ": expected 3 to " + std::to_string(kMaxColumns));
  if (options.levels < 3 || options.levels > kMaxLevels)
    throw std::invalid_argument("table levels " + std::to_string(options.levels) +
                                ": expected 3 to " + std::to_string(kMaxLevels));
  if (!(options.smoothing_readings >= 8.0f && options.smoothing_readings <= 10000.0f))
    throw std::invalid_argument("table smoothing " + std::to_string(options.smoothing_readings) +
                                " readings: expected 8 to 10000");
  if (config.sensor.adc_bits > 15) {
    // The MCU's codes are 16-bit words and the code difference must wrap.
    throw std::invalid_argument("sensor.adc_bits = " + std::to_string(config.sensor.adc_bits) +
                                ": the sensing tables support angle sensors of 6 to 15 bits");
  }
  if (!(options.max_force_factor >= 1.0 && options.max_force_factor <= 4.0))
    throw std::invalid_argument("table max force factor " +
                                std::to_string(options.max_force_factor) + ": expected 1 to 4");

  const model::FingerModel design = model::build_finger_model(config);
  const model::FingerGeometry& g = design.geometry;
  SensingTables t;

  // Drive and linkage (nominal pivot).
  const model::FingerLinkage linkage =
      model::finger_linkage(config.linkage, config.linkage.pivot_radius_mm);
  t.microsteps_per_mm = static_cast<float>(model::microsteps_per_mm(config.drive));
  t.backlash_mm = static_cast<float>(config.drive.backlash_mm);
  t.linkage_points = kMaxLinkagePoints;
  const double step_mm = config.linkage.max_travel_mm / (kMaxLinkagePoints - 1);
  t.linkage_travel_step_mm = static_cast<float>(step_mm);
  for (int k = 0; k < kMaxLinkagePoints; ++k) {
    t.finger_angle_rad[k] = static_cast<float>(
        model::angle_for_travel_rad(linkage, std::min(k * step_mm, config.linkage.max_travel_mm)));
  }

  // Sensor and detection: a reading's spread is the noise and the rounding.
  const double counts_per_mm = std::ldexp(1.0, config.sensor.adc_bits) /
                               model::deg_to_rad(config.sensor.range_deg) /
                               config.rope.pulley_radius_mm;
  t.counts_per_rope_mm = static_cast<float>(counts_per_mm);
  t.adc_modulus = static_cast<std::uint16_t>(1u << config.sensor.adc_bits);
  const double sigma = std::sqrt(config.sensor.noise_lsb * config.sensor.noise_lsb + 1.0 / 12.0);
  t.noise_counts = static_cast<float>(sigma);
  // Five sigma, three readings in a row: no false contact in hours of free motion.
  t.detect_threshold_counts = static_cast<float>(std::max(2.0, std::ceil(5.0 * sigma)));
  t.detect_consecutive = 3;
  t.baseline_readings = 200;
  t.completion_readings = static_cast<std::uint16_t>(
      std::max(1.0, std::round(0.05 * config.grasp.control_rate_hz)));  // 50 ms still
  t.smoothing_readings = options.smoothing_readings;

  // Paper method: the linear model at each contact node.
  const Eigen::Vector2d tip = g.nodes_mm[static_cast<size_t>(g.tip_node - 1)];
  t.tip_x_mm = static_cast<float>(tip.x());
  t.tip_y_mm = static_cast<float>(tip.y());
  const model::SensingWorkspace ws(design);
  model::LinearFrameData frame(design.frame);
  Eigen::VectorXd load = Eigen::VectorXd::Zero(design.frame.dof_count);
  const int tip_mesh = model::FingerMesh::mesh_node_of(g.tip_node);
  if (g.contact_nodes.size() > static_cast<size_t>(kMaxContactNodes))
    throw std::runtime_error("sensing table: " + std::to_string(g.contact_nodes.size()) +
                             " contact nodes, the table holds " + std::to_string(kMaxContactNodes));
  t.node_count = static_cast<std::uint8_t>(g.contact_nodes.size());
  t.prior_node_index = static_cast<std::uint8_t>(g.contact_nodes.size() / 2);
  for (size_t i = 0; i < g.contact_nodes.size(); ++i) {
    const int node = g.contact_nodes[i];
    const double s = g.contact_s_mm(node);
    const model::ContactSensitivity cs = model::contact_sensitivity(design, ws, s);
    load.setZero();
    model::add_contact_flank_force(design, s, g.contact_inward_normal, load);
    model::solve_linear(design.frame, frame, load);
    PaperNode& n = t.nodes[i];
    n.node_id = static_cast<std::int16_t>(node);
    n.s_mm = static_cast<float>(s);
    n.distance_to_tip_mm =
        static_cast<float>((g.nodes_mm[static_cast<size_t>(node - 1)] - tip).norm());
    n.k_i9_n_per_mm = static_cast<float>(cs.k_i9_n_per_mm);
    n.rope_mm_per_n = static_cast<float>(cs.c_L_mm_per_n);
    n.tip_dx_mm_per_n = static_cast<float>(cs.tip_displacement_mm_per_n.x());
    n.tip_dy_mm_per_n = static_cast<float>(cs.tip_displacement_mm_per_n.y());
    n.tip_rotation_rad_per_n =
        static_cast<float>(frame.displacement(model::dof_index(tip_mesh, 2)));
  }

  // Model method: the nominal nonlinear finger closing onto a rigid circle,
  // first contact at each column's s₀ (spread over the contact nodes' span).
  const model::GripperConfig nominal = nominal_config(config, options.elements_per_segment);
  const double max_force = options.max_force_factor * config.grasp.final_force_n;
  const double s_first = g.contact_s_mm(g.contact_nodes.front());
  const double s_last = g.contact_s_mm(g.contact_nodes.back());
  const double margin = 0.5 * (s_last - s_first) / std::max<size_t>(1, g.contact_nodes.size() - 1);
  double s_lo = std::max(0.5, s_first - margin);
  double s_hi = std::min(g.contact_flank_length_mm - 0.5, s_last + margin);
  // Spend the columns where the table's circle can touch at all.
  {
    double lo = s_hi, hi = s_lo;
    for (double s = s_lo; s <= s_hi; s += 0.25) {
      try {
        model::place_object(g, config.finger, linkage, options.table_diameter_mm, s);
        lo = std::min(lo, s);
        hi = std::max(hi, s);
      } catch (const std::invalid_argument&) {
      }
    }
    if (hi > lo) {
      s_lo = lo;
      s_hi = hi;
    }
  }
  std::vector<ColumnRun> runs(static_cast<size_t>(options.columns));
  std::atomic<size_t> next{0};
  auto work = [&] {
    for (size_t j = next++; j < runs.size(); j = next++) {
      const double s = s_lo + (s_hi - s_lo) * static_cast<double>(j) / (runs.size() - 1);
      runs[j] = run_column(nominal, options.table_diameter_mm, s, max_force, counts_per_mm);
    }
  };
  std::vector<std::thread> pool;
  for (int k = 1; k < std::max(1, options.threads); ++k) pool.emplace_back(work);
  work();
  for (std::thread& th : pool) th.join();
  runs.erase(std::remove_if(runs.begin(), runs.end(), [](const ColumnRun& r) { return !r.valid; }),
             runs.end());
  if (runs.size() < 2) {
    // The circle is an input (TableOptions::table_diameter_mm): a bad one is
    // the caller's error, not an internal one.
    char what[200];
    std::snprintf(what, sizeof what,
                  "table diameter %.1f mm: the fingers press such a circle to %.1f N at fewer "
                  "than two positions along the contact flank; expected a circle they close on",
                  options.table_diameter_mm, max_force);
    throw std::invalid_argument(what);
  }

  // The rope's sign under load, and levels common to every column: from
  // twice the detection threshold to what the median column reaches.
  std::vector<double> peaks;
  int positive = 0;
  for (const ColumnRun& r : runs) {
    positive += r.samples.back().counts > 0.0 ? 1 : -1;
  }
  const int sign = positive >= 0 ? 1 : -1;
  for (const ColumnRun& r : runs) {
    double peak = 0.0;
    for (const ResponseSample& s : r.samples) peak = std::max(peak, sign * s.counts);
    peaks.push_back(peak);
  }
  std::nth_element(peaks.begin(), peaks.begin() + static_cast<long>(peaks.size() / 2), peaks.end());
  const double top = 0.999 * peaks[peaks.size() / 2];
  const double bottom = 1.5 * t.detect_threshold_counts;
  if (!(top > 2.0 * bottom)) {
    throw std::runtime_error("sensing table: the rope signal reaches only " + std::to_string(top) +
                             " counts at " + std::to_string(max_force) +
                             " N: the sensor cannot resolve the force (blind finger)");
  }
  t.rope_sign = static_cast<std::int8_t>(sign);
  t.level_count = static_cast<std::uint8_t>(options.levels);
  for (int k = 0; k < options.levels; ++k) {
    // Geometric: equal relative steps, so the location is fitted from
    // several levels early in the force rise, where a wrong location costs
    // the most relative error.
    const double u = static_cast<double>(k) / (options.levels - 1);
    t.level_counts[k] = static_cast<float>(bottom * std::pow(top / bottom, u));
  }
  t.table_diameter_mm = static_cast<float>(options.table_diameter_mm);
  t.flank_length_mm = static_cast<float>(g.contact_flank_length_mm);
  t.column_count = static_cast<std::uint8_t>(runs.size());
  for (size_t j = 0; j < runs.size(); ++j) {
    const ColumnRun& r = runs[j];
    t.column_s_mm[j] = static_cast<float>(r.s_mm);
    {
      // The contact point on the outer surface and its normal, finger frame
      // (origin at the pivot): a turn dψ brings the object dψ·|P × n| closer.
      const Eigen::Vector2d n = g.contact_inward_normal;
      const Eigen::Vector2d p =
          g.contact_point_mm(r.s_mm) - 0.5 * config.finger.flank_thickness_mm * n;
      t.column_lever_mm[j] = static_cast<float>(std::fabs(p.x() * n.y() - p.y() * n.x()));
    }
    size_t contact = 0;
    while (contact < r.samples.size() && !r.samples[contact].in_contact) ++contact;
    const double contact_angle = r.samples[contact > 0 ? contact - 1 : 0].angle_rad;
    size_t at = contact;
    int k = 0;
    double last_force = 0.0;
    // The force's lever grows as the flank wraps the object: a straight line
    // in the force through the lever at first touch, fitted to the levels.
    double sum_fl = 0.0, sum_ff = 0.0;
    for (; k < options.levels; ++k) {
      ResponseSample c;
      if (!crossing(r.samples, at, sign, t.level_counts[k], &at, &c)) break;
      if (k > 0 && !(c.force_n > last_force)) break;  // non-monotone: the column ends
      last_force = c.force_n;
      sum_fl += c.force_n * (c.lever_mm - t.column_lever_mm[j]);
      sum_ff += c.force_n * c.force_n;
      t.rotation[j][k] =
          to_fixed(c.angle_rad - contact_angle, kRotationScale, "rotation (rad)", j, k);
      t.force[j][k] = to_fixed(c.force_n, kForceScale, "force (N)", j, k);
      t.position[j][k] = to_fixed(c.position_s_mm, kPositionScale, "position (mm)", j, k);
      if (k > 0 && t.rotation[j][k] <= t.rotation[j][k - 1]) break;
    }
    t.column_levels[j] = static_cast<std::uint8_t>(k);
    t.column_lever_mm_per_n[j] = sum_ff > 0.0 ? static_cast<float>(sum_fl / sum_ff) : 0.0f;
  }
  // The tables are the nominal finger's (the config's E); each finger's own
  // modulus scales its force for the same shape (docs/calibration.md).
  for (int i = 0; i < kFingerCount; ++i) {
    t.finger_force_correction[i] = static_cast<float>(
        config.material.finger_modulus_factors[static_cast<std::size_t>(i)] - 1.0);
  }
  const TablesCheck check = check_tables(t);
  if (check.status != TablesStatus::kOk) {
    throw std::runtime_error(std::string("sensing table: generated field ") + check.field +
                             (check.index >= 0 ? "[" + std::to_string(check.index) + "]" : "") +
                             " is invalid (" + to_string(check.status) + ")");
  }
  return t;
}

SensingTables with_pulley_radius_factor(const SensingTables& tables, double radius_factor) {
  if (!(radius_factor >= 0.5 && radius_factor <= 2.0)) {
    throw std::invalid_argument("pulley radius factor " + std::to_string(radius_factor) +
                                ": expected 0.5 … 2");
  }
  SensingTables t = tables;
  const float counts_factor = static_cast<float>(1.0 / radius_factor);
  t.counts_per_rope_mm *= counts_factor;
  for (int k = 0; k < t.level_count; ++k) t.level_counts[k] *= counts_factor;
  const TablesCheck check = check_tables(t);
  if (check.status != TablesStatus::kOk) {
    throw std::invalid_argument("pulley radius factor " + std::to_string(radius_factor) +
                                ": the tables fail their check at " + check.field);
  }
  return t;
}

std::vector<std::uint8_t> tables_blob(const SensingTables& tables) {
  std::vector<std::uint8_t> blob(tables_blob_size());
  std::size_t written = 0;
  const TablesStatus status = serialize_tables(tables, blob.data(), blob.size(), &written);
  if (status != TablesStatus::kOk) throw std::runtime_error(to_string(status));
  blob.resize(written);
  return blob;
}

namespace {

// The initializer of one SensingTables, field by field in declaration order
// (an aggregate), floats as exact hex literals. A test serialises the
// constant and compares it with the blob, so a field out of order fails.
class InitializerWriter {
 public:
  explicit InitializerWriter(std::ostringstream& out) : out_(out) {}
  void value(float v) {
    char text[48];
    std::snprintf(text, sizeof text, "%af", static_cast<double>(v));
    item(text);
  }
  void value(std::int64_t v) { item(std::to_string(v)); }
  template <class T, std::size_t N>
  void array(const T (&values)[N]) {
    open();
    for (const T& v : values) scalar(v);
    close();
  }
  template <class T, std::size_t N, std::size_t M>
  void array(const T (&values)[N][M]) {
    open();
    for (const auto& row : values) array(row);
    close();
  }
  void open() {
    separate();
    out_ << "{";
    first_ = true;
  }
  void close() {
    out_ << "}";
    first_ = false;
  }
  template <class T>
  void scalar(const T& v) {
    if constexpr (std::is_floating_point_v<T>)
      value(v);
    else
      value(static_cast<std::int64_t>(v));
  }

 private:
  void separate() {
    if (!first_) out_ << ",";
    if (++items_ % 8 == 0) out_ << "\n   ";
    first_ = false;
  }
  void item(const std::string& text) {
    separate();
    out_ << text;
  }
  std::ostringstream& out_;
  bool first_ = true;
  long items_ = 0;
};

void write_node(InitializerWriter& w, const PaperNode& n) {
  w.open();
  w.scalar(n.node_id);
  w.scalar(n.s_mm);
  w.scalar(n.distance_to_tip_mm);
  w.scalar(n.k_i9_n_per_mm);
  w.scalar(n.rope_mm_per_n);
  w.scalar(n.tip_dx_mm_per_n);
  w.scalar(n.tip_dy_mm_per_n);
  w.scalar(n.tip_rotation_rad_per_n);
  w.close();
}

}  // namespace

std::string tables_initializer(const SensingTables& t) {
  std::ostringstream out;
  InitializerWriter w(out);
  w.open();
  w.scalar(t.microsteps_per_mm);
  w.scalar(t.backlash_mm);
  w.scalar(t.linkage_travel_step_mm);
  w.scalar(t.linkage_points);
  w.array(t.finger_angle_rad);
  w.scalar(t.counts_per_rope_mm);
  w.scalar(t.adc_modulus);
  w.scalar(t.noise_counts);
  w.scalar(t.detect_threshold_counts);
  w.scalar(t.detect_consecutive);
  w.scalar(t.baseline_readings);
  w.scalar(t.completion_readings);
  w.scalar(t.smoothing_readings);
  w.scalar(t.tip_x_mm);
  w.scalar(t.tip_y_mm);
  w.scalar(t.node_count);
  w.scalar(t.prior_node_index);
  w.open();
  for (const PaperNode& n : t.nodes) write_node(w, n);
  w.close();
  w.scalar(t.table_diameter_mm);
  w.scalar(t.flank_length_mm);
  w.scalar(t.column_count);
  w.scalar(t.level_count);
  w.scalar(t.rope_sign);
  w.array(t.level_counts);
  w.array(t.column_s_mm);
  w.array(t.column_levels);
  w.array(t.column_lever_mm);
  w.array(t.column_lever_mm_per_n);
  w.array(t.rotation);
  w.array(t.force);
  w.array(t.position);
  w.array(t.finger_force_correction);
  w.close();
  return out.str();
}

std::string tables_header(const SensingTables& tables, const std::string& source) {
  const std::vector<std::uint8_t> blob = tables_blob(tables);
  std::ostringstream h;
  h << "// Generated by `ropegrip tables --header` from " << source << ". Do not edit.\n"
    << "// Sensing tables, format version " << kTablesFormatVersion << ": the blob (" << blob.size()
    << " bytes, parse with ropegrip::sensing::parse_tables, the same path as a serial upload)\n"
    << "// and the same tables as a constant, which an MCU with little RAM keeps in flash.\n"
    << "#pragma once\n\n#include <cstdint>\n\n#include \"ropegrip/sensing/sensing_tables.hpp\"\n\n"
    << "namespace ropegrip::sensing::generated {\n\n"
    << "alignas(4) inline constexpr std::uint8_t kSensingTablesBlob[" << blob.size() << "] = {";
  for (size_t i = 0; i < blob.size(); ++i) {
    if (i % 16 == 0) h << "\n   ";
    h << " 0x" << std::hex << std::setw(2) << std::setfill('0') << static_cast<int>(blob[i])
      << std::dec << ",";
  }
  h << "\n};\n\n// clang-format off\ninline constexpr SensingTables kSensingTables = "
    << tables_initializer(tables) << ";\n// clang-format on\n\n"
    << "}  // namespace ropegrip::sensing::generated\n";
  return h.str();
}

}  // namespace ropegrip::sensing
