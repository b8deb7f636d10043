// The refined frame mesh of a finger: each segment of the interface geometry
// split into several elements, as many as its kind's refinement asks. Mesh nodes 0 … 2N+2 are the
// interface nodes 1 … 2N+3 in order; interior nodes follow (DESIGN.md §2.1).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "ropegrip/model/finger_geometry.hpp"

namespace ropegrip::model {

struct MeshElement {
  int node_a = 0;  // mesh node indices, 0-based
  int node_b = 0;
  int segment_id = 0;  // the FingerSegment it belongs to (1-based)
  double length_mm = 0.0;
  double cos_angle = 1.0;  // direction a→b against the global x axis
  double sin_angle = 0.0;
  double area_mm2 = 0.0;           // thickness × width
  double second_moment_mm4 = 0.0;  // width × thickness³ / 12
};

// Where a point on the contact flank lies in the mesh.
struct ContactFlankLocation {
  int element = 0;         // index into FingerMesh::elements
  double from_a_mm = 0.0;  // distance from the element's node_a (its tip-side end)
};

struct FingerMesh {
  int interface_node_count = 0;
  std::vector<Eigen::Vector2d> nodes_mm;
  std::vector<MeshElement> elements;
  std::vector<int> clamped_nodes;           // mesh nodes of interface nodes 1 and 2N+3
  std::vector<int> contact_flank_elements;  // tip→base, each with node_a toward the tip
  double contact_flank_length_mm = 0.0;
  MeshRefinement refinement;

  static int mesh_node_of(int interface_id) { return interface_id - 1; }
  int dof_count() const { return 3 * static_cast<int>(nodes_mm.size()); }
  // s in [0, contact_flank_length_mm] from the tip; clamped to the ends.
  ContactFlankLocation locate_on_contact_flank(double s_mm) const;
};

FingerMesh build_finger_mesh(const FingerGeometry& geometry, const MeshRefinement& refinement);
// Every segment split alike (the linear model's mesh).
FingerMesh build_finger_mesh(const FingerGeometry& geometry, int elements_per_segment);

}  // namespace ropegrip::model
