// Contact between the contact flank's outer surface and a circular object
// (DESIGN.md §2.3, docs/twin.md "Contact"): the object's circle is the smooth
// master surface; the finger's contact flank is sampled by material points on
// its outer surface (the centre line offset by half the thickness, carried by
// the nodes), several per element, and every sample inside the circle is
// pushed out along the circle's normal with a linear penalty k·δ. The energy
// is smooth in the finger's DOFs wherever the contact goes. k is the
// object's contact stiffness (compliant) or a large penalty (rigid).
// Optional Coulomb friction, regularised over a slip length ε, one Tresca
// step per solve: the samples in contact at the last commit stick to their
// anchors within cones μ·(their normal force then); commit() updates them.
#pragma once

#include <Eigen/Core>
#include <array>
#include <vector>

#include "ropegrip/model/finger_geometry.hpp"
#include "ropegrip/model/finger_mesh.hpp"
#include "ropegrip/twin/corotational_frame.hpp"

namespace ropegrip::twin {

struct ContactResult {
  bool in_contact = false;
  Eigen::Vector2d force_on_finger_n = Eigen::Vector2d::Zero();  // Σ over segments
  double force_n = 0.0;                // |Σ F|: what the object's sensor reads
  double normal_force_n = 0.0;         // Σ of the normal parts
  double friction_force_n = 0.0;       // Σ |friction parts|
  int slipping = 0;                    // samples at the friction limit
  double max_tangential_gap_mm = 0.0;  // largest |g| of an anchored sample
  double position_s_mm = 0.0;          // force-weighted arc length from the tip
  double span_begin_s_mm = 0.0;        // first and last penetrated point
  double span_end_s_mm = 0.0;
  double max_penetration_mm = 0.0;
  int active_segments = 0;  // samples inside the object
};

// What commit() did to the stick anchors.
struct FrictionCommit {
  int anchored = 0;                     // samples in contact that already had an anchor
  int new_anchors = 0;                  // samples that came into contact and now stick there
  int slipped = 0;                      // anchored samples whose gap exceeded the stick limit
  double max_slip_mm = 0.0;             // the largest slip beyond the limit
  double slipped_normal_force_n = 0.0;  // Σ normal force of the slipped samples
  // The stick state differs from before (an anchor made, moved or
  // forgotten, or a cone changed): the last equilibrium may no longer be one.
  bool changed = false;
};

// The default slip scale ε of the regularised friction law (docs/twin.md,
// "Friction"): 1 µm, below the rigid penalty's 5 µm at 10 N and two orders
// below the 0.43 mm sample spacing.
inline constexpr double kDefaultFrictionSlipMm = 1e-3;

class CircleContact : public ForceTerm {
 public:
  // surface_nodes: mesh nodes of the contact flank from the tip to the foot.
  CircleContact(const model::FingerGeometry& geometry, const model::FingerMesh& mesh,
                double half_thickness_mm, double stiffness_n_per_mm);

  // The circle for this solve, moving linearly from `from` (λ = 0) to `to`
  // (λ = 1) so a solve can follow the object in increments; the object turns
  // from angle_from to angle_to (rad, in the finger frame) meanwhile.
  void set_circle(const Eigen::Vector2d& from_mm, const Eigen::Vector2d& to_mm, double radius_mm,
                  double angle_from_rad = 0.0, double angle_to_rad = 0.0);
  void set_stiffness(double stiffness_n_per_mm) { stiffness_ = stiffness_n_per_mm; }
  // Coulomb coefficient μ ≥ 0 and the slip scale ε > 0 (mm) of the law
  // F = μN_c·tanh(g/ε); throws std::invalid_argument otherwise.
  void set_friction(double coefficient, double slip_mm = kDefaultFrictionSlipMm);
  double friction_coefficient() const { return friction_; }
  double friction_slip_mm() const { return slip_mm_; }
  // The gap ε·atanh(0.99) at which a sample counts as slipping.
  double stick_gap_limit_mm() const;
  // After a converged solve at λ = 1: sticking points keep their anchors,
  // slipping ones move them back to the stick limit, new contacts stick
  // where they touch, lost ones are forgotten.
  FrictionCommit commit(const Eigen::VectorXd& q);
  // Forget all stick state (a new, unloaded start).
  void clear_friction();

  void add(const NonlinearFrameModel& model, const Eigen::VectorXd& q, double load_factor,
           Eigen::VectorXd& residual_full, TangentAccumulator& k) override;

  // Contact force and position at q (the circle at λ = 1).
  ContactResult evaluate(const Eigen::VectorXd& q) const;

  // Surface point of flank node k (0 = tip) at q.
  Eigen::Vector2d surface_point(const Eigen::VectorXd& q, size_t k) const;
  // Smallest clearance between the circle (at λ = 1) and the surface; < 0 penetrates.
  double clearance_mm(const Eigen::VectorXd& q) const;
  const std::vector<int>& surface_nodes() const { return surface_nodes_; }

 private:
  // Material sample points: segment k, ξ, arc length from the tip.
  struct Sample {
    size_t segment = 0;
    double xi = 0.0;
    double s_mm = 0.0;
  };
  Eigen::Vector2d sample_point(const Eigen::VectorXd& q, const Sample& p) const;
  // visit(sample index, its carried point) for every sample of an element
  // the circle centred at c can reach or that holds a stick anchor.
  template <class Visit>
  void for_each_sample_near(const Eigen::VectorXd& q, const Eigen::Vector2d& c,
                            Visit&& visit) const;
  std::vector<Sample> samples_;

  // Friction state of a sample in contact at the last commit: the object's
  // point it sticks to (in the object's frame) and its normal force then
  // (the cone μN_c of the next solve).
  struct Anchor {
    bool active = false;
    Eigen::Vector2d object_point = Eigen::Vector2d::Zero();
    double normal_force_n = 0.0;
  };
  Eigen::Vector2d object_to_finger(const Eigen::Vector2d& p, double load_factor) const;

  std::vector<Anchor> anchors_;       // one per sample
  std::vector<char> touched_;         // commit()'s scratch, one per sample
  std::vector<int> element_anchors_;  // active anchors per contact-flank element
  int anchored_samples_ = 0;          // active anchors in all (their sum)
  double friction_ = 0.0;
  double slip_mm_ = kDefaultFrictionSlipMm;
  double angle_from_ = 0.0;
  double angle_to_ = 0.0;
  std::vector<int> surface_nodes_;  // mesh nodes, tip → foot
  // Per contact-flank element, the couplings of its two nodes in the tangent
  // of couplings_of_ (looked up at the first tangent, sized at construction;
  // again for a model at another address: one model at a time, kept alive
  // beside the term).
  std::vector<std::array<int, 4>> segment_couplings_;
  const NonlinearFrameModel* couplings_of_ = nullptr;
  std::vector<Eigen::Vector2d> node_ref_mm_;  // their undeformed positions

  std::vector<double> surface_s_mm_;  // their arc length from the tip
  Eigen::Vector2d offset_mm_;         // outward normal · half thickness (undeformed)
  double stiffness_;
  Eigen::Vector2d from_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d to_ = Eigen::Vector2d::Zero();
  double radius_ = 0.0;
};

}  // namespace ropegrip::twin
