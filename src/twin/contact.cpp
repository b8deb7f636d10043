#include "ropegrip/twin/contact.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "ropegrip/model/linear_frame.hpp"
#include "ropegrip/twin/small_angles.hpp"

namespace ropegrip::twin {
namespace {

using Vector6 = Eigen::Matrix<double, 6, 1>;
using model::dof_index;

// Samples per mesh element of the contact flank: with a rigid object the
// force sits on the one or two samples nearest the tangent point, so this
// sets the resolution of the contact position (0.9 mm for the default mesh).
constexpr int kSamplesPerElement = 8;

Eigen::Vector2d perp(const Eigen::Vector2d& v) {
  return {-v.y(), v.x()};
}

// A sample p = (1−ξ)·S_a + ξ·S_b between the two nodes' surface points
// S = X + u + R(θ)·o, and ∂p/∂q (2×6) on (ux_a, uy_a, θ_a, ux_b, uy_b, θ_b).
struct Carried {
  Eigen::Vector2d point;
  Eigen::Matrix<double, 2, 6> jacobian;
  Eigen::Vector2d turned_a, turned_b;  // R(θ)·o at each node, for ∂²p/∂θ²
};

// The two nodes' surface points of an element, computed once for all its samples.
struct ElementEnds {
  Eigen::Vector2d sa, sb, turned_a, turned_b;
};

ElementEnds ends(const Eigen::Vector2d& xa, const Eigen::Vector2d& xb,
                 const Eigen::Vector2d& offset, const double* q) {
  ElementEnds e;
  e.turned_a = rotated(offset, q[2]);
  e.turned_b = rotated(offset, q[5]);
  e.sa = xa + Eigen::Vector2d(q[0], q[1]) + e.turned_a;
  e.sb = xb + Eigen::Vector2d(q[3], q[4]) + e.turned_b;
  return e;
}

Carried carry(const ElementEnds& e, double xi) {
  Carried c;
  c.turned_a = e.turned_a;
  c.turned_b = e.turned_b;
  c.point = (1.0 - xi) * e.sa + xi * e.sb;
  c.jacobian.setZero();
  c.jacobian(0, 0) = c.jacobian(1, 1) = 1.0 - xi;
  c.jacobian(0, 3) = c.jacobian(1, 4) = xi;
  c.jacobian.col(2) = (1.0 - xi) * perp(e.turned_a);
  c.jacobian.col(5) = xi * perp(e.turned_b);
  return c;
}

Carried carry(const Eigen::Vector2d& xa, const Eigen::Vector2d& xb, const Eigen::Vector2d& offset,
              double xi, const double* q) {
  return carry(ends(xa, xb, offset, q), xi);
}

// Distance from c to the segment [a, b].
double segment_distance(const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                        const Eigen::Vector2d& c) {
  const Eigen::Vector2d d = b - a;
  const double t = std::clamp((c - a).dot(d) / d.squaredNorm(), 0.0, 1.0);
  return (a + t * d - c).norm();
}

void gather(const Eigen::VectorXd& q, int na, int nb, double* dofs) {
  for (int i = 0; i < 3; ++i) {
    dofs[i] = q(dof_index(na, i));
    dofs[3 + i] = q(dof_index(nb, i));
  }
}

// Normal penalty of one sample: δ = R − |p − c|, E = ½kδ² for δ > 0.
// Gradient kδ·(−u)ᵀ∂p/∂q with u = (p − c)/|p − c|; Hessian
// Jᵀ(k uuᵀ − kδ (I − uuᵀ)/r)J + the offsets' turning, g_p·∂²p/∂θ².
double sample_normal(const Carried& p, double xi, const Eigen::Vector2d& c, double radius, double k,
                     Vector6* gradient, model::Matrix6d* hessian) {
  const Eigen::Vector2d w = p.point - c;
  const double r = w.norm();
  const double penetration = radius - r;
  if (penetration <= 0.0 || r <= 0.0) return penetration;
  const Eigen::Vector2d u = w / r;
  const Eigen::Vector2d g_p = -k * penetration * u;  // ∂E/∂p
  *gradient += p.jacobian.transpose() * g_p;
  if (hessian == nullptr) return penetration;
  const Eigen::Matrix2d h_p =
      k * u * u.transpose() -
      (k * penetration / r) * (Eigen::Matrix2d::Identity() - u * u.transpose());
  *hessian += p.jacobian.transpose() * h_p * p.jacobian;
  // ∂²p/∂θ_a² = −(1−ξ)·R(θ_a)o, ∂²p/∂θ_b² = −ξ·R(θ_b)o.
  (*hessian)(2, 2) += g_p.dot(-(1.0 - xi) * p.turned_a);
  (*hessian)(5, 5) += g_p.dot(-xi * p.turned_b);
  return penetration;
}

// Regularised Coulomb friction on one sample, one Tresca step per control
// tick (docs/twin.md, "Friction"). The sample sticks to the object's point
// P_o; its tangential gap g(p) = (p − P_o)·τ, τ = perp(u), u = (p − c)/r,
// r = |p − c|, is measured along the circle's tangent at the sample. With the
// cone C = μN_c fixed over the tick (N_c: the sample's normal force at the
// last commit) the friction is the gradient of the potential
//   ψ(g) = C ε log cosh(g/ε),   ψ' = F = C tanh(g/ε),   ψ'' = C (1 − tanh²) / ε,
// convex in g: stiffness C/ε while sticking, the cone C in slip, ε the slip
// scale (a length). Gradient and Hessian of g in p, with h = (p − P_o)·u:
//   ∇g = (1 − h/r) τ,
//   ∇²g = −((1 − h/r)/r)(u τᵀ + τ uᵀ) − (g/r²) τ τᵀ   (symmetric),
// so the residual gets F·Jᵀ∇g and the tangent
//   ψ''·(Jᵀ∇g)(Jᵀ∇g)ᵀ + F·Jᵀ∇²g J + F·∇g·∂²p/∂θ²,
// symmetric like every other term. (1 − h/r) differs from 1 by the sample's
// normal motion since it was anchored over the object's radius, ~10⁻⁷.
struct FrictionForce {
  double gap_mm = 0.0;
  double force_n = 0.0;                                   // F = ψ'(g)
  Eigen::Vector2d on_finger_n = Eigen::Vector2d::Zero();  // −F ∇g
};

FrictionForce sample_friction(const Carried& p, double xi, const Eigen::Vector2d& c,
                              const Eigen::Vector2d& object_point, double cap, double slip_mm,
                              Vector6* gradient, model::Matrix6d* hessian) {
  FrictionForce out;
  const Eigen::Vector2d w = p.point - c;
  const double r = w.norm();
  if (!(r > 0.0) || !(cap > 0.0)) return out;
  const Eigen::Vector2d u = w / r;
  const Eigen::Vector2d tau = perp(u);
  const Eigen::Vector2d e = p.point - object_point;
  const double g = e.dot(tau);
  const double along = 1.0 - e.dot(u) / r;  // 1 − h/r
  const Eigen::Vector2d grad_g = along * tau;
  const double t = std::tanh(g / slip_mm);
  out.gap_mm = g;
  out.force_n = cap * t;
  out.on_finger_n = -out.force_n * grad_g;
  if (gradient == nullptr) return out;
  const Vector6 a = p.jacobian.transpose() * grad_g;
  *gradient += out.force_n * a;
  if (hessian == nullptr) return out;
  const Eigen::Matrix2d hess_g = -(along / r) * (u * tau.transpose() + tau * u.transpose()) -
                                 (g / (r * r)) * tau * tau.transpose();
  hessian->noalias() += (cap * (1.0 - t * t) / slip_mm) * a * a.transpose();
  hessian->noalias() += out.force_n * (p.jacobian.transpose() * hess_g * p.jacobian);
  (*hessian)(2, 2) += out.force_n * grad_g.dot(-(1.0 - xi) * p.turned_a);
  (*hessian)(5, 5) += out.force_n * grad_g.dot(-xi * p.turned_b);
  return out;
}

// Friction at or beyond this share of the cone counts as slip; commit()
// keeps each anchor's gap below the gap that gives it, ε·atanh(0.99) = 2.65 ε.
constexpr double kSlipShare = 0.99;

}  // namespace

CircleContact::CircleContact(const model::FingerGeometry& g, const model::FingerMesh& mesh,
                             double half_thickness_mm, double stiffness_n_per_mm)
    : offset_mm_(-half_thickness_mm * g.contact_inward_normal), stiffness_(stiffness_n_per_mm) {
  double s = 0.0;
  for (size_t k = 0; k < mesh.contact_flank_elements.size(); ++k) {
    const model::MeshElement& e =
        mesh.elements[static_cast<size_t>(mesh.contact_flank_elements[k])];
    if (k == 0) {
      surface_nodes_.push_back(e.node_a);
      surface_s_mm_.push_back(0.0);
    }
    for (int i = 0; i < kSamplesPerElement; ++i) {
      const double xi = static_cast<double>(i) / kSamplesPerElement;
      samples_.push_back({k, xi, s + xi * e.length_mm});
    }
    s += e.length_mm;
    surface_nodes_.push_back(e.node_b);
    surface_s_mm_.push_back(s);
  }
  // The foot itself is clamped: a sample there could push on nothing.
  for (int n : surface_nodes_) node_ref_mm_.push_back(mesh.nodes_mm[static_cast<size_t>(n)]);
  anchors_.resize(samples_.size());
  touched_.assign(samples_.size(), 0);
  element_anchors_.assign(mesh.contact_flank_elements.size(), 0);
  segment_couplings_.assign(surface_nodes_.empty() ? 0 : surface_nodes_.size() - 1,
                            std::array<int, 4>{-1, -1, -1, -1});
}

void CircleContact::set_friction(double coefficient, double slip_mm) {
  if (!(coefficient >= 0.0) || !std::isfinite(coefficient) || !(slip_mm > 0.0) ||
      !std::isfinite(slip_mm)) {
    throw std::invalid_argument(
        "CircleContact::set_friction: expected a coefficient >= 0 and a positive slip scale");
  }
  friction_ = coefficient;
  slip_mm_ = slip_mm;
}

double CircleContact::stick_gap_limit_mm() const {
  return slip_mm_ * std::atanh(kSlipShare);
}

void CircleContact::set_circle(const Eigen::Vector2d& from, const Eigen::Vector2d& to,
                               double radius_mm, double angle_from, double angle_to) {
  from_ = from;
  to_ = to;
  radius_ = radius_mm;
  angle_from_ = angle_from;
  angle_to_ = angle_to;
}

Eigen::Vector2d CircleContact::surface_point(const Eigen::VectorXd& q, size_t k) const {
  const double* d = q.data() + dof_index(surface_nodes_[k], 0);
  return node_ref_mm_[k] + Eigen::Vector2d(d[0], d[1]) + rotated(offset_mm_, d[2]);
}

Eigen::Vector2d CircleContact::sample_point(const Eigen::VectorXd& q, const Sample& p) const {
  double dofs[6];
  gather(q, surface_nodes_[p.segment], surface_nodes_[p.segment + 1], dofs);
  return carry(node_ref_mm_[p.segment], node_ref_mm_[p.segment + 1], offset_mm_, p.xi, dofs).point;
}

Eigen::Vector2d CircleContact::object_to_finger(const Eigen::Vector2d& p, double lf) const {
  const Eigen::Vector2d c = from_ + lf * (to_ - from_);
  return c + rotated(p, angle_from_ + lf * (angle_to_ - angle_from_));
}

template <class Visit>
void CircleContact::for_each_sample_near(const Eigen::VectorXd& q, const Eigen::Vector2d& c,
                                         Visit&& visit) const {
  // Samples are stored element by element (kSamplesPerElement each): the
  // element's ends once, then its samples if the circle can reach the
  // element or one of them carries friction.
  double dofs[6];
  const double reach = radius_ + offset_mm_.norm();
  for (size_t first = 0, element = 0; first < samples_.size();
       first += kSamplesPerElement, ++element) {
    const size_t segment = samples_[first].segment;
    gather(q, surface_nodes_[segment], surface_nodes_[segment + 1], dofs);
    const bool anchored = element_anchors_[element] > 0;
    // Every surface point is within |o| of the centre line between the
    // nodes: a cheap test first, without turning the offsets.
    if (!anchored &&
        !(segment_distance(node_ref_mm_[segment] + Eigen::Vector2d(dofs[0], dofs[1]),
                           node_ref_mm_[segment + 1] + Eigen::Vector2d(dofs[3], dofs[4]),
                           c) < reach)) {
      continue;
    }
    const ElementEnds element_ends =
        ends(node_ref_mm_[segment], node_ref_mm_[segment + 1], offset_mm_, dofs);
    if (!anchored && !(segment_distance(element_ends.sa, element_ends.sb, c) < radius_)) continue;
    const size_t last = std::min(samples_.size(), first + kSamplesPerElement);
    for (size_t i = first; i < last; ++i) visit(i, carry(element_ends, samples_[i].xi));
  }
}

void CircleContact::add(const NonlinearFrameModel& model, const Eigen::VectorXd& q,
                        double load_factor, Eigen::VectorXd& residual, TangentAccumulator& k) {
  if (k.active() && couplings_of_ != &model) {
    for (size_t e = 0; e < segment_couplings_.size(); ++e) {
      segment_couplings_[e] =
          TangentAccumulator::pair_couplings(model, surface_nodes_[e], surface_nodes_[e + 1]);
    }
    couplings_of_ = &model;
  }
  const Eigen::Vector2d c = from_ + load_factor * (to_ - from_);
  for_each_sample_near(q, c, [&](size_t i, const Carried& p) {
    const Sample& smp = samples_[i];
    Vector6 g = Vector6::Zero();
    model::Matrix6d h = model::Matrix6d::Zero();
    model::Matrix6d* hessian = k.active() ? &h : nullptr;
    const double penetration = sample_normal(p, smp.xi, c, radius_, stiffness_, &g, hessian);
    const Anchor& a = anchors_[i];
    // Friction acts on the samples anchored at the last commit, in contact
    // now or not (Tresca step: contact set and cones of the last tick).
    const bool friction = a.active && friction_ > 0.0;
    if (penetration <= 0.0 && !friction) return;
    if (friction) {
      sample_friction(p, smp.xi, c, object_to_finger(a.object_point, load_factor),
                      friction_ * a.normal_force_n, slip_mm_, &g, hessian);
    }
    const int na = surface_nodes_[smp.segment];
    const int nb = surface_nodes_[smp.segment + 1];
    residual.segment<3>(dof_index(na, 0)) += g.head<3>();
    residual.segment<3>(dof_index(nb, 0)) += g.tail<3>();
    if (hessian != nullptr)
      k.add_coupled_pair(segment_couplings_[static_cast<size_t>(smp.segment)], h);
  });
}

void CircleContact::clear_friction() {
  for (Anchor& a : anchors_) a = Anchor{};
  std::fill(element_anchors_.begin(), element_anchors_.end(), 0);
  anchored_samples_ = 0;
}

FrictionCommit CircleContact::commit(const Eigen::VectorXd& q) {
  FrictionCommit report;
  // Frictionless with no anchor left from an earlier coefficient: nothing
  // to anchor, slip or forget (the twin commits every finger every tick).
  if (friction_ <= 0.0 && anchored_samples_ == 0) return report;
  std::fill(touched_.begin(), touched_.end(), 0);
  // The object's frame in the finger frame at λ = 1: centre to_, angle angle_to_.
  auto to_object = [&](const Eigen::Vector2d& p) { return rotated(p - to_, -angle_to_); };
  const double limit = stick_gap_limit_mm();
  if (friction_ > 0.0) {
    for_each_sample_near(q, to_, [&](size_t i, const Carried& carried) {
      const Eigen::Vector2d& p = carried.point;
      const double penetration = radius_ - (p - to_).norm();
      if (penetration <= 0.0) return;  // left the object: forgotten below
      touched_[i] = 1;
      Anchor& a = anchors_[i];
      if (a.active) {
        // Slip corrector: keep the elastic gap within the stick limit; what
        // exceeds it has slipped.
        ++report.anchored;
        const Eigen::Vector2d po = to_ + rotated(a.object_point, angle_to_);
        const Eigen::Vector2d tau = perp((p - to_).normalized());
        const double g = (p - po).dot(tau);
        if (std::abs(g) > limit) {
          a.object_point = to_object(p - (g > 0.0 ? limit : -limit) * tau);
          report.changed = true;
          ++report.slipped;
          report.max_slip_mm = std::max(report.max_slip_mm, std::abs(g) - limit);
          report.slipped_normal_force_n += stiffness_ * penetration;
        }
      } else {
        a.active = true;
        a.object_point = to_object(p);
        ++report.new_anchors;
        report.changed = true;
      }
      const double normal = stiffness_ * penetration;
      if (normal != a.normal_force_n) report.changed = true;
      a.normal_force_n = normal;
    });
  }
  std::fill(element_anchors_.begin(), element_anchors_.end(), 0);
  anchored_samples_ = 0;
  for (size_t i = 0; i < anchors_.size(); ++i) {
    if (!touched_[i]) {
      if (anchors_[i].active) report.changed = true;
      anchors_[i] = Anchor{};
    } else {
      ++element_anchors_[i / kSamplesPerElement];
      ++anchored_samples_;
    }
  }
  return report;
}

double CircleContact::clearance_mm(const Eigen::VectorXd& q) const {
  double best = std::numeric_limits<double>::infinity();
  double dofs[6];
  for (size_t first = 0; first < samples_.size(); first += kSamplesPerElement) {
    const size_t segment = samples_[first].segment;
    gather(q, surface_nodes_[segment], surface_nodes_[segment + 1], dofs);
    // No sample of the element is nearer than the centre line between its
    // nodes less |o|, nor than the segment through its surface ends.
    if (segment_distance(node_ref_mm_[segment] + Eigen::Vector2d(dofs[0], dofs[1]),
                         node_ref_mm_[segment + 1] + Eigen::Vector2d(dofs[3], dofs[4]), to_) -
            offset_mm_.norm() - radius_ >=
        best) {
      continue;
    }
    const ElementEnds e = ends(node_ref_mm_[segment], node_ref_mm_[segment + 1], offset_mm_, dofs);
    if (segment_distance(e.sa, e.sb, to_) - radius_ >= best) continue;
    const size_t last = std::min(samples_.size(), first + kSamplesPerElement);
    for (size_t i = first; i < last; ++i) {
      best = std::min(best, (carry(e, samples_[i].xi).point - to_).norm() - radius_);
    }
  }
  return best;
}

ContactResult CircleContact::evaluate(const Eigen::VectorXd& q) const {
  ContactResult r;
  double weighted_s = 0.0;
  double weight = 0.0;
  for_each_sample_near(q, to_, [&](size_t i, const Carried& p) {
    const Sample& smp = samples_[i];
    const Eigen::Vector2d w = p.point - to_;
    const double penetration = radius_ - w.norm();
    const Anchor& a = anchors_[i];
    if (a.active && friction_ > 0.0) {
      const double cap = friction_ * a.normal_force_n;
      const FrictionForce f = sample_friction(p, smp.xi, to_, object_to_finger(a.object_point, 1.0),
                                              cap, slip_mm_, nullptr, nullptr);
      r.force_on_finger_n += f.on_finger_n;
      r.friction_force_n += f.on_finger_n.norm();
      r.slipping += std::abs(f.force_n) >= kSlipShare * cap ? 1 : 0;
      r.max_tangential_gap_mm = std::max(r.max_tangential_gap_mm, std::abs(f.gap_mm));
    }
    if (penetration <= 0.0) return;
    const Eigen::Vector2d u = w.normalized();
    const double normal = stiffness_ * penetration;
    r.force_on_finger_n += normal * u;
    r.normal_force_n += normal;
    weighted_s += smp.s_mm * normal;
    weight += normal;
    r.span_begin_s_mm = r.active_segments == 0 ? smp.s_mm : std::min(r.span_begin_s_mm, smp.s_mm);
    r.span_end_s_mm = r.active_segments == 0 ? smp.s_mm : std::max(r.span_end_s_mm, smp.s_mm);
    r.max_penetration_mm = std::max(r.max_penetration_mm, penetration);
    ++r.active_segments;
  });
  r.in_contact = r.active_segments > 0;
  r.force_n = r.force_on_finger_n.norm();
  r.position_s_mm = weight > 0.0 ? weighted_s / weight : 0.0;
  return r;
}

}  // namespace ropegrip::twin
