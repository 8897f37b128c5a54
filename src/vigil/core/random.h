// Deterministic random numbers: every stream is created from a literal seed and owned by the
// component that uses it (no global state), so a run is reproducible for a seed.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <random>

namespace vigil {

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : engine_(seed) {}

  /// Standard normal sample.
  double Normal() { return normal_(engine_); }
  /// Uniform sample in [lo, hi).
  double Uniform(double lo, double hi) {
    return lo + (hi - lo) * std::uniform_real_distribution<double>(0.0, 1.0)(engine_);
  }
  /// Vector of independent standard normal samples.
  template <int N>
  Eigen::Matrix<double, N, 1> NormalVector() {
    Eigen::Matrix<double, N, 1> v;
    for (int i = 0; i < N; ++i) v[i] = Normal();
    return v;
  }
  /// A child stream whose seed derives from this one: independent sub-streams per sensor.
  Rng Fork() { return Rng(engine_()); }
  /// A seed for a component that builds its own streams (same sequence as Fork()).
  std::uint64_t NextSeed() { return engine_(); }

 private:
  std::mt19937_64 engine_;
  std::normal_distribution<double> normal_{0.0, 1.0};
};

}  // namespace vigil
