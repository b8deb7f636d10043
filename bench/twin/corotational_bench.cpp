// The nonlinear finger's cost (DESIGN.md §9): a whole grasp is ≥ 200 load
// steps in ≤ 50 ms, so one load step must stay well under 250 µs.
// Run: build/host-release/bench/twin/twin_bench --benchmark_repetitions=5
//      --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include "ropegrip/model/finger_model.hpp"
#include "ropegrip/twin/newton_solver.hpp"

namespace {

using namespace ropegrip;

struct PaperFinger {
  model::FingerModel finger;
  twin::NonlinearFrameModel model;
  Eigen::VectorXd load;

  explicit PaperFinger(int elements_per_segment) {
    model::GripperConfig c = model::load_preset("paper");
    c.mesh.elements_per_segment = elements_per_segment;
    finger = model::build_finger_model(c);
    model = twin::build_nonlinear_frame_model(finger.mesh, c.material.youngs_modulus_mpa);
    load = Eigen::VectorXd::Zero(finger.mesh.dof_count());
    // 10 N along the contact flank's inward normal at interface node 13.
    load.segment<2>(3 * model::FingerMesh::mesh_node_of(13)) =
        10.0 * finger.geometry.contact_inward_normal;
  }
};

// One nonlinear static solve from the undeformed state, 20 load steps.
void BM_SolveStatic10N(benchmark::State& state) {
  const PaperFinger p(static_cast<int>(state.range(0)));
  twin::NonlinearFrameData data(p.model);
  constexpr int kSteps = 20;
  twin::NewtonReport report;
  for (auto _ : state) {
    twin::reset(data);
    report = twin::solve_static(p.model, data, p.load, kSteps);
    if (!report.converged) state.SkipWithError(report.reason.c_str());
    benchmark::DoNotOptimize(data.q.data());
  }
  state.counters["free_dofs"] = p.model.free_dof_count;
  state.counters["newton_iterations"] = report.iterations;
  state.counters["load_steps"] = report.load_steps;
  // Seconds per load step (printed with an SI prefix: "84u" is 84 µs).
  state.counters["time_per_load_step"] = benchmark::Counter(
      kSteps, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_SolveStatic10N)->Arg(4)->Arg(1)->Arg(2)->Arg(8)->Unit(benchmark::kMicrosecond);

// One Newton iteration at the loaded state: assemble residual and tangent,
// factorise, solve.
void BM_NewtonIteration(benchmark::State& state) {
  const PaperFinger p(static_cast<int>(state.range(0)));
  twin::NonlinearFrameData data(p.model);
  if (!twin::solve_static(p.model, data, p.load, 20).converged) {
    state.SkipWithError("setup solve failed");
    return;
  }
  // A state near (not at) equilibrium.
  data.q *= 0.98;
  const Eigen::VectorXd q0 = data.q;
  for (auto _ : state) {
    data.q = q0;
    twin::assemble_residual(p.model, data, p.load, 1.0);
    const bool ok = twin::compute_newton_correction(p.model, data);
    benchmark::DoNotOptimize(ok);
    benchmark::DoNotOptimize(data.correction.data());
  }
  state.counters["free_dofs"] = p.model.free_dof_count;
  state.counters["L_nonzeros"] = static_cast<double>(data.factor.factor_nonzeros());
}
BENCHMARK(BM_NewtonIteration)->Arg(4)->Arg(1)->Arg(8)->Unit(benchmark::kMicrosecond);

// The parts of an iteration.
void BM_AssembleOnly(benchmark::State& state) {
  const PaperFinger p(static_cast<int>(state.range(0)));
  twin::NonlinearFrameData data(p.model);
  (void)twin::solve_static(p.model, data, p.load, 20);
  for (auto _ : state) {
    twin::assemble_residual(p.model, data, p.load, 1.0);
    benchmark::DoNotOptimize(data.residual.data());
  }
}
BENCHMARK(BM_AssembleOnly)->Arg(4)->Unit(benchmark::kMicrosecond);

void BM_FactoriseOnly(benchmark::State& state) {
  const PaperFinger p(static_cast<int>(state.range(0)));
  twin::NonlinearFrameData data(p.model);
  (void)twin::solve_static(p.model, data, p.load, 20);
  for (auto _ : state) {
    const bool ok = data.factor.factorize(data.tangent);
    benchmark::DoNotOptimize(ok);
  }
}
BENCHMARK(BM_FactoriseOnly)->Arg(4)->Unit(benchmark::kMicrosecond);

// One back-substitution with the factorisation (K⁻¹ r).
void BM_SolveOnly(benchmark::State& state) {
  const PaperFinger p(static_cast<int>(state.range(0)));
  twin::NonlinearFrameData data(p.model);
  (void)twin::solve_static(p.model, data, p.load, 20);
  if (!data.factor.factorize(data.tangent)) {
    state.SkipWithError("singular");
    return;
  }
  Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(p.model.free_dof_count, 1.0, 2.0);
  for (auto _ : state) {
    data.factor.solve_in_place(b);
    benchmark::DoNotOptimize(b.data());
  }
}
BENCHMARK(BM_SolveOnly)->Arg(4)->Unit(benchmark::kMicrosecond);

}  // namespace
