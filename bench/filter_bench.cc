// Real-time factor of a whole known-landmark run (issue: ≥ 100 for a 3 km flight on one core):
// the simulated dataset is built once; each iteration runs the filter over the 120 s flight.
// Counters: realtime_factor = flight seconds per CPU second, and the per-frame visual-update
// time split into triangulation (LOST, Jacobians, projection) and the stacked update.
#include <benchmark/benchmark.h>

#include "vigil/pipeline/run.h"
#include "vigil/sim/simulator.h"

namespace vigil {
namespace {

void BM_KnownLandmarkRun(benchmark::State& state, const char* scenario, VisualMode mode) {
  Config config;
  config.sim.scenario = scenario;
  config.estimator.visual.mode = mode;
  config.integrity.mode =
      IntegrityMode::kNone;  // the navigation filter alone (the monitor doubles the work)
  const Dataset data = Simulate(config.sim, 1);
  RunRecord last;
  for (auto _ : state) {
    last = RunFilter(data, config);
    benchmark::DoNotOptimize(last.metrics.e2d_final_m);
  }
  state.counters["realtime_factor"] = benchmark::Counter(
      last.metrics.flight_s * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["frame_ms_mean"] = last.metrics.frame_ms_mean;
  state.counters["frame_ms_p99"] = last.metrics.frame_ms_p99;
  state.counters["triangulation_ms_per_frame"] = last.metrics.triangulation_ms_per_frame;
  state.counters["update_ms_per_frame"] = last.metrics.update_ms_per_frame;
  state.counters["drift_pct"] = last.metrics.drift_pct_final;
}
BENCHMARK_CAPTURE(BM_KnownLandmarkRun, straight_level_msckf, "straight_level", VisualMode::kMsckf)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3);
BENCHMARK_CAPTURE(BM_KnownLandmarkRun, zigzag_level_msckf, "zigzag_level", VisualMode::kMsckf)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3);
BENCHMARK_CAPTURE(BM_KnownLandmarkRun, straight_level_paper, "straight_level", VisualMode::kPaper)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);

}  // namespace
}  // namespace vigil

BENCHMARK_MAIN();
