// Distribution of track lengths from a front end's histogram (KltFrontEnd::TrackLengthHistogram):
// count, mean, quantiles and a binned table with cumulative fractions, and its Markdown form for
// docs/benchmarks.md. Plain functions on value types; no OpenCV.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace vigil {

struct TrackLengthBin {
  int min_length = 0;  ///< frames, inclusive
  int max_length = 0;  ///< frames, inclusive; -1 for the open last bin
  std::uint64_t count = 0;
  double fraction = 0.0;    ///< count / total
  double cumulative = 0.0;  ///< fraction of tracks with length <= max_length
};

struct TrackLengthDistribution {
  std::uint64_t tracks = 0;
  double mean = 0.0;  ///< frames
  int median = 0;     ///< lower median: smallest L with at least half the tracks <= L
  int p10 = 0;        ///< smallest L with at least 10 % of the tracks <= L
  int p90 = 0;        ///< smallest L with at least 90 % of the tracks <= L
  int max = 0;
  std::vector<TrackLengthBin> bins;
};

/// Bin edges used when none are given: 1, 2, 3, 5, 10, 20, 50, 100, 200, 500 frames.
std::vector<int> DefaultTrackLengthEdges();

/// `histogram[L]` = number of tracks observed in exactly L frames (index 0 must be 0). `edges` are
/// the strictly increasing lower bounds of the bins (the first >= 1); the last bin is open.
/// VIGIL_CHECK on a malformed histogram or edges (both come from code, not from users).
TrackLengthDistribution SummariseTrackLengths(
    const std::vector<std::uint64_t>& histogram,
    const std::vector<int>& edges = DefaultTrackLengthEdges());

/// Markdown: a summary line and a table "| length (frames) | tracks | fraction | cumulative |".
std::string TrackLengthMarkdown(const TrackLengthDistribution& distribution);

}  // namespace vigil
