#include "vigil/frontend/track_stats.h"

#include <cstdio>
#include <sstream>

#include "vigil/core/error.h"

namespace vigil {
namespace {

/// Smallest L whose cumulative count reaches q · total.
int Quantile(const std::vector<std::uint64_t>& histogram, std::uint64_t total, double q) {
  const double target = q * static_cast<double>(total);
  std::uint64_t cumulative = 0;
  for (std::size_t L = 1; L < histogram.size(); ++L) {
    cumulative += histogram[L];
    if (histogram[L] > 0 && static_cast<double>(cumulative) >= target) return static_cast<int>(L);
  }
  return 0;
}

std::string Percent(double fraction) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f %%", 100.0 * fraction);
  return buf;
}

}  // namespace

std::vector<int> DefaultTrackLengthEdges() { return {1, 2, 3, 5, 10, 20, 50, 100, 200, 500}; }

TrackLengthDistribution SummariseTrackLengths(const std::vector<std::uint64_t>& histogram,
                                              const std::vector<int>& edges) {
  VIGIL_CHECK(histogram.empty() || histogram[0] == 0, "a track has at least one observation");
  VIGIL_CHECK(!edges.empty() && edges.front() >= 1, "bin edges start at a length >= 1");
  for (std::size_t i = 1; i < edges.size(); ++i) {
    VIGIL_CHECK(edges[i] > edges[i - 1], "bin edges must increase strictly");
  }
  TrackLengthDistribution d;
  double sum = 0.0;
  for (std::size_t L = 1; L < histogram.size(); ++L) {
    d.tracks += histogram[L];
    sum += static_cast<double>(L) * static_cast<double>(histogram[L]);
    if (histogram[L] > 0) d.max = static_cast<int>(L);
  }
  if (d.tracks > 0) {
    d.mean = sum / static_cast<double>(d.tracks);
    d.median = Quantile(histogram, d.tracks, 0.5);
    d.p10 = Quantile(histogram, d.tracks, 0.1);
    d.p90 = Quantile(histogram, d.tracks, 0.9);
  }
  std::uint64_t below = 0;  // tracks shorter than the first edge
  for (int L = 1; L < edges.front() && L < static_cast<int>(histogram.size()); ++L) {
    below += histogram[static_cast<std::size_t>(L)];
  }
  std::uint64_t cumulative = below;
  for (std::size_t b = 0; b < edges.size(); ++b) {
    TrackLengthBin bin;
    bin.min_length = edges[b];
    bin.max_length = b + 1 < edges.size() ? edges[b + 1] - 1 : -1;
    const int hi = bin.max_length < 0 ? static_cast<int>(histogram.size()) - 1 : bin.max_length;
    for (int L = bin.min_length; L <= hi && L < static_cast<int>(histogram.size()); ++L) {
      bin.count += histogram[static_cast<std::size_t>(L)];
    }
    cumulative += bin.count;
    if (d.tracks > 0) {
      bin.fraction = static_cast<double>(bin.count) / static_cast<double>(d.tracks);
      bin.cumulative = static_cast<double>(cumulative) / static_cast<double>(d.tracks);
    }
    d.bins.push_back(bin);
  }
  return d;
}

std::string TrackLengthMarkdown(const TrackLengthDistribution& d) {
  std::ostringstream os;
  char mean[32];
  std::snprintf(mean, sizeof mean, "%.1f", d.mean);
  os << d.tracks << " tracks; length in frames: mean " << mean << ", median " << d.median
     << ", p10 " << d.p10 << ", p90 " << d.p90 << ", max " << d.max << "\n\n";
  os << "| length (frames) | tracks | fraction | cumulative |\n";
  os << "|---|---:|---:|---:|\n";
  for (const TrackLengthBin& b : d.bins) {
    os << "| ";
    if (b.max_length < 0) {
      os << "≥ " << b.min_length;
    } else if (b.max_length == b.min_length) {
      os << b.min_length;
    } else {
      os << b.min_length << "–" << b.max_length;
    }
    os << " | " << b.count << " | " << Percent(b.fraction) << " | " << Percent(b.cumulative)
       << " |\n";
  }
  return os.str();
}

}  // namespace vigil
