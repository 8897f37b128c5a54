#include "vigil/estimator/paper_update.h"

#include <gtest/gtest.h>

#include <map>
#include <vector>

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
  lo.recursive_weights = "frozen";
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

}  // namespace
}  // namespace vigil
