// Small order statistics shared by the report, the benchmarks and the front end's summaries.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

namespace vigil {

/// Median (mean of the two middle values for an even count); NaN for an empty set. Non-finite
/// values are the caller's to filter out (NaN has no order).
inline double Median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const std::size_t n = v.size();
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(n / 2);
  std::nth_element(v.begin(), mid, v.end());
  if (n % 2 == 1) return *mid;
  return 0.5 * (*std::max_element(v.begin(), mid) + *mid);
}

/// The element of rank ⌊n/2⌋: the median for an odd count, the upper of the two middle values
/// for an even one (no averaging: a value that occurs). NaN for an empty set. What the front
/// end's parallax, the keyframe rule and the ZUPT's flow take.
inline double UpperMedian(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

/// Median of the finite values only (NaN when there are none): for tables over runs where a
/// diverged or undetected run contributes NaN.
inline double FiniteMedian(std::vector<double> v) {
  std::erase_if(v, [](double x) { return !std::isfinite(x); });
  return Median(std::move(v));
}

}  // namespace vigil
