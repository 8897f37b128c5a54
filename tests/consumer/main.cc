// Uses the core and io through the installed headers and libraries: a χ² gate, one GPS update
// of the estimator, a configuration read with a mode word, and the threaded ForEachIndex. Exits
// non-zero when a figure is off, so the ctest checks more than linking.
#include <atomic>
#include <cmath>
#include <cstdio>

#include "vigil/core/chi2.h"
#include "vigil/estimator/estimator.h"
#include "vigil/io/config_yaml.h"
#include "vigil/runtime/parallel.h"

int main() {
  const double q = vigil::ChiSquareQuantile(0.95, 3.0);
  if (std::abs(q - 7.814727903) > 1e-6) {
    std::fprintf(stderr, "ChiSquareQuantile(0.95, 3) = %.9f\n", q);
    return 1;
  }
  vigil::NominalState x0;
  vigil::Estimator est(vigil::EstimatorOptions{}, vigil::ImuNoise{}, x0);
  vigil::GpsFix fix;
  fix.t_ns = x0.t_ns;
  fix.p_N = x0.p_NB + Eigen::Vector3d(0.1, 0.0, 0.0);
  fix.R_p = 0.09 * Eigen::Matrix3d::Identity();
  const auto reports = est.UpdateGps(fix);
  if (reports.empty() || !reports.front().accepted) {
    std::fprintf(stderr, "the GPS update was not accepted\n");
    return 1;
  }
  const vigil::Config config = vigil::LoadConfig({}, {"integrity.mode=baseline"});
  if (config.integrity.mode != vigil::IntegrityMode::kBaseline) {
    std::fprintf(stderr, "integrity.mode=baseline was not read\n");
    return 1;
  }
  std::atomic<int> sum{0};
  vigil::ParallelForEach(2)(10, [&](std::size_t i) { sum += static_cast<int>(i); });
  if (sum != 45) {
    std::fprintf(stderr, "ParallelForEach summed %d, not 45\n", sum.load());
    return 1;
  }
  std::printf("vigil consumer: chi2(0.95, 3) = %.6f, x after one fix = %.6f m\n", q,
              est.state().p_NB.x());
  return 0;
}
