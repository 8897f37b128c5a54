// Integer-nanosecond timestamps: every sensor sample and state carries a TimeNs, so that
// sample alignment (camera = every 10th IMU sample, GPS at 5 Hz) is exact and runs are
// reproducible bit for bit. Conversions to seconds happen only where arithmetic needs them.
#pragma once

#include <chrono>
#include <cmath>
#include <cstdint>
#include <string>

#include "vigil/core/error.h"

namespace vigil {

using TimeNs = std::int64_t;  ///< nanoseconds since an arbitrary epoch

constexpr TimeNs kNsPerSecond = 1'000'000'000;

/// Seconds as a double (exact for |t| < 104 days).
constexpr double ToSeconds(TimeNs t_ns) { return static_cast<double>(t_ns) * 1e-9; }

/// Largest |time| FromSeconds accepts: ~292 years fit in int64 nanoseconds; 10⁹ s (31 years)
/// leaves a margin for sums of times and is far beyond any flight.
constexpr double kMaxSeconds = 1e9;

/// Nearest integer nanosecond of a time in seconds. Throws InputError for NaN, infinity or
/// |t_s| > kMaxSeconds (the conversion to int64 would be undefined): times come from config
/// files and datasets.
inline TimeNs FromSeconds(double t_s) {
  if (!(std::abs(t_s) <= kMaxSeconds)) {
    throw InputError("time " + std::to_string(t_s) + " s is not finite or exceeds " +
                     std::to_string(kMaxSeconds) + " s");
  }
  return static_cast<TimeNs>(std::llround(t_s * 1e9));
}

/// Wall-clock milliseconds since t0 (for the timing statistics of the updaters; never used to
/// navigate).
inline double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace vigil
