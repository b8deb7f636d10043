#include "ropegrip/sensing/sensing_tables.hpp"

#include <cmath>
#include <cstring>

#include "ropegrip/common/little_endian.hpp"

namespace ropegrip::sensing {
namespace {

// One description of the payload layout, walked by the writer, the reader
// and the size count alike, so the three cannot disagree.
template <class Tables, class Visitor>
void visit_fields(Tables& t, Visitor& v) {
  v(t.microsteps_per_mm);
  v(t.backlash_mm);
  v(t.linkage_travel_step_mm);
  v(t.linkage_points);
  for (auto& a : t.finger_angle_rad) v(a);
  v(t.counts_per_rope_mm);
  v(t.adc_modulus);
  v(t.noise_counts);
  v(t.detect_threshold_counts);
  v(t.detect_consecutive);
  v(t.baseline_readings);
  v(t.completion_readings);
  v(t.smoothing_readings);
  v(t.tip_x_mm);
  v(t.tip_y_mm);
  v(t.node_count);
  v(t.prior_node_index);
  for (auto& n : t.nodes) {
    v(n.node_id);
    v(n.s_mm);
    v(n.distance_to_tip_mm);
    v(n.k_i9_n_per_mm);
    v(n.rope_mm_per_n);
    v(n.tip_dx_mm_per_n);
    v(n.tip_dy_mm_per_n);
    v(n.tip_rotation_rad_per_n);
  }
  v(t.table_diameter_mm);
  v(t.flank_length_mm);
  v(t.column_count);
  v(t.level_count);
  v(t.rope_sign);
  for (auto& l : t.level_counts) v(l);
  for (auto& s : t.column_s_mm) v(s);
  for (auto& n : t.column_levels) v(n);
  for (auto& l : t.column_lever_mm) v(l);
  for (auto& l : t.column_lever_mm_per_n) v(l);
  for (auto& row : t.rotation)
    for (auto& x : row) v(x);
  for (auto& row : t.force)
    for (auto& x : row) v(x);
  for (auto& row : t.position)
    for (auto& x : row) v(x);
  for (auto& c : t.finger_force_correction) v(c);
}

using little_endian::BufferSink;
using little_endian::get_u16;
using little_endian::get_u32;
using little_endian::put_u16;
using little_endian::put_u32;
using little_endian::Reader;
using little_endian::SizeCounter;
using little_endian::Writer;

std::size_t payload_size() {
  static const SensingTables scratch{};  // layout only; its values are never read
  SizeCounter counter;
  visit_fields(scratch, counter);
  return counter.bytes;
}

constexpr std::uint8_t kMagic[4] = {'R', 'G', 'S', 'T'};

bool finite_in(float v, float lo, float hi) {
  return std::isfinite(v) && v >= lo && v <= hi;
}

TablesCheck bad(const char* field, int index = -1) {
  return {TablesStatus::kBadValue, field, index};
}

}  // namespace

const char* to_string(TablesStatus status) {
  switch (status) {
    case TablesStatus::kOk:
      return "ok";
    case TablesStatus::kTooShort:
      return "blob shorter than its header or stated length";
    case TablesStatus::kBadMagic:
      return "not a sensing-table blob (magic is not RGST)";
    case TablesStatus::kBadVersion:
      return "unsupported sensing-table format version";
    case TablesStatus::kBadLength:
      return "payload length does not match the format version";
    case TablesStatus::kBadCrc:
      return "CRC-32 mismatch (corrupted blob)";
    case TablesStatus::kBadValue:
      return "a field is outside its range";
    case TablesStatus::kBufferTooSmall:
      return "output buffer too small for the blob";
  }
  return "unknown status";
}

std::uint32_t crc32(const std::uint8_t* data, std::size_t size, std::uint32_t crc) {
  // Bitwise, table-free: 1 KB of flash saved, and blobs are checked once.
  crc = ~crc;
  for (std::size_t i = 0; i < size; ++i) {
    crc ^= data[i];
    for (int b = 0; b < 8; ++b) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return ~crc;
}

TablesCheck check_tables(const SensingTables& t) {
  if (!finite_in(t.microsteps_per_mm, 1.0f, 1e6f)) return bad("microsteps_per_mm");
  if (!finite_in(t.backlash_mm, 0.0f, 10.0f)) return bad("backlash_mm");
  if (!finite_in(t.linkage_travel_step_mm, 1e-3f, 100.0f)) return bad("linkage_travel_step_mm");
  if (t.linkage_points < 3 || t.linkage_points > kMaxLinkagePoints) return bad("linkage_points");
  for (int k = 0; k < t.linkage_points; ++k) {
    if (!finite_in(t.finger_angle_rad[k], -3.2f, 3.2f)) return bad("finger_angle_rad", k);
    if (k > 0 && !(t.finger_angle_rad[k] > t.finger_angle_rad[k - 1]))
      return bad("finger_angle_rad", k);  // closing must turn the finger monotonically
  }
  if (!finite_in(t.counts_per_rope_mm, 1e-3f, 1e6f)) return bad("counts_per_rope_mm");
  if (t.adc_modulus < 16) return bad("adc_modulus");
  if (!finite_in(t.noise_counts, 0.0f, 1000.0f)) return bad("noise_counts");
  if (!finite_in(t.detect_threshold_counts, 0.5f, 1000.0f)) return bad("detect_threshold_counts");
  if (t.detect_consecutive < 1) return bad("detect_consecutive");
  if (t.baseline_readings < 1) return bad("baseline_readings");
  if (t.completion_readings < 1) return bad("completion_readings");
  // One line of W readings, read from a weight of 4 (docs/sensing.md §1).
  if (!finite_in(t.smoothing_readings, 8.0f, 10000.0f)) return bad("smoothing_readings");
  // The paper method works in 2^-20 mm within 32 bits (docs/sensing.md §3):
  // a finger up to 2 m.
  if (!finite_in(t.tip_x_mm, -2000.0f, 2000.0f)) return bad("tip_x_mm");
  if (!finite_in(t.tip_y_mm, 1.0f, 2000.0f)) return bad("tip_y_mm");
  if (t.node_count < 1 || t.node_count > kMaxContactNodes) return bad("node_count");
  if (t.prior_node_index >= t.node_count) return bad("prior_node_index");
  for (int i = 0; i < t.node_count; ++i) {
    const PaperNode& n = t.nodes[i];
    if (n.node_id < 1) return bad("nodes.node_id", i);
    // Increasing, and apart by more than the 2^-16 mm the MCU compares
    // them in (its nearest-node walk, FingerSensing).
    if (!finite_in(n.s_mm, 0.0f, 1e4f) ||
        (i > 0 && !(n.s_mm > t.nodes[i - 1].s_mm + 1.0f / 32768.0f)))
      return bad("nodes.s_mm", i);
    if (!finite_in(n.distance_to_tip_mm, 0.0f, 2000.0f)) return bad("nodes.distance_to_tip_mm", i);
    if (!finite_in(n.k_i9_n_per_mm, 1e-6f, 1e6f)) return bad("nodes.k_i9_n_per_mm", i);
    // The paper's method divides by c_L: a node the rope cannot see is refused.
    if (!finite_in(n.rope_mm_per_n, -1e3f, 1e3f) || std::fabs(n.rope_mm_per_n) < 1e-4f)
      return bad("nodes.rope_mm_per_n", i);
    if (!finite_in(n.tip_dx_mm_per_n, -1e3f, 1e3f)) return bad("nodes.tip_dx_mm_per_n", i);
    if (!finite_in(n.tip_dy_mm_per_n, -1e3f, 1e3f)) return bad("nodes.tip_dy_mm_per_n", i);
    if (!finite_in(n.tip_rotation_rad_per_n, -10.0f, 10.0f))
      return bad("nodes.tip_rotation_rad_per_n", i);
  }
  if (!finite_in(t.table_diameter_mm, 1.0f, 1e4f)) return bad("table_diameter_mm");
  // A finger half or twice as stiff as the config's is a wrong config, not
  // a spread (printed TPU fingers of one batch differ by a few per cent).
  for (int i = 0; i < kFingerCount; ++i) {
    if (!finite_in(t.finger_force_correction[i], -0.5f, 1.0f))
      return bad("finger_force_correction", i);
  }
  if (!finite_in(t.flank_length_mm, 1.0f, 1e4f)) return bad("flank_length_mm");
  if (t.column_count < 2 || t.column_count > kMaxColumns) return bad("column_count");
  if (t.level_count < 2 || t.level_count > kMaxLevels) return bad("level_count");
  if (t.rope_sign != 1 && t.rope_sign != -1) return bad("rope_sign");
  for (int k = 0; k < t.level_count; ++k) {
    if (!finite_in(t.level_counts[k], 0.5f, 1e5f) ||
        (k > 0 && !(t.level_counts[k] > t.level_counts[k - 1])))
      return bad("level_counts", k);
    // The read-outs' integer quadratics (docs/sensing.md §4): levels at
    // least 1/16 count apart and each gap within 64 times the one before,
    // so that a Lagrange weight between three levels stays below 17.
    if (k > 0 && t.level_counts[k] - t.level_counts[k - 1] < 0.0625f) return bad("level_counts", k);
    if (k > 1) {
      const float before = t.level_counts[k - 1] - t.level_counts[k - 2];
      const float gap = t.level_counts[k] - t.level_counts[k - 1];
      if (gap > 64.0f * before || before > 64.0f * gap) return bad("level_counts", k);
    }
  }
  for (int j = 0; j < t.column_count; ++j) {
    if (!finite_in(t.column_s_mm[j], 0.0f, t.flank_length_mm) ||
        (j > 0 && !(t.column_s_mm[j] > t.column_s_mm[j - 1])))
      return bad("column_s_mm", j);
    if (t.column_levels[j] > t.level_count) return bad("column_levels", j);
    // 0: not tabulated (no object estimate there).
    if (t.column_lever_mm[j] != 0.0f && !finite_in(t.column_lever_mm[j], 1.0f, 1000.0f))
      return bad("column_lever_mm", j);
    if (!finite_in(t.column_lever_mm_per_n[j], -100.0f, 100.0f))
      return bad("column_lever_mm_per_n", j);
    for (int k = 0; k < t.column_levels[j]; ++k) {
      // Along a column the finger turns further and pushes harder.
      if (k > 0 && !(t.rotation[j][k] > t.rotation[j][k - 1])) return bad("rotation", j);
      if (!(t.force[j][k] > 0) || (k > 0 && !(t.force[j][k] > t.force[j][k - 1])))
        return bad("force", j);
      if (t.position[j][k] < 0) return bad("position", j);
    }
  }
  return {};
}

std::size_t tables_blob_size() {
  return kTablesHeaderBytes + payload_size() + 4;
}

TablesStatus serialize_tables(const SensingTables& tables, std::uint8_t* out, std::size_t capacity,
                              std::size_t* written) {
  const std::size_t total = tables_blob_size();
  if (capacity < total) return TablesStatus::kBufferTooSmall;
  std::memcpy(out, kMagic, 4);
  put_u16(out + 4, kTablesFormatVersion);
  put_u32(out + 6, static_cast<std::uint32_t>(payload_size()));
  BufferSink sink{out + kTablesHeaderBytes};
  Writer<BufferSink> w{sink};
  visit_fields(tables, w);
  put_u32(out + total - 4, crc32(out, total - 4));
  if (written != nullptr) *written = total;
  return TablesStatus::kOk;
}

TablesCheck parse_tables(const std::uint8_t* blob, std::size_t size, SensingTables* staging,
                         SensingTables* out) {
  if (size < kTablesHeaderBytes + 4) return {TablesStatus::kTooShort, "blob", -1};
  if (std::memcmp(blob, kMagic, 4) != 0) return {TablesStatus::kBadMagic, "magic", -1};
  if (get_u16(blob + 4) != kTablesFormatVersion) return {TablesStatus::kBadVersion, "version", -1};
  const std::uint32_t length = get_u32(blob + 6);
  if (length != payload_size()) return {TablesStatus::kBadLength, "length", -1};
  const std::size_t total = kTablesHeaderBytes + length + 4;
  if (size < total) return {TablesStatus::kTooShort, "blob", -1};
  if (crc32(blob, total - 4) != get_u32(blob + total - 4))
    return {TablesStatus::kBadCrc, "crc", -1};
  Reader r{blob + kTablesHeaderBytes};
  visit_fields(*staging, r);
  const TablesCheck check = check_tables(*staging);
  if (check.status != TablesStatus::kOk) return check;
  if (out != staging) *out = *staging;
  return {};
}

TablesCheck parse_tables(const std::uint8_t* blob, std::size_t size, SensingTables* out) {
  SensingTables staging;
  return parse_tables(blob, size, &staging, out);
}

}  // namespace ropegrip::sensing
