// The subcommands of the `ropegrip` program. Each returns the exit status:
// 0 success, 2 bad input (message on stderr).
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "ropegrip/model/gripper_config.hpp"
#include "ropegrip/model/sensing_map.hpp"

namespace ropegrip::experiment {
struct ExperimentResult;
}

namespace ropegrip::cli {

struct ConfigSource {
  std::string config_path;  // empty: use the preset
  std::string preset_name = "paper";
  model::GripperConfig load() const;
};

struct ModelOptions {
  ConfigSource source;
  bool json = false;
  std::string svg_path;
  int samples = 201;
  int text_rows = 21;
};
int run_model(const ModelOptions& options);

struct SolveOptions {
  ConfigSource source;
  std::vector<std::string> loads;  // NODE:FX,FY[,MZ]
  bool json = false;
  bool nonlinear = false;
  int steps = 20;                   // load increments of a nonlinear solve
  int elements_per_segment = 0;     // nonlinear: 0 = the config's twin mesh
  double indenter_radius_mm = 0.0;  // > 0: rigid circular indenter
  int indent_node = 0;
  double indent_mm = 0.0;
};

struct SimulateOptions {
  ConfigSource source;
  double diameter_mm = 0.0;
  int contact_node = 0;
  std::uint64_t seed = 1;
  std::optional<std::uint64_t> gripper_seed;  // set: the fingers' spreads from it
  double modulus_error = 0.0;
  double pulley_radius_error = 0.0;
  double object_stiffness_n_per_mm = 0.0;
  std::string csv_path;
  bool estimate = false;           // also run the firmware's sensing on the grasp
  double table_diameter_mm = 0.0;  // > 0: its tables for this circle (default: the config's)
  int threads = 2;                 // the fingers settled side by side (1 to 3)
  bool json = false;
};
int run_simulate(const SimulateOptions& options);

struct ExperimentOptions {
  ConfigSource source;
  std::vector<double> diameters_mm{80.0, 90.0, 100.0};
  std::vector<int> nodes{11, 13, 14};
  double modulus_error = 0.0;
  double pulley_radius_error = 0.0;
  std::uint64_t seed = 1;
  double final_force_n = 0.0;  // > 0: overrides grasp.final_force_n
  double noise_lsb = -1.0;     // >= 0: overrides sensor.noise_lsb
  double object_stiffness_n_per_mm = 0.0;
  int threads = 2;
  bool json = false;
  bool calibrate = false;
  bool fit_pulley_radius = false;  // with calibrate
  double table_diameter_mm = 0.0;  // > 0: the tables' rigid circle
  bool one_gripper = false;        // every case with the same fingers
  std::string out_dir;
};
int run_experiment(const ExperimentOptions& options);

struct CalibrateOptions {
  ConfigSource source;
  std::vector<std::string> logs;
  std::string out_path;
  double object_stiffness_n_per_mm = 0.0;  // > 0: reference-free, an object of this stiffness
  bool fit_pulley_radius = false;          // also the rope's effective pulley radius
  bool per_finger = false;                 // also each finger's modulus (logs of one gripper)
  double object_diameter_mm = 0.0;         // > 0: reference-free, a rigid object this size
  int threads = 2;
  bool json = false;
};
int run_calibrate(const CalibrateOptions& options);
// Figs. 7–9 of every case as PNG (the studio's chart code).
void write_experiment_figures(const std::filesystem::path& dir,
                              const experiment::ExperimentResult& result);

struct TablesOptions {
  ConfigSource source;
  double table_diameter_mm = 90.0;
  std::string header_path;
  std::string blob_path;
  bool json = false;
};
int run_tables(const TablesOptions& options);
int run_solve(const SolveOptions& options);

// Writes the finger, its node numbers, the rope and the sensing map as SVG.
void write_finger_svg(const std::string& path, const model::FingerModel& model,
                      const model::SensingMap& map);

// Thrown for bad command-line values; main turns it into exit status 2.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// An output file written whole or not at all (output_file.cpp): write()
// fills a sibling temporary, commit() renames it over the target; a
// PendingFile destroyed uncommitted removes its temporary. Errors are
// UsageErrors naming the option and the path.
class PendingFile {
 public:
  PendingFile(std::string option, std::string path);
  ~PendingFile();
  PendingFile(const PendingFile&) = delete;
  PendingFile& operator=(const PendingFile&) = delete;
  void write(const std::string& content, bool binary = false);
  void commit();

 private:
  std::string option_, path_, temporary_;
  bool started_ = false;  // the temporary was (being) written
  bool written_ = false;
  bool committed_ = false;
};

// One output file, whole or not at all.
void write_output_file(const std::string& option, const std::string& path,
                       const std::string& content, bool binary = false);

}  // namespace ropegrip::cli
