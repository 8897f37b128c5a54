// The streaming run against the batch one: the same estimates, reports, errors and metrics on
// the same simulated flight, and containers that do not grow with the flight.
#include "vigil/pipeline/stream_run.h"

#include <gtest/gtest.h>

#include <cmath>

#include "vigil/core/random.h"
#include "vigil/eval/metrics.h"
#include "vigil/eval/metrics_stream.h"
#include "vigil/pipeline/run.h"
#include "vigil/sim/simulator.h"

namespace vigil {
namespace {

/// Keeps everything the loop gives out.
struct Collect : RunSink {
  std::vector<EstimateSample> estimates;
  std::vector<UpdateReport> updates;
  std::vector<TruthSample> truth;
  std::vector<ErrorSample> errors;
  void OnEstimate(const EstimateSample& e) override { estimates.push_back(e); }
  void OnUpdate(const UpdateReport& u) override { updates.push_back(u); }
  void OnError(const TruthSample& t, const ErrorSample& e) override {
    truth.push_back(t);
    errors.push_back(e);
  }
};

Config ShortFlight(IntegrityMode integrity_mode) {
  Config c;
  c.sim.scenario = "straight_level";
  c.sim.trajectory.duration_s = 40.0;
  c.sim.gps.available_until_s = 15.0;
  c.integrity.mode = integrity_mode;
  return c;
}

bool Same(double a, double b) { return (std::isnan(a) && std::isnan(b)) || a == b; }

void ExpectSameMetrics(const Metrics& s, const Metrics& b, double nis_tolerance) {
  EXPECT_TRUE(Same(s.flight_s, b.flight_s)) << s.flight_s << " " << b.flight_s;
  EXPECT_TRUE(Same(s.distance_m, b.distance_m)) << s.distance_m << " " << b.distance_m;
  EXPECT_TRUE(Same(s.gps_loss_t_s, b.gps_loss_t_s)) << s.gps_loss_t_s << " " << b.gps_loss_t_s;
  EXPECT_TRUE(Same(s.drift_pct_final, b.drift_pct_final));
  EXPECT_TRUE(Same(s.drift_pct_from_gps_loss, b.drift_pct_from_gps_loss))
      << s.drift_pct_from_gps_loss << " " << b.drift_pct_from_gps_loss;
  EXPECT_TRUE(Same(s.e2d_final_m, b.e2d_final_m));
  EXPECT_TRUE(Same(s.e2d_max_m, b.e2d_max_m));
  EXPECT_TRUE(Same(s.e3d_final_m, b.e3d_final_m));
  EXPECT_TRUE(Same(s.ate_m, b.ate_m));
  EXPECT_TRUE(Same(s.rpe_100m_m, b.rpe_100m_m)) << s.rpe_100m_m << " " << b.rpe_100m_m;
  EXPECT_TRUE(Same(s.nees_pos_mean, b.nees_pos_mean));
  EXPECT_TRUE(Same(s.nees_att_mean, b.nees_att_mean));
  EXPECT_NEAR(s.nis_gps_mean, b.nis_gps_mean, nis_tolerance * b.nis_gps_mean);
  EXPECT_EQ(s.gps_fixes_accepted, b.gps_fixes_accepted);
  EXPECT_EQ(s.gps_fixes_rejected, b.gps_fixes_rejected);
  EXPECT_TRUE(Same(s.nees_pos_mean_after_gps_loss, b.nees_pos_mean_after_gps_loss));
  EXPECT_TRUE(Same(s.nees_att_mean_after_gps_loss, b.nees_att_mean_after_gps_loss));
  EXPECT_EQ(s.camera_frames, b.camera_frames);
  EXPECT_EQ(s.visual_features_used, b.visual_features_used);
  EXPECT_EQ(s.visual_slam_updates, b.visual_slam_updates);
  EXPECT_EQ(s.gps_attack_detected, b.gps_attack_detected);
  EXPECT_TRUE(Same(s.gps_detect_delay_s, b.gps_detect_delay_s));
  EXPECT_TRUE(Same(s.e2d_max_during_attack_m, b.e2d_max_during_attack_m));
  EXPECT_EQ(s.gps_false_alarms, b.gps_false_alarms);
}

void ExpectSameRun(const Config& config, std::uint64_t seed, double nis_tolerance = 0.0) {
  Config seeded = config;
  seeded.run.seed = seed;
  const RunRecord batch = RunScenario(seeded, seed);
  SimulationStream stream(seeded.sim, seed);
  Collect sink;
  const StreamRunResult streamed = RunStream(stream, seeded, sink);

  ASSERT_EQ(sink.estimates.size(), batch.estimate.size());
  for (std::size_t i = 0; i < batch.estimate.size(); ++i) {
    ASSERT_EQ(sink.estimates[i].t_ns, batch.estimate[i].t_ns);
    ASSERT_EQ(sink.estimates[i].p_NB, batch.estimate[i].p_NB) << i;
    ASSERT_EQ(sink.estimates[i].P_p, batch.estimate[i].P_p) << i;
  }
  std::vector<UpdateReport> updates = sink.updates;
  updates.insert(updates.end(), streamed.gate_updates.begin(), streamed.gate_updates.end());
  std::stable_sort(updates.begin(), updates.end(),
                   [](const UpdateReport& a, const UpdateReport& b) { return a.t_ns < b.t_ns; });
  ASSERT_EQ(updates.size(), batch.updates.size());
  for (std::size_t i = 0; i < updates.size(); ++i) {
    EXPECT_EQ(updates[i].t_ns, batch.updates[i].t_ns);
    EXPECT_EQ(updates[i].nis, batch.updates[i].nis);
  }
  ASSERT_EQ(sink.errors.size(), batch.errors.size());
  ASSERT_EQ(sink.truth.size(), batch.truth.size());
  for (std::size_t i = 0; i < batch.errors.size(); ++i) {
    EXPECT_EQ(sink.errors[i].t_ns, batch.errors[i].t_ns);
    EXPECT_EQ(sink.errors[i].d_m, batch.errors[i].d_m);
    EXPECT_EQ(sink.errors[i].err_p_N, batch.errors[i].err_p_N);
    EXPECT_TRUE(Same(sink.errors[i].nees_pos, batch.errors[i].nees_pos));
    EXPECT_EQ(sink.truth[i].p_NB, batch.truth[i].p_NB);
    EXPECT_EQ(sink.truth[i].q_BN.coeffs(), batch.truth[i].q_BN.coeffs());
  }
  ASSERT_EQ(streamed.integrity.size(), batch.integrity.size());
  ExpectSameMetrics(streamed.metrics, batch.metrics, nis_tolerance);
}

TEST(SimulationStream, IsSimulateSampleForSample) {
  Config c = ShortFlight(IntegrityMode::kNone);
  c.sim.gps.attack.type = GpsAttackType::kMeaconing;
  c.sim.gps.attack.start_s = 5.0;
  const Dataset data = Simulate(c.sim, 101);
  // The batch camera simulator on the simulated truth gives the stream's frames.
  const std::vector<CameraFrame> frames =
      SimulateCameraFrames(data.truth, 10, c.sim.camera_sim, [] {
        Rng root(101);
        for (int k = 0; k < 4; ++k) root.Fork();
        return root.NextSeed();
      }());
  ASSERT_EQ(frames.size(), data.frames.size());
  for (std::size_t i = 0; i < frames.size(); ++i) {
    ASSERT_EQ(frames[i].features.size(), data.frames[i].features.size());
    for (std::size_t j = 0; j < frames[i].features.size(); ++j) {
      EXPECT_EQ(frames[i].features[j].id, data.frames[i].features[j].id);
      EXPECT_EQ(frames[i].features[j].uv, data.frames[i].features[j].uv);
    }
  }
  // The batch fault model on the genuine fixes gives the stream's fixes.
  Config genuine = c;
  genuine.sim.gps.attack.type = GpsAttackType::kNone;
  const Dataset clean = Simulate(genuine.sim, 101);
  ASSERT_EQ(clean.gps.size(), 75u);
  ASSERT_EQ(data.gps.size(), clean.gps.size());  // a replay of 5 s before exists for each
  int replayed = 0;
  for (std::size_t i = 0; i < data.gps.size(); ++i) {
    if (!data.gps_attacked[i]) {
      EXPECT_EQ(data.gps[i].p_N, clean.gps[i].p_N);
      continue;
    }
    // A replayed fix is the genuine fix of delay_s earlier, reported now.
    const TimeNs replay = data.gps[i].t_ns - FromSeconds(c.sim.gps.attack.delay_s);
    bool found = false;
    for (const GpsFix& g : clean.gps) found |= g.t_ns == replay && g.p_N == data.gps[i].p_N;
    EXPECT_TRUE(found) << i;
    ++replayed;
  }
  EXPECT_EQ(replayed, 50);  // 5 s to 15 s at 5 Hz
}

TEST(RunStream, EqualsRunFilterWithoutIntegrityGate) {
  ExpectSameRun(ShortFlight(IntegrityMode::kNone), 101);
}

TEST(RunStream, EqualsRunFilterWithTheMonitor) {
  // Re-admitted fixes fused by the gate come at the end: the NIS mean sums them in another order.
  ExpectSameRun(ShortFlight(IntegrityMode::kMonitor), 102, 1e-12);
}

TEST(RunStream, EqualsRunFilterUnderAnAttack) {
  Config c = ShortFlight(IntegrityMode::kMonitor);
  c.sim.gps.available_until_s = -1.0;
  c.sim.gps.attack.type = GpsAttackType::kJump;
  c.sim.gps.attack.start_s = 20.0;
  ExpectSameRun(c, 103, 1e-12);
}

TEST(RunStream, EqualsRunFilterWhenStoppedEarlyAtEveryImuSample) {
  Config c = ShortFlight(IntegrityMode::kNone);
  c.run.duration_s = 25.05;
  c.run.estimate_rate_hz = 0.0;
  ExpectSameRun(c, 104);
}

/// Counts without keeping.
struct Count : RunSink {
  std::size_t estimates = 0, errors = 0;
  void OnEstimate(const EstimateSample&) override { ++estimates; }
  void OnError(const TruthSample&, const ErrorSample&) override { ++errors; }
};

TEST(RunStream, HoldsABoundedNumberOfSamplesOverALongFlight) {
  // 10 minutes: the loop, the stream and the accumulators hold as much at the end as after a
  // minute (the RPE queue holds the last 100 m of path: 4 s at 25 m/s).
  Config c = ShortFlight(IntegrityMode::kNone);
  c.sim.trajectory.duration_s = 600.0;
  c.sim.gps.available_until_s = 30.0;
  c.estimator.visual.mode =
      VisualMode::kNone;  // the container sizes, not the visual update, are tested
  c.run.init_source =
      RunInitSource::kTruth;  // an estimate at every 50 ms from the first sample: counted
  SimulationStream stream(c.sim, 105);
  Count sink;
  const StreamRunResult r = RunStream(stream, c, sink);
  // One estimate per 50 ms from the Navigator's first output, which comes once its delayed
  // horizon (navigator.delay_window_s = 0.3 s) has reached the first sample, to the last sample.
  ASSERT_DOUBLE_EQ(c.navigator.delay_window_s, 0.3);
  EXPECT_EQ(sink.estimates, 600u * 20u + 1u - 6u);
  EXPECT_LT(r.peak_held, 200u);
  EXPECT_LE(stream.queued(), 4u);
  // The landmark cells of the last few seconds only (the footprint is a few cells wide).
  SimulationStream frames(c.sim, 105);
  StreamSample s;
  std::size_t most = 0, n = 0;
  while (frames.Next(s)) {
    if (s.kind == SampleKind::kFrame) most = std::max(most, frames.landmark_cells_held());
    ++n;
  }
  EXPECT_GT(n, 240000u);
  EXPECT_LT(most, 400u);
}

TEST(PosYawAlignment, RecoversAYawAndOffset) {
  const Eigen::Vector3d g(0.0, 0.0, 9.81);
  const double psi = 0.7;
  const Eigen::Matrix3d R = Eigen::AngleAxisd(psi, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d t(3.0, -2.0, 1.0);
  PosYawAlignment a(g);
  for (int k = 0; k < 50; ++k) {
    const Eigen::Vector3d p_est(std::cos(0.1 * k) * k, std::sin(0.3 * k) * 5.0, 0.2 * k);
    a.Add(p_est, R * p_est + t);
  }
  EXPECT_LT((a.R() - R).norm(), 1e-12);
  EXPECT_LT((a.t() - t).norm(), 1e-10);
}

}  // namespace
}  // namespace vigil
