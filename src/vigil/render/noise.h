// Deterministic hash-based noise for the renderer's procedural worlds: an integer hash of lattice
// coordinates (no state, no storage, the same value for a seed on every platform) and
// multi-octave 2-D value noise with quintic fade, with a bound on its gradient for conservative
// ray marching.
#pragma once

#include <cmath>
#include <cstdint>

namespace vigil {

/// SplitMix64 finaliser: a well-mixed 64-bit hash.
inline std::uint64_t Mix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

/// Hash of (seed, a, b, c) for signed lattice coordinates: the coordinates are spread by odd
/// multipliers before one finalising mix (two mixes in all; the renderer calls it per pixel).
inline std::uint64_t HashLattice(std::uint64_t seed, std::int64_t a, std::int64_t b,
                                 std::int64_t c = 0) {
  return Mix64(Mix64(seed) ^ (static_cast<std::uint64_t>(a) * 0x9e3779b97f4a7c15ULL) ^
               (static_cast<std::uint64_t>(b) * 0xc2b2ae3d27d4eb4fULL) ^
               (static_cast<std::uint64_t>(c) * 0x165667b19e3779f9ULL));
}

/// Uniform in [0, 1) from a hash.
inline double HashUnit(std::uint64_t h) { return static_cast<double>(h >> 11) * 0x1.0p-53; }

/// Sum of octaves of value noise, normalised to [-1, 1]: octave o has lattice spacing cell/2^o
/// and amplitude gain^o. Lattice values are hashed, so the field is infinite and stateless.
class ValueNoise2 {
 public:
  ValueNoise2(std::uint64_t seed, double cell, int octaves, double gain)
      : seed_(seed), cell_(cell), octaves_(octaves), gain_(gain) {
    double amplitude = 1.0;
    double sum = 0.0;
    for (int o = 0; o < octaves_; ++o, amplitude *= gain_) sum += amplitude;
    norm_ = 1.0 / sum;
  }

  double operator()(double x, double y) const {
    double amplitude = norm_;
    double inv_cell = 1.0 / cell_;
    double value = 0.0;
    for (int o = 0; o < octaves_; ++o, amplitude *= gain_, inv_cell *= 2.0) {
      value += amplitude * Octave(o, x * inv_cell, y * inv_cell);
    }
    return value;
  }

  /// Upper bound of the gradient norm: per octave |∂f/∂x| <= max fade' (15/8) · 2 · amplitude /
  /// spacing along each axis.
  double LipschitzBound() const {
    double amplitude = norm_;
    double inv_cell = 1.0 / cell_;
    double bound = 0.0;
    for (int o = 0; o < octaves_; ++o, amplitude *= gain_, inv_cell *= 2.0) {
      bound += amplitude * 3.75 * std::sqrt(2.0) * inv_cell;
    }
    return bound;
  }

 private:
  static double Fade(double t) { return t * t * t * (t * (t * 6.0 - 15.0) + 10.0); }

  double Lattice(int o, std::int64_t i, std::int64_t j) const {
    return 2.0 * HashUnit(HashLattice(seed_, i, j, o)) - 1.0;
  }

  double Octave(int o, double x, double y) const {
    const double fx = std::floor(x);
    const double fy = std::floor(y);
    const auto i = static_cast<std::int64_t>(fx);
    const auto j = static_cast<std::int64_t>(fy);
    const double sx = Fade(x - fx);
    const double sy = Fade(y - fy);
    const double a = Lattice(o, i, j);
    const double b = Lattice(o, i + 1, j);
    const double c = Lattice(o, i, j + 1);
    const double d = Lattice(o, i + 1, j + 1);
    const double top = a + sx * (b - a);
    const double bottom = c + sx * (d - c);
    return top + sy * (bottom - top);
  }

  std::uint64_t seed_;
  double cell_;
  int octaves_;
  double gain_;
  double norm_ = 1.0;
};

}  // namespace vigil
