// The gripper configuration: every dimension, material and sensor value the
// models use, loaded from a TOML file or a built-in preset (DESIGN.md §1).
#pragma once

#include <array>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace ropegrip::model {

struct FingerParams {
  double height_mm = 0.0;
  double base_width_mm = 0.0;
  int crossbeams = 0;
  double flank_thickness_mm = 0.0;
  double crossbeam_thickness_mm = 0.0;
  double width_mm = 0.0;
};

inline constexpr int kFingerCount = 3;  // fingers of the gripper, 120° apart

struct MaterialParams {
  double youngs_modulus_mpa = 0.0;
  double poisson_ratio = 0.0;
  // Each finger's modulus over youngs_modulus_mpa (printed fingers differ by
  // a few per cent; `ropegrip calibrate --per-finger` fits them).
  std::array<double, kFingerCount> finger_modulus_factors{1.0, 1.0, 1.0};
};

struct MeshParams {
  int elements_per_segment = 0;
};

// Frame elements per segment of each kind. The twin's mesh is graded: fine on
// the contact flank, where the object touches and the contact rolls, coarse
// on the back flank and the crossbeams, which carry only end loads and whose
// refinement moves the rope signal by at most 0.35 % (docs/twin.md, "Mesh
// of the twin").
struct MeshRefinement {
  int contact_flank = 1;  // elements per contact-flank segment
  int back_flank = 1;     // elements per back-flank segment
  int crossbeam = 1;      // elements per crossbeam
  static MeshRefinement uniform(int per_segment) { return {per_segment, per_segment, per_segment}; }
  bool is_uniform() const { return contact_flank == back_flank && back_flank == crossbeam; }
  // Elements of a finger with this many crossbeams (N + 1 segments a flank).
  int element_count(int crossbeams) const {
    return (crossbeams + 1) * (contact_flank + back_flank) + crossbeams * crossbeam;
  }
};

// A rope waypoint is fixed to the finger's base, or attached to an interface
// node with a rigid offset that turns with the node (DESIGN.md §2.2).
enum class WaypointAttachment { kBase, kNode };

struct RopeWaypoint {
  WaypointAttachment attachment = WaypointAttachment::kBase;
  int node = 0;       // interface node id (1-based) when attached to a node
  double x_mm = 0.0;  // base: position; node: offset from the node
  double y_mm = 0.0;
  std::string label;  // "anchor", "hole 3", "exit", "eyelet 2", "pulley", ...
};

enum class RopeRouting { kZigzag, kCustom };

struct RopeParams {
  RopeRouting routing = RopeRouting::kZigzag;
  double anchor_inset_mm = 0.0;
  double hole_inset_mm = 0.0;
  double exit_above_top_crossbeam_mm = 0.0;
  double eyelet_standoff_mm = 0.0;
  double pulley_radius_mm = 0.0;
  double spring_tension_n = 0.0;
  std::vector<RopeWaypoint> custom_waypoints;  // only with RopeRouting::kCustom
};

struct SensorParams {
  int adc_bits = 0;
  double range_deg = 0.0;
  double noise_lsb = 0.0;
  double blind_spot_counts_per_n = 0.0;
};

// Stepper → lead screw → sleeve (DESIGN.md §1).
struct DriveParams {
  int steps_per_rev = 0;
  int microsteps = 0;
  double lead_mm_per_rev = 0.0;
  double backlash_mm = 0.0;  // play between the sleeve and the links
};

// Slider-crank from the sleeve to a lever on each finger's pivot, in the
// finger's radial plane (gripper axis at radius 0); docs/twin.md.
struct LinkageParams {
  double pivot_radius_mm = 0.0;         // finger pivot (node 1) from the gripper axis
  double lever_length_mm = 0.0;         // lever along the finger's +x from the pivot
  double link_length_mm = 0.0;          // sleeve joint → lever end
  double sleeve_joint_radius_mm = 0.0;  // sleeve joint from the axis
  double open_angle_deg = 0.0;          // finger angle at sleeve travel 0
  double max_travel_mm = 0.0;           // end of the screw
};

// The closing motion (the firmware's profile) and the grasp's end.
struct GraspParams {
  double control_rate_hz = 0.0;
  double closing_speed_mm_per_s = 0.0;  // sleeve
  double acceleration_mm_per_s2 = 0.0;
  double final_force_n = 0.0;  // per finger, true force, then hold
  double hold_s = 0.0;
};

// Digital twin only: the real gripper's departures from the design, which the
// estimator never sees (DESIGN.md §2.3).
struct TwinParams {
  MeshRefinement mesh;           // of the twin's nonlinear finger, and so of the sensing tables
  double modulus_spread = 0.0;   // σ of each finger's E factor
  double pivot_spread_mm = 0.0;  // σ of each finger's pivot radius
  double sensor_offset_counts = 0.0;  // mean ADC code at rest
  double sensor_offset_spread_counts = 0.0;
  double reference_noise_n = 0.0;                 // σ of the object's force sensor
  double rigid_contact_stiffness_n_per_mm = 0.0;  // penalty of a rigid object
  double friction_coefficient = 0.0;              // Coulomb, finger on object
};

struct GripperConfig {
  FingerParams finger;
  MaterialParams material;
  MeshParams mesh;
  RopeParams rope;
  SensorParams sensor;
  DriveParams drive;
  LinkageParams linkage;
  GraspParams grasp;
  TwinParams twin;
  std::string source;  // file path or "preset:NAME", for messages
};

// Every configuration problem: the message names the source, line, key, value
// and what was expected.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Parses and validates a configuration document. `source` names it in errors.
GripperConfig parse_gripper_config(std::string_view toml_text, const std::string& source);

// Reads and parses a file; a missing or unreadable file is a ConfigError.
GripperConfig load_gripper_config(const std::string& path);
// The file's text as it is (for an edit that keeps its comments); a
// missing or unreadable file is a ConfigError.
std::string read_config_text(const std::string& path);

// Built-in presets: their commented TOML text, and the parsed configuration.
std::vector<std::string> preset_names();
std::string_view preset_text(std::string_view name);  // throws ConfigError if unknown
GripperConfig load_preset(std::string_view name);

// Serialises a configuration back to TOML (all keys, no comments).
std::string to_toml(const GripperConfig& config);

// One key of a config text to set: its dotted path ("material.youngs_modulus_mpa"),
// the new value as TOML ("30.5", "[1.0, 0.99, 1.01]") and a comment line put
// above the key's line ("" for none).
struct ConfigEdit {
  std::string path;
  std::string value_toml;
  std::string note;
};

// The text with each key's value replaced where it stands, however it is
// written (a line of its own, a dotted key, an inline table, an array over
// several lines); everything else, comments included, is kept byte for byte.
// ConfigError if the text is not TOML, a key is missing, or two edits
// overlap. The result is not validated as a gripper config (the caller
// parses it).
std::string edit_config_text(std::string_view toml_text, const std::string& source,
                             const std::vector<ConfigEdit>& edits);

}  // namespace ropegrip::model
