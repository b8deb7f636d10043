// Newton–Raphson static solver of the nonlinear finger: incremental dead
// loads, backtracking line search, automatic step cutting. It never returns a
// silently unconverged state: NewtonReport::converged is false with a reason
// saying what failed (callers throw).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "ropegrip/twin/corotational_frame.hpp"

namespace ropegrip::twin {

struct NewtonOptions {
  int max_iterations = 30;  // Newton iterations per load increment
  // Convergence test (both must hold, on the free DOFs):
  //   ‖r‖∞ ≤ force_tolerance_n · max(1, ‖λ f_ext‖∞, ‖f_terms‖∞)
  //   ‖K⁻¹ r‖∞ ≤ displacement_tolerance_mm
  // r: residual, f_ext: external load, f_terms: the force terms' part of r;
  // forces in N and moments in N·mm enter the norms alike, rotations in rad
  // as mm. The floor 1 makes force_tolerance_n an absolute tolerance in N for
  // loads under 1 N. K⁻¹ r is the simplified Newton correction with the last
  // factorised tangent of the increment (one back-substitution): an estimate
  // of the displacement error left, which catches a small residual on a soft
  // structure. At the first iterate of an increment nothing has been
  // factorised and the force test alone decides.
  double force_tolerance_n = 1e-8;
  double displacement_tolerance_mm = 1e-6;
  // An increment that fails (iterations exhausted, line search stuck,
  // singular tangent, non-finite state, local rotation out of range) is
  // retried from its start with half the load increment, down to
  // 2^-max_step_halvings of the nominal increment; after a success the
  // increment doubles back toward the nominal one.
  int max_step_halvings = 10;
  // Backtracking on the residual norm measured through the current tangent
  // (Deuflhard's natural monotonicity test): α = 1, ½, ¼, … until
  //   ‖K(q)⁻¹ r(q + α δq)‖₂ ≤ (1 − α/4) ‖K(q)⁻¹ r(q)‖₂ = (1 − α/4) ‖δq‖₂,
  // or the trial residual passes the force test. The plain ‖r‖₂ would reject
  // good Newton steps of a slender frame, whose stiff axial residuals jump
  // by orders of magnitude while the solution error drops. One extra
  // back-substitution per trial, no extra factorisation.
  bool line_search = true;
  int max_line_search_halvings = 10;
  // Start each increment from the linear extrapolation of the last two
  // converged states (not after a failed attempt): on the paper finger it
  // cuts the Newton iterations by 20–33 % (2.5 instead of 3.1 an increment
  // at 20 increments to 10 N).
  bool secant_predictor = true;
  // A converged or trial state with an element's |θ̄| (node rotation relative
  // to its chord) above this is rejected: the small-strain local element is
  // meaningless there, or an iterate jumped to another 2π branch.
  double max_local_rotation_rad = 1.0;
  // After convergence, assemble and factorise the tangent at the solution
  // for NewtonReport::negative_pivots (one assembly and one factorisation
  // more per solve). Off: negative_pivots is 0 and data.tangent / data.factor
  // may belong to the last Newton iterate before the solution.
  bool check_stability = true;
};

struct NewtonReport {
  bool converged = false;
  int iterations = 0;          // Newton iterations, all increments, failed ones included
  int load_steps = 0;          // converged load increments (≥ the requested ones if cut)
  int step_halvings = 0;       // increments that were cut
  double load_factor = 0.0;    // λ of the last converged state (1 on success)
  double residual_norm = 0.0;  // ‖r_free‖∞ at the returned state (N or N·mm)
  // Negative pivots of the tangent at the converged state = its negative
  // eigenvalues: > 0 is an unstable equilibrium (past a buckling or limit
  // load: load control cannot reach it physically); −1: singular there.
  // Only with NewtonOptions::check_stability.
  int negative_pivots = 0;
  std::string reason;  // "converged", or what failed, at which λ and by how much
};

// r = f_int(q) − λ f_ext + Σ terms at data.q, and the tangent ∂r/∂q. Fills
// data.internal_force, data.residual, data.reactions, data.tangent,
// data.term_residual; returns ‖r_free‖∞.
double assemble_residual(const NonlinearFrameModel& model, NonlinearFrameData& data,
                         const Eigen::Ref<const Eigen::VectorXd>& external_load, double load_factor,
                         const std::vector<ForceTerm*>& extra_terms = {});

// Factorises data.tangent and solves K δ = −r on the free DOFs into
// data.correction (all DOFs, 0 at the clamps). False if the tangent is
// singular (data.factor.failed_column() says where).
bool compute_newton_correction(const NonlinearFrameModel& model, NonlinearFrameData& data);

// Static equilibrium f_int(q) + Σ terms(q, λ) = λ f_ext for λ = 1, from the
// state in data.q (an equilibrium at λ = 0, normally q = 0: see reset()),
// in load increments λ_k = k / load_steps. external_load: all DOFs, global
// directions fixed (dead load); entries on clamped DOFs go to the reactions.
// On success data.q is the equilibrium at λ = 1; on failure it is the last
// converged state (report.load_factor). Bad arguments (sizes, non-finite
// loads, load_steps < 1) throw std::invalid_argument. Does not allocate on
// success.
NewtonReport solve_static(const NonlinearFrameModel& model, NonlinearFrameData& data,
                          const Eigen::Ref<const Eigen::VectorXd>& external_load, int load_steps,
                          const NewtonOptions& options = {},
                          const std::vector<ForceTerm*>& extra_terms = {});

}  // namespace ropegrip::twin
