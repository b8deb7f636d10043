// The tables the sensing library runs on (docs/sensing.md §2): everything the
// estimator knows about the gripper, computed offline from the gripper config
// and nothing else. Plain data with fixed capacities, so the same struct lives
// in the MCU's RAM, in a generated firmware header and in a serial upload.
#pragma once

#include <cstddef>
#include <cstdint>

namespace ropegrip::sensing {

// 2: column_lever_mm; 3: finger_force_correction; 4: smoothing_readings is
// one line's window (two lines', W and W/2, before: a stored blob of 3 was
// tuned for them, and is refused rather than run on the one line).
inline constexpr std::uint16_t kTablesFormatVersion = 4;
inline constexpr int kFingerCount = 3;        // fingers of the gripper, one rope sensor each
inline constexpr int kMaxContactNodes = 12;   // the contact flank's nodes (N+3 … 2N+2)
inline constexpr int kMaxLinkagePoints = 48;  // finger angle against sleeve travel
inline constexpr int kMaxColumns = 40;        // first-contact positions s₀ of the response table
inline constexpr int kMaxLevels = 20;         // rope-signal levels of the response table

// One contact node for the paper's method (docs/sensing.md §3), linear model.
struct PaperNode {
  std::int16_t node_id = 0;
  float s_mm = 0.0f;                // arc length from the tip
  float distance_to_tip_mm = 0.0f;  // |node − tip|, undeformed (the paper's FD)
  float k_i9_n_per_mm = 0.0f;       // Eq. 6: F = k_i9 · s_i9
  float rope_mm_per_n = 0.0f;       // c_L: rope change per newton at the node
  float tip_dx_mm_per_n = 0.0f;     // tip displacement per newton, finger frame
  float tip_dy_mm_per_n = 0.0f;
  float tip_rotation_rad_per_n = 0.0f;  // tip crossbeam rotation per newton
};

struct SensingTables {
  // Drive: microsteps → sleeve travel → (play) → finger angle.
  float microsteps_per_mm = 0.0f;
  float backlash_mm = 0.0f;
  float linkage_travel_step_mm = 0.0f;  // finger_angle_rad[k] is at k · step
  std::uint8_t linkage_points = 0;
  float finger_angle_rad[kMaxLinkagePoints] = {};

  // Angle sensor.
  float counts_per_rope_mm = 0.0f;  // ADC counts per mm of rope (pulley and ADC)
  std::uint16_t adc_modulus = 0;    // 2^bits: the code wraps around
  float noise_counts = 0.0f;        // standard deviation of one reading, counts

  // Detection and smoothing (docs/sensing.md §1).
  float detect_threshold_counts = 0.0f;
  std::uint8_t detect_consecutive = 0;    // readings beyond the threshold in a row
  std::uint16_t baseline_readings = 0;    // readings averaged before the drive moves
  std::uint16_t completion_readings = 0;  // still drive and steady rope: grasp complete
  float smoothing_readings = 0.0f;        // window of the rope-signal fit

  // Finger geometry for the paper's method: the tip at rest, finger frame
  // (origin at the pivot, y base → tip).
  float tip_x_mm = 0.0f;
  float tip_y_mm = 0.0f;
  std::uint8_t node_count = 0;
  std::uint8_t prior_node_index = 0;  // used until the grasp has turned far enough
  PaperNode nodes[kMaxContactNodes] = {};

  // Model method: the nonlinear response of the nominal finger pressed by a
  // rigid circle, per first-contact position s₀ (column j) at rope levels
  // |Δcounts| = level_counts[k] (docs/sensing.md §4). Stored as int16 with
  // fixed scales to fit the MCU's RAM.
  float table_diameter_mm = 0.0f;
  float flank_length_mm = 0.0f;
  std::uint8_t column_count = 0;
  std::uint8_t level_count = 0;
  std::int8_t rope_sign = 0;  // sign of Δcounts when the finger is pressed
  float level_counts[kMaxLevels] = {};
  float column_s_mm[kMaxColumns] = {};
  std::uint8_t column_levels[kMaxColumns] = {};  // levels the column reaches
  // Distance from the pivot to the line of the contact force, the object's
  // approach per radian of finger turn (docs/sensing.md §7): at first touch
  // (the contact normal at s₀), growing by lever_mm_per_n per newton as the
  // flank wraps the object. 0: not tabulated (no object estimate there).
  float column_lever_mm[kMaxColumns] = {};
  float column_lever_mm_per_n[kMaxColumns] = {};
  std::int16_t rotation[kMaxColumns][kMaxLevels] = {};  // Δφ since contact, kRotationScale rad
  std::int16_t force[kMaxColumns][kMaxLevels] = {};     // kForceScale N
  std::int16_t position[kMaxColumns][kMaxLevels] = {};  // contact s now, kPositionScale mm

  // Each finger's force against the nominal finger the tables are for, less
  // one (its own TPU modulus over the config's, from a per-finger
  // calibration: docs/calibration.md): finger i's force estimates, both
  // methods, are multiplied by 1 + finger_force_correction[i]. 0: the
  // nominal finger. A departure from 1, not the scale itself, so that
  // default tables are all zeros (.bss on the MCU, no image in flash).
  float finger_force_correction[kFingerCount] = {};
};

inline constexpr float kRotationScale = 2e-5f;  // rad per unit (±0.65 rad)
inline constexpr float kForceScale = 1e-3f;     // N per unit (±32 N)
inline constexpr float kPositionScale = 1e-2f;  // mm per unit (±327 mm)

enum class TablesStatus : std::uint8_t {
  kOk = 0,
  kTooShort,        // fewer bytes than the header or the stated length
  kBadMagic,        // not a sensing-table blob
  kBadVersion,      // another format version
  kBadLength,       // stated payload length is not this version's
  kBadCrc,          // corrupted
  kBadValue,        // a field outside its range (see TablesCheck)
  kBufferTooSmall,  // serialise: the output buffer cannot hold the blob
};

const char* to_string(TablesStatus status);

// Where a value check failed: the field's name and its index (or -1).
struct TablesCheck {
  TablesStatus status = TablesStatus::kOk;
  const char* field = "";
  int index = -1;
};

// Range and consistency checks of every field (monotone levels and linkage,
// counts within capacity, finite numbers).
TablesCheck check_tables(const SensingTables& tables);

// Blob: "RGST", u16 version, u32 payload length, payload (every field, little
// endian, in declaration order), u32 CRC-32 of all bytes before it.
inline constexpr std::size_t kTablesHeaderBytes = 10;
std::size_t tables_blob_size();
TablesStatus serialize_tables(const SensingTables& tables, std::uint8_t* out, std::size_t capacity,
                              std::size_t* written);
// Decodes into the caller's *staging, checks it, and copies it to *out only
// if the whole blob is valid; otherwise *out is untouched. On the MCU the
// staging area is a caller-owned buffer (the tables are ~5.7 KB: too large
// for the stack).
TablesCheck parse_tables(const std::uint8_t* blob, std::size_t size, SensingTables* staging,
                         SensingTables* out);
// Host convenience: the staging copy on the stack.
TablesCheck parse_tables(const std::uint8_t* blob, std::size_t size, SensingTables* out);

// CRC-32 (IEEE 802.3, reflected, as zlib); `crc` chains calls, start with 0.
std::uint32_t crc32(const std::uint8_t* data, std::size_t size, std::uint32_t crc = 0);

}  // namespace ropegrip::sensing
