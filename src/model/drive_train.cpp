#include "ropegrip/model/drive_train.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "ropegrip/model/angles.hpp"

namespace ropegrip::model {
namespace {

std::string fmt(double v, int precision = 3) {
  std::ostringstream out;
  out.setf(std::ios::fixed);
  out.precision(precision);
  out << v;
  return out.str();
}

// Radial offset of the lever end from the sleeve joint, from cos ψ.
double radial_gap_for_cos_mm(const FingerLinkage& l, double cos_psi) {
  return l.pivot_radius_mm - l.lever_length_mm * cos_psi - l.sleeve_joint_radius_mm;
}

double radial_gap_mm(const FingerLinkage& l, double psi) {
  return radial_gap_for_cos_mm(l, std::cos(psi));
}

}  // namespace

double microsteps_per_mm(const DriveParams& d) {
  return d.steps_per_rev * static_cast<double>(d.microsteps) / d.lead_mm_per_rev;
}

double sleeve_travel_mm(const DriveParams& d, long microsteps) {
  return static_cast<double>(microsteps) / microsteps_per_mm(d);
}

Backlash::Backlash(double play_mm, double input_mm) : play_mm_(play_mm), output_mm_(input_mm) {}

double Backlash::update(double input_mm) {
  // The output lags the input by up to the play in either direction.
  if (input_mm > output_mm_ + play_mm_) output_mm_ = input_mm - play_mm_;
  if (input_mm < output_mm_) output_mm_ = input_mm;
  return output_mm_;
}

FingerLinkage finger_linkage(const LinkageParams& p, double pivot_radius_mm) {
  FingerLinkage l;
  l.pivot_radius_mm = pivot_radius_mm;
  l.lever_length_mm = p.lever_length_mm;
  l.link_length_mm = p.link_length_mm;
  l.sleeve_joint_radius_mm = p.sleeve_joint_radius_mm;
  l.open_angle_rad = deg_to_rad(p.open_angle_deg);
  l.max_travel_mm = p.max_travel_mm;
  return l;
}

double dead_point_travel_mm(const FingerLinkage& l, double* angle_rad) {
  // Scan in 0.05° steps from the open angle to 90° past it, for the largest travel.
  double best = 0.0, best_angle = l.open_angle_rad;
  const double step = deg_to_rad(0.05);
  for (double psi = l.open_angle_rad; psi < l.open_angle_rad + 0.5 * kPi; psi += step) {
    const double gap = radial_gap_mm(l, psi);
    if (gap * gap >= l.link_length_mm * l.link_length_mm) break;
    const double t = travel_for_angle_mm(l, psi);
    if (t < best) break;
    best = t;
    best_angle = psi;
  }
  if (angle_rad != nullptr) *angle_rad = best_angle;
  return best;
}

double sleeve_height_mm(const FingerLinkage& l, double psi) {
  // Lever end at (ρ_p − L_v cos ψ, −L_v sin ψ); the sleeve joint hangs the
  // link length below it (slider-crank, docs/twin.md).
  const double gap = radial_gap_mm(l, psi);
  const double vertical2 = l.link_length_mm * l.link_length_mm - gap * gap;
  if (vertical2 <= 0.0) {
    throw std::invalid_argument("linkage: at a finger angle of " + fmt(rad_to_deg(psi), 1) +
                                " deg the link (" + fmt(l.link_length_mm) +
                                " mm) cannot reach the sleeve joint");
  }
  return -l.lever_length_mm * std::sin(psi) - std::sqrt(vertical2);
}

double travel_for_angle_mm(const FingerLinkage& l, double psi) {
  return sleeve_height_mm(l, l.open_angle_rad) - sleeve_height_mm(l, psi);
}

double angle_for_travel_rad(const FingerLinkage& l, double travel, double* dangle_dtravel) {
  if (!(travel >= -1e-9 && travel <= l.max_travel_mm + 1e-9)) {
    throw std::invalid_argument(
        "linkage: sleeve travel " + fmt(travel) +
        " mm is outside 0 … linkage.max_travel_mm = " + fmt(l.max_travel_mm) + " mm");
  }
  // Bracketed Newton: travel(ψ) increases monotonically on [ψ_open, ψ_open + 90°).
  // The twin calls this for every finger every tick: one sine and cosine an
  // iteration, the slope analytic, dτ/dψ = −dh/dψ = L_v cos ψ − g L_v sin ψ / √(L² − g²)
  // with the radial gap g = ρ_p − L_v cos ψ − ρ_s (dg/dψ = L_v sin ψ).
  const double open_height = sleeve_height_mm(l, l.open_angle_rad);
  double lo = l.open_angle_rad;
  double hi = l.open_angle_rad + 0.5 * kPi - 1e-6;
  double psi = l.open_angle_rad + travel / l.lever_length_mm;
  psi = std::min(std::max(psi, lo), hi);
  double slope = 0.0;
  for (int k = 0; k < 60; ++k) {
    const double sin_psi = std::sin(psi);
    const double cos_psi = std::cos(psi);
    const double gap = radial_gap_for_cos_mm(l, cos_psi);
    const double vertical2 = l.link_length_mm * l.link_length_mm - gap * gap;
    if (vertical2 <= 0.0) (void)sleeve_height_mm(l, psi);  // throws, naming the angle
    const double vertical = std::sqrt(vertical2);
    const double f = open_height + l.lever_length_mm * sin_psi + vertical - travel;
    slope = l.lever_length_mm * cos_psi - gap * l.lever_length_mm * sin_psi / vertical;
    if (f > 0)
      hi = psi;
    else
      lo = psi;
    if (std::abs(f) < 1e-12) break;
    double next = psi - f / slope;
    if (!(next > lo && next < hi) || slope <= 0.0) next = 0.5 * (lo + hi);
    psi = next;
  }
  if (dangle_dtravel != nullptr) *dangle_dtravel = 1.0 / slope;
  return psi;
}

Eigen::Vector2d finger_to_plane(const FingerLinkage& l, double psi, const Eigen::Vector2d& p) {
  // Finger x toward the axis when ψ = 0, finger y along the axis.
  const Eigen::Vector2d x_axis(-std::cos(psi), -std::sin(psi));
  const Eigen::Vector2d y_axis(-std::sin(psi), std::cos(psi));
  return Eigen::Vector2d(l.pivot_radius_mm, 0.0) + p.x() * x_axis + p.y() * y_axis;
}

Eigen::Vector2d plane_to_finger(const FingerLinkage& l, double psi, const Eigen::Vector2d& w) {
  const Eigen::Vector2d d = w - Eigen::Vector2d(l.pivot_radius_mm, 0.0);
  const Eigen::Vector2d x_axis(-std::cos(psi), -std::sin(psi));
  const Eigen::Vector2d y_axis(-std::sin(psi), std::cos(psi));
  return {d.dot(x_axis), d.dot(y_axis)};
}

ObjectPlacement place_object(const FingerGeometry& g, const FingerParams& finger,
                             const FingerLinkage& l, double diameter_mm, double s_mm) {
  const double radius = 0.5 * diameter_mm;
  // Centre of a circle tangent to the flank's outer surface at s, in the
  // finger frame: outward normal −n, half the flank thickness plus R.
  const Eigen::Vector2d centre_f =
      g.contact_point_mm(s_mm) -
      (0.5 * finger.flank_thickness_mm + radius) * g.contact_inward_normal;
  // The centre is on the axis (ρ = 0) at the contact angle: bisection on ψ.
  auto rho = [&](double psi) { return finger_to_plane(l, psi, centre_f).x(); };
  // Scan in 0.5° steps for the first angle at which the centre reaches the
  // axis, then bisect.
  const double step = deg_to_rad(0.5);
  double lo = l.open_angle_rad - 0.5 * kPi;
  double hi = lo;
  bool found = false;
  for (; lo < l.open_angle_rad + 0.5 * kPi; lo = hi) {
    hi = lo + step;
    if ((rho(lo) > 0.0) != (rho(hi) > 0.0)) {
      found = true;
      break;
    }
  }
  if (!found) {
    throw std::invalid_argument("a " + fmt(diameter_mm, 1) +
                                " mm object cannot touch the contact flank at s = " + fmt(s_mm, 2) +
                                " mm from any finger angle");
  }
  for (int k = 0; k < 200 && hi - lo > 1e-13; ++k) {
    const double mid = 0.5 * (lo + hi);
    ((rho(lo) > 0.0) == (rho(mid) > 0.0) ? lo : hi) = mid;
  }
  ObjectPlacement out;
  out.contact_angle_rad = 0.5 * (lo + hi);
  out.centre_height_mm = finger_to_plane(l, out.contact_angle_rad, centre_f).y();
  if (out.contact_angle_rad <= l.open_angle_rad) {
    throw std::invalid_argument(
        "the gripper cannot open around a " + fmt(diameter_mm, 1) +
        " mm object touching at s = " + fmt(s_mm, 2) +
        " mm: first contact needs a finger angle of " + fmt(rad_to_deg(out.contact_angle_rad), 2) +
        " deg, more open than linkage.open_angle_deg = " + fmt(rad_to_deg(l.open_angle_rad), 2) +
        " deg");
  }
  // The open finger must clear the object everywhere along the flank, or the
  // grasp would start in contact somewhere else (the foot swings up toward
  // the object as the finger opens).
  const Eigen::Vector2d centre_open =
      plane_to_finger(l, l.open_angle_rad, finger_to_plane(l, out.contact_angle_rad, centre_f));
  for (int k = 0; k <= 200; ++k) {
    const double s = g.contact_flank_length_mm * k / 200.0;
    const Eigen::Vector2d surface =
        g.contact_point_mm(s) - 0.5 * finger.flank_thickness_mm * g.contact_inward_normal;
    if ((surface - centre_open).norm() <= radius) {
      throw std::invalid_argument(
          "a " + fmt(diameter_mm, 1) + " mm object placed for first contact at s = " +
          fmt(s_mm, 2) + " mm would already touch the open finger at s = " + fmt(s, 2) +
          " mm (linkage.open_angle_deg = " + fmt(rad_to_deg(l.open_angle_rad), 2) +
          " deg); expected a smaller open angle or another contact node");
    }
  }
  out.contact_travel_mm = travel_for_angle_mm(l, out.contact_angle_rad);
  if (out.contact_travel_mm >= l.max_travel_mm) {
    throw std::invalid_argument(
        "a " + fmt(diameter_mm, 1) + " mm object touching at s = " + fmt(s_mm, 2) +
        " mm is out of reach: first contact needs " + fmt(out.contact_travel_mm) +
        " mm of sleeve travel, beyond "
        "linkage.max_travel_mm = " +
        fmt(l.max_travel_mm) + " mm");
  }
  if (out.centre_height_mm - radius < 0.0) {
    throw std::invalid_argument("a " + fmt(diameter_mm, 1) +
                                " mm object touching at s = " + fmt(s_mm, 2) + " mm would sit " +
                                fmt(radius - out.centre_height_mm) + " mm into the palm");
  }
  return out;
}

}  // namespace ropegrip::model
