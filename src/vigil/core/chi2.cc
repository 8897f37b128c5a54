#include "vigil/core/chi2.h"

#include <array>
#include <boost/math/distributions/chi_squared.hpp>
#include <boost/math/special_functions/gamma.hpp>
#include <cstddef>

#include "vigil/core/error.h"

namespace vigil {
namespace {

// Boost.Math reports domain errors by exception; the callers' arguments are checked first, so
// one here is a broken invariant and VIGIL_CHECK handles it.
double Quantile(double p, double dof) {
  return boost::math::quantile(boost::math::chi_squared_distribution<double>(dof), p);
}

// The gates ask for the same (p, dof) at every feature of every keyframe: a small memo of the
// latest distinct queries, one per thread (no locks, nothing shared). Each answer is the exact
// Boost value, so the memo cannot change a result, only skip re-solving it.
struct QuantileMemo {
  static constexpr std::size_t kSize = 32;
  struct Entry {
    double p = -1.0;
    double dof = -1.0;
    double x = 0.0;
  };
  std::array<Entry, kSize> entries;
  std::size_t next = 0;  // round-robin replacement

  double Get(double p, double dof) {
    for (const Entry& e : entries) {
      if (e.p == p && e.dof == dof) return e.x;
    }
    const double x = Quantile(p, dof);
    entries[next] = {p, dof, x};
    next = (next + 1) % kSize;
    return x;
  }
};

}  // namespace

double RegularizedGammaP(double a, double x) {
  VIGIL_CHECK(a > 0.0 && x >= 0.0, "RegularizedGammaP needs a > 0 and x >= 0");
  if (x == 0.0) return 0.0;
  return boost::math::gamma_p(a, x);
}

double ChiSquareCdf(double x, double dof) {
  if (x <= 0.0) return 0.0;
  return RegularizedGammaP(0.5 * dof, 0.5 * x);
}

double ChiSquareQuantile(double p, double dof) {
  VIGIL_CHECK(p > 0.0 && p < 1.0 && dof > 0.0, "ChiSquareQuantile needs 0 < p < 1, dof > 0");
  thread_local QuantileMemo memo;
  return memo.Get(p, dof);
}

ChiSquareBounds MeanChiSquareBounds(double dof, int runs, double alpha) {
  VIGIL_CHECK(runs > 0, "MeanChiSquareBounds needs at least one run");
  const double n = static_cast<double>(runs);
  return {ChiSquareQuantile(0.5 * alpha, dof * n) / n,
          ChiSquareQuantile(1.0 - 0.5 * alpha, dof * n) / n};
}

}  // namespace vigil
