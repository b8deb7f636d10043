// The twin's force terms (object contact, rope tension): residuals against the
// energies they derive from, tangents against finite differences with the
// shared checker.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>
#include <utility>

#include "finite_difference.hpp"
#include "ropegrip/model/finger_model.hpp"
#include "ropegrip/twin/contact.hpp"
#include "ropegrip/twin/newton_solver.hpp"
#include "ropegrip/twin/rope_tension.hpp"

namespace ropegrip::twin {
namespace {

struct FingerSetup {
  model::FingerModel design;
  model::FingerMesh mesh;
  model::RopeModel rope;
  NonlinearFrameModel frame;

  explicit FingerSetup(int elements_per_segment)
      : design(model::build_finger_model(model::load_preset("paper"))),
        mesh(model::build_finger_mesh(design.geometry, elements_per_segment)),
        rope(model::build_rope_model(design.geometry, mesh, design.config.rope)),
        frame(build_nonlinear_frame_model(mesh, 35.0, RopeTension::couplings(rope))) {}
};

// The term's residual on all DOFs and its tangent as a dense free×free matrix
// (in the free-DOF order of model.free_dofs).
void evaluate(const NonlinearFrameModel& frame, ForceTerm& term, const Eigen::VectorXd& q,
              Eigen::VectorXd& residual, Eigen::MatrixXd* tangent, double load_factor = 1.0) {
  NonlinearFrameData data(frame);
  data.tangent.coeffs().setZero();
  residual.setZero(frame.dof_count);
  TangentAccumulator k(frame, data.tangent);
  term.add(frame, q, load_factor, residual, k);
  if (tangent == nullptr) return;
  const Eigen::MatrixXd upper = Eigen::MatrixXd(data.tangent);
  Eigen::MatrixXd full = upper + upper.transpose();
  full.diagonal() = upper.diagonal();
  *tangent = full;
}

Eigen::VectorXd free_part(const NonlinearFrameModel& frame, const Eigen::VectorXd& full) {
  Eigen::VectorXd out(frame.free_dof_count);
  for (int f = 0; f < frame.free_dof_count; ++f)
    out(f) = full(frame.free_dofs[static_cast<size_t>(f)]);
  return out;
}

Eigen::VectorXd from_free(const NonlinearFrameModel& frame, const Eigen::VectorXd& base,
                          const Eigen::VectorXd& free) {
  Eigen::VectorXd q = base;
  for (int f = 0; f < frame.free_dof_count; ++f)
    q(frame.free_dofs[static_cast<size_t>(f)]) = free(f);
  return q;
}

void expect_tangent_matches(const NonlinearFrameModel& frame, ForceTerm& term,
                            const Eigen::VectorXd& q, double abs_tol) {
  Eigen::VectorXd r;
  Eigen::MatrixXd k;
  evaluate(frame, term, q, r, &k);
  const auto check = testing::check_jacobian(
      [&](const Eigen::VectorXd& x, Eigen::VectorXd& out) {
        Eigen::VectorXd full;
        evaluate(frame, term, from_free(frame, q, x), full, nullptr);
        out = free_part(frame, full);
      },
      free_part(frame, q), k, {1e-6, 1e-4, abs_tol});
  EXPECT_TRUE(check.passed) << check.report();
}

TEST(RopeTension, ResidualIsTensionTimesTheLengthGradient) {
  FingerSetup s(2);
  RopeTension term(s.rope, s.mesh);
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 1.0);
  Eigen::VectorXd q(s.frame.dof_count);
  for (int i = 0; i < q.size(); ++i) q(i) = (i % 3 == 2 ? 0.05 : 0.5) * noise(rng);
  for (int c : s.frame.clamped_dofs) q(c) = 0.0;
  Eigen::VectorXd r;
  evaluate(s.frame, term, q, r, nullptr);
  Eigen::VectorXd g(s.frame.dof_count);
  model::rope_length_gradient(s.rope, s.mesh, q, g);
  EXPECT_LT((r - s.rope.spring_tension_n * g).cwiseAbs().maxCoeff(), 1e-12);
  expect_tangent_matches(s.frame, term, q, 1e-8);
}

TEST(CircleContact, ForceAndTangentOfAPenetratingCircle) {
  FingerSetup s(2);
  const model::FingerGeometry& g = s.design.geometry;
  CircleContact contact(g, s.mesh, 1.5, 50.0);
  // A 40 mm circle pressed 2 mm into the flank 2 mm below node 13 (inside
  // a segment, away from the region boundaries at the nodes).
  const double radius = 40.0;
  const double s_contact = g.contact_s_mm(13) + 2.0;
  const Eigen::Vector2d centre =
      g.contact_point_mm(s_contact) - (1.5 + radius - 2.0) * g.contact_inward_normal;
  contact.set_circle(centre, centre, radius);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(s.frame.dof_count);
  const ContactResult r = contact.evaluate(q);
  ASSERT_TRUE(r.in_contact);
  // The samples inside the circle straddle the contact symmetrically.
  EXPECT_NEAR(r.position_s_mm, s_contact, 0.5);
  const double half_chord = std::sqrt(2.0 * radius * 2.0 - 4.0);
  EXPECT_NEAR(r.span_begin_s_mm, s_contact - half_chord, 1.0);
  EXPECT_NEAR(r.span_end_s_mm, s_contact + half_chord, 1.0);
  EXPECT_NEAR(r.max_penetration_mm, 2.0, 0.01);
  EXPECT_GT(r.active_segments, 10);
  // The force pushes the finger along the inward normal.
  EXPECT_GT(r.force_on_finger_n.dot(g.contact_inward_normal), 0.999 * r.force_n);
  EXPECT_NEAR(contact.clearance_mm(q), -2.0, 0.01);
  // The residual's translational parts sum to minus the force on the finger.
  Eigen::VectorXd residual;
  evaluate(s.frame, contact, q, residual, nullptr);
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  for (int n = 0; n < s.frame.node_count; ++n) sum += residual.segment<2>(3 * n);
  EXPECT_NEAR((sum + r.force_on_finger_n).norm(), 0.0, 1e-9);
  // Tangent against finite differences of the residual, at rest and deformed.
  expect_tangent_matches(s.frame, contact, q, 1e-4);
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 1.0);
  for (int i = 0; i < q.size(); ++i) q(i) = (i % 3 == 2 ? 0.01 : 0.2) * noise(rng);
  for (int c : s.frame.clamped_dofs) q(c) = 0.0;
  expect_tangent_matches(s.frame, contact, q, 1e-4);
}

