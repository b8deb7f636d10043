// The co-rotational frame element and the nonlinear model's assembly
// (DESIGN.md §8): consistent tangent against central differences at large
// deformed states, invariance under rigid motions of any size, the linear
// limit, the sparse pattern and its factorisation.
#include "ropegrip/twin/corotational_frame.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <Eigen/SparseCholesky>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>
#include <vector>

#include "finite_difference.hpp"
#include "ropegrip/model/angles.hpp"
#include "ropegrip/model/finger_model.hpp"
#include "ropegrip/model/frame_element.hpp"
#include "ropegrip/model/linear_frame.hpp"

namespace ropegrip::twin {
namespace {

using model::Matrix6d;
using model::Vector6d;

constexpr double kE = 35.0;  // MPa

model::MeshElement section(double length_mm, double angle_rad) {
  model::MeshElement e;
  e.length_mm = length_mm;
  e.cos_angle = std::cos(angle_rad);
  e.sin_angle = std::sin(angle_rad);
  e.area_mm2 = 3.0 * 20.0;
  e.second_moment_mm4 = 20.0 * 27.0 / 12.0;
  return e;
}

// A deformed state built from its parts: the reference element turned by
// `rotation` about node a, stretched, translated, with local end rotations.
struct ElementCase {
  model::MeshElement e;
  Eigen::Vector2d xa0, xb0;
  Vector6d q;
};

ElementCase make_case(double l0, double angle0, const Eigen::Vector2d& xa0, double rotation,
                      double stretch, const Eigen::Vector2d& translation, double theta_a,
                      double theta_b) {
  ElementCase c;
  c.e = section(l0, angle0);
  c.xa0 = xa0;
  c.xb0 = xa0 + l0 * Eigen::Vector2d(std::cos(angle0), std::sin(angle0));
  const Eigen::Vector2d xa = xa0 + translation;
  const Eigen::Vector2d xb =
      xa + stretch * l0 * Eigen::Vector2d(std::cos(angle0 + rotation), std::sin(angle0 + rotation));
  c.q << xa - c.xa0, rotation + theta_a, xb - c.xb0, rotation + theta_b;
  return c;
}

Vector6d force_of(const ElementCase& c, const Vector6d& q) {
  Vector6d f;
  corotational_element(c.e, c.xa0, c.xb0, q, kE, f, nullptr);
  return f;
}

Matrix6d tangent_of(const ElementCase& c, Vector6d* f_out = nullptr) {
  Vector6d f;
  Matrix6d k;
  corotational_element(c.e, c.xa0, c.xb0, c.q, kE, f, &k);
  if (f_out != nullptr) *f_out = f;
  return k;
}

testing::DifferenceCheck check_tangent(const ElementCase& c, const Matrix6d& k) {
  const auto f = [&c](const Eigen::VectorXd& x, Eigen::VectorXd& out) {
    out = force_of(c, Vector6d(x));
  };
  testing::DifferenceOptions options;
  options.step = 1e-6;
  options.rel_tol = 1e-6;
  options.abs_tol = 1e-6;  // N/mm, N, N·mm: entries reach 10³, forces 10²
  return testing::check_jacobian(f, Eigen::VectorXd(c.q), Eigen::MatrixXd(k), options);
}

// The geometric part of the tangent, rebuilt here from the element's own
// internal force: N = rᵀf/2, M_a = f(2), M_b = f(5).
Matrix6d geometric_part(const ElementCase& c, const Vector6d& f, bool axial, bool moments) {
  const Eigen::Vector2d d = c.xb0 + c.q.segment<2>(3) - c.xa0 - c.q.segment<2>(0);
  const double l = d.norm();
  const double cs = d.x() / l, sn = d.y() / l;
  Vector6d r, z;
  r << -cs, -sn, 0.0, cs, sn, 0.0;
  z << sn, -cs, 0.0, -sn, cs, 0.0;
  const double n = r.dot(f) / 2.0;
  Matrix6d g = Matrix6d::Zero();
  if (axial) g += n / l * z * z.transpose();
  if (moments) g += (f(2) + f(5)) / (l * l) * (r * z.transpose() + z * r.transpose());
  return g;
}

TEST(CorotationalElement, TangentMatchesCentralDifferencesAtLargeDeformations) {
  std::mt19937 rng(20240619);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  double max_error = 0.0, max_relative = 0.0;
  for (int trial = 0; trial < 300; ++trial) {
    const ElementCase c = make_case(
        5.0 + 10.0 * (unit(rng) + 1.0), 3.2 * unit(rng),
        Eigen::Vector2d(30 * unit(rng), 30 * unit(rng)), 2.0 * unit(rng), 1.0 + 0.1 * unit(rng),
        Eigen::Vector2d(20 * unit(rng), 20 * unit(rng)), 0.6 * unit(rng), 0.6 * unit(rng));
    const Matrix6d k = tangent_of(c);
    const testing::DifferenceCheck check = check_tangent(c, k);
    ASSERT_TRUE(check.passed) << "trial " << trial << ": " << check.report();
    max_error = std::max(max_error, check.max_abs_error);
    max_relative = std::max(max_relative, check.max_abs_error / k.cwiseAbs().maxCoeff());
  }
  std::printf(
      "[ figure ] element tangent vs central differences, 300 states: max abs error "
      "%.3g, max relative to max|K| %.3g\n",
      max_error, max_relative);
}

TEST(CorotationalElement, TangentIsSymmetric) {
  const ElementCase c = make_case(8.0, 0.4, {1.0, 2.0}, 1.7, 1.05, {3.0, -2.0}, 0.3, -0.45);
  const Matrix6d k = tangent_of(c);
  EXPECT_LT((k - k.transpose()).cwiseAbs().maxCoeff(), 1e-12 * k.cwiseAbs().maxCoeff());
}

TEST(CorotationalElement, CheckerCatchesATangentWithoutTheGeometricTerms) {
  // Stretched, bent and turned far: N and M_a + M_b both large.
  const ElementCase c = make_case(10.0, 0.3, {0.0, 0.0}, 1.4, 1.08, {5.0, 1.0}, 0.5, 0.35);
  Vector6d f;
  const Matrix6d k = tangent_of(c, &f);
  ASSERT_TRUE(check_tangent(c, k).passed) << check_tangent(c, k).report();
  const testing::DifferenceCheck no_geometric =
      check_tangent(c, k - geometric_part(c, f, true, true));
  EXPECT_FALSE(no_geometric.passed) << no_geometric.report();
  const testing::DifferenceCheck no_axial = check_tangent(c, k - geometric_part(c, f, true, false));
  EXPECT_FALSE(no_axial.passed) << no_axial.report();
  const testing::DifferenceCheck no_moment =
      check_tangent(c, k - geometric_part(c, f, false, true));
  EXPECT_FALSE(no_moment.passed) << no_moment.report();
  std::printf("[ figure ] tangent without geometric terms: checker %s, max error %.3g\n",
              no_geometric.passed ? "passed (BAD)" : "failed (good)", no_geometric.max_abs_error);
}

TEST(CorotationalElement, TangentMatchesDifferencesAcrossTheChordAngleBranchCut) {
  // The chord passes ±π (β wraps) and the nodes have turned by more than a full turn.
  for (double rotation : {3.0, 3.3, -3.3, 7.5, -9.0}) {
    const ElementCase c = make_case(10.0, 0.1, {2.0, 3.0}, rotation, 0.97, {1.0, 1.0}, 0.2, -0.3);
    const testing::DifferenceCheck check = check_tangent(c, tangent_of(c));
    EXPECT_TRUE(check.passed) << "rotation " << rotation << ": " << check.report();
  }
}

TEST(CorotationalElement, RigidMotionsOfAnySizeGiveNoForce) {
  for (double rotation : {0.0, 0.5, 2.0, model::kPi, 3.5, -4.0, 7.0, -20.0, 100.0}) {
    for (double angle0 : {0.0, 1.1, -2.9}) {
      const ElementCase c =
          make_case(12.0, angle0, {4.0, -7.0}, rotation, 1.0, {-35.0, 60.0}, 0.0, 0.0);
      Vector6d f;
      const Matrix6d k = tangent_of(c, &f);
      // Scale: EA/l0 · 1 mm ≈ 175 N, 4EI/l0 · 1 rad ≈ 525 N·mm.
      EXPECT_LT(f.cwiseAbs().maxCoeff(), 1e-10) << "rotation " << rotation << ", angle " << angle0;
      // Unstressed: the tangent is the linear stiffness in the turned frame.
      const Matrix6d kl =
          model::frame_element_stiffness_local(kE, c.e.area_mm2, c.e.second_moment_mm4, 12.0);
      const Matrix6d rot =
          model::frame_element_rotation(std::cos(angle0 + rotation), std::sin(angle0 + rotation));
      EXPECT_LT((k - rot.transpose() * kl * rot).cwiseAbs().maxCoeff(), 1e-10 * kl.maxCoeff())
          << "rotation " << rotation;
    }
  }
}

TEST(CorotationalElement, LocalStateOfAKnownDeformation) {
  // Turned by 2.5 rad, stretched by 2 %, end rotations 0.1 and −0.2 against the chord.
  const ElementCase c = make_case(10.0, 0.7, {0.0, 0.0}, 2.5, 1.02, {1.0, 2.0}, 0.1, -0.2);
  const CorotationalLocalState s = corotational_local_state(c.e, c.xa0, c.xb0, c.q, kE);
  EXPECT_NEAR(s.length_mm, 10.2, 1e-12);
  EXPECT_NEAR(s.stretch_mm, 0.2, 1e-12);
  EXPECT_NEAR(s.chord_angle_rad, std::remainder(3.2, 2 * model::kPi), 1e-12);
  EXPECT_NEAR(s.theta_a_rad, 0.1, 1e-12);
  EXPECT_NEAR(s.theta_b_rad, -0.2, 1e-12);
  const double ei_l = kE * c.e.second_moment_mm4 / 10.0;
  // Shallow-arch beam: ε̄ l0 = u_l + l0 (2θa² − θaθb + 2θb²)/30, N = EA ε̄,
  // M_a = EI/l0 (4θa + 2θb) + N l0 (4θa − θb)/30, M_b likewise.
  const double n = kE * c.e.area_mm2 / 10.0 * (0.2 + 10.0 * (0.02 + 0.02 + 0.08) / 30.0);
  EXPECT_NEAR(s.axial_force_n, n, 1e-10);
  EXPECT_NEAR(s.moment_a_nmm, ei_l * (0.4 - 0.4) + n * 10.0 * (0.4 + 0.2) / 30.0, 1e-10);
  EXPECT_NEAR(s.moment_b_nmm, ei_l * (0.2 - 0.8) + n * 10.0 * (-0.8 - 0.1) / 30.0, 1e-10);
}

model::FingerModel paper(int elements_per_segment) {
  model::GripperConfig c = model::load_preset("paper");
  c.mesh.elements_per_segment = elements_per_segment;
  return model::build_finger_model(c);
}

// The free tangent as a dense matrix in global-order free DOFs (the linear model's order).
Eigen::MatrixXd dense_free_tangent(const NonlinearFrameModel& m, const NonlinearFrameData& d,
                                   const model::LinearFrameModel& linear) {
  Eigen::MatrixXd k = Eigen::MatrixXd::Zero(m.free_dof_count, m.free_dof_count);
  for (int col = 0; col < d.tangent.outerSize(); ++col) {
    for (Eigen::SparseMatrix<double>::InnerIterator it(d.tangent, col); it; ++it) {
      const int gi = m.free_dofs[static_cast<size_t>(it.row())];
      const int gj = m.free_dofs[static_cast<size_t>(it.col())];
      const int li = linear.free_index[static_cast<size_t>(gi)];
      const int lj = linear.free_index[static_cast<size_t>(gj)];
      k(li, lj) = it.value();
      k(lj, li) = it.value();
    }
  }
  return k;
}

TEST(CorotationalModel, TangentAtRestIsTheLinearStiffness) {
  for (int m : {1, 3}) {
    const model::FingerModel finger = paper(m);
    const NonlinearFrameModel nl =
        build_nonlinear_frame_model(finger.mesh, finger.config.material.youngs_modulus_mpa);
    NonlinearFrameData data(nl);
    assemble_internal(nl, data);
    EXPECT_EQ(data.internal_force.cwiseAbs().maxCoeff(), 0.0);
    const Eigen::MatrixXd k = dense_free_tangent(nl, data, finger.frame);
    const double scale = finger.frame.stiffness_free.cwiseAbs().maxCoeff();
    EXPECT_LT((k - finger.frame.stiffness_free).cwiseAbs().maxCoeff(), 1e-12 * scale)
        << "elements_per_segment = " << m;
  }
}

// A deformed finger state for the assembly checks: a smooth field of
// displacements and rotations (several mm, tenths of a radian).
void deform(const NonlinearFrameModel& m, NonlinearFrameData& d, double amplitude) {
  for (int n = 0; n < m.node_count; ++n) {
    const Eigen::Vector2d& x = m.nodes_mm[static_cast<size_t>(n)];
    d.q(3 * n + 0) = amplitude * std::sin(0.03 * x.y() + 0.01 * x.x()) * x.y() / 100.0;
    d.q(3 * n + 1) = -amplitude * 0.4 * std::cos(0.02 * x.x()) * x.y() / 100.0;
    d.q(3 * n + 2) = amplitude * 0.02 * std::sin(0.05 * x.y());
  }
  for (int dof : m.clamped_dofs) d.q(dof) = 0.0;
}

TEST(CorotationalModel, AssembledTangentMatchesDifferencesOfTheInternalForce) {
  const model::FingerModel finger = paper(2);
  const NonlinearFrameModel nl =
      build_nonlinear_frame_model(finger.mesh, finger.config.material.youngs_modulus_mpa);
  NonlinearFrameData data(nl);
  deform(nl, data, 8.0);
  assemble_internal(nl, data);
  EXPECT_GT(data.max_local_rotation_rad, 0.01);
  const Eigen::MatrixXd analytic = dense_free_tangent(nl, data, finger.frame);
  Eigen::VectorXd x(finger.frame.free_dof_count);
  std::vector<int> global_of(static_cast<size_t>(finger.frame.free_dof_count));
  for (int g = 0; g < nl.dof_count; ++g) {
    const int f = finger.frame.free_index[static_cast<size_t>(g)];
    if (f < 0) continue;
    global_of[static_cast<size_t>(f)] = g;
    x(f) = data.q(g);
  }
  NonlinearFrameData probe(nl);
  const auto internal = [&](const Eigen::VectorXd& y, Eigen::VectorXd& out) {
    probe.q.setZero();
    for (Eigen::Index f = 0; f < y.size(); ++f) probe.q(global_of[static_cast<size_t>(f)]) = y(f);
    assemble_internal(nl, probe);
    for (Eigen::Index f = 0; f < y.size(); ++f)
      out(f) = probe.internal_force(global_of[static_cast<size_t>(f)]);
  };
  testing::DifferenceOptions options;
  options.rel_tol = 1e-6;
  options.abs_tol = 1e-5;
  const testing::DifferenceCheck check = testing::check_jacobian(internal, x, analytic, options);
  EXPECT_TRUE(check.passed) << check.report();
}

TEST(CorotationalModel, SparseLdltSolvesLikeADenseFactorisationAndCountsNegativePivots) {
  const model::FingerModel finger = paper(2);
  const NonlinearFrameModel nl =
      build_nonlinear_frame_model(finger.mesh, finger.config.material.youngs_modulus_mpa);
  NonlinearFrameData data(nl);
  deform(nl, data, 8.0);
  assemble_internal(nl, data);
  Eigen::MatrixXd dense = Eigen::MatrixXd::Zero(nl.free_dof_count, nl.free_dof_count);
  for (int col = 0; col < data.tangent.outerSize(); ++col) {
    for (Eigen::SparseMatrix<double>::InnerIterator it(data.tangent, col); it; ++it) {
      dense(it.row(), it.col()) = it.value();
      dense(it.col(), it.row()) = it.value();
    }
  }
  Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(nl.free_dof_count, -1.0, 2.0);
  ASSERT_TRUE(data.factor.factorize(data.tangent));
  Eigen::VectorXd x = b;
  data.factor.solve_in_place(x);
  const Eigen::VectorXd x_dense = dense.ldlt().solve(b);
  EXPECT_LT((x - x_dense).cwiseAbs().maxCoeff(), 1e-9 * x_dense.cwiseAbs().maxCoeff());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Upper> eigen_ldlt(data.tangent);
  const Eigen::VectorXd x_eigen = eigen_ldlt.solve(b);
  EXPECT_LT((x - x_eigen).cwiseAbs().maxCoeff(), 1e-9 * x_dense.cwiseAbs().maxCoeff());
  std::printf("[ figure ] paper finger m=2: %d free DOFs, %ld upper nonzeros, L has %ld nonzeros\n",
              nl.free_dof_count, static_cast<long>(data.tangent.nonZeros()),
              static_cast<long>(data.factor.factor_nonzeros()));

  // Inertia: the (deformed, not equilibrated, so indefinite) tangent shifted
  // to between two eigenvalues has as many negative pivots as eigenvalues
  // below the shift.
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(dense);
  const Eigen::VectorXd& lambda = eig.eigenvalues();
  for (int j : {0, 1, 4, 9}) {
    const double shift = j == 0 ? lambda(0) - 1.0 : 0.5 * (lambda(j - 1) + lambda(j));
    Eigen::SparseMatrix<double> shifted = data.tangent;
    for (int col = 0; col < shifted.outerSize(); ++col) shifted.coeffRef(col, col) -= shift;
    ASSERT_TRUE(data.factor.factorize(shifted));
    EXPECT_EQ(data.factor.negative_pivots(), j) << "shift " << shift;
  }
  std::printf("[ figure ] deformed (non-equilibrium) finger state: %ld negative eigenvalues\n",
              static_cast<long>((lambda.array() < 0.0).count()));
}

// Two 3×3 node blocks, the first Q·diag(λ)·Qᵀ, as the factorisation sees
// them: the upper triangle of a full 6×6 pattern.
Eigen::SparseMatrix<double> two_node_blocks(const Eigen::Vector3d& lambda, double coupling) {
  const Eigen::Matrix3d q =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1.0, 2.0, 3.0).normalized()).toRotationMatrix();
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(6, 6);
  a.topLeftCorner<3, 3>() = q * lambda.asDiagonal() * q.transpose();
  a.bottomRightCorner<3, 3>() = Eigen::Matrix3d::Identity() * 2.0 + Eigen::Matrix3d::Constant(0.1);
  a.topRightCorner<3, 3>() = Eigen::Matrix3d::Constant(coupling);
  a.bottomLeftCorner<3, 3>() = a.topRightCorner<3, 3>().transpose();
  Eigen::SparseMatrix<double> upper(6, 6);
  std::vector<Eigen::Triplet<double>> entries;
  for (int c = 0; c < 6; ++c)
    for (int r = 0; r <= c; ++r) entries.emplace_back(r, c, a(r, c));
  upper.setFromTriplets(entries.begin(), entries.end());
  upper.makeCompressed();
  return upper;
}

