#include "vigil/frontend/track_stats.h"

#include <gtest/gtest.h>

namespace vigil {
namespace {

TEST(TrackLengths, SummaryOfAKnownHistogram) {
  // 4 tracks of length 1, 3 of length 2, 2 of length 10, 1 of length 30: 10 tracks.
  std::vector<std::uint64_t> h(31, 0);
  h[1] = 4;
  h[2] = 3;
  h[10] = 2;
  h[30] = 1;
  const TrackLengthDistribution d = SummariseTrackLengths(h, {1, 2, 5, 20});
  EXPECT_EQ(d.tracks, 10u);
  EXPECT_DOUBLE_EQ(d.mean, (4 * 1 + 3 * 2 + 2 * 10 + 30) / 10.0);
  EXPECT_EQ(d.median, 2);  // 7 of 10 tracks are <= 2, 4 are <= 1
  EXPECT_EQ(d.p10, 1);
  EXPECT_EQ(d.p90, 10);
  EXPECT_EQ(d.max, 30);
  ASSERT_EQ(d.bins.size(), 4u);
  EXPECT_EQ(d.bins[0].min_length, 1);
  EXPECT_EQ(d.bins[0].max_length, 1);
  EXPECT_EQ(d.bins[0].count, 4u);
  EXPECT_EQ(d.bins[1].count, 3u);  // 2-4
  EXPECT_EQ(d.bins[2].count, 2u);  // 5-19
  EXPECT_EQ(d.bins[3].max_length, -1);
  EXPECT_EQ(d.bins[3].count, 1u);  // >= 20
  EXPECT_DOUBLE_EQ(d.bins[1].fraction, 0.3);
  EXPECT_DOUBLE_EQ(d.bins[2].cumulative, 0.9);
  EXPECT_DOUBLE_EQ(d.bins[3].cumulative, 1.0);
  const std::string md = TrackLengthMarkdown(d);
  EXPECT_NE(md.find("10 tracks"), std::string::npos) << md;
  EXPECT_NE(md.find("| 2–4 | 3 | 30.0 % | 70.0 % |"), std::string::npos) << md;
  EXPECT_NE(md.find("| ≥ 20 | 1 | 10.0 % | 100.0 % |"), std::string::npos) << md;
}

TEST(TrackLengths, EmptyHistogramGivesZeros) {
  const TrackLengthDistribution d = SummariseTrackLengths({});
  EXPECT_EQ(d.tracks, 0u);
  EXPECT_EQ(d.median, 0);
  EXPECT_EQ(d.bins.size(), DefaultTrackLengthEdges().size());
  for (const TrackLengthBin& b : d.bins) EXPECT_EQ(b.count, 0u);
}

TEST(TrackLengths, TracksBelowTheFirstEdgeCountInTheCumulative) {
  std::vector<std::uint64_t> h = {0, 5, 5};
  const TrackLengthDistribution d = SummariseTrackLengths(h, {2});
  ASSERT_EQ(d.bins.size(), 1u);
  EXPECT_EQ(d.bins[0].count, 5u);
  EXPECT_DOUBLE_EQ(d.bins[0].cumulative, 1.0);
}

}  // namespace
}  // namespace vigil
