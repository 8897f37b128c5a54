// Integer-nanosecond timestamps: every sensor sample and state carries a TimeNs, so that
// sample alignment (camera = every 10th IMU sample, GPS at 5 Hz) is exact and runs are
// reproducible bit for bit. Conversions to seconds happen only where arithmetic needs them.
#pragma once

#include <chrono>
#include <cmath>
#include <cstdint>

namespace vigil {

using TimeNs = std::int64_t;  ///< nanoseconds since an arbitrary epoch

constexpr TimeNs kNsPerSecond = 1'000'000'000;

/// Seconds as a double (exact for |t| < 104 days).
constexpr double ToSeconds(TimeNs t_ns) { return static_cast<double>(t_ns) * 1e-9; }

/// Nearest integer nanosecond of a time in seconds.
inline TimeNs FromSeconds(double t_s) { return static_cast<TimeNs>(std::llround(t_s * 1e9)); }

/// Wall-clock milliseconds since t0 (for the timing statistics of the updaters; never used to
/// navigate).
inline double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace vigil
