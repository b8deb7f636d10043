#include "ropegrip/twin/rope_tension.hpp"

#include <cmath>

#include "ropegrip/model/linear_frame.hpp"
#include "ropegrip/twin/small_angles.hpp"

namespace ropegrip::twin {
namespace {

using model::dof_index;
using Jacobian = Eigen::Matrix<double, 2, 3>;  // ∂p/∂(ux, uy, θ) of a waypoint

}  // namespace

RopeTension::RopeTension(const model::RopeModel& rope, const model::FingerMesh& mesh)
    : rope_(&rope),
      mesh_(&mesh),
      segment_couplings_(rope.waypoints.empty() ? 0 : rope.waypoints.size() - 1) {}

std::vector<std::pair<int, int>> RopeTension::couplings(const model::RopeModel& rope) {
  std::vector<std::pair<int, int>> pairs;
  for (size_t k = 0; k + 1 < rope.waypoints.size(); ++k) {
    const int a = rope.waypoints[k].mesh_node;
    const int b = rope.waypoints[k + 1].mesh_node;
    if (a >= 0 && b >= 0 && a != b) pairs.emplace_back(a, b);
  }
  return pairs;
}

void RopeTension::add(const NonlinearFrameModel& model, const Eigen::VectorXd& q, double,
                      Eigen::VectorXd& residual, TangentAccumulator& k) {
  const double tension = rope_->spring_tension_n;
  if (tension == 0.0) return;
  const auto& w = rope_->waypoints;
  const size_t count = w.size();
  // A waypoint: position, Jacobian ∂p/∂(ux, uy, θ) and the turned offset R(θ)·o
  // (for ∂²p/∂θ²); each is computed once and serves both its segments.
  struct Point {
    Eigen::Vector2d p = Eigen::Vector2d::Zero();
    Eigen::Vector2d turned = Eigen::Vector2d::Zero();
    Jacobian j = Jacobian::Zero();
  };
  auto point = [&](size_t i) {
    Point out;
    const int n = w[i].mesh_node;
    if (n < 0) {
      out.p = w[i].offset_mm;
      return out;
    }
    out.turned = rotated(w[i].offset_mm, q(dof_index(n, 2)));
    const Eigen::Vector2d u(q(dof_index(n, 0)), q(dof_index(n, 1)));
    out.p = mesh_->nodes_mm[static_cast<size_t>(n)] + u + out.turned;
    out.j(0, 0) = 1.0;
    out.j(1, 1) = 1.0;
    out.j(0, 2) = -out.turned.y();
    out.j(1, 2) = out.turned.x();
    return out;
  };
  const bool tangent = k.active();
  if (tangent && couplings_of_ != &model) {
    for (size_t s = 0; s + 1 < count; ++s) {
      const int na = w[s].mesh_node;
      const int nb = w[s + 1].mesh_node;
      // A waypoint on the base couples nothing: the other's node stands in
      // for it (only that node's own block is added).
      segment_couplings_[s] = na < 0 && nb < 0 ? std::array<int, 4>{-1, -1, -1, -1}
                                               : TangentAccumulator::pair_couplings(
                                                     model, na >= 0 ? na : nb, nb >= 0 ? nb : na);
    }
    couplings_of_ = &model;
  }
  Point a = point(0);
  for (size_t s = 0; s + 1 < count; ++s) {
    const Point b = point(s + 1);
    const Eigen::Vector2d d = b.p - a.p;
    const double len = d.norm();
    const Eigen::Vector2d t = d / len;
    const int na = w[s].mesh_node;
    const int nb = w[s + 1].mesh_node;
    // Residual += T ∂L/∂q; tangent += T ∂²L/∂q², with ∂|d|/∂d = t,
    // ∂²|d|/∂d² = (I − t tᵀ)/|d| and the rotation of each offset,
    // ∂²p/∂θ² = −R(θ)·o.
    if (na >= 0) residual.segment<3>(dof_index(na, 0)) += a.j.transpose() * (-tension * t);
    if (nb >= 0) residual.segment<3>(dof_index(nb, 0)) += b.j.transpose() * (tension * t);
    if (tangent) {
      const Eigen::Matrix2d h = tension * (Eigen::Matrix2d::Identity() - t * t.transpose()) / len;
      const std::array<int, 4>& c = segment_couplings_[s];  // (a,a), (a,b), (b,a), (b,b)
      if (na >= 0) {
        Eigen::Matrix3d kaa = a.j.transpose() * h * a.j;
        kaa(2, 2) += (-tension * t).dot(-a.turned);
        k.add_coupled_block(c[0], kaa);
      }
      if (nb >= 0) {
        Eigen::Matrix3d kbb = b.j.transpose() * h * b.j;
        kbb(2, 2) += (tension * t).dot(-b.turned);
        k.add_coupled_block(c[3], kbb);
      }
      if (na >= 0 && nb >= 0) {
        const Eigen::Matrix3d kab = -(a.j.transpose() * h * b.j);
        k.add_coupled_block(c[1], kab);
        k.add_coupled_block(c[2], kab.transpose());
      }
    }
    a = b;
  }
}

}  // namespace ropegrip::twin
