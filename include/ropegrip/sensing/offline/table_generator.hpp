// Builds the SensingTables from a gripper config (docs/sensing.md §2): the
// linear model's node quantities for the paper's method, and the nonlinear
// response of the nominal finger for the model method. Offline, on the host;
// the result goes to the firmware as a generated header or a serial blob.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "ropegrip/model/gripper_config.hpp"
#include "ropegrip/sensing/sensing_tables.hpp"

namespace ropegrip::sensing {

struct TableOptions {
  // The rigid circle the nominal finger is pressed by; the estimator's one
  // assumption about the object (docs/sensing.md §4 measures its effect).
  double table_diameter_mm = 90.0;
  int columns = kMaxColumns;
  int levels = kMaxLevels;
  double max_force_factor = 1.6;  // table reaches this × grasp.final_force_n
  int elements_per_segment = 0;   // every segment alike; 0: the config's twin mesh
  float smoothing_readings = 20.0f;
  int threads = 2;
};

// Throws std::invalid_argument naming the option when an option is out of
// range, std::runtime_error when the model cannot produce a valid table.
SensingTables build_sensing_tables(const model::GripperConfig& config,
                                   const TableOptions& options = {});

// The same finger's tables read through a pulley whose effective radius is
// `radius_factor` times the one they were built for: every response stays at
// its rope length, and the ADC counts it shows there are divided by the
// factor (level_counts, counts_per_rope_mm; the noise and the threshold are
// the sensor's own). What a full rebuild at that radius tabulates, at its
// own levels, in a microsecond instead of seconds: the calibration searches
// the radius with it (docs/calibration.md). Throws std::invalid_argument for
// a factor outside 0.5 … 2.
SensingTables with_pulley_radius_factor(const SensingTables& tables, double radius_factor);

std::vector<std::uint8_t> tables_blob(const SensingTables& tables);
// The aggregate initializer `{…}` of these tables (exact hex floats).
std::string tables_initializer(const SensingTables& tables);
// A C++ header defining, in namespace ropegrip::sensing::generated, the blob
// as `kSensingTablesBlob` (parsed at start-up with parse_tables, the same
// path as a serial upload) and the tables as `constexpr kSensingTables`
// (kept in flash where RAM is short: the QEMU image).
std::string tables_header(const SensingTables& tables, const std::string& source);

}  // namespace ropegrip::sensing
