// The sensing update (three fingers, both methods) on a recorded twin grasp:
// time per control tick on the host (items/s = ticks/s). A worst-tick figure
// is left to the MCU's instruction count (issue 6, QEMU): on a shared host it
// measures preemption, not the code. Run: build/host-release/bench/sensing/sensing_bench
//   --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <vector>

#include "ropegrip/experiment/experiment.hpp"
#include "ropegrip/sensing/offline/table_generator.hpp"

namespace {

using namespace ropegrip;

struct Recorded {
  sensing::SensingTables tables;
  std::vector<std::int32_t> microsteps;
  std::vector<std::array<std::uint16_t, 3>> codes;
};

const Recorded& recorded() {
  static const Recorded r = [] {
    const model::GripperConfig config = model::load_preset("paper");
    Recorded out;
    out.tables = sensing::build_sensing_tables(config);
    twin::GraspCase grasp;
    grasp.diameter_mm = 90.0;
    grasp.contact_node = 13;
    const twin::GraspRun run = twin::simulate_grasp(config, grasp);
    for (const twin::TwinSample& s : run.samples) {
      out.microsteps.push_back(static_cast<std::int32_t>(s.microsteps));
      out.codes.push_back({static_cast<std::uint16_t>(s.fingers[0].adc_code),
                           static_cast<std::uint16_t>(s.fingers[1].adc_code),
                           static_cast<std::uint16_t>(s.fingers[2].adc_code)});
    }
    return out;
  }();
  return r;
}

void BM_SensingUpdatePerTick(benchmark::State& state) {
  const Recorded& r = recorded();
  for (auto _ : state) {
    sensing::GripperSensing sensing;
    for (size_t k = 0; k < r.microsteps.size(); ++k) {
      const std::uint16_t codes[3] = {r.codes[k][0], r.codes[k][1], r.codes[k][2]};
      sensing.update(r.tables, r.microsteps[k], codes, static_cast<std::uint32_t>(k * 1000));
      sensing.finish_background(r.tables);
      benchmark::DoNotOptimize(sensing.finger(0).model.force_n);
    }
  }
  state.SetItemsProcessed(state.iterations() * static_cast<long>(r.microsteps.size()));
  state.counters["ticks"] = static_cast<double>(r.microsteps.size());
}
BENCHMARK(BM_SensingUpdatePerTick)->Unit(benchmark::kMillisecond);

void BM_BuildSensingTables(benchmark::State& state) {
  const model::GripperConfig config = model::load_preset("paper");
  for (auto _ : state) benchmark::DoNotOptimize(sensing::build_sensing_tables(config).column_count);
}
BENCHMARK(BM_BuildSensingTables)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

}  // namespace