// A circle of the radius pressed 0.5 mm into the flank's surface (half its
// 1.5 mm thickness off the axis) 2 mm past node 13.
Eigen::Vector2d pressing_circle_centre(const model::FingerGeometry& g, double radius) {
  return g.contact_point_mm(g.contact_s_mm(13) + 2.0) -
         (1.5 + radius - 0.5) * g.contact_inward_normal;
}

// The finger at rest, pressed by a 40 mm circle with friction μ = 0.5, the
// contact's circle held where it touches (the friction tests' start).
struct FrictionPress {
  FingerSetup s{2};
  const model::FingerGeometry& g = s.design.geometry;
  CircleContact contact{g, s.mesh, 1.5, 100.0};
  const double radius = 40.0;
  const Eigen::Vector2d centre = pressing_circle_centre(g, radius);
  const Eigen::VectorXd q = Eigen::VectorXd::Zero(s.frame.dof_count);
  FrictionPress() {
    contact.set_friction(0.5);
    contact.set_circle(centre, centre, radius);
  }
};

TEST(CircleContact, FrictionHoldsTheFingerUntilTheCone) {
  FrictionPress p;
  p.contact.commit(p.q);  // the samples inside start sticking
  const ContactResult stuck = p.contact.evaluate(p.q);
  EXPECT_NEAR(stuck.friction_force_n, 0.0, 1e-9);
  // Slide the object 0.001 mm along the flank: sticking, an elastic pull.
  const Eigen::Vector2d along = p.g.contact_tangent;
  p.contact.set_circle(p.centre, p.centre + 0.001 * along, p.radius);
  const ContactResult pulled = p.contact.evaluate(p.q);
  EXPECT_GT(pulled.friction_force_n, 0.0);
  EXPECT_EQ(pulled.slipping, 0);
  EXPECT_GT(pulled.force_on_finger_n.dot(along), 0.0);  // dragged along with the object
  // While the anchors and cones are fixed (one solve), friction is the
  // gradient of a potential: its tangent is exact.
  expect_tangent_matches(p.s.frame, p.contact, p.q, 1e-6);
  // Slide 1 mm: the anchored samples slip, friction at μ times their last
  // normal force (a sample that came into contact on the way has no anchor yet).
  p.contact.set_circle(p.centre, p.centre + 1.0 * along, p.radius);
  const ContactResult slid = p.contact.evaluate(p.q);
  EXPECT_GE(slid.slipping, stuck.active_segments - 2);
  EXPECT_LE(slid.friction_force_n, 0.5 * stuck.normal_force_n + 1e-9);
  EXPECT_GE(slid.friction_force_n, 0.85 * 0.5 * stuck.normal_force_n);
}

