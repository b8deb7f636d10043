// The coil spring keeps the rope at a constant tension T, so the rope loads
// the finger with the potential T·L(q): force −T ∂L/∂q, stiffness T ∂²L/∂q²
// (docs/twin.md, "Rope"). L is the exact length through the waypoints.
#pragma once

#include <array>
#include <utility>
#include <vector>

#include "ropegrip/model/finger_mesh.hpp"
#include "ropegrip/model/rope.hpp"
#include "ropegrip/twin/corotational_frame.hpp"

namespace ropegrip::twin {

class RopeTension : public ForceTerm {
 public:
  RopeTension(const model::RopeModel& rope, const model::FingerMesh& mesh);

  // Node pairs the rope couples (consecutive waypoints on different nodes):
  // give them to build_nonlinear_frame_model.
  static std::vector<std::pair<int, int>> couplings(const model::RopeModel& rope);

  void add(const NonlinearFrameModel& model, const Eigen::VectorXd& q, double load_factor,
           Eigen::VectorXd& residual_full, TangentAccumulator& k) override;

 private:
  const model::RopeModel* rope_;
  const model::FingerMesh* mesh_;
  // Per rope segment, the couplings of its two waypoints' nodes in the
  // tangent of couplings_of_ (looked up at the first tangent; sized here so
  // that add() never allocates). They are looked up again for a model at
  // another address: a term serves one model at a time, kept alive beside
  // it (as in a twin's finger).
  std::vector<std::array<int, 4>> segment_couplings_;
  const NonlinearFrameModel* couplings_of_ = nullptr;
};

}  // namespace ropegrip::twin