// A node block whose eigenvalues span ten decades: its inverse by the
// adjugate alone erred by 12 % here (the determinant cancels), the LDLᵀ's
// by about 10⁻⁵ (review of 2026-12-22); the factorisation falls back to it.
TEST(CorotationalModel, SparseLdltKeepsAnIllConditionedNodeBlockAccurate) {
  const Eigen::SparseMatrix<double> a = two_node_blocks({1.0, 1e-6, 1e-10}, 1e-3);
  SparseLdlt ldlt;
  ldlt.analyze(a);
  ASSERT_TRUE(ldlt.factorize(a));
  const Eigen::MatrixXd upper = Eigen::MatrixXd(a);
  const Eigen::MatrixXd dense = upper.selfadjointView<Eigen::Upper>();
  const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(6, -1.0, 2.0);
  Eigen::VectorXd x = b;
  ldlt.solve_in_place(x);
  const Eigen::VectorXd want = dense.ldlt().solve(b);
  EXPECT_LT((x - want).cwiseAbs().maxCoeff(), 1e-3 * want.cwiseAbs().maxCoeff());
  // The coupling makes it indefinite: its inertia, as the dense eigenvalues.
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(dense);
  EXPECT_EQ(ldlt.negative_pivots(), (eig.eigenvalues().array() < 0.0).count());
  EXPECT_GT(ldlt.negative_pivots(), 0);
  // A rank-2 node block is singular: reported, not factorised.
  const Eigen::SparseMatrix<double> singular = two_node_blocks({1.0, 1e-6, 0.0}, 0.0);
  ldlt.analyze(singular);
  EXPECT_FALSE(ldlt.factorize(singular));
  EXPECT_GE(ldlt.failed_column(), 0);
  EXPECT_LT(ldlt.failed_column(), 3);
}