// Friction turned off with anchors in place: the next commit forgets them
// (a frictionless commit with no anchor returns at once; with anchors left
// from a coefficient it must still clear them), and no friction acts after.
TEST(CircleContact, ACommitAfterFrictionIsTurnedOffForgetsTheAnchors) {
  FrictionPress p;
  const FrictionCommit anchored = p.contact.commit(p.q);
  ASSERT_GT(anchored.new_anchors, 0);
  p.contact.set_friction(0.0);
  const FrictionCommit forgot = p.contact.commit(p.q);
  EXPECT_TRUE(forgot.changed);
  EXPECT_EQ(forgot.anchored, 0);
  // Turned on again, the samples start afresh: new anchors, none slid.
  p.contact.set_friction(0.5);
  p.contact.set_circle(p.centre, p.centre + 0.001 * p.g.contact_tangent, p.radius);
  EXPECT_NEAR(p.contact.evaluate(p.q).friction_force_n, 0.0, 1e-12);
  const FrictionCommit again = p.contact.commit(p.q);
  EXPECT_GT(again.new_anchors, 0);
  EXPECT_EQ(again.anchored, 0);
  EXPECT_FALSE(p.contact.commit(p.q).changed);
}

// The friction term's tangent against central differences of its residual,
// with the shared checker: in stick (gaps within the regularisation) and in
// slip (gaps far beyond it), at rest and in a deformed state, with the rigid
// penalty of the twin and an object that slides and turns. The friction of a
// Tresca step is the gradient of a potential, so its tangent is symmetric;
// the checker fails it without the curvature of the gap (∇²g).
TEST(CircleContact, FrictionTangentMatchesDifferencesInStickAndSlip) {
  FingerSetup s(2);
  const model::FingerGeometry& g = s.design.geometry;
  const double k = 2000.0;
  const double radius = 45.0;
  const Eigen::Vector2d centre = g.contact_point_mm(g.contact_s_mm(13) + 2.0) -
                                 (1.5 + radius - 0.02) * g.contact_inward_normal;
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 1.0);
  Eigen::VectorXd deformed = Eigen::VectorXd::Zero(s.frame.dof_count);
  for (int i = 0; i < deformed.size(); ++i) deformed(i) = (i % 3 == 2 ? 1e-4 : 1e-3) * noise(rng);
  for (int c : s.frame.clamped_dofs) deformed(c) = 0.0;
  struct Case {
    const char* name;
    double slide_mm;  // the object moves this far along the flank after the anchors are set
    bool slip;
  };
  for (const Case& c : {Case{"stick", 4e-4, false}, Case{"slip", 0.05, true}}) {
    for (const Eigen::VectorXd& q :
         {Eigen::VectorXd(Eigen::VectorXd::Zero(s.frame.dof_count)), deformed}) {
      SCOPED_TRACE(c.name);
      CircleContact contact(g, s.mesh, 1.5, k);
      contact.set_friction(0.5);
      contact.set_circle(centre, centre, radius);
      const FrictionCommit anchored = contact.commit(Eigen::VectorXd::Zero(s.frame.dof_count));
      ASSERT_GE(anchored.new_anchors, 3);
      // The object slides and turns a little (about its centre) meanwhile.
      const Eigen::Vector2d moved = centre + c.slide_mm * g.contact_tangent;
      contact.set_circle(moved, moved, radius, 0.0, 1e-6);
      const ContactResult r = contact.evaluate(q);
      ASSERT_TRUE(r.in_contact);
      ASSERT_GT(r.friction_force_n, 0.0);
      if (c.slip) {
        EXPECT_EQ(r.slipping, anchored.new_anchors);
        EXPECT_GT(r.max_tangential_gap_mm, 10.0 * contact.stick_gap_limit_mm());
      } else {
        EXPECT_EQ(r.slipping, 0);
        EXPECT_LT(r.max_tangential_gap_mm, contact.stick_gap_limit_mm());
      }
      Eigen::VectorXd residual;
      Eigen::MatrixXd tangent;
      evaluate(s.frame, contact, q, residual, &tangent);
      const auto fd = [&](const Eigen::VectorXd& x, Eigen::VectorXd& out) {
        Eigen::VectorXd full;
        evaluate(s.frame, contact, from_free(s.frame, q, x), full, nullptr);
        out = free_part(s.frame, full);
      };
      // Central differences over 1e-7 mm of a tanh over ε = 1 µm: truncation
      // ~(h/ε)² of the stick stiffness, hence the absolute tolerance
      // (5·10⁻⁸ of the largest entry, the penalty's 2000 N/mm and more).
      const testing::DifferenceOptions options{1e-7, 1e-5, 2e-3};
      const auto check = testing::check_jacobian(fd, free_part(s.frame, q), tangent, options);
      EXPECT_TRUE(check.passed) << check.report();
      std::printf("[ friction tangent ] %s: max error %.3g (largest entry %.3g)\n", c.name,
                  check.max_abs_error, tangent.cwiseAbs().maxCoeff());
      // The same term without the friction makes a different tangent the
      // checker rejects: friction is in it, not hidden under the penalty.
      CircleContact frictionless(g, s.mesh, 1.5, k);
      frictionless.set_circle(moved, moved, radius, 0.0, 1e-6);
      Eigen::VectorXd r0;
      Eigen::MatrixXd k0;
      evaluate(s.frame, frictionless, q, r0, &k0);
      EXPECT_FALSE(testing::check_jacobian(fd, free_part(s.frame, q), k0, options).passed);
    }
  }
}

