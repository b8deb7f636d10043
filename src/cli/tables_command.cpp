// `ropegrip tables`: the sensing tables of a config, as the firmware header
// and the serial-upload blob (docs/sensing.md §2).
#include <cstdio>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "commands.hpp"
#include "ropegrip/sensing/offline/table_generator.hpp"

namespace ropegrip::cli {

int run_tables(const TablesOptions& o) {
  const model::GripperConfig config = o.source.load();
  sensing::TableOptions options;
  options.table_diameter_mm = o.table_diameter_mm;
  sensing::SensingTables t;
  try {
    t = sensing::build_sensing_tables(config, options);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  const std::vector<std::uint8_t> blob = sensing::tables_blob(t);
  const std::uint32_t crc = sensing::crc32(blob.data(), blob.size() - 4);
  // Both files or neither: each is written whole to its side first.
  if (!o.blob_path.empty() && !o.header_path.empty()) {
    std::error_code ec;
    if (o.blob_path == o.header_path || std::filesystem::equivalent(o.blob_path, o.header_path, ec))
      throw UsageError("--blob and --header name the same file (" + o.blob_path +
                       "): expected two paths");
  }
  PendingFile blob_file("--blob", o.blob_path), header_file("--header", o.header_path);
  if (!o.blob_path.empty()) blob_file.write(std::string(blob.begin(), blob.end()), /*binary=*/true);
  if (!o.header_path.empty()) header_file.write(sensing::tables_header(t, config.source));
  blob_file.commit();
  header_file.commit();
  if (o.json) {
    nlohmann::json nodes = nlohmann::json::array();
    for (int i = 0; i < t.node_count; ++i) {
      const sensing::PaperNode& n = t.nodes[i];
      nodes.push_back({{"node", n.node_id},
                       {"s_mm", n.s_mm},
                       {"k_i9_n_per_mm", n.k_i9_n_per_mm},
                       {"rope_mm_per_n", n.rope_mm_per_n},
                       {"tip_rotation_rad_per_n", n.tip_rotation_rad_per_n}});
    }
    nlohmann::json columns = nlohmann::json::array();
    for (int j = 0; j < t.column_count; ++j) {
      nlohmann::json force = nlohmann::json::array(), turn = nlohmann::json::array();
      for (int k = 0; k < t.column_levels[j]; ++k) {
        force.push_back(sensing::kForceScale * t.force[j][k]);
        turn.push_back(sensing::kRotationScale * t.rotation[j][k]);
      }
      columns.push_back({{"s_mm", t.column_s_mm[j]}, {"force_n", force}, {"turn_rad", turn}});
    }
    nlohmann::json levels = nlohmann::json::array();
    for (int k = 0; k < t.level_count; ++k) levels.push_back(t.level_counts[k]);
    std::cout << nlohmann::json{{"config", config.source},
                                {"format_version", sensing::kTablesFormatVersion},
                                {"blob_bytes", blob.size()},
                                {"crc32", crc},
                                {"table_diameter_mm", t.table_diameter_mm},
                                {"counts_per_rope_mm", t.counts_per_rope_mm},
                                {"detect_threshold_counts", t.detect_threshold_counts},
                                {"rope_sign", t.rope_sign},
                                {"level_counts", levels},
                                {"nodes", nodes},
                                {"columns", columns}}
                     .dump(2)
              << "\n";
    return 0;
  }
  std::printf("sensing tables for %s: format %u, %zu bytes, CRC-32 0x%08x\n", config.source.c_str(),
              sensing::kTablesFormatVersion, blob.size(), crc);
  std::printf(
      "detection: %.0f counts (sigma %.2f), %u readings in a row; %.1f counts per mm of "
      "rope\n",
      t.detect_threshold_counts, t.noise_counts, t.detect_consecutive, t.counts_per_rope_mm);
  std::printf("\npaper method (linear model at the nodes)\n%5s %8s %10s %11s %12s\n", "node",
              "s_mm", "k_i9_N/mm", "c_L_mm/N", "tip_rot_deg/N");
  for (int i = 0; i < t.node_count; ++i) {
    const sensing::PaperNode& n = t.nodes[i];
    std::printf("%5d %8.2f %10.4f %11.4f %12.4f\n", n.node_id, n.s_mm, n.k_i9_n_per_mm,
                n.rope_mm_per_n, n.tip_rotation_rad_per_n * 57.29578f);
  }
  std::printf("\nmodel method: %u first-contact positions x %u rope levels, %.0f mm rigid circle\n",
              t.column_count, t.level_count, t.table_diameter_mm);
  std::printf("%8s %8s %10s %12s\n", "s0_mm", "levels", "F_last_N", "turn_last_deg");
  for (int j = 0; j < t.column_count; ++j) {
    const int k = t.column_levels[j] - 1;
    std::printf("%8.2f %8u %10.3f %12.3f\n", t.column_s_mm[j], t.column_levels[j],
                k >= 0 ? sensing::kForceScale * t.force[j][k] : 0.0f,
                k >= 0 ? sensing::kRotationScale * t.rotation[j][k] * 57.29578f : 0.0f);
  }
  if (!o.header_path.empty()) std::printf("wrote %s\n", o.header_path.c_str());
  if (!o.blob_path.empty()) std::printf("wrote %s\n", o.blob_path.c_str());
  return 0;
}

}  // namespace ropegrip::cli
