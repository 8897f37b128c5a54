// Small order statistics shared by the report, the benchmarks and the front end's summaries.
#pragma once

#include <algorithm>
#include <array>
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

/// Wall times in constant memory: count, mean and quantiles from a histogram with 100
/// logarithmic bins per decade over [1 µs, 1000 s] (a quantile is the geometric centre of its
/// bin: within 1.2 % of the exact order statistic; times outside the range fall in the end
/// bins). What a flight of any length keeps of its per-frame timings.
class TimingHistogram {
 public:
  void Add(double ms) {
    ++count_;
    sum_ += ms;
    ++bins_[Bin(ms)];
  }
  long long count() const { return count_; }
  /// NaN when empty.
  double Mean() const {
    return count_ == 0 ? std::numeric_limits<double>::quiet_NaN() : sum_ / count_;
  }
  /// The value of rank ⌊q (n − 1)⌋ to bin resolution; NaN when empty. q in [0, 1].
  double Quantile(double q) const {
    if (count_ == 0) return std::numeric_limits<double>::quiet_NaN();
    const long long rank = static_cast<long long>(std::clamp(q, 0.0, 1.0) * (count_ - 1));
    long long seen = 0;
    for (int b = 0; b < kBins; ++b) {
      seen += bins_[static_cast<std::size_t>(b)];
      if (seen > rank) return std::pow(10.0, kLogMin + (b + 0.5) / kPerDecade);
    }
    return std::pow(10.0, kLogMin + (kBins - 0.5) / kPerDecade);
  }

 private:
  static constexpr int kPerDecade = 100;
  static constexpr double kLogMin = -3.0;       // 1 µs in ms
  static constexpr int kBins = 9 * kPerDecade;  // up to 10⁶ ms
  static int Bin(double ms) {
    if (!(ms > 0.0)) return 0;
    const double b = std::floor((std::log10(ms) - kLogMin) * kPerDecade);
    return static_cast<int>(std::clamp(b, 0.0, static_cast<double>(kBins - 1)));
  }
  std::array<long long, kBins> bins_{};
  long long count_ = 0;
  double sum_ = 0.0;
};

/// Median of the finite values only (NaN when there are none): for tables over runs where a
/// diverged or undetected run contributes NaN.
inline double FiniteMedian(std::vector<double> v) {
  std::erase_if(v, [](double x) { return !std::isfinite(x); });
  return Median(std::move(v));
}

}  // namespace vigil