TEST(CorotationalModel, SingularMatrixIsReportedNotFactorised) {
  const model::FingerModel finger = paper(1);
  const NonlinearFrameModel nl =
      build_nonlinear_frame_model(finger.mesh, finger.config.material.youngs_modulus_mpa);
  NonlinearFrameData data(nl);
  assemble_internal(nl, data);
  Eigen::MatrixXd dense = Eigen::MatrixXd::Zero(nl.free_dof_count, nl.free_dof_count);
  for (int col = 0; col < data.tangent.outerSize(); ++col) {
    for (Eigen::SparseMatrix<double>::InnerIterator it(data.tangent, col); it; ++it) {
      dense(it.row(), it.col()) = it.value();
      dense(it.col(), it.row()) = it.value();
    }
  }
  // The lowest eigenvalue as exactly as double allows: the Rayleigh quotient
  // of its eigenvector in long double (its error is of the order of the
  // eigenvector's squared). The shifted matrix is then singular to the
  // round-off of the factorisation itself (its last pivot ~10⁻¹³·|A_kk|, at
  // the threshold), so an exactly singular one follows.
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(dense);
  const Eigen::VectorXd v = eig.eigenvectors().col(0);
  long double vav = 0.0L, vv = 0.0L;
  for (int i = 0; i < dense.rows(); ++i) {
    long double av = 0.0L;
    for (int j = 0; j < dense.cols(); ++j) av += static_cast<long double>(dense(i, j)) * v(j);
    vav += av * v(i);
    vv += static_cast<long double>(v(i)) * v(i);
  }
  const double lowest = static_cast<double>(vav / vv);
  Eigen::SparseMatrix<double> singular = data.tangent;
  for (int col = 0; col < singular.outerSize(); ++col) singular.coeffRef(col, col) -= lowest;
  EXPECT_FALSE(data.factor.factorize(singular));
  EXPECT_GE(data.factor.failed_column(), 0);
  Eigen::VectorXd b = Eigen::VectorXd::Ones(nl.free_dof_count);
  EXPECT_THROW(data.factor.solve_in_place(b), std::logic_error);
  // Exactly singular: a DOF in the middle of the order with no stiffness.
  Eigen::SparseMatrix<double> decoupled = data.tangent;
  const int k = nl.free_dof_count / 2 + 1;
  for (int col = 0; col < decoupled.outerSize(); ++col) {
    for (Eigen::SparseMatrix<double>::InnerIterator it(decoupled, col); it; ++it) {
      if (it.row() == k || it.col() == k) it.valueRef() = 0.0;
    }
  }
  EXPECT_FALSE(data.factor.factorize(decoupled));
  EXPECT_EQ(data.factor.failed_column(), k);
  // And the factorisation is usable again afterwards (its scratch is clean).
  ASSERT_TRUE(data.factor.factorize(data.tangent));
  Eigen::VectorXd x = Eigen::VectorXd::LinSpaced(nl.free_dof_count, -1.0, 2.0);
  const Eigen::VectorXd rhs = x;
  data.factor.solve_in_place(x);
  Eigen::MatrixXd full = dense;
  EXPECT_LT((full * x - rhs).cwiseAbs().maxCoeff(), 1e-9 * rhs.cwiseAbs().maxCoeff());
}

