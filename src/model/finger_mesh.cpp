#include "ropegrip/model/finger_mesh.hpp"

#include <algorithm>
#include <cmath>

namespace ropegrip::model {

FingerMesh build_finger_mesh(const FingerGeometry& g, int elements_per_segment) {
  return build_finger_mesh(g, MeshRefinement::uniform(elements_per_segment));
}

FingerMesh build_finger_mesh(const FingerGeometry& g, const MeshRefinement& refinement) {
  FingerMesh mesh;
  mesh.interface_node_count = g.node_count;
  mesh.refinement = refinement;
  mesh.nodes_mm = g.nodes_mm;
  mesh.clamped_nodes = {FingerMesh::mesh_node_of(g.back_foot_node),
                        FingerMesh::mesh_node_of(g.contact_foot_node)};
  mesh.contact_flank_length_mm = g.contact_flank_length_mm;
  for (const FingerSegment& seg : g.segments) {
    const int m = seg.kind == SegmentKind::kContactFlank ? refinement.contact_flank
                  : seg.kind == SegmentKind::kBackFlank  ? refinement.back_flank
                                                         : refinement.crossbeam;
    const int a = FingerMesh::mesh_node_of(seg.node_a);
    const int b = FingerMesh::mesh_node_of(seg.node_b);
    const Eigen::Vector2d pa = g.nodes_mm[static_cast<size_t>(a)];
    const Eigen::Vector2d pb = g.nodes_mm[static_cast<size_t>(b)];
    int previous = a;
    for (int k = 1; k <= m; ++k) {
      int next = b;
      if (k < m) {
        next = static_cast<int>(mesh.nodes_mm.size());
        mesh.nodes_mm.push_back(pa + (pb - pa) * (static_cast<double>(k) / m));
      }
      MeshElement e;
      e.node_a = previous;
      e.node_b = next;
      e.segment_id = seg.id;
      const Eigen::Vector2d d =
          mesh.nodes_mm[static_cast<size_t>(next)] - mesh.nodes_mm[static_cast<size_t>(previous)];
      e.length_mm = d.norm();
      e.cos_angle = d.x() / e.length_mm;
      e.sin_angle = d.y() / e.length_mm;
      e.area_mm2 = seg.thickness_mm * g.width_mm;
      e.second_moment_mm4 = g.width_mm * std::pow(seg.thickness_mm, 3) / 12.0;
      if (seg.kind == SegmentKind::kContactFlank) {
        mesh.contact_flank_elements.push_back(static_cast<int>(mesh.elements.size()));
      }
      mesh.elements.push_back(e);
      previous = next;
    }
  }
  return mesh;
}

ContactFlankLocation FingerMesh::locate_on_contact_flank(double s_mm) const {
  double s = std::clamp(s_mm, 0.0, contact_flank_length_mm);
  for (size_t k = 0; k < contact_flank_elements.size(); ++k) {
    const int e = contact_flank_elements[k];
    const double len = elements[static_cast<size_t>(e)].length_mm;
    if (s <= len || k + 1 == contact_flank_elements.size()) {
      return {e, std::min(s, len)};
    }
    s -= len;
  }
  return {contact_flank_elements.front(), 0.0};
}

}  // namespace ropegrip::model
