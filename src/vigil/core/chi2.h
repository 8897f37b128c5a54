// χ² distribution: CDF and quantiles, used for measurement gates (math.md §6.4, §7.2) and for the
// NEES/NIS consistency bounds (scenarios.md §3). Thresholds are computed, never tabulated by hand:
// Boost.Math (incomplete gamma and its inverse), with quantiles memoised per (p, dof).
#pragma once

namespace vigil {

/// Regularised lower incomplete gamma function P(a, x), a > 0, x >= 0.
double RegularizedGammaP(double a, double x);

/// CDF of the χ² distribution with `dof` degrees of freedom.
double ChiSquareCdf(double x, double dof);

/// Quantile: the x with ChiSquareCdf(x, dof) = p, for p in (0, 1). Repeated queries of the same
/// (p, dof) are answered from a small per-thread memo (the gates ask once per feature).
double ChiSquareQuantile(double p, double dof);

/// Two-sided (1 - alpha) bounds of the mean of `runs` independent χ²(dof) variables, i.e. the
/// Monte Carlo NEES/NIS acceptance interval of Bar-Shalom.
struct ChiSquareBounds {
  double lower;
  double upper;
};
ChiSquareBounds MeanChiSquareBounds(double dof, int runs, double alpha = 0.05);

}  // namespace vigil
