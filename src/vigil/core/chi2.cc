#include "vigil/core/chi2.h"

#include <cmath>
#include <limits>

#include "vigil/core/error.h"

namespace vigil {
namespace {

// Series expansion of P(a, x), good for x < a + 1.
double GammaPSeries(double a, double x) {
  double sum = 1.0 / a;
  double term = sum;
  for (int n = 1; n < 100000; ++n) {
    term *= x / (a + n);
    sum += term;
    if (std::abs(term) < std::abs(sum) * 1e-16) break;
  }
  return sum * std::exp(-x + a * std::log(x) - std::lgamma(a));
}

// Continued fraction for Q(a, x) = 1 - P(a, x) (modified Lentz), good for x >= a + 1.
double GammaQContinuedFraction(double a, double x) {
  constexpr double kTiny = 1e-300;
  double b = x + 1.0 - a;
  double c = 1.0 / kTiny;
  double d = 1.0 / b;
  double h = d;
  for (int i = 1; i < 100000; ++i) {
    const double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::abs(d) < kTiny) d = kTiny;
    c = b + an / c;
    if (std::abs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    const double delta = d * c;
    h *= delta;
    if (std::abs(delta - 1.0) < 1e-16) break;
  }
  return std::exp(-x + a * std::log(x) - std::lgamma(a)) * h;
}

}  // namespace

double RegularizedGammaP(double a, double x) {
  VIGIL_CHECK(a > 0.0 && x >= 0.0, "RegularizedGammaP needs a > 0 and x >= 0");
  if (x == 0.0) return 0.0;
  if (x < a + 1.0) return GammaPSeries(a, x);
  return 1.0 - GammaQContinuedFraction(a, x);
}

double ChiSquareCdf(double x, double dof) {
  if (x <= 0.0) return 0.0;
  return RegularizedGammaP(0.5 * dof, 0.5 * x);
}

double ChiSquareQuantile(double p, double dof) {
  VIGIL_CHECK(p > 0.0 && p < 1.0 && dof > 0.0, "ChiSquareQuantile needs 0 < p < 1, dof > 0");
  // Bracket, then bisect: monotone and robust for every dof; 200 halvings reach machine precision.
  double lo = 0.0;
  double hi = std::max(1.0, dof);
  while (ChiSquareCdf(hi, dof) < p) hi *= 2.0;
  for (int i = 0; i < 200 && hi - lo > 1e-14 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (ChiSquareCdf(mid, dof) < p) {
      lo = mid;
    } else {
      hi = mid;
    }
  }
  return 0.5 * (lo + hi);
}

ChiSquareBounds MeanChiSquareBounds(double dof, int runs, double alpha) {
  VIGIL_CHECK(runs > 0, "MeanChiSquareBounds needs at least one run");
  const double n = static_cast<double>(runs);
  return {ChiSquareQuantile(0.5 * alpha, dof * n) / n,
          ChiSquareQuantile(1.0 - 0.5 * alpha, dof * n) / n};
}

}  // namespace vigil