// A grasp in miniature, tick by tick as the twin runs it: the finger (with
// its rope) turns about its pivot, the finger-frame origin, into a fixed
// 90 mm object first touching the flank at node 13; in the finger frame the
// object turns about the origin by the finger's angle. One Newton solve per
// tick, then the contact's forces and commit().
struct MiniGrasp {
  FingerSetup s;
  RopeTension rope;
  CircleContact contact;
  NonlinearFrameData data;
  Eigen::VectorXd zero;
  Eigen::Vector2d centre0;
  double radius = 45.0;
  double angle = 0.0;
  int iterations = 0;

  MiniGrasp(double friction, int elements_per_segment)
      : s(elements_per_segment),
        rope(s.rope, s.mesh),
        contact(s.design.geometry, s.mesh, 1.5, 2000.0),
        data(s.frame),
        zero(Eigen::VectorXd::Zero(s.frame.dof_count)) {
    const model::FingerGeometry& g = s.design.geometry;
    centre0 = g.contact_point_mm(g.contact_s_mm(13)) - (1.5 + radius) * g.contact_inward_normal;
    contact.set_friction(friction);
    reset(data);
    if (!solve_static(s.frame, data, zero, 1, NewtonOptions{}, {&rope}).converged) {
      throw std::runtime_error("rest state");
    }
  }
  Eigen::Vector2d centre(double a) const {
    return Eigen::Vector2d(std::cos(a) * centre0.x() - std::sin(a) * centre0.y(),
                           std::sin(a) * centre0.x() + std::cos(a) * centre0.y());
  }
  // One tick: the finger turns by `step` rad. Returns the contact at the new
  // equilibrium (before commit) and what commit did.
  std::pair<ContactResult, FrictionCommit> tick(double step) {
    const double next = angle + step;
    contact.set_circle(centre(angle), centre(next), radius, angle, next);
    NewtonOptions o;
    o.force_tolerance_n = 1e-7;
    const NewtonReport r = solve_static(s.frame, data, zero, 1, o, {&rope, &contact});
    if (!r.converged) throw std::runtime_error(r.reason);
    iterations += r.iterations;
    angle = next;
    const ContactResult c = contact.evaluate(data.q);
    return {c, contact.commit(data.q)};
  }
};