TEST(CorotationalModel, ExtraCouplingsEnterThePatternAndUndeclaredPairsThrow) {
  const model::FingerModel finger = paper(2);
  const int tip = model::FingerMesh::mesh_node_of(9);
  const int contact = model::FingerMesh::mesh_node_of(13);
  const NonlinearFrameModel plain =
      build_nonlinear_frame_model(finger.mesh, finger.config.material.youngs_modulus_mpa);
  const NonlinearFrameModel coupled = build_nonlinear_frame_model(
      finger.mesh, finger.config.material.youngs_modulus_mpa, {{tip, contact}});
  EXPECT_EQ(plain.coupling(tip, contact), -1);
  EXPECT_GE(coupled.coupling(tip, contact), 0);
  EXPECT_GE(coupled.coupling(contact, tip), 0);
  EXPECT_GT(coupled.tangent_pattern.nonZeros(), plain.tangent_pattern.nonZeros());
  NonlinearFrameData data(plain);
  TangentAccumulator k(plain, data.tangent);
  EXPECT_THROW(k.add_block(tip, contact, Eigen::Matrix3d::Identity()), std::logic_error);
  EXPECT_NO_THROW(k.add_block(tip, tip, Eigen::Matrix3d::Identity()));
  // A data of one model does not fit another.
  NonlinearFrameData other(coupled);
  EXPECT_THROW(TangentAccumulator(plain, other.tangent), std::logic_error);
}

