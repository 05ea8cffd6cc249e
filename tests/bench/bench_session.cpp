// Speed of a whole paper_barrel session: simulated seconds per wall second, one thread.
#include <benchmark/benchmark.h>

#include "surfmap/io/scenario.hpp"
#include "surfmap/session/session.hpp"

namespace {

void BM_PaperBarrelSession(benchmark::State& state) {
  const auto cfg =
      surfmap::io::loadScenario(SURFMAP_SOURCE_DIR "/datasets/scenarios/paper_barrel.yaml");
  double simulated = 0.0;
  for (auto _ : state) {
    const auto r = surfmap::session::simulate(cfg);
    simulated += r.metrics.simulated_s;
    benchmark::DoNotOptimize(r.metrics.standoff_rms_m);
  }
  // Simulated seconds per wall second: the real-time factor.
  state.counters["real_time_factor"] = benchmark::Counter(simulated, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_PaperBarrelSession)->Unit(benchmark::kMillisecond)->UseRealTime();

// The fixed cost inside every session: mesh import (assimp), AABB tree, URDF, home IK, reach.
void BM_PaperBarrelSetup(benchmark::State& state) {
  auto cfg = surfmap::io::loadScenario(SURFMAP_SOURCE_DIR "/datasets/scenarios/paper_barrel.yaml");
  cfg.duration_s = 1.0 / 300.0;
  for (auto _ : state) benchmark::DoNotOptimize(surfmap::session::simulate(cfg).metrics.samples);
}
BENCHMARK(BM_PaperBarrelSetup)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
