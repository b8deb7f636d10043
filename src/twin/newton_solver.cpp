#include "ropegrip/twin/newton_solver.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace ropegrip::twin {
namespace {

struct Evaluation {
  double inf_norm = 0.0;  // ‖r_free‖∞
  double scale = 1.0;     // max(1, ‖λ f_ext‖∞, ‖f_terms‖∞) on the free DOFs
  bool finite = true;
  double max_local_rotation = 0.0;
};

// r (and, with_tangent, ∂r/∂q) at data.q. A line-search trial needs only the
// residual: its tangent is assembled if the iteration goes on from it.
Evaluation evaluate(const NonlinearFrameModel& model, NonlinearFrameData& data,
                    const Eigen::Ref<const Eigen::VectorXd>& load, double lambda,
                    const std::vector<ForceTerm*>& terms, bool with_tangent = true) {
  assemble_internal(model, data, with_tangent);
  data.term_residual.setZero();
  if (!terms.empty()) {
    TangentAccumulator k =
        with_tangent ? TangentAccumulator(model, data.tangent) : TangentAccumulator(model);
    for (ForceTerm* term : terms) term->add(model, data.q, lambda, data.term_residual, k);
  }
  // The twin's grasp loads the finger through its terms only: an external
  // load of zeros is skipped, not multiplied (the same residual to the bit).
  const bool loaded = lambda != 0.0 && (load.array() != 0.0).any();
  if (loaded) {
    data.residual = data.internal_force - lambda * load + data.term_residual;
  } else {
    data.residual = data.internal_force + data.term_residual;
  }
  data.reactions.setZero();
  for (int d : model.clamped_dofs) data.reactions(d) = data.residual(d);
  Evaluation ev;
  double load_inf = 0.0, term_inf = 0.0;
  for (int g : model.free_dofs) {
    const double r = data.residual(g);
    ev.inf_norm = std::max(ev.inf_norm, std::abs(r));
    term_inf = std::max(term_inf, std::abs(data.term_residual(g)));
  }
  if (loaded) {
    for (int g : model.free_dofs) load_inf = std::max(load_inf, std::abs(lambda * load(g)));
  }
  ev.finite = std::isfinite(ev.inf_norm);
  ev.scale = std::max({1.0, load_inf, term_inf});
  ev.max_local_rotation = data.max_local_rotation_rad;
  if (!std::isfinite(ev.max_local_rotation)) ev.finite = false;
  return ev;
}

enum class Failure { kNone, kIterations, kLineSearch, kSingular, kNonFinite, kRotation };

struct IncrementResult {
  Failure failure = Failure::kNone;
  int iterations = 0;
  Evaluation last;
  double tolerance = 0.0;
  double last_correction = 0.0;  // ‖α δq‖∞ of the last applied correction
  double error_estimate = 0.0;   // ‖K⁻¹ r‖∞ at the last state, when its force test passed
  int singular_dof = -1;         // global DOF of a zero pivot
  bool tangent_current = true;   // data.tangent is at the returned state
};

double free_inf_norm(const NonlinearFrameModel& model, const Eigen::VectorXd& v) {
  double m = 0.0;
  for (int g : model.free_dofs) m = std::max(m, std::abs(v(g)));
  return m;
}

double free_l2_norm(const NonlinearFrameModel& model, const Eigen::VectorXd& v) {
  double sq = 0.0;
  for (int g : model.free_dofs) sq += v(g) * v(g);
  return std::sqrt(sq);
}

// K⁻¹ r into data.free_work with the factorisation still in data.factor and
// the residual in data.residual: the simplified Newton correction (negated).
void simplified_correction(const NonlinearFrameModel& model, NonlinearFrameData& data) {
  for (int f = 0; f < model.free_dof_count; ++f) {
    data.free_work(f) = data.residual(model.free_dofs[static_cast<size_t>(f)]);
  }
  data.factor.solve_in_place(data.free_work);
}

// Newton iterations at load factor `lambda` from data.q.
IncrementResult newton_increment(const NonlinearFrameModel& model, NonlinearFrameData& data,
                                 const Eigen::Ref<const Eigen::VectorXd>& load, double lambda,
                                 const NewtonOptions& options,
                                 const std::vector<ForceTerm*>& terms) {
  IncrementResult out;
  Evaluation ev = evaluate(model, data, load, lambda, terms);
  bool tangent_current = true;   // data.tangent is at data.q
  bool factorised = false;       // data.factor holds a tangent of this increment
  double error_estimate = -1.0;  // ‖K⁻¹ r‖∞ at the current state if known, else < 0
  for (int it = 0;; ++it) {
    out.last = ev;
    if (!ev.finite) {
      out.failure = Failure::kNonFinite;
      return out;
    }
    const double tolerance = options.force_tolerance_n * ev.scale;
    out.tolerance = tolerance;
    const bool force_ok = ev.inf_norm <= tolerance;
    if (force_ok) {
      // The displacement error left, estimated by the simplified Newton
      // correction with the last tangent (no new factorisation). At the
      // first iterate nothing has been factorised: the force test decides.
      if (factorised && error_estimate < 0.0) {
        simplified_correction(model, data);
        error_estimate = data.free_work.lpNorm<Eigen::Infinity>();
      }
      out.error_estimate = factorised ? error_estimate : 0.0;
      if (out.error_estimate <= options.displacement_tolerance_mm) {
        out.failure = ev.max_local_rotation > options.max_local_rotation_rad ? Failure::kRotation
                                                                             : Failure::kNone;
        out.tangent_current = tangent_current;
        return out;
      }
    }
    if (it == options.max_iterations) {
      out.failure = Failure::kIterations;
      return out;
    }
    ++out.iterations;
    // The state came from a residual-only trial: its tangent now (the
    // residual is recomputed, bit for bit the same).
    if (!tangent_current) {
      evaluate(model, data, load, lambda, terms);
      tangent_current = true;
    }
    if (!compute_newton_correction(model, data)) {
      const int f = data.factor.failed_column();
      out.singular_dof = f >= 0 ? model.free_dofs[static_cast<size_t>(f)] : -1;
      out.failure = Failure::kSingular;
      return out;
    }
    factorised = true;
    error_estimate = -1.0;
    const double correction_norm = free_inf_norm(model, data.correction);
    // Merit of the line search: the residual measured through the current
    // factorisation, ‖K(q)⁻¹ r(q + α δq)‖₂ against ‖δq‖₂ = ‖K(q)⁻¹ r(q)‖₂
    // (Deuflhard's natural monotonicity test). Unlike ‖r‖₂ it is blind to
    // the scale of the residual's components, so the stiff axial residuals
    // of a full Newton step on a bending-dominated frame do not reject it.
    const double merit0 = free_l2_norm(model, data.correction);
    data.q_iterate = data.q;
    double alpha = 1.0;
    for (int h = 0;; ++h) {
      data.q = data.q_iterate + alpha * data.correction;
      // A trial needs only the residual; its tangent follows if the
      // iteration goes on from it.
      const Evaluation trial = evaluate(model, data, load, lambda, terms, false);
      tangent_current = false;
      const bool admissible =
          trial.finite && trial.max_local_rotation <= options.max_local_rotation_rad;
      // Once the residual is converged the step only polishes the displacement:
      // no decrease can be asked of a residual at round-off level.
      bool accept = !options.line_search || force_ok ||
                    (admissible && trial.inf_norm <= options.force_tolerance_n * trial.scale);
      if (!accept && admissible) {
        simplified_correction(model, data);
        accept = data.free_work.norm() <= (1.0 - 0.25 * alpha) * merit0;
        if (accept) error_estimate = data.free_work.lpNorm<Eigen::Infinity>();
      }
      if (accept) {
        ev = trial;
        break;
      }
      if (h == options.max_line_search_halvings) {
        out.last = trial;
        out.failure = admissible ? Failure::kLineSearch
                                 : (trial.finite ? Failure::kRotation : Failure::kNonFinite);
        return out;
      }
      alpha *= 0.5;
    }
    out.last_correction = alpha * correction_norm;
  }
}

std::string describe(const IncrementResult& r, const NewtonOptions& options) {
  std::ostringstream out;
  switch (r.failure) {
    case Failure::kIterations:
      out << "no convergence in " << options.max_iterations
          << " Newton iterations (|r|inf = " << r.last.inf_norm << ", tolerance " << r.tolerance
          << "; last correction " << r.last_correction << " mm";
      if (r.last.inf_norm <= r.tolerance) {
        out << ", displacement error estimate " << r.error_estimate << " mm, tolerance "
            << options.displacement_tolerance_mm;
      }
      out << ")";
      break;
    case Failure::kLineSearch:
      out << "the line search could not reduce the residual in " << options.max_line_search_halvings
          << " halvings (|r|inf = " << r.last.inf_norm << ")";
      break;
    case Failure::kSingular:
      out << "singular tangent";
      if (r.singular_dof >= 0) {
        out << " at mesh node " << r.singular_dof / 3 << " DOF " << r.singular_dof % 3;
      }
      out << " (a limit point, a bifurcation or a mechanism)";
      break;
    case Failure::kNonFinite:
      out << "non-finite residual or state";
      break;
    case Failure::kRotation:
      out << "an element's rotation relative to its chord reached " << r.last.max_local_rotation
          << " rad > max_local_rotation_rad = " << options.max_local_rotation_rad
          << " (mesh too coarse for this deflection, or an iterate jumped a 2 pi branch)";
      break;
    case Failure::kNone:
      out << "converged";
      break;
  }
  return out.str();
}

void check_arguments(const NonlinearFrameModel& model, const NonlinearFrameData& data,
                     const Eigen::Ref<const Eigen::VectorXd>& load, int load_steps,
                     const NewtonOptions& o) {
  if (data.q.size() != model.dof_count || data.factor.size() != model.free_dof_count) {
    throw std::invalid_argument("solve_static: the data was not made for this model");
  }
  if (load.size() != model.dof_count) {
    throw std::invalid_argument("solve_static: the external load has " +
                                std::to_string(load.size()) + " entries, the model " +
                                std::to_string(model.dof_count) + " DOFs");
  }
  if (!load.allFinite()) throw std::invalid_argument("solve_static: non-finite external load");
  if (!data.q.allFinite()) throw std::invalid_argument("solve_static: non-finite starting state");
  if (load_steps < 1) throw std::invalid_argument("solve_static: load_steps must be at least 1");
  if (o.max_iterations < 1 || !(o.force_tolerance_n > 0.0) ||
      !(o.displacement_tolerance_mm > 0.0) || o.max_step_halvings < 0 ||
      o.max_line_search_halvings < 0 || !(o.max_local_rotation_rad > 0.0)) {
    throw std::invalid_argument(
        "solve_static: NewtonOptions needs max_iterations >= 1, positive tolerances and "
        "rotation limit, and non-negative halving counts");
  }
}

}  // namespace

