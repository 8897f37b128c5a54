// The keyframe chain: the relative pose and its inverse, and on a simulated flight a chain whose
// links' covariance tells the truth (NEES of the relative pose against χ² bounds) and whose
// fixes are tied to their keyframe.
#include "vigil/navigator/keyframes.h"

#include <gtest/gtest.h>

#include <cmath>

#include "vigil/core/chi2.h"
#include "vigil/core/random.h"
#include "vigil/core/so3.h"
#include "vigil/eval/metrics.h"
#include "vigil/pipeline/stream_run.h"
#include "vigil/sim/simulator.h"

namespace vigil {
namespace {

TEST(Keyframes, ComposeInvertsBetween) {
  Rng rng(21);
  for (int trial = 0; trial < 20; ++trial) {
    KeyframePose a{0, 100.0 * rng.NormalVector<3>(), ExpQ(rng.NormalVector<3>())};
    KeyframePose b{1, 100.0 * rng.NormalVector<3>(), ExpQ(rng.NormalVector<3>())};
    const KeyframePose c = Compose(a, Between(a, b), 1);
    EXPECT_LT((c.p_NB - b.p_NB).norm(), 1e-9);
    EXPECT_LT(AttitudeError(b.q_BN, c.q_BN).norm(), 1e-12);
  }
}

/// A back end that only records what RunStream gives it.
struct Recorder : TrajectorySmoother {
  std::vector<KeyframeStart> starts;
  std::vector<KeyframeLink> links;
  std::vector<AnchoredFix> fixes;
  std::vector<EstimateSample> estimates;
  std::vector<std::optional<KeyframePose>> estimate_keyframes;
  std::vector<PoseSample> pending;
  std::size_t outputs = 0;
  void OnKeyframeStart(const KeyframeStart& s) override { starts.push_back(s); }
  void OnKeyframeLink(const KeyframeLink& l) override { links.push_back(l); }
  void OnAnchoredFix(const AnchoredFix& f) override { fixes.push_back(f); }
  void AddEstimate(const EstimateSample& e, const std::optional<KeyframePose>& k) override {
    estimates.push_back(e);
    estimate_keyframes.push_back(k);
    pending.push_back({e.t_ns, e.p_NB, e.q_BN});
  }
  void Step() override {}
  void Finish() override {}
  void TakeWritten(std::vector<PoseSample>* out) override {
    out->insert(out->end(), pending.begin(), pending.end());
    pending.clear();
  }
  LiveOutput Live(const NavOutput& o) override {
    ++outputs;
    return {o.estimate.t_ns, o.estimate.p_NB, o.estimate.q_BN, o.estimate.v_N, 0, 0.0};
  }
  SmootherStats stats() const override { return {}; }
};

struct Written : RunSink {
  std::vector<PoseSample> poses;
  void OnWritten(const PoseSample& p) override { poses.push_back(p); }
};

TEST(Keyframes, ChainOfASimulatedFlightTellsTheTruth) {
  // straight_level for 120 s, GPS until 60 s: links with GPS and links on vision alone. The
  // relative pose's error against the truth, whitened by the link's covariance (J P Jᵀ of the two
  // clones), has χ²₆ statistics: its mean over all links within the two-sided 99 % bounds.
  double nees_sum = 0.0;
  int links = 0;
  for (const std::uint64_t seed : {101, 102}) {
    Config c;
    c.sim.scenario = "straight_level";
    c.sim.trajectory.duration_s = 120.0;
    c.sim.gps.available_until_s = 60.0;
    c.run.seed = seed;
    const Dataset truth = Simulate(c.sim, seed);
    SimulationStream stream(c.sim, seed);
    Recorder rec;
    Written sink;
    const StreamRunResult r = RunStream(stream, c, sink, {}, nullptr, nullptr, &rec);
    EXPECT_EQ(r.metrics.backend, "pose_graph");
    ASSERT_EQ(rec.starts.size(), 1u);
    ASSERT_GT(rec.links.size(), 20u);  // 3 km in links of 100 m
    // A chain: each link starts where the one before ended, 8 clones of 12.5 m apart.
    EXPECT_EQ(rec.links.front().from.t_ns, rec.starts.front().pose.t_ns);
    for (std::size_t i = 1; i < rec.links.size(); ++i) {
      EXPECT_EQ(rec.links[i].from.t_ns, rec.links[i - 1].to.t_ns);
      EXPECT_NEAR(rec.links[i].relative.dp_B.norm(), 100.0, 15.0);
    }
    for (const KeyframeLink& l : rec.links) {
      const TruthSample a = InterpolateTruth(truth.truth, l.from.t_ns);
      const TruthSample b = InterpolateTruth(truth.truth, l.to.t_ns);
      const RelativePose t = Between({a.t_ns, a.p_NB, a.q_BN}, {b.t_ns, b.p_NB, b.q_BN});
      Eigen::Matrix<double, 6, 1> e;
      e.head<3>() = t.dp_B - l.relative.dp_B;
      e.tail<3>() = AttitudeError(t.dq, l.relative.dq);
      nees_sum += e.dot(l.relative.cov.ldlt().solve(e));
      ++links;
    }
    // Every fix fused is tied to a keyframe at or before it, and the tie reproduces the point.
    EXPECT_GT(rec.fixes.size(), 200u);
    for (const AnchoredFix& f : rec.fixes) {
      EXPECT_LE(f.anchor_t_ns, f.t_ns);
      EXPECT_LT(f.offset_N.norm(), 150.0);
    }
    // The written trajectory is what the back end wrote: here every estimate, in order.
    ASSERT_EQ(sink.poses.size(), rec.estimates.size());
    EXPECT_GT(rec.outputs, rec.estimates.size());  // the live output at every IMU sample
    EXPECT_FALSE(std::isnan(r.metrics.filter_ate_m));
  }
  const double mean = nees_sum / links;
  const ChiSquareBounds bounds = MeanChiSquareBounds(6, links, 0.01);
  EXPECT_GT(mean, bounds.lower) << links << " links";
  EXPECT_LT(mean, bounds.upper) << links << " links";
}

TEST(Keyframes, NoChainWithoutTheMsckf) {
  Config c;
  c.sim.scenario = "straight_level";
  c.sim.trajectory.duration_s = 20.0;
  c.estimator.visual.mode = VisualMode::kNone;
  SimulationStream stream(c.sim, 101);
  Recorder rec;
  Written sink;
  const StreamRunResult r = RunStream(stream, c, sink, {}, nullptr, nullptr, &rec);
  EXPECT_EQ(rec.links.size(), 0u);
  EXPECT_NE(r.metrics.backend.find("off"), std::string::npos) << r.metrics.backend;
  EXPECT_GT(sink.poses.size(), 0u);  // the filter's poses are written
}

}  // namespace
}  // namespace vigil
