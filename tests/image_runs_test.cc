// Image-based runs end to end: a short flight on rendered images through the KLT and the MSCKF,
// the real EuRoC snippet on its own pixels, and the CLI on bad image input (clear error naming
// the file, exit code 2) or degraded images (graceful recovery).
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <sys/wait.h>

#include "tool_runner.h"
#include "vigil/frontend/track_stats.h"
#include "vigil/imaging/image_pipeline.h"
#include "vigil/io/euroc.h"
#include "vigil/sim/simulator.h"

namespace vigil {
namespace {

namespace fs = std::filesystem;

using testing_tool::Contains;
using testing_tool::Result;
using testing_tool::Vigil;

fs::path TempDir(const std::string& name) {
  return testing_tool::TempDir("vigil_image_runs_test_", name);
}

constexpr char kTextures[] = VIGIL_SHARED_DATA_DIR "/textures";

// 20 s of straight_level on rendered images, no GPS, no biases, from the true state: the
// MSCKF on KLT tracks alone. The bound is the must figure of straight_level (1 % of the path).
TEST(ImageRuns, StraightLevelOnRenderedImagesDriftsLessThanOnePercent) {
  Config config;
  config.sim.trajectory.duration_s = 20.0;
  config.sim.gps.available_until_s = 0.0;
  config.sim.imu.initial_beta_a.setZero();
  config.sim.imu.initial_beta_w.setZero();
  config.images.source = ImageSource::kRender;
  config.images.render.texture.texture_dir = kTextures;  // pix4d when present
  // From the true state, as the comment above says: without GPS a vehicle in steady flight
  // cannot be initialised from its sensors (the IMU sees no acceleration, so its velocity is
  // unknown; the Navigator's look-ahead start would take it for a vehicle at rest).
  config.run.init_source = RunInitSource::kTruth;
  const ImageRun run = RunScenarioWithImages(config, 3);
  EXPECT_EQ(run.images.frames, 401u);
  EXPECT_EQ(run.images.frames_without_features, 0u);
  EXPECT_GT(run.realtime_factor, 0.0);
  const Metrics& m = run.record.metrics;
  EXPECT_NEAR(m.distance_m, 500.0, 1.0);
  EXPECT_LT(m.drift_pct_final, 1.0) << "e2d " << m.e2d_final_m << " m";
  // Visual updates happened (the run is not inertial only).
  int visual = 0;
  for (const UpdateReport& u : run.record.updates) {
    visual += u.kind == MeasurementKind::kCamera && u.accepted;
  }
  EXPECT_GT(visual, 10);
}

TEST(RunStop, DurationAndLastFrameStopTheRunAndItsMetrics) {
  Config config;
  config.sim.trajectory.duration_s = 30.0;
  config.run.duration_s = 10.0;
  RunRecord rec = RunScenario(config, 1);
  EXPECT_NEAR(rec.metrics.flight_s, 10.0, 1e-9);
  EXPECT_NEAR(rec.metrics.distance_m, 250.0, 1e-6);
  EXPECT_EQ(rec.estimate.back().t_ns, FromSeconds(10.0));
  // The simulated frames stop at 20 s: the run stops with them.
  config.run.duration_s = 0.0;
  config.run.end_at_last_frame = true;
  Dataset data = Simulate(config.sim, 1);
  while (data.frames.back().t_ns > FromSeconds(20.0)) data.frames.pop_back();
  rec = RunFilter(data, config);
  EXPECT_NEAR(rec.metrics.flight_s, 20.0, 1e-9);
  EXPECT_EQ(rec.estimate.back().t_ns, FromSeconds(20.0));
}

// The real EuRoC V1_01 snippet: its 752x480 images with their calibration, its IMU, started
// from its ground truth with the truth biases and stopped at the last image (4.7 s; the IMU
// lasts 145 s). The MAV moves 1.4 cm: without baseline the MSCKF takes no clone (keyframes by
// distance) and the run is inertial. Its error is then set by the ground truth's own tilt
// against gravity and bias error: a tilt δθ leaks g·δθ of horizontal acceleration, so
// δθ = 0.5° gives 0.5·g·δθ·T² = 0.94 m after T = 4.7 s; the bound is 1 m (measured: 0.65 m,
// growing quadratically, 0.058 m/s² ≈ 0.34° of tilt).
TEST(ImageRuns, RealEurocSnippetStaysPut) {
  const std::string dir = std::string(VIGIL_SHARED_DATA_DIR) + "/euroc_v101_micro";
  if (!fs::exists(dir + "/mav0/cam0/data.csv")) GTEST_SKIP() << "shared data absent: " << dir;
  Config config;
  config.images.source = ImageSource::kFolder;
  config.run.init_source =
      RunInitSource::kTruth;  // this test measures the visual update, not the start
  config.run.init_biases_from_truth = true;
  config.run.end_at_last_frame = true;
  config.estimator.imu_noise_from_dataset = true;
  const ImageRun run = RunDatasetWithImages(ReadAslDataset(dir), config, dir);
  EXPECT_EQ(run.images.frames, 95u);
  EXPECT_EQ(run.images.frames_without_features, 0u);
  const Metrics& m = run.record.metrics;
  EXPECT_NEAR(m.flight_s, 4.7, 0.1);
  EXPECT_LT(m.distance_m, 0.05);
  EXPECT_LT(m.e3d_final_m, 1.0);
  // Real pixels track well: 95 frames, long tracks.
  const TrackLengthDistribution d = SummariseTrackLengths(run.images.track_lengths);
  EXPECT_GT(d.mean, 20.0);
}

// A rendered 1 s dataset folder written by `vigil simulate` with images.source=render.
fs::path RenderedDataset(const std::string& name) {
  fs::path dir = TempDir(name);
  const Result r = Vigil(
      "simulate --scenario straight_level --set sim.trajectory.duration_s=1 "
      "--set images.source=render "
      "--set images.render.texture.texture=procedural --out " +
      (dir / "data").string());
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(fs::exists(dir / "data" / "mav0" / "cam0" / "sensor.yaml"));
  return dir;
}

std::string FrameImage(const fs::path& dir, int i) {
  std::ifstream csv(dir / "data" / "mav0" / "cam0" / "data.csv");
  std::string line;
  std::getline(csv, line);  // header
  for (int k = 0; k <= i; ++k) std::getline(csv, line);
  return (dir / "data" / "mav0" / "cam0" / "data" / line.substr(line.find(',') + 1)).string();
}

// The 1 s flight is shorter than the GPS + IMU start's window: the image pipeline is what these
// tests exercise, so the filter starts from the dataset's truth.
Result RunFolder(const fs::path& dir) {
  return Vigil("run --dataset " + (dir / "data").string() +
               " --set images.source=folder --set run.init_source=truth --out " +
               (dir / "out").string());
}

TEST(ImageCli, RenderedDatasetRunsFromItsImagesAndWritesImagesJson) {
  const fs::path dir = RenderedDataset("ok");
  const Result r = RunFolder(dir);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(Contains(r.output, "front end ms")) << r.output;
  std::ifstream in(dir / "out" / "images.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["source"], "folder");
  EXPECT_EQ(j["frames"], 21);
  EXPECT_GT(j["track_lengths"]["tracks"].get<int>(), 100);
}

TEST(ImageCli, MissingUnreadableOrMisSizedImageExitsTwoNamingTheFile) {
  const fs::path dir = RenderedDataset("bad");
  const std::string image = FrameImage(dir, 7);
  fs::remove(image);
  Result r = RunFolder(dir);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_TRUE(Contains(r.output, image)) << r.output;
  std::ofstream(image) << "garbage";
  r = RunFolder(dir);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_TRUE(Contains(r.output, image)) << r.output;
  cv::imwrite(image, cv::Mat(480, 752, CV_8U, cv::Scalar(90)));
  r = RunFolder(dir);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_TRUE(Contains(r.output, image)) << r.output;
  EXPECT_TRUE(Contains(r.output, "752x480")) << r.output;
}

TEST(ImageCli, BlackAndSaturatedFramesAreSurvived) {
  const fs::path dir = RenderedDataset("black");
  cv::imwrite(FrameImage(dir, 5), cv::Mat(480, 640, CV_8U, cv::Scalar(0)));
  cv::imwrite(FrameImage(dir, 6), cv::Mat(480, 640, CV_8U, cv::Scalar(255)));
  const Result r = RunFolder(dir);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::ifstream in(dir / "out" / "images.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["frames_without_features"], 2);
  EXPECT_EQ(j["tracks"]["textureless_frames"], 2);
}

TEST(ImageCli, CityImagesPresetIsResolvedIntoTheWrittenConfig) {
  const fs::path dir = TempDir("city");
  const Result r = Vigil(
      "run --scenario city_images --set sim.trajectory.duration_s=1 "
      "--set images.render.texture.texture=procedural --out " +
      (dir / "out").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::ifstream in(dir / "out" / "resolved_config.yaml");
  const std::string yaml((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_TRUE(Contains(yaml, "heading_deg: 315")) << yaml.substr(0, 2000);
  EXPECT_TRUE(Contains(yaml, "world: city"));
  EXPECT_TRUE(Contains(yaml, "source: render"));
  EXPECT_TRUE(Contains(r.output, "city_images")) << r.output;
}

}  // namespace
}  // namespace vigil