double assemble_residual(const NonlinearFrameModel& model, NonlinearFrameData& data,
                         const Eigen::Ref<const Eigen::VectorXd>& external_load, double load_factor,
                         const std::vector<ForceTerm*>& extra_terms) {
  if (external_load.size() != model.dof_count) {
    throw std::invalid_argument("assemble_residual: the external load has the wrong size");
  }
  return evaluate(model, data, external_load, load_factor, extra_terms).inf_norm;
}

bool compute_newton_correction(const NonlinearFrameModel& model, NonlinearFrameData& data) {
  if (!data.factor.factorize(data.tangent)) return false;
  for (int f = 0; f < model.free_dof_count; ++f) {
    data.free_work(f) = -data.residual(model.free_dofs[static_cast<size_t>(f)]);
  }
  data.factor.solve_in_place(data.free_work);
  for (int f = 0; f < model.free_dof_count; ++f) {
    data.correction(model.free_dofs[static_cast<size_t>(f)]) = data.free_work(f);
  }
  return true;
}

NewtonReport solve_static(const NonlinearFrameModel& model, NonlinearFrameData& data,
                          const Eigen::Ref<const Eigen::VectorXd>& external_load, int load_steps,
                          const NewtonOptions& options,
                          const std::vector<ForceTerm*>& extra_terms) {
  check_arguments(model, data, external_load, load_steps, options);
  NewtonReport report;
  const double nominal = 1.0 / load_steps;
  double lambda = 0.0;
  double increment = nominal;
  int depth = 0;                    // halvings below the nominal increment
  int successes = 0;                // consecutive converged increments at this depth
  double previous_increment = 0.0;  // > 0: data.q_previous is the state one increment back
  IncrementResult last;
  while (lambda < 1.0) {
    double target = lambda + increment;
    if (target > 1.0 - 1e-12 * nominal) target = 1.0;
    data.q_step_start = data.q;
    if (options.secant_predictor && previous_increment > 0.0) {
      data.q += ((target - lambda) / previous_increment) * (data.q_step_start - data.q_previous);
    }
    last = newton_increment(model, data, external_load, target, options, extra_terms);
    report.iterations += last.iterations;
    if (last.failure == Failure::kNone) {
      data.q_previous = data.q_step_start;
      previous_increment = target - lambda;
      lambda = target;
      ++report.load_steps;
      report.load_factor = lambda;
      report.residual_norm = last.last.inf_norm;
      if (depth > 0 && ++successes >= 2) {
        increment *= 2.0;
        --depth;
        successes = 0;
      }
      continue;
    }
    data.q = data.q_step_start;
    previous_increment = 0.0;  // retry from the converged state itself
    if (depth == options.max_step_halvings) {
      std::ostringstream reason;
      reason << "Newton failed: " << describe(last, options) << ", in the load increment to "
             << "lambda = " << target << " after " << depth << " step halvings (increment 1/"
             << load_steps << " / 2^" << depth
             << "); data.q holds the converged state at lambda = " << lambda;
      report.reason = reason.str();
      report.residual_norm = last.last.inf_norm;
      report.converged = false;
      // Leave the data consistent with data.q for the caller's inspection.
      evaluate(model, data, external_load, lambda, extra_terms);
      return report;
    }
    ++depth;
    ++report.step_halvings;
    successes = 0;
    increment *= 0.5;
  }
  // data.residual is at the converged state; its stability from the inertia
  // of the tangent there.
  report.converged = true;
  if (options.check_stability) {
    if (!last.tangent_current) evaluate(model, data, external_load, lambda, extra_terms);
    report.negative_pivots =
        data.factor.factorize(data.tangent) ? data.factor.negative_pivots() : -1;
  }
  report.reason = "converged";
  return report;
}

}  // namespace ropegrip::twin
