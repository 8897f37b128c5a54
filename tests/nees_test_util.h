// Monte Carlo consistency test of a time-averaged NEES with bounds for its actual variance
// (derivation: docs/statistics.md). Each seed's run gives one time average ā_i of a d-dof NEES
// over a window; the seeds are independent, so the ā_i are i.i.d. with mean d when the filter is
// consistent, whatever the correlation between the epochs of one run. Their variance is that
// correlation's effect and is estimated from the seeds themselves: T = (m - d) / (s / √N), with m
// and s the mean and standard deviation of the N averages, is Student-t with N - 1 dof (the ā_i
// are near normal: each is an average over hundreds of epochs). The filter passes when
// |T| <= t_{1-α/2}(N - 1), i.e. m ∈ [d - t s/√N, d + t s/√N].
#pragma once

#include <boost/math/distributions/students_t.hpp>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

namespace vigil::test {

struct TimeAverageNeesTest {
  int runs = 0;        ///< seeds with a finite average
  int non_finite = 0;  ///< seeds without one (diverged): the test fails when any
  double mean = 0.0;   ///< m, mean over seeds of the per-seed time averages
  double sd = 0.0;     ///< s, their sample standard deviation
  double lower = 0.0;  ///< d - t s / √N
  double upper = 0.0;  ///< d + t s / √N
  bool pass() const { return non_finite == 0 && runs >= 2 && mean >= lower && mean <= upper; }
  std::string Describe() const {
    return "mean " + std::to_string(mean) + " over " + std::to_string(runs) + " seeds (" +
           std::to_string(non_finite) + " diverged), sd " + std::to_string(sd) + ", bounds [" +
           std::to_string(lower) + ", " + std::to_string(upper) + "]";
  }
};

/// `per_run` holds one time-averaged NEES per seed; `alpha` is the two-sided level (1 %: the
/// tests run once per change, a false failure every hundred consistent filters is acceptable).
inline TimeAverageNeesTest TestTimeAverageNees(const std::vector<double>& per_run, double dof,
                                               double alpha = 0.01) {
  TimeAverageNeesTest t;
  double sum = 0.0;
  for (double v : per_run) {
    if (std::isfinite(v)) {
      sum += v;
      ++t.runs;
    } else {
      ++t.non_finite;
    }
  }
  if (t.runs < 2) return t;
  t.mean = sum / t.runs;
  double ss = 0.0;
  for (double v : per_run) {
    if (std::isfinite(v)) ss += (v - t.mean) * (v - t.mean);
  }
  t.sd = std::sqrt(ss / (t.runs - 1));
  const boost::math::students_t student(t.runs - 1);
  const double q = boost::math::quantile(student, 1.0 - 0.5 * alpha);
  t.lower = dof - q * t.sd / std::sqrt(static_cast<double>(t.runs));
  t.upper = dof + q * t.sd / std::sqrt(static_cast<double>(t.runs));
  return t;
}

/// Seeds first..first+count-1 (evaluation seeds start at 101: no default was chosen on them).
inline std::vector<std::uint64_t> Seeds(std::uint64_t first, int count) {
  std::vector<std::uint64_t> s;
  for (int k = 0; k < count; ++k) s.push_back(first + static_cast<std::uint64_t>(k));
  return s;
}

}  // namespace vigil::test
