// Latency figures of a live run (issue 16) in constant memory: a histogram of 10 µs bins up to
// 100 ms (longer ones in the last bin, their maximum kept exactly). Safe to read from another
// thread while one adds.
#pragma once

#include <array>
#include <cstdint>
#include <mutex>

#include "vigil/core/time.h"

namespace vigil {

class LatencyHistogram {
 public:
  static constexpr TimeNs kBinNs = 10'000;
  static constexpr std::size_t kBins = 10'000;

  void Add(TimeNs latency_ns);
  std::uint64_t count() const;
  /// The q-quantile, ms (the upper edge of its bin); NaN before the first sample.
  double QuantileMs(double q) const;
  double MaxMs() const;

 private:
  mutable std::mutex mutex_;
  std::array<std::uint64_t, kBins> bins_{};
  std::uint64_t count_ = 0;
  TimeNs max_ns_ = 0;
};

}  // namespace vigil
