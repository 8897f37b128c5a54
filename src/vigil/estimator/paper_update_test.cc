#include "vigil/estimator/paper_update.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <vector>

#include "vigil/core/time.h"
#include "vigil/sim/landmarks.h"
#include "vigil/sim/simulator.h"

namespace vigil {
namespace {

TEST(PaperLandmarks, RecursiveLostFromTruePosesFindsTheSimulatedLandmarks) {
  SimOptions o;
  o.scenario = "straight_level";
  o.trajectory.duration_s = 6.0;
  constexpr std::uint64_t kSeed = 3;
  const Dataset data = Simulate(o, 1);
  ASSERT_TRUE(data.camera.has_value());
  const Camera camera(*data.camera);
  // The frames again, with a seed of our own, so that SimulatedLandmark finds their landmarks.
  const int every = static_cast<int>(o.imu.rate_hz / o.camera_sim.rate_hz);
  const std::vector<CameraFrame> frames =
      SimulateCameraFrames(data.truth, every, o.camera_sim, kSeed);
  std::map<TimeNs, const TruthSample*> truth;
  for (const TruthSample& s : data.truth) truth[s.t_ns] = &s;
  // The paper mode's landmarks (PaperUpdater: frozen weights, reprojection test at 0.999), here
  // from the true poses: what the paper update relies on when its poses are right.
  LostOptions lo;
  lo.recursive_weights = LostWeightStrategy::kFrozen;
  lo.reprojection_probability = 0.999;
  std::map<std::uint64_t, RecursiveLost> lost;
  std::map<std::uint64_t, std::vector<LostView>> views;
  for (const CameraFrame& f : frames) {
    const TruthSample& x = *truth.at(f.t_ns);
    const Eigen::Matrix3d R_BN = x.q_BN.toRotationMatrix();
    for (const FeatureObservation& z : f.features) {
      const LostView v{CameraCentre(camera, R_BN, x.p_NB), CameraAttitude(camera, R_BN), z.xn,
                       data.pixel_sigma_px / camera.fx()};
      lost.try_emplace(z.id, lo).first->second.AddView(v);
      views[z.id].push_back(v);
    }
  }
  int checked = 0, passed = 0;
  for (const auto& [id, rl] : lost) {
    if (rl.num_views() < 40) continue;
    const Eigen::Vector3d p_true = SimulatedLandmark(o.camera_sim, kSeed, id);
    const LostResult rec = rl.Estimate();
    const LostResult batch = TriangulateLost(views[id], lo);
    EXPECT_LT((batch.p_N - p_true).norm(), 3.0) << id;
    EXPECT_LT((rec.p_N - p_true).norm(), 3.0) << id;
    passed += rec.ok();
    ++checked;
  }
  EXPECT_GT(checked, 10);
  // LOST's reprojection test at its 0.999 quantile: about one landmark in a thousand fails.
  EXPECT_GE(passed, checked * 95 / 100);
}

/// A straight level flight at 150 m, 25 m/s on exact IMU data with noise-free features of a
/// 10 m ground grid at 20 frames per second, through the paper's update.
struct PaperFlight {
  Camera cam{CameraOptions{}};
  std::vector<Eigen::Vector3d> ground;
  Estimator est;
  PaperUpdater updater;
  ImuSample imu{0, Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, -9.81)};
  TimeNs t = 0;

  static VisualOptions Visual() {
    VisualOptions v;
    v.mode = VisualMode::kPaper;
    v.paper_min_views = 10;
    return v;
  }
  static NominalState Start() {
    NominalState x0;
    x0.p_NB = Eigen::Vector3d(0, 0, -150);
    x0.v_B = Eigen::Vector3d(25, 0, 0);
    return x0;
  }
  PaperFlight() : est(EstimatorOptions{}, ImuNoise{}, Start()), updater(Visual(), cam, 0.7) {
    for (int i = -20; i < 400; ++i) {
      for (int j = -8; j <= 8; ++j) ground.emplace_back(10.0 * i + 3.0, 10.0 * j + 1.0, 0.0);
    }
    est.Propagate(imu);
  }
  Eigen::Vector3d TruePosition() const { return {25.0 * ToSeconds(t), 0, -150}; }
  /// Propagates 50 ms and returns the true frame there.
  CameraFrame Next() {
    for (int s = 0; s < 10; ++s) {
      imu.t_ns = (t += 5'000'000);
      est.Propagate(imu);
    }
    CameraFrame f;
    f.t_ns = t;
    for (std::size_t i = 0; i < ground.size(); ++i) {
      const Eigen::Vector3d p_C =
          CameraFramePoint(cam, Eigen::Matrix3d::Identity(), TruePosition(), ground[i]);
      const Eigen::Vector2d xn(p_C.x() / p_C.z(), p_C.y() / p_C.z());
      const Eigen::Vector2d uv(400 * xn.x() + 319.5, 400 * xn.y() + 239.5);
      if (uv.x() < 0 || uv.x() > 639 || uv.y() < 0 || uv.y() > 479) continue;
      f.features.push_back({i, uv, xn});
    }
    return f;
  }
};

TEST(PaperUpdater, UsesALandmarkOnlyOnceItHasPaperMinViewsAndStaysOnAPerfectFlight) {
  PaperFlight h;
  // A landmark has k views after the k-th frame that saw it: none is used before frame 11.
  for (int frame = 1; frame <= 10; ++frame) {
    EXPECT_TRUE(h.updater.ProcessFrame(h.est, h.Next()).empty()) << frame;
  }
  EXPECT_EQ(h.updater.stats().features_used, 0);
  int updates = 0;
  for (int frame = 11; frame <= 80; ++frame) {
    for (const UpdateReport& u : h.updater.ProcessFrame(h.est, h.Next())) {
      EXPECT_EQ(u.kind, MeasurementKind::kCamera);
      EXPECT_TRUE(u.accepted) << u.reason;
      EXPECT_GT(u.dof, 0);
      EXPECT_EQ(u.dof % 2, 0);  // two rows per landmark
      EXPECT_TRUE(std::isfinite(u.nis));
      ++updates;
    }
  }
  EXPECT_EQ(updates, 70);  // one stacked update per frame
  EXPECT_GT(h.updater.stats().features_used, 70 * 10);
  EXPECT_EQ(h.updater.stats().features_rejected_gate, 0);
  // Exact measurements of the true flight: the estimate stays on it.
  EXPECT_LT((h.est.state().p_NB - h.TruePosition()).norm(), 0.05);
  EXPECT_TRUE(IsCovariance(h.est.Covariance()));
}

TEST(PaperUpdater, AFeatureFarFromItsLandmarkIsGatedOut) {
  PaperFlight h;
  for (int frame = 1; frame <= 20; ++frame) h.updater.ProcessFrame(h.est, h.Next());
  const int used_before = h.updater.stats().features_used;
  CameraFrame f = h.Next();
  ASSERT_FALSE(f.features.empty());
  f.features.front().xn.x() += 30.0 / 400.0;  // 30 px off its landmark
  const std::vector<UpdateReport> reports = h.updater.ProcessFrame(h.est, f);
  EXPECT_EQ(h.updater.stats().features_rejected_gate, 1);
  ASSERT_EQ(reports.size(), 1u);
  EXPECT_EQ(h.updater.stats().features_used - used_before, reports.front().dof / 2);
  EXPECT_LT((h.est.state().p_NB - h.TruePosition()).norm(), 0.05);
}

}  // namespace
}  // namespace vigil
