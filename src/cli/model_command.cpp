#include <cmath>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "ropegrip/model/angles.hpp"

namespace ropegrip::cli {

using model::ContactSensitivity;
using model::FingerModel;
using model::SensingMap;
using nlohmann::json;

model::GripperConfig ConfigSource::load() const {
  return config_path.empty() ? model::load_preset(preset_name)
                             : model::load_gripper_config(config_path);
}

namespace {

json sensitivity_json(const ContactSensitivity& p) {
  return {{"s_mm", p.s_mm},
          {"x_mm", p.point_mm.x()},
          {"y_mm", p.point_mm.y()},
          {"tip_ux_mm_per_n", p.tip_displacement_mm_per_n.x()},
          {"tip_uy_mm_per_n", p.tip_displacement_mm_per_n.y()},
          {"k_i9_n_per_mm", p.k_i9_n_per_mm},
          {"c_n_mm_per_n", p.c_n_mm_per_n},
          {"c_L_mm_per_n", p.c_L_mm_per_n},
          {"counts_per_n", p.counts_per_n},
          {"lever_arm_mm", p.lever_arm_mm},
          {"rope_per_rotation_mm_per_rad", p.rope_per_rotation_mm_per_rad}};
}

std::string node_role(const model::FingerGeometry& g, int id) {
  if (id == g.back_foot_node) return "back flank foot, clamped (pivot)";
  if (id == g.contact_foot_node) return "contact flank foot, clamped";
  if (id == g.tip_node) return "tip (terminal point)";
  if (id < g.tip_node) return "back flank";
  return "contact flank (contact node)";
}

json model_json(const FingerModel& m, const SensingMap& map) {
  const model::FingerGeometry& g = m.geometry;
  json j;
  j["source"] = m.config.source;
  json nodes = json::array();
  for (int id = 1; id <= g.node_count; ++id) {
    const auto& p = g.nodes_mm[static_cast<size_t>(id - 1)];
    nodes.push_back({{"id", id}, {"x_mm", p.x()}, {"y_mm", p.y()}, {"role", node_role(g, id)}});
  }
  j["nodes"] = nodes;
  json elements = json::array();
  for (const auto& s : g.segments) {
    const auto d = g.nodes_mm[static_cast<size_t>(s.node_b - 1)] -
                   g.nodes_mm[static_cast<size_t>(s.node_a - 1)];
    elements.push_back({{"id", s.id},
                        {"nodes", {s.node_a, s.node_b}},
                        {"kind", model::to_string(s.kind)},
                        {"length_mm", d.norm()},
                        {"thickness_mm", s.thickness_mm}});
  }
  j["elements"] = elements;
  j["mesh"] = {{"elements_per_segment", m.mesh.refinement.contact_flank},
               {"nodes", m.mesh.nodes_mm.size()},
               {"elements", m.mesh.elements.size()},
               {"dofs", m.frame.dof_count},
               {"free_dofs", m.frame.free_dof_count}};
  j["contact_flank"] = {
      {"length_mm", g.contact_flank_length_mm},
      {"angle_to_base_deg",
       model::rad_to_deg(std::atan2(-g.contact_tangent.y(), g.contact_tangent.x()))},
      {"inward_normal", {g.contact_inward_normal.x(), g.contact_inward_normal.y()}}};
  json waypoints = json::array();
  for (const auto& w : g.rope) {
    const auto p = g.waypoint_position_mm(w);
    json wj = {{"label", w.label},
               {"attach", w.attachment == model::WaypointAttachment::kBase ? "base" : "node"},
               {"x_mm", p.x()},
               {"y_mm", p.y()}};
    if (w.attachment == model::WaypointAttachment::kNode) {
      wj["node"] = w.node;
      wj["dx_mm"] = w.x_mm;
      wj["dy_mm"] = w.y_mm;
    }
    waypoints.push_back(wj);
  }
  j["rope"] = {{"length_mm", map.rope_length_mm},
               {"pulley_radius_mm", m.rope.pulley_radius_mm},
               {"counts_per_rad", map.counts_per_rad},
               {"waypoints", waypoints}};
  json at_nodes = json::array();
  for (size_t k = 0; k < map.at_contact_nodes.size(); ++k) {
    json row = sensitivity_json(map.at_contact_nodes[k]);
    row["node"] = map.contact_node_ids[k];
    at_nodes.push_back(row);
  }
  j["contact_nodes"] = at_nodes;
  json along = json::array();
  for (const auto& p : map.along_s) along.push_back(sensitivity_json(p));
  j["along_s"] = along;
  json spots = json::array();
  for (const auto& b : map.blind_spots) {
    spots.push_back({{"s_begin_mm", b.s_begin_mm},
                     {"s_end_mm", b.s_end_mm},
                     {"min_abs_counts_per_n", b.min_abs_counts_per_n}});
  }
  j["blind_spots"] = {{"threshold_counts_per_n", map.blind_spot_threshold_counts_per_n},
                      {"weak", spots},
                      {"sign_changes_s_mm", map.sign_changes_s_mm}};
  return j;
}

void print_sensitivity_header() {
  std::printf("  %6s %7s %13s %12s %12s %12s %10s %14s\n", "node", "s_mm", "k_i9_n_per_mm",
              "c_n_mm_per_n", "c_L_mm_per_n", "counts_per_n", "lever_mm", "dL/dphi_mm/rad");
}

void print_sensitivity(const char* node, const ContactSensitivity& p) {
  std::printf("  %6s %7.2f %13.4f %12.5f %12.6f %12.3f %10.2f %14.3f\n", node, p.s_mm,
              p.k_i9_n_per_mm, p.c_n_mm_per_n, p.c_L_mm_per_n, p.counts_per_n, p.lever_arm_mm,
              p.rope_per_rotation_mm_per_rad);
}

void print_text(const FingerModel& m, const SensingMap& map, int rows) {
  const model::FingerGeometry& g = m.geometry;
  const auto& cfg = m.config;
  std::printf("ropegrip model: %s\n", cfg.source.c_str());
  std::printf(
      "finger: %d crossbeams, %d interface nodes, %zu elements; mesh %d per segment = "
      "%zu elements, %d DOFs\n",
      g.crossbeams, g.node_count, g.segments.size(), m.mesh.refinement.contact_flank,
      m.mesh.elements.size(), m.frame.dof_count);
  std::printf("contact flank: %.3f mm long, %.2f deg to the base; E = %g MPa\n\n",
              g.contact_flank_length_mm,
              model::rad_to_deg(std::atan2(-g.contact_tangent.y(), g.contact_tangent.x())),
              cfg.material.youngs_modulus_mpa);
  std::printf("nodes\n  %4s %9s %9s  %s\n", "id", "x_mm", "y_mm", "role");
  for (int id = 1; id <= g.node_count; ++id) {
    const auto& p = g.nodes_mm[static_cast<size_t>(id - 1)];
    std::printf("  %4d %9.3f %9.3f  %s\n", id, p.x(), p.y(), node_role(g, id).c_str());
  }
  std::printf("\nelements\n  %4s %5s %5s  %-14s %10s %13s\n", "id", "a", "b", "kind", "length_mm",
              "thickness_mm");
  for (const auto& s : g.segments) {
    const double len = (g.nodes_mm[static_cast<size_t>(s.node_b - 1)] -
                        g.nodes_mm[static_cast<size_t>(s.node_a - 1)])
                           .norm();
    std::printf("  %4d %5d %5d  %-14s %10.3f %13.2f\n", s.id, s.node_a, s.node_b,
                model::to_string(s.kind), len, s.thickness_mm);
  }
  std::printf("\nrope: %zu waypoints, length %.3f mm; pulley r = %g mm, %.3f counts/rad\n",
              g.rope.size(), map.rope_length_mm, m.rope.pulley_radius_mm, map.counts_per_rad);
  for (const auto& w : g.rope) {
    const auto p = g.waypoint_position_mm(w);
    if (w.attachment == model::WaypointAttachment::kBase) {
      std::printf("  %-10s base          at (%8.3f, %8.3f)\n", w.label.c_str(), p.x(), p.y());
    } else {
      std::printf("  %-10s node %2d %+6.2f,%+6.2f at (%8.3f, %8.3f)\n", w.label.c_str(), w.node,
                  w.x_mm, w.y_mm, p.x(), p.y());
    }
  }
  std::printf(
      "\nsensing at the contact nodes (unit force along the contact flank's inward "
      "normal; s from the tip)\n");
  print_sensitivity_header();
  for (size_t k = 0; k < map.at_contact_nodes.size(); ++k) {
    print_sensitivity(std::to_string(map.contact_node_ids[k]).c_str(), map.at_contact_nodes[k]);
  }
  const size_t n = map.along_s.size();
  const size_t shown = std::min(n, static_cast<size_t>(rows));
  std::printf("\nalong s (%zu of %zu samples; --json for all)\n", shown, n);
  print_sensitivity_header();
  for (size_t r = 0; r < shown; ++r) {
    const size_t k = shown > 1 ? r * (n - 1) / (shown - 1) : 0;
    print_sensitivity("-", map.along_s[k]);
  }
  std::printf("\nblind spots (|counts_per_n| < %g):", map.blind_spot_threshold_counts_per_n);
  if (map.blind_spots.empty()) std::printf(" none");
  std::printf("\n");
  for (const auto& b : map.blind_spots) {
    std::printf("  s = %.2f … %.2f mm (min %.3f counts/N)\n", b.s_begin_mm, b.s_end_mm,
                b.min_abs_counts_per_n);
  }
  std::printf("rope sensitivity changes sign at:");
  if (map.sign_changes_s_mm.empty()) std::printf(" nowhere");
  for (double s : map.sign_changes_s_mm) std::printf(" s = %.2f mm", s);
  std::printf("\n");
}

}  // namespace

int run_model(const ModelOptions& options) {
  const FingerModel m = model::build_finger_model(options.source.load());
  const model::SensingWorkspace ws(m);
  const SensingMap map = model::compute_sensing_map(m, ws, options.samples);
  if (!options.svg_path.empty()) write_finger_svg(options.svg_path, m, map);
  if (options.json) {
    std::cout << model_json(m, map).dump(2) << "\n";
  } else {
    print_text(m, map, options.text_rows);
    if (!options.svg_path.empty()) std::printf("\nwrote %s\n", options.svg_path.c_str());
  }
  return 0;
}

}  // namespace ropegrip::cli