// With a large μ the contact sticks: no anchored sample slides along the
// object between ticks beyond the regularisation (its gap stays within
// ε·atanh(0.99) of its anchor), and the contact stays on its first-touch
// point. At μ = 0.5 the same closing slides the loaded samples every tick:
// the rotation drives the contact point 52° off the normal, and the flank,
// stiff along itself (≈25 N/mm) and soft across (≈1 N/mm), would need μ of
// the order of a hundred to hold it (at μ = 100 it still slips some 7 µm a
// tick).
TEST(CircleContact, ALargeFrictionSticksAndASmallOneSlides) {
  for (double mu : {0.5, 1000.0}) {
    SCOPED_TRACE(mu);
    MiniGrasp grasp(mu, 2);
    double slipped_share_sum = 0.0, slip_max = 0.0, gap_max = 0.0;
    int ticks = 0;
    ContactResult last;
    while (last.force_n < 5.0 && ticks < 1000) {
      const auto [c, commit] = grasp.tick(5e-4);
      last = c;
      if (!c.in_contact) continue;
      ++ticks;
      slipped_share_sum += commit.slipped_normal_force_n / c.normal_force_n;
      slip_max = std::max(slip_max, commit.max_slip_mm);
      gap_max = std::max(gap_max, c.max_tangential_gap_mm);
    }
    ASSERT_GE(last.force_n, 5.0);
    const double first_s = grasp.s.design.geometry.contact_s_mm(13);
    std::printf(
        "[ stick ] mu %g: %d ticks in contact to %.2f N (s %.2f mm, first %.2f mm); "
        "slipped share of the normal force %.3f; largest slip %.3g mm, gap %.3g mm "
        "(stick limit %.3g mm)\n",
        mu, ticks, last.force_n, last.position_s_mm, first_s, slipped_share_sum / ticks, slip_max,
        gap_max, grasp.contact.stick_gap_limit_mm());
    if (mu > 100.0) {
      EXPECT_EQ(slip_max, 0.0);
      EXPECT_LE(gap_max, grasp.contact.stick_gap_limit_mm());
      EXPECT_NEAR(last.position_s_mm, first_s, 0.5);  // within a sample spacing
    } else {
      EXPECT_GT(slipped_share_sum / ticks, 0.9);
      EXPECT_GT(slip_max, 5.0 * grasp.contact.stick_gap_limit_mm());
      EXPECT_LT(last.position_s_mm, first_s - 5.0);  // slides, rolls toward the tip
    }
  }
}

