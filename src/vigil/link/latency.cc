#include "vigil/link/latency.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace vigil {

void LatencyHistogram::Add(TimeNs latency_ns) {
  const TimeNs l = std::max<TimeNs>(latency_ns, 0);
  const std::size_t bin = std::min<std::size_t>(static_cast<std::size_t>(l / kBinNs), kBins - 1);
  std::lock_guard<std::mutex> lock(mutex_);
  ++bins_[bin];
  ++count_;
  max_ns_ = std::max(max_ns_, l);
}

std::uint64_t LatencyHistogram::count() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return count_;
}

double LatencyHistogram::QuantileMs(double q) const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (count_ == 0) return std::numeric_limits<double>::quiet_NaN();
  const auto rank = static_cast<std::uint64_t>(std::ceil(std::clamp(q, 0.0, 1.0) * count_));
  std::uint64_t seen = 0;
  for (std::size_t i = 0; i < kBins; ++i) {
    seen += bins_[i];
    if (seen >= std::max<std::uint64_t>(rank, 1)) {
      if (i == kBins - 1) return 1e-6 * static_cast<double>(max_ns_);
      return 1e-6 * static_cast<double>((i + 1) * kBinNs);
    }
  }
  return 1e-6 * static_cast<double>(max_ns_);
}

double LatencyHistogram::MaxMs() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return 1e-6 * static_cast<double>(max_ns_);
}

}  // namespace vigil
