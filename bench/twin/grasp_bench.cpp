// Targets (DESIGN.md §9): one nonlinear grasp on the twin ≤ 50 ms; the
// paper's set (3 diameters × 3 contact nodes, three fingers each) ≤ 3 s on
// 2 cores. Run: build/host-release/bench/twin/grasp_bench
//   --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
// (docs/twin.md, "Cost", says where the time goes).
#include <benchmark/benchmark.h>

#include <atomic>
#include <thread>
#include <vector>

#include "ropegrip/twin/gripper_twin.hpp"

namespace {

using namespace ropegrip;

// One 90 mm grasp with first contact at node state.range(0), repeated;
// friction_coefficient < 0: the preset's.
void time_one_grasp(benchmark::State& state, double friction_coefficient, int solver_threads = 1,
                    const model::MeshRefinement* mesh = nullptr) {
  model::GripperConfig config = model::load_preset("paper");
  if (mesh != nullptr) config.twin.mesh = *mesh;
  twin::GraspCase grasp;
  grasp.diameter_mm = 90.0;
  grasp.contact_node = static_cast<int>(state.range(0));
  grasp.friction_coefficient = friction_coefficient;
  long ticks = 0, iterations = 0;
  for (auto _ : state) {
    const twin::GraspRun run = twin::simulate_grasp(config, grasp, solver_threads);
    ticks = static_cast<long>(run.samples.size());
    iterations = run.newton_iterations;
    benchmark::DoNotOptimize(run.samples.data());
  }
  state.counters["ticks"] = static_cast<double>(ticks);
  state.counters["newton_iterations"] = static_cast<double>(iterations);
}

void BM_OneGrasp(benchmark::State& state) {
  time_one_grasp(state, -1.0);
}
BENCHMARK(BM_OneGrasp)->Arg(11)->Arg(13)->Arg(14)->Unit(benchmark::kMillisecond);

// The same grasp with the fingers settled on two threads (wall time).
void BM_OneGraspTwoThreads(benchmark::State& state) {
  time_one_grasp(state, -1.0, 2);
}
BENCHMARK(BM_OneGraspTwoThreads)
    ->Arg(11)
    ->Arg(13)
    ->Arg(14)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// The mesh before it was graded, 4 elements in every segment, for the ratio
// side by side (docs/twin.md, "Mesh of the twin").
void BM_OneGraspUniformMesh(benchmark::State& state) {
  const model::MeshRefinement uniform = model::MeshRefinement::uniform(4);
  time_one_grasp(state, -1.0, 1, &uniform);
}
BENCHMARK(BM_OneGraspUniformMesh)->Arg(14)->Unit(benchmark::kMillisecond);

// The same grasp with Coulomb friction μ = 0.5 (TPU on a printed shell).
void BM_OneGraspFriction(benchmark::State& state) {
  time_one_grasp(state, 0.5);
}
BENCHMARK(BM_OneGraspFriction)->Arg(13)->Unit(benchmark::kMillisecond);

// The paper's nine grasps on two worker threads.
void BM_PaperGraspSet(benchmark::State& state) {
  const model::GripperConfig config = model::load_preset("paper");
  std::vector<twin::GraspCase> cases;
  for (double d : {80.0, 90.0, 100.0}) {
    for (int node : {11, 13, 14}) {
      twin::GraspCase g;
      g.diameter_mm = d;
      g.contact_node = node;
      cases.push_back(g);
    }
  }
  const int threads = static_cast<int>(state.range(0));
  for (auto _ : state) {
    std::atomic<size_t> next{0};
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t) {
      pool.emplace_back([&] {
        for (size_t k = next++; k < cases.size(); k = next++) {
          benchmark::DoNotOptimize(twin::simulate_grasp(config, cases[k]).samples.size());
        }
      });
    }
    for (auto& th : pool) th.join();
  }
}
BENCHMARK(BM_PaperGraspSet)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
