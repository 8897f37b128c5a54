// Cost of ESKF propagation per IMU sample with a full window of pose clones, the cross terms
// P_IC brought up to date once per camera frame (every 10th sample) as in the real loop
// (issue: ≤ 2 µs per sample on one core). Prints ns per IMU sample.
#include <benchmark/benchmark.h>

#include "vigil/estimator/estimator.h"

namespace vigil {
namespace {

void BM_PropagatePerImuSample(benchmark::State& state) {
  const int n_clones = static_cast<int>(state.range(0));
  EstimatorOptions options;
  options.max_clones = n_clones;
  options.visual.mode = VisualMode::kNone;  // propagation only; the window is filled by hand below
  NominalState x0;
  x0.p_NB = Eigen::Vector3d(0, 0, -150);
  x0.v_B = Eigen::Vector3d(25, 0, 0);
  Estimator est(options, ImuNoise{}, x0);
  TimeNs t = 0;
  ImuSample imu{t, Eigen::Vector3d(0.01, -0.02, 0.03), Eigen::Vector3d(0.1, 0.0, -9.81)};
  est.Propagate(imu);
  for (int j = 0; j < n_clones; ++j) {
    for (int s = 0; s < 10; ++s) {
      imu.t_ns = (t += 5'000'000);
      est.Propagate(imu);
    }
    est.AugmentClone();
  }
  int sample = 0;
  for (auto _ : state) {
    imu.t_ns = (t += 5'000'000);
    est.Propagate(imu);
    if (++sample == 10) {
      // Once per camera frame (20 Hz): the accumulated transition is applied to P_IC.
      sample = 0;
      est.FlushCrossTerms();
    }
    benchmark::DoNotOptimize(est.state());
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["ns_per_imu_sample"] =
      benchmark::Counter(static_cast<double>(state.iterations()),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_PropagatePerImuSample)->Arg(0)->Arg(20)->Unit(benchmark::kNanosecond);

void BM_PropagateCoreOnly(benchmark::State& state) {
  NominalState x0;
  x0.v_B = Eigen::Vector3d(25, 0, 0);
  Estimator est(EstimatorOptions{}, ImuNoise{}, x0);
  TimeNs t = 0;
  ImuSample imu{t, Eigen::Vector3d(0.01, -0.02, 0.03), Eigen::Vector3d(0.1, 0.0, -9.81)};
  for (auto _ : state) {
    imu.t_ns = (t += 5'000'000);
    est.Propagate(imu);
    benchmark::DoNotOptimize(est.CoreCovariance());
  }
}
BENCHMARK(BM_PropagateCoreOnly)->Unit(benchmark::kNanosecond);

}  // namespace
}  // namespace vigil

BENCHMARK_MAIN();
