#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "ropegrip/twin/contact.hpp"
#include "ropegrip/twin/newton_solver.hpp"

namespace ropegrip::cli {
namespace {

struct NodalLoad {
  int node = 0;
  double fx_n = 0.0, fy_n = 0.0, mz_nmm = 0.0;
};

double parse_number(const std::string& text, const std::string& spec, const char* what) {
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || errno == ERANGE || !std::isfinite(v)) {
    throw UsageError("--load " + spec + ": " + what + " = '" + text +
                     "': expected a finite number");
  }
  // A finger breaks long before; larger values overflow the solve to NaN.
  if (std::fabs(v) > 1e6) {
    throw UsageError("--load " + spec + ": " + what + " = '" + text +
                     "': expected at most 1e6 (N or N·mm) in size");
  }
  return v;
}

NodalLoad parse_load(const std::string& spec, const model::FingerGeometry& g) {
  const std::string expected = "expected NODE:FX,FY[,MZ] (N, N·mm)";
  const auto colon = spec.find(':');
  if (colon == std::string::npos) throw UsageError("--load " + spec + ": no ':'; " + expected);
  NodalLoad load;
  const std::string node_text = spec.substr(0, colon);
  char* end = nullptr;
  const long node = std::strtol(node_text.c_str(), &end, 10);
  if (node_text.empty() || *end != '\0' || node < 1 || node > g.node_count) {
    throw UsageError("--load " + spec + ": node = '" + node_text +
                     "': expected an interface node id from 1 to " + std::to_string(g.node_count));
  }
  load.node = static_cast<int>(node);
  if (load.node == g.back_foot_node || load.node == g.contact_foot_node) {
    throw UsageError("--load " + spec + ": node " + node_text +
                     " is clamped, a load there moves nothing; expected a free node (2 to " +
                     std::to_string(g.node_count - 1) + ")");
  }
  std::vector<std::string> parts;
  std::string rest = spec.substr(colon + 1);
  size_t start = 0;
  while (true) {
    const auto comma = rest.find(',', start);
    parts.push_back(
        rest.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  if (parts.size() < 2 || parts.size() > 3) {
    throw UsageError("--load " + spec + ": " + std::to_string(parts.size()) + " components; " +
                     expected);
  }
  load.fx_n = parse_number(parts[0], spec, "FX");
  load.fy_n = parse_number(parts[1], spec, "FY");
  if (parts.size() == 3) load.mz_nmm = parse_number(parts[2], spec, "MZ");
  return load;
}

}  // namespace

namespace {

nlohmann::json node_table(const model::FingerGeometry& g, const Eigen::VectorXd& q) {
  nlohmann::json nodes = nlohmann::json::array();
  for (int id = 1; id <= g.node_count; ++id) {
    const int n = model::FingerMesh::mesh_node_of(id);
    nodes.push_back({{"id", id},
                     {"ux_mm", q(model::dof_index(n, 0))},
                     {"uy_mm", q(model::dof_index(n, 1))},
                     {"rz_rad", q(model::dof_index(n, 2))}});
  }
  return nodes;
}

nlohmann::json reaction_table(const model::FingerGeometry& g, const Eigen::VectorXd& r) {
  nlohmann::json reactions = nlohmann::json::array();
  for (int id : {g.back_foot_node, g.contact_foot_node}) {
    const int n = model::FingerMesh::mesh_node_of(id);
    reactions.push_back({{"node", id},
                         {"fx_n", r(model::dof_index(n, 0))},
                         {"fy_n", r(model::dof_index(n, 1))},
                         {"mz_nmm", r(model::dof_index(n, 2))}});
  }
  return reactions;
}

void print_solution(const nlohmann::json& j, const model::FingerGeometry& g) {
  std::printf("  %4s %12s %12s %12s\n", "node", "ux_mm", "uy_mm", "rz_rad");
  for (const auto& n : j["nodes"]) {
    std::printf("  %4d %12.6f %12.6f %12.6f%s\n", n["id"].get<int>(), n["ux_mm"].get<double>(),
                n["uy_mm"].get<double>(), n["rz_rad"].get<double>(),
                n["id"].get<int>() == g.tip_node ? "  (tip)" : "");
  }
  std::printf("reactions\n  %4s %12s %12s %14s\n", "node", "fx_n", "fy_n", "mz_nmm");
  for (const auto& r : j["reactions"]) {
    std::printf("  %4d %12.6f %12.6f %14.6f\n", r["node"].get<int>(), r["fx_n"].get<double>(),
                r["fy_n"].get<double>(), r["mz_nmm"].get<double>());
  }
}

Eigen::VectorXd nodal_loads(const SolveOptions& options, const model::FingerGeometry& g,
                            int dof_count) {
  Eigen::VectorXd f = Eigen::VectorXd::Zero(dof_count);
  for (const auto& spec : options.loads) {
    const NodalLoad l = parse_load(spec, g);
    const int n = model::FingerMesh::mesh_node_of(l.node);
    f(model::dof_index(n, 0)) += l.fx_n;
    f(model::dof_index(n, 1)) += l.fy_n;
    f(model::dof_index(n, 2)) += l.mz_nmm;
  }
  return f;
}

void require_converged(const twin::NewtonReport& r, const char* what) {
  if (!r.converged) {
    throw UsageError(std::string(what) + ": no equilibrium found (" + r.reason +
                     "); try more --steps or a smaller load");
  }
}

}  // namespace

int run_solve(const SolveOptions& options) {
  const model::FingerModel m = model::build_finger_model(options.source.load());
  const model::FingerGeometry& g = m.geometry;
  const bool indenter =
      options.indenter_radius_mm > 0.0 || options.indent_node != 0 || options.indent_mm != 0.0;
  if (indenter == !options.loads.empty()) {
    throw UsageError(indenter ? "--load cannot be combined with an indenter"
                              : "expected --load NODE:FX,FY[,MZ], or --indenter-radius-mm R with "
                                "--indent-node NODE and --indent-mm D");
  }
  nlohmann::json j;
  j["source"] = m.config.source;
  j["tip_node"] = g.tip_node;
  if (!indenter && !options.nonlinear) {
    const Eigen::VectorXd f = nodal_loads(options, g, m.frame.dof_count);
    model::LinearFrameData data(m.frame);
    model::solve_linear(m.frame, data, f);
    const Eigen::VectorXd& q = data.displacement;
    Eigen::VectorXd gradient(m.frame.dof_count);
    model::rope_length_gradient(m.rope, m.mesh, Eigen::VectorXd::Zero(m.frame.dof_count), gradient);
    j["solver"] = "linear";
    j["nodes"] = node_table(g, q);
    j["reactions"] = reaction_table(g, data.reactions);
    j["rope_length_change_mm"] = gradient.dot(q);
    j["rope_length_change_exact_mm"] =
        model::rope_length_mm(m.rope, m.mesh, q) - m.rope.undeformed_length_mm;
  } else {
    // Nonlinear: the twin's co-rotational finger on a refined mesh.
    const model::MeshRefinement refinement =
        options.elements_per_segment > 0
            ? model::MeshRefinement::uniform(options.elements_per_segment)
            : m.config.twin.mesh;
    const model::FingerMesh mesh = model::build_finger_mesh(g, refinement);
    const model::RopeModel rope = model::build_rope_model(g, mesh, m.config.rope);
    const twin::NonlinearFrameModel frame =
        twin::build_nonlinear_frame_model(mesh, m.config.material.youngs_modulus_mpa);
    twin::NonlinearFrameData data(frame);
    twin::reset(data);
    twin::NewtonReport report;
    j["solver"] = "nonlinear";
    j["mesh"] = {{"contact_flank_elements_per_segment", refinement.contact_flank},
                 {"back_flank_elements_per_segment", refinement.back_flank},
                 {"crossbeam_elements", refinement.crossbeam},
                 {"elements", mesh.elements.size()}};
    if (!indenter) {
      const Eigen::VectorXd f = nodal_loads(options, g, frame.dof_count);
      report = twin::solve_static(frame, data, f, options.steps);
      require_converged(report, "nonlinear solve");
    } else {
      // The twin samples the flank's surface every 0.4 mm or so (8 samples an
      // element): a smaller circle can fall between them and read 0 N.
      if (!(options.indenter_radius_mm >= 1.0) || !std::isfinite(options.indenter_radius_mm)) {
        throw UsageError("--indenter-radius-mm " + std::to_string(options.indenter_radius_mm) +
                         ": expected a radius of at least 1 mm (the twin's contact samples are "
                         "about 0.4 mm apart)");
      }
      if (!g.is_contact_node(options.indent_node)) {
        throw UsageError("--indent-node " + std::to_string(options.indent_node) +
                         ": expected a contact node from " + std::to_string(g.tip_node + 1) +
                         " to " + std::to_string(g.contact_foot_node - 1));
      }
      if (!(options.indent_mm > 0.0) || !std::isfinite(options.indent_mm)) {
        throw UsageError("--indent-mm " + std::to_string(options.indent_mm) +
                         ": expected a positive indentation in mm");
      }
      const double half = 0.5 * m.config.finger.flank_thickness_mm;
      const Eigen::Vector2d n = g.contact_inward_normal;
      // First touching the outer surface at the node, then moved along n.
      const Eigen::Vector2d start = g.nodes_mm[static_cast<size_t>(options.indent_node - 1)] -
                                    (half + options.indenter_radius_mm) * n;
      const Eigen::Vector2d end = start + options.indent_mm * n;
      twin::CircleContact contact(g, mesh, half, m.config.twin.rigid_contact_stiffness_n_per_mm);
      contact.set_circle(start, end, options.indenter_radius_mm);
      const Eigen::VectorXd zero = Eigen::VectorXd::Zero(frame.dof_count);
      report =
          twin::solve_static(frame, data, zero, options.steps, twin::NewtonOptions{}, {&contact});
      require_converged(report, "indentation");
      const twin::ContactResult c = contact.evaluate(data.q);
      j["indenter"] = {{"radius_mm", options.indenter_radius_mm},
                       {"node", options.indent_node},
                       {"indent_mm", options.indent_mm},
                       {"centre_mm", {end.x(), end.y()}}};
      // The force the indenter applies to the finger, and its magnitude.
      j["contact"] = {{"fx_n", c.force_on_finger_n.x()},
                      {"fy_n", c.force_on_finger_n.y()},
                      {"force_n", c.force_n},
                      {"position_s_mm", c.position_s_mm},
                      {"span_s_mm", {c.span_begin_s_mm, c.span_end_s_mm}},
                      {"penetration_mm", c.max_penetration_mm},
                      {"points", c.active_segments}};
    }
    j["nodes"] = node_table(g, data.q);
    j["reactions"] = reaction_table(g, data.reactions);
    j["rope_length_change_mm"] =
        model::rope_length_mm(rope, mesh, data.q) - rope.undeformed_length_mm;
    j["newton"] = {{"iterations", report.iterations},
                   {"load_steps", report.load_steps},
                   {"residual_norm", report.residual_norm}};
  }

  if (options.json) {
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  std::printf("ropegrip solve (%s): %s\n", j["solver"].get<std::string>().c_str(),
              m.config.source.c_str());
  if (j.contains("contact")) {
    const auto& c = j["contact"];
    std::printf(
        "indenter R = %g mm at node %d, %g mm deep: contact force (%.5f, %.5f) N, "
        "|F| = %.5f N, at s = %.3f mm, span %.3f … %.3f mm\n",
        options.indenter_radius_mm, options.indent_node, options.indent_mm, c["fx_n"].get<double>(),
        c["fy_n"].get<double>(), c["force_n"].get<double>(), c["position_s_mm"].get<double>(),
        c["span_s_mm"][0].get<double>(), c["span_s_mm"][1].get<double>());
  }
  print_solution(j, g);
  std::printf("rope length change: %.6f mm\n", j["rope_length_change_mm"].get<double>());
  if (j.contains("newton")) {
    std::printf("newton: %d iterations over %d load steps, residual %.3g\n",
                j["newton"]["iterations"].get<int>(), j["newton"]["load_steps"].get<int>(),
                j["newton"]["residual_norm"].get<double>());
  }
  return 0;
}

}  // namespace ropegrip::cli