// Equilibrium with friction: in a sliding contact (μ = 0.5, the friction at
// its cone, half the normal force), the clamp reactions, the contact force
// (normal and friction parts, as evaluate() reports it) and the rope's pull
// on the finger cancel, forces and moment about the origin (deformed
// positions).
TEST(CircleContact, FrictionalContactRopeAndClampsAreInEquilibrium) {
  MiniGrasp grasp(0.5, 2);
  ContactResult c;
  while (c.force_n < 3.0) c = grasp.tick(5e-4).first;
  // One more tick, checked before commit() touches the anchors.
  const double next = grasp.angle + 5e-4;
  grasp.contact.set_circle(grasp.centre(grasp.angle), grasp.centre(next), grasp.radius, grasp.angle,
                           next);
  NewtonOptions o;
  o.force_tolerance_n = 1e-9;
  o.displacement_tolerance_mm = 1e-9;
  const NewtonReport r =
      solve_static(grasp.s.frame, grasp.data, grasp.zero, 1, o, {&grasp.rope, &grasp.contact});
  ASSERT_TRUE(r.converged) << r.reason;
  const Eigen::VectorXd& q = grasp.data.q;
  c = grasp.contact.evaluate(q);
  ASSERT_TRUE(c.in_contact);
  EXPECT_GT(c.friction_force_n, 0.45 * c.normal_force_n);  // sliding at the cone
  EXPECT_GT(c.slipping, 0);
  const NonlinearFrameModel& frame = grasp.s.frame;
  Eigen::VectorXd contact_residual, rope_residual;
  evaluate(frame, grasp.contact, q, contact_residual, nullptr);
  evaluate(frame, grasp.rope, q, rope_residual, nullptr);
  // Force and moment about the origin that a term's residual puts on the finger.
  auto resultant = [&](const Eigen::VectorXd& res) {
    Eigen::Vector3d out = Eigen::Vector3d::Zero();
    for (int n = 0; n < frame.node_count; ++n) {
      const Eigen::Vector2d x = grasp.s.mesh.nodes_mm[static_cast<size_t>(n)] + q.segment<2>(3 * n);
      const Eigen::Vector3d f = -res.segment<3>(3 * n);
      out.head<2>() += f.head<2>();
      out(2) += x.x() * f.y() - x.y() * f.x() + f(2);
    }
    return out;
  };
  const Eigen::Vector3d contact = resultant(contact_residual);
  const Eigen::Vector3d rope = resultant(rope_residual);
  // The contact's residual is the force evaluate() reports.
  EXPECT_NEAR((contact.head<2>() - c.force_on_finger_n).norm(), 0.0, 1e-12 * c.force_n);
  Eigen::Vector3d clamps = Eigen::Vector3d::Zero();
  for (int node : grasp.s.mesh.clamped_nodes) {
    const Eigen::Vector2d x =
        grasp.s.mesh.nodes_mm[static_cast<size_t>(node)] + q.segment<2>(3 * node);
    const Eigen::Vector3d rf = grasp.data.reactions.segment<3>(3 * node);
    clamps.head<2>() += rf.head<2>();
    clamps(2) += x.x() * rf.y() - x.y() * rf.x() + rf(2);
  }
  const Eigen::Vector3d sum = clamps + contact + rope;
  std::printf(
      "[ equilibrium ] contact %.4f N (friction %.4f N), rope %.4f N: |sum F| %.2e N, "
      "sum M %.2e N mm\n",
      c.force_n, c.friction_force_n, rope.head<2>().norm(), sum.head<2>().norm(), sum(2));
  EXPECT_LT(sum.head<2>().norm(), 1e-7 * c.force_n);
  EXPECT_LT(std::abs(sum(2)), 1e-7 * std::abs(contact(2)) + 1e-6);
}