TEST(CorotationalModel, ClampedEntriesAreDroppedFromTheTangent) {
  const model::FingerModel finger = paper(1);
  const NonlinearFrameModel nl =
      build_nonlinear_frame_model(finger.mesh, finger.config.material.youngs_modulus_mpa);
  NonlinearFrameData data(nl);
  TangentAccumulator k(nl, data.tangent);
  const int clamp = finger.mesh.clamped_nodes.front();
  k.add_block(clamp, clamp, Eigen::Matrix3d::Constant(5.0));
  EXPECT_EQ(data.tangent.coeffs().cwiseAbs().maxCoeff(), 0.0);
}

model::FingerMesh bar(int elements) {
  model::FingerMesh mesh;
  for (int k = 0; k <= elements; ++k) mesh.nodes_mm.emplace_back(10.0 * k, 0.0);
  for (int k = 0; k < elements; ++k) {
    model::MeshElement e = section(10.0, 0.0);
    e.node_a = k;
    e.node_b = k + 1;
    mesh.elements.push_back(e);
  }
  mesh.clamped_nodes = {0};
  return mesh;
}

TEST(CorotationalModel, BuildRejectsMeshesItCannotSolve) {
  EXPECT_NO_THROW(build_nonlinear_frame_model(bar(3), kE));
  model::FingerMesh no_clamp = bar(3);
  no_clamp.clamped_nodes.clear();
  EXPECT_THROW(build_nonlinear_frame_model(no_clamp, kE), std::invalid_argument);
  model::FingerMesh loose = bar(3);
  loose.nodes_mm.emplace_back(50.0, 0.0);  // node 4 in no element
  EXPECT_THROW(build_nonlinear_frame_model(loose, kE), std::invalid_argument);
  model::FingerMesh floating = bar(3);  // a second bar attached to nothing
  floating.nodes_mm.emplace_back(0.0, 20.0);
  floating.nodes_mm.emplace_back(10.0, 20.0);
  model::MeshElement e = section(10.0, 0.0);
  e.node_a = 4;
  e.node_b = 5;
  floating.elements.push_back(e);
  EXPECT_THROW(build_nonlinear_frame_model(floating, kE), std::invalid_argument);
  model::FingerMesh mismeasured = bar(3);
  mismeasured.elements[1].length_mm = 11.0;
  EXPECT_THROW(build_nonlinear_frame_model(mismeasured, kE), std::invalid_argument);
  EXPECT_THROW(build_nonlinear_frame_model(bar(3), 0.0), std::invalid_argument);
  EXPECT_THROW(build_nonlinear_frame_model(bar(3), kE, {{0, 9}}), std::invalid_argument);
}

}  // namespace
}  // namespace ropegrip::twin
