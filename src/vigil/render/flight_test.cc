#include "vigil/render/flight.h"

#include <gtest/gtest.h>

#include "vigil/render/image_folder.h"
#include "vigil/render/render_test_util.h"
#include "vigil/sim/simulator.h"

namespace vigil {
namespace {

using render_test::Contains;
using render_test::FreshDir;
using render_test::MessageOf;

Dataset ShortFlight(double duration_s) {
  SimOptions o;
  o.scenario = "straight_level";
  o.trajectory.duration_s = duration_s;
  return Simulate(o, 1);
}

TEST(RenderFlight, CameraFramesAreEveryTenthImuSampleAt20Hz) {
  const Dataset d = ShortFlight(2.0);
  ASSERT_EQ(d.truth.size(), d.imu.size());
  const std::vector<std::size_t> idx = CameraSampleIndices(d.truth, 20.0);
  ASSERT_EQ(idx.size(), 41u);  // t = 0, 0.05, ..., 2.0 s
  for (std::size_t k = 0; k < idx.size(); ++k) {
    EXPECT_EQ(idx[k], 10 * k);
    EXPECT_EQ(d.truth[idx[k]].t_ns, static_cast<TimeNs>(k) * 50'000'000);
  }
  EXPECT_TRUE(Contains(MessageOf([] { CameraSampleIndices({}, 20.0); }), "no truth"));
  EXPECT_TRUE(Contains(MessageOf([&] { CameraSampleIndices(d.truth, 0.0); }), "camera_rate_hz"));
}

TEST(RenderFlight, InterpolatedPoseLiesBetweenItsSamples) {
  const Dataset d = ShortFlight(1.0);
  const TruthSample& a = d.truth[3];
  const TruthSample& b = d.truth[4];
  const BodyPose mid = InterpolatePose(d.truth, (a.t_ns + b.t_ns) / 2);
  EXPECT_LT((mid.p_NB - 0.5 * (a.p_NB + b.p_NB)).norm(), 1e-9);
  const BodyPose at_a = InterpolatePose(d.truth, a.t_ns);
  EXPECT_LT((at_a.R_BN - a.q_BN.toRotationMatrix()).norm(), 1e-12);
  EXPECT_EQ(InterpolatePose(d.truth, -5).p_NB, d.truth.front().p_NB);
}

TEST(RenderFlight, WritesAFolderOfTheTruePoseImages) {
  const Dataset d = ShortFlight(0.5);
  CameraOptions small;  // a small camera keeps the test fast; same field of view
  small.width = 160;
  small.height = 120;
  small.fx = small.fy = 100.0;
  small.cx = 79.5;
  small.cy = 59.5;
  RenderOptions o;
  o.texture.texture = TextureSource::kProcedural;
  o.world = RenderWorld::kCity;
  const GroundRenderer renderer(o, Camera(small));
  const std::string dir = FreshDir("flight") + "/mav0/cam0";
  const std::size_t n = RenderFlightToFolder(renderer, d.truth, 20.0, dir);
  EXPECT_EQ(n, 11u);
  const ImageFolder folder(dir);
  ASSERT_EQ(folder.size(), 11u);
  ASSERT_TRUE(folder.camera().has_value());
  EXPECT_EQ(folder.camera()->width, 160);
  const std::vector<std::size_t> idx = CameraSampleIndices(d.truth, 20.0);
  for (std::size_t k = 0; k < folder.size(); ++k) {
    const TruthSample& s = d.truth[idx[k]];
    EXPECT_EQ(folder.frame(k).t_ns, s.t_ns);
    const cv::Mat expected = renderer.Render(s.q_BN.normalized().toRotationMatrix(), s.p_NB);
    EXPECT_EQ(cv::norm(folder.Load(k), expected, cv::NORM_INF), 0.0) << "frame " << k;
  }
  // The aircraft moves 25 m/s north: consecutive frames differ.
  EXPECT_GT(cv::norm(folder.Load(0), folder.Load(10), cv::NORM_L1), 0.0);
}

}  // namespace
}  // namespace vigil