TEST(CircleContact, IndentationIsInEquilibriumWithTheClamps) {
  // A rigid 45 mm indenter pushed 4 mm into the flank at node 13: the clamp
  // reactions balance the contact force, forces and moment.
  FingerSetup s(2);
  const model::FingerGeometry& g = s.design.geometry;
  CircleContact contact(g, s.mesh, 1.5, 2000.0);
  const double radius = 45.0;
  const Eigen::Vector2d start = g.nodes_mm[12] - (1.5 + radius) * g.contact_inward_normal;
  contact.set_circle(start, start + 4.0 * g.contact_inward_normal, radius);
  NonlinearFrameData data(s.frame);
  reset(data);
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(s.frame.dof_count);
  const NewtonReport r = solve_static(s.frame, data, zero, 20, NewtonOptions{}, {&contact});
  ASSERT_TRUE(r.converged) << r.reason;
  const ContactResult c = contact.evaluate(data.q);
  ASSERT_TRUE(c.in_contact);
  EXPECT_GT(c.force_n, 1.0);
  Eigen::Vector2d reaction = Eigen::Vector2d::Zero();
  for (int node : s.mesh.clamped_nodes) reaction += data.reactions.segment<2>(3 * node);
  // The clamps' reactions and the contact force on the finger cancel.
  EXPECT_NEAR((reaction + c.force_on_finger_n).norm(), 0.0, 1e-6 * c.force_n)
      << reaction.transpose() << " vs " << c.force_on_finger_n.transpose();
  // Moment of the contact force about the origin, from its samples.
  double contact_moment = 0.0;
  {
    Eigen::VectorXd res;
    evaluate(s.frame, contact, data.q, res, nullptr);
    for (int n = 0; n < s.frame.node_count; ++n) {
      const Eigen::Vector2d x = s.mesh.nodes_mm[static_cast<size_t>(n)] + data.q.segment<2>(3 * n);
      contact_moment -= x.x() * res(3 * n + 1) - x.y() * res(3 * n) + res(3 * n + 2);
    }
  }
  const Eigen::VectorXd& q = data.q;
  double clamp_moment = 0.0;
  for (int node : s.mesh.clamped_nodes) {
    const Eigen::Vector2d x = s.mesh.nodes_mm[static_cast<size_t>(node)] + q.segment<2>(3 * node);
    const Eigen::Vector2d rf = data.reactions.segment<2>(3 * node);
    clamp_moment += x.x() * rf.y() - x.y() * rf.x() + data.reactions(3 * node + 2);
  }
  EXPECT_NEAR(clamp_moment + contact_moment, 0.0, 1e-5 * std::abs(contact_moment) + 1e-6);
}

TEST(CircleContact, NoForceWithClearance) {
  FingerSetup s(1);
  const model::FingerGeometry& g = s.design.geometry;
  CircleContact contact(g, s.mesh, 1.5, 50.0);
  const Eigen::Vector2d centre =
      g.contact_point_mm(50.0) - (1.5 + 30.0 + 0.1) * g.contact_inward_normal;
  contact.set_circle(centre, centre, 30.0);
  const Eigen::VectorXd q = Eigen::VectorXd::Zero(s.frame.dof_count);
  EXPECT_FALSE(contact.evaluate(q).in_contact);
  EXPECT_NEAR(contact.clearance_mm(q), 0.1, 0.01);
  Eigen::VectorXd residual;
  evaluate(s.frame, contact, q, residual, nullptr);
  EXPECT_EQ(residual.cwiseAbs().maxCoeff(), 0.0);
}

TEST(CircleContact, TheTipCornerIsAContactToo) {
  // A circle beyond the tip, touching only the corner, pushes on the vertex.
  FingerSetup s(1);
  const model::FingerGeometry& g = s.design.geometry;
  CircleContact contact(g, s.mesh, 1.5, 50.0);
  const Eigen::VectorXd q = Eigen::VectorXd::Zero(s.frame.dof_count);
  const Eigen::Vector2d corner = contact.surface_point(q, 0);
  const Eigen::Vector2d centre = corner + Eigen::Vector2d(0.0, 9.5);
  contact.set_circle(centre, centre, 10.0);
  const ContactResult r = contact.evaluate(q);
  ASSERT_TRUE(r.in_contact);
  EXPECT_EQ(r.active_segments, 1);
  EXPECT_NEAR(r.force_on_finger_n.y(), -50.0 * 0.5, 1e-9);
  EXPECT_NEAR(r.position_s_mm, 0.0, 1e-12);
}

}  // namespace
}  // namespace ropegrip::twin
