#include "vigil/imaging/image_pipeline.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <set>

#include "vigil/core/error.h"
#include "vigil/core/error_test_util.h"
#include "vigil/core/so3.h"
#include "vigil/render/flight.h"
#include "vigil/render/renderer.h"
#include "vigil/sim/simulator.h"

namespace vigil {
namespace {

namespace fs = std::filesystem;

using test::MessageOf;

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

std::string FreshDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("vigil_imaging_test_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

/// A short simulated flight without landmark frames.
Dataset Flight(const std::string& scenario, double duration_s, bool noise_free = false) {
  SimOptions sim;
  sim.scenario = scenario;
  sim.trajectory.duration_s = duration_s;
  sim.camera_sim.enabled = false;
  if (noise_free) {
    sim.imu.noise = ImuNoise{0.0, 0.0, 0.0, 0.0};
    sim.imu.initial_beta_a.setZero();
    sim.imu.initial_beta_w.setZero();
  }
  return Simulate(sim, 5);
}

/// The procedural texture keeps these tests independent of the shared data.
ImagePipelineOptions Procedural() {
  ImagePipelineOptions o;
  o.source = ImageSource::kRender;
  o.render.texture.texture = TextureSource::kProcedural;
  return o;
}

std::size_t SharedIds(const CameraFrame& a, const CameraFrame& b) {
  std::set<std::uint64_t> ids;
  for (const FeatureObservation& o : a.features) ids.insert(o.id);
  std::size_t n = 0;
  for (const FeatureObservation& o : b.features) n += ids.count(o.id);
  return n;
}

TEST(GyroRotation, ConstantRateIntegratesToItsExponential) {
  std::vector<ImuSample> imu;
  const Eigen::Vector3d w(0.3, -0.2, 0.5);
  for (int k = 0; k <= 100; ++k) imu.push_back(ImuSample{k * 5'000'000LL, w, {}});
  // 50 ms starting between two samples.
  const Eigen::Matrix3d R = GyroRotation(imu, 12'500'000LL, 62'500'000LL);
  EXPECT_LT((R - Exp(w * 0.05)).norm(), 1e-12);
  EXPECT_EQ(GyroRotation(imu, 10, 10), Eigen::Matrix3d::Identity());
  // The camera prior is the inverse rotation seen in the camera frame.
  const Eigen::Matrix3d R_CB = Exp(Eigen::Vector3d(0.1, 0.2, -1.5));
  const Eigen::Matrix3d R_C1C0 = CameraRotationPrior(imu, R_CB, 12'500'000LL, 62'500'000LL);
  EXPECT_LT((R_C1C0 - R_CB * Exp(-w * 0.05) * R_CB.transpose()).norm(), 1e-12);
}

TEST(GyroRotation, MatchesTheTrueAttitudeChangeBetweenFramesOfTheZigzag) {
  const Dataset data = Flight("zigzag_level", 30.0, /*noise_free=*/true);
  double worst = 0.0;
  for (std::size_t k = 0; k + 10 < data.truth.size(); k += 10) {
    const Eigen::Matrix3d R_NB0 = data.truth[k].q_BN.toRotationMatrix().transpose();
    const Eigen::Matrix3d R_NB1 = data.truth[k + 10].q_BN.toRotationMatrix().transpose();
    const Eigen::Matrix3d R = GyroRotation(data.imu, data.truth[k].t_ns, data.truth[k + 10].t_ns);
    worst = std::max(worst, Log(R.transpose() * R_NB0.transpose() * R_NB1).norm());
  }
  EXPECT_LT(worst, 1e-5);  // rad over 50 ms of turning at up to 30° bank
}

TEST(RenderAndTrack, TracksEveryRenderedFrameAndTheTracksAgreeWithTheTrueGeometry) {
  Dataset data = Flight("straight_level", 3.0);
  const CameraOptions camera;  // scenarios.md §1: 640x480, f = 400 px, nadir
  const ImagePipelineOptions options = Procedural();
  const ImagePipelineStats stats = RenderAndTrack(data, options, camera, 20.0);
  ASSERT_EQ(stats.frames, 61u);  // 0 .. 3 s at 20 Hz
  ASSERT_EQ(data.frames.size(), 61u);
  EXPECT_EQ(stats.source, "render");
  EXPECT_EQ(stats.frames_without_features, 0u);
  EXPECT_GT(stats.frontend_ms_mean, 0.0);
  EXPECT_GE(stats.frontend_ms_p99, stats.frontend_ms_mean);
  EXPECT_GT(stats.image_s, 0.0);
  ASSERT_TRUE(data.camera.has_value());
  EXPECT_EQ(data.pixel_sigma_px, options.pixel_sigma_px);
  std::uint64_t counted = 0;
  for (const std::uint64_t c : stats.track_lengths) counted += c;
  EXPECT_EQ(counted, stats.tracks.tracks_started);
  for (std::size_t f = 1; f < data.frames.size(); ++f) {
    EXPECT_GE(data.frames[f].features.size(), 100u) << f;
    EXPECT_GE(SharedIds(data.frames[f - 1], data.frames[f]), 80u) << f;
  }

  // Each track's first pixel, cast onto the ground from the true pose, projects through the
  // filter's camera model (p_C = R_CB (R_BN (p_N - p_NB) - p_BC)) onto its later pixels: the
  // renderer's and the filter's conventions agree, and KLT follows the ground point.
  const Camera cam(camera);
  const GroundRenderer renderer(options.render, cam);
  std::map<std::uint64_t, Eigen::Vector3d> ground;
  std::vector<double> errors;
  for (const CameraFrame& frame : data.frames) {
    const BodyPose pose = InterpolatePose(data.truth, frame.t_ns);
    for (const FeatureObservation& o : frame.features) {
      auto it = ground.find(o.id);
      if (it == ground.end()) {
        const std::optional<RayHit> hit = renderer.RayCast(pose.R_BN, pose.p_NB, o.uv);
        ASSERT_TRUE(hit.has_value());
        ground.emplace(o.id, hit->p_N);
        continue;
      }
      const Eigen::Vector3d p_C = cam.R_CB() * (pose.R_BN * (it->second - pose.p_NB) - cam.p_BC());
      errors.push_back((cam.Project(p_C).value() - o.uv).norm());
      const Eigen::Vector2d xn = cam.Unproject(o.uv).head<2>();
      EXPECT_LT((xn - o.xn).norm(), 1e-9);
    }
  }
  ASSERT_GT(errors.size(), 1000u);
  std::sort(errors.begin(), errors.end());
  EXPECT_LT(errors[errors.size() / 2], 0.5);         // median, px
  EXPECT_LT(errors[errors.size() * 95 / 100], 2.0);  // 95 %, px
}

class ImageFolderRun : public ::testing::Test {
 protected:
  void SetUp() override {
    data_ = Flight("straight_level", 1.0);
    dir_ = FreshDir(::testing::UnitTest::GetInstance()->current_test_info()->name());
    ImagePipelineOptions o = Procedural();
    renderer_.emplace(o.render, Camera(CameraOptions{}));
    RenderFlightToFolder(*renderer_, data_.truth, 20.0, dir_);
  }
  std::string Image(std::size_t i) const {
    const std::vector<std::size_t> ticks = CameraSampleIndices(data_.truth, 20.0);
    return (fs::path(dir_) / "data" / (std::to_string(data_.truth[ticks[i]].t_ns) + ".png"))
        .string();
  }
  ImagePipelineStats Track() { return TrackImageFolder(data_, Procedural(), dir_); }

  Dataset data_;
  std::string dir_;
  std::optional<GroundRenderer> renderer_;
};

TEST_F(ImageFolderRun, ReadsEveryImageWithTheFoldersCalibration) {
  const ImagePipelineStats stats = Track();
  EXPECT_EQ(stats.source, "folder");
  EXPECT_EQ(stats.frames, 21u);
  EXPECT_EQ(stats.frames_without_features, 0u);
  ASSERT_TRUE(data_.camera.has_value());
  EXPECT_EQ(data_.camera->width, 640);
}

TEST_F(ImageFolderRun, BlackAndSaturatedFramesGiveNoFeaturesAndTracksRestartAfterThem) {
  cv::imwrite(Image(8), cv::Mat(480, 640, CV_8U, cv::Scalar(0)));
  cv::imwrite(Image(12), cv::Mat(480, 640, CV_8U, cv::Scalar(255)));
  const ImagePipelineStats stats = Track();
  EXPECT_EQ(stats.frames, 21u);
  EXPECT_EQ(stats.frames_without_features, 2u);
  EXPECT_TRUE(data_.frames[8].features.empty());
  EXPECT_TRUE(data_.frames[12].features.empty());
  EXPECT_GE(data_.frames[9].features.size(), 100u);              // new tracks at once
  EXPECT_GE(SharedIds(data_.frames[9], data_.frames[10]), 80u);  // and they are tracked
  EXPECT_EQ(SharedIds(data_.frames[7], data_.frames[9]), 0u);    // the old ones ended
}

TEST_F(ImageFolderRun, AFrameWhereEveryTrackIsLostRestartsTheTracks) {
  // From frame 10 on the images come from 400 m away: every track of frame 9 is lost.
  const std::vector<std::size_t> ticks = CameraSampleIndices(data_.truth, 20.0);
  for (std::size_t i = 10; i < ticks.size(); ++i) {
    const TruthSample& s = data_.truth[ticks[i]];
    cv::imwrite(Image(i), renderer_->Render(s.q_BN.toRotationMatrix(),
                                            s.p_NB + Eigen::Vector3d(0.0, 400.0, 0.0)));
  }
  Track();
  EXPECT_EQ(SharedIds(data_.frames[9], data_.frames[10]), 0u);
  EXPECT_GE(data_.frames[10].features.size(), 100u);
  EXPECT_GE(SharedIds(data_.frames[10], data_.frames[11]), 80u);
}

TEST_F(ImageFolderRun, MissingUnreadableOrMisSizedImagesAreNamed) {
  const std::string image = Image(5);
  fs::remove(image);
  std::string message = MessageOf([&] { Track(); });
  EXPECT_TRUE(Contains(message, image)) << message;
  EXPECT_TRUE(Contains(message, "not found")) << message;

  std::ofstream(image) << "not a png";
  message = MessageOf([&] { Track(); });
  EXPECT_TRUE(Contains(message, image)) << message;
  EXPECT_TRUE(Contains(message, "cannot read")) << message;

  cv::imwrite(image, cv::Mat(240, 320, CV_8U, cv::Scalar(100)));
  message = MessageOf([&] { Track(); });
  EXPECT_TRUE(Contains(message, image)) << message;
  EXPECT_TRUE(Contains(message, "320x240")) << message;

  // Without sensor.yaml the size check falls to the front end, still naming the image.
  fs::remove(fs::path(dir_) / "sensor.yaml");
  data_.camera = CameraOptions{};
  message = MessageOf([&] { Track(); });
  EXPECT_TRUE(Contains(message, image)) << message;
  data_.camera.reset();
  message = MessageOf([&] { Track(); });
  EXPECT_TRUE(Contains(message, "no camera calibration")) << message;
}

TEST(RunScenarioWithImages, FolderSourceNeedsADataset) {
  Config config;
  config.images.source = ImageSource::kFolder;
  EXPECT_TRUE(Contains(MessageOf([&] { RunScenarioWithImages(config, 1); }), "images.source"));
}

}  // namespace
}  // namespace vigil
