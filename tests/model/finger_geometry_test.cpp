// Finger numbering (DESIGN.md §2.1), rope routing and the refined mesh.
#include "ropegrip/model/finger_geometry.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "ropegrip/model/angles.hpp"
#include "ropegrip/model/finger_mesh.hpp"

namespace ropegrip::model {
namespace {

GripperConfig paper_with(int crossbeams) {
  GripperConfig c = load_preset("paper");
  c.finger.crossbeams = crossbeams;
  return c;
}

TEST(FingerGeometry, PaperNumbering) {
  const FingerGeometry g = build_finger_geometry(load_preset("paper"));
  ASSERT_EQ(g.node_count, 17);
  EXPECT_EQ(g.segments.size(), 23u);
  EXPECT_EQ(g.tip_node, 9);
  EXPECT_EQ(g.contact_foot_node, 17);
  EXPECT_EQ(g.contact_nodes, (std::vector<int>{10, 11, 12, 13, 14, 15, 16}));
  // Nodes 1…9 up the back flank, 9…17 down the contact flank.
  for (int k = 1; k <= 9; ++k) {
    EXPECT_DOUBLE_EQ(g.nodes_mm[static_cast<size_t>(k - 1)].x(), 0.0);
    EXPECT_DOUBLE_EQ(g.nodes_mm[static_cast<size_t>(k - 1)].y(), 12.5 * (k - 1));
  }
  // Crossbeam k joins node k and node 18 − k (k = 2…8), parallel to the base.
  for (int k = 2; k <= 8; ++k) {
    const FingerSegment& s = g.segments[static_cast<size_t>(16 + k - 2)];
    EXPECT_EQ(s.kind, SegmentKind::kCrossbeam);
    EXPECT_EQ(s.node_a, k);
    EXPECT_EQ(s.node_b, 18 - k);
    EXPECT_DOUBLE_EQ(g.nodes_mm[static_cast<size_t>(s.node_a - 1)].y(),
                     g.nodes_mm[static_cast<size_t>(s.node_b - 1)].y());
  }
  // The contact flank at ≈64.1° to the base (the paper's 64.14°).
  EXPECT_NEAR(rad_to_deg(std::atan2(-g.contact_tangent.y(), g.contact_tangent.x())), 64.12, 0.01);
  EXPECT_NEAR(g.contact_flank_length_mm, std::hypot(100.0, 48.5), 1e-12);
  EXPECT_LT(g.contact_inward_normal.x(), 0.0);
  EXPECT_NEAR(g.contact_inward_normal.dot(g.contact_tangent), 0.0, 1e-15);
  EXPECT_NEAR(g.contact_s_mm(13), 4.0 / 8.0 * g.contact_flank_length_mm, 1e-12);
  EXPECT_NEAR((g.contact_point_mm(g.contact_s_mm(11)) - g.nodes_mm[10]).norm(), 0.0, 1e-12);
}

class CrossbeamCount : public ::testing::TestWithParam<int> {};

TEST_P(CrossbeamCount, HasTwoNPlusThreeNodesAndAlternatingHoles) {
  const int n = GetParam();
  const FingerGeometry g = build_finger_geometry(paper_with(n));
  EXPECT_EQ(g.node_count, 2 * n + 3);
  EXPECT_EQ(static_cast<int>(g.segments.size()), 3 * n + 2);
  EXPECT_EQ(static_cast<int>(g.contact_nodes.size()), n);
  // anchor, N holes, exit, N eyelets, pulley.
  ASSERT_EQ(static_cast<int>(g.rope.size()), 2 * n + 3);
  EXPECT_EQ(g.rope.front().label, "anchor");
  EXPECT_EQ(g.rope.back().label, "pulley");
  for (int j = 1; j <= n; ++j) {
    const RopeWaypoint& hole = g.rope[static_cast<size_t>(j)];
    const bool back_end = j % 2 == 1;
    EXPECT_EQ(hole.node, back_end ? j + 1 : 2 * n + 3 - j) << "hole " << j;
    EXPECT_GT(back_end ? hole.x_mm : -hole.x_mm, 0.0) << "hole " << j << " points along its beam";
  }
}

INSTANTIATE_TEST_SUITE_P(Counts, CrossbeamCount, ::testing::Values(1, 2, 3, 5, 7, 9));

TEST(FingerMesh, RefinementKeepsTheInterfaceNumbering) {
  const FingerGeometry g = build_finger_geometry(load_preset("paper"));
  for (int m : {1, 2, 5}) {
    const FingerMesh mesh = build_finger_mesh(g, m);
    EXPECT_EQ(mesh.elements.size(), g.segments.size() * static_cast<size_t>(m));
    EXPECT_EQ(mesh.nodes_mm.size(), 17u + g.segments.size() * static_cast<size_t>(m - 1));
    for (int id = 1; id <= 17; ++id) {
      EXPECT_EQ(mesh.nodes_mm[static_cast<size_t>(FingerMesh::mesh_node_of(id))],
                g.nodes_mm[static_cast<size_t>(id - 1)]);
    }
    EXPECT_EQ(mesh.contact_flank_elements.size(), static_cast<size_t>(8 * m));
    double total = 0.0;
    for (int e : mesh.contact_flank_elements)
      total += mesh.elements[static_cast<size_t>(e)].length_mm;
    EXPECT_NEAR(total, g.contact_flank_length_mm, 1e-9);
    const ContactFlankLocation mid = mesh.locate_on_contact_flank(0.5 * total);
    const MeshElement& e = mesh.elements[static_cast<size_t>(mid.element)];
    const Eigen::Vector2d p = mesh.nodes_mm[static_cast<size_t>(e.node_a)] +
                              mid.from_a_mm * Eigen::Vector2d(e.cos_angle, e.sin_angle);
    EXPECT_NEAR((p - g.contact_point_mm(0.5 * total)).norm(), 0.0, 1e-9);
  }
}

TEST(FingerMesh, AGradedMeshSplitsEachKindAsAsked) {
  const FingerGeometry g = build_finger_geometry(load_preset("paper"));
  const MeshRefinement r{4, 2, 1};
  const FingerMesh mesh = build_finger_mesh(g, r);
  // 8 contact-flank and 8 back-flank segments, 7 crossbeams.
  EXPECT_EQ(mesh.elements.size(), static_cast<size_t>(8 * 4 + 8 * 2 + 7));
  EXPECT_EQ(mesh.elements.size(), static_cast<size_t>(r.element_count(g.crossbeams)));
  EXPECT_EQ(mesh.nodes_mm.size(), static_cast<size_t>(17 + 8 * 3 + 8 * 1));
  EXPECT_EQ(mesh.contact_flank_elements.size(), 32u);
  std::vector<int> per_segment(g.segments.size() + 1, 0);
  for (const MeshElement& e : mesh.elements) ++per_segment[static_cast<size_t>(e.segment_id)];
  for (const FingerSegment& s : g.segments) {
    const int expected = s.kind == SegmentKind::kContactFlank ? 4
                         : s.kind == SegmentKind::kBackFlank  ? 2
                                                              : 1;
    EXPECT_EQ(per_segment[static_cast<size_t>(s.id)], expected) << "segment " << s.id;
  }
  for (int id = 1; id <= 17; ++id) {
    EXPECT_EQ(mesh.nodes_mm[static_cast<size_t>(FingerMesh::mesh_node_of(id))],
              g.nodes_mm[static_cast<size_t>(id - 1)]);
  }
  // The preset's twin mesh is this kind of graded mesh.
  EXPECT_EQ(load_preset("paper").twin.mesh.contact_flank, 4);
  EXPECT_EQ(load_preset("paper").twin.mesh.crossbeam, 1);
}

}  // namespace
}  // namespace ropegrip::model
