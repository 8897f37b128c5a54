// Cost of the KLT front end per 640×480 frame with ~150 tracked features on one core
// (scenarios.md §4: target ≤ 3 ms), on a synthetic nadir sequence flown at 3 px/frame with a slow
// yaw drift and a roll oscillation (test_scene.h). The sequence is played forwards and backwards
// so that the motion never jumps. Stage benchmarks show where the time goes.
#include <algorithm>
#include <benchmark/benchmark.h>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "vigil/frontend/klt_tracker.h"
#include "vigil/frontend/test_scene.h"

namespace vigil {
namespace {

constexpr int kFrames = 120;
constexpr TimeNs kPeriodNs = 50'000'000;

test::CameraPose Pose(int k) {
  test::CameraPose pose;
  pose.c_N = Eigen::Vector3d(3.0 * 150.0 / 400.0 * k, 0.2 * k, -150.0);
  pose.R_CN = test::NadirAttitude(0.004 * k, 0.01 * std::sin(0.2 * k), 0.015 * std::sin(0.3 * k));
  return pose;
}

struct Sequence {
  std::vector<cv::Mat> images;
  std::vector<test::CameraPose> poses;
  Camera camera{CameraOptions{}};
};

const Sequence& GetSequence() {
  static const Sequence seq = [] {
    Sequence s;
    const test::GroundScene scene(test::BlobTexture(2400, 1800, 7), 0.25, s.camera);
    for (int k = 0; k < kFrames; ++k) {
      s.poses.push_back(Pose(k));
      s.images.push_back(scene.Render(s.poses.back()));
    }
    return s;
  }();
  return seq;
}

/// Frame index of step i of the forwards-backwards playback.
int PingPong(std::int64_t i) {
  const std::int64_t period = 2 * (kFrames - 1);
  const std::int64_t r = i % period;
  return static_cast<int>(r < kFrames ? r : period - r);
}

void BM_FrontEndPerFrame(benchmark::State& state) {
  cv::setNumThreads(1);
  const bool with_prior = state.range(0) != 0;
  const Sequence& seq = GetSequence();
  FrontEndOptions options;
  if (state.range(1) > 0) options.window_size_px = static_cast<int>(state.range(1));
  if (state.range(2) >= 0) options.pyramid_levels = static_cast<int>(state.range(2));
  if (state.range(3) > 0) options.max_iterations = static_cast<int>(state.range(3));
  if (state.range(4) > 0) options.epsilon_px = 1e-3 * static_cast<double>(state.range(4));
  KltFrontEnd fe(options, seq.camera);
  std::int64_t i = 0;
  double features = 0.0;
  int prev = 0;
  for (auto _ : state) {
    const int k = PingPong(i);
    std::optional<Eigen::Matrix3d> prior;
    if (with_prior && i > 0) prior = seq.poses[k].R_CN * seq.poses[prev].R_CN.transpose();
    const CameraFrame frame = fe.Process(i * kPeriodNs, seq.images[k], prior);
    features += static_cast<double>(frame.features.size());
    benchmark::DoNotOptimize(frame.features.data());
    prev = k;
    ++i;
  }
  state.counters["features"] = benchmark::Counter(features / static_cast<double>(i));
  std::uint64_t detections = fe.stats().tracks_started;
  state.counters["new_per_frame"] =
      benchmark::Counter(static_cast<double>(detections) / static_cast<double>(i));
  state.SetItemsProcessed(state.iterations());
}
// Args: rotation prior (0/1), LK window (0 = default), pyramid levels (-1 = default), LK
// iterations (0 = default), LK epsilon in 1e-3 px (0 = default).
BENCHMARK(BM_FrontEndPerFrame)
    ->ArgNames({"prior", "window", "levels", "iter", "eps_mpx"})
    ->Args({0, 0, -1, 0, 0})   // defaults (window 15, 2 levels)
    ->Args({1, 0, -1, 0, 0})   // defaults with the gyro rotation prior
    ->Args({0, 21, -1, 0, 0})  // OpenCV's default window
    ->Args({0, 0, 3, 0, 0})    // one pyramid level more (the default until 2026-12)
    ->Args({0, 0, -1, 10, 0})  // fewer LK iterations
    ->Args({0, 0, -1, 0, 50})  // looser LK convergence
    // The development machine is shared: with --benchmark_repetitions the minimum over the
    // repetitions is the figure least disturbed by other processes.
    ->ComputeStatistics("min",
                        [](const std::vector<double>& v) {
                          return *std::min_element(v.begin(), v.end());
                        })
    ->Unit(benchmark::kMillisecond);

// --- Stages, with the front end's default parameters --------------------------------------

const FrontEndOptions kOptions;
cv::Size Window() { return {kOptions.window_size_px, kOptions.window_size_px}; }

std::vector<cv::Point2f> Corners(const cv::Mat& image) {
  std::vector<cv::Point2f> pts;
  cv::goodFeaturesToTrack(image, pts, 150, kOptions.quality_level, kOptions.min_distance_px,
                          cv::noArray(), kOptions.block_size_px);
  return pts;
}

void BM_Pyramid(benchmark::State& state) {
  cv::setNumThreads(1);
  const Sequence& seq = GetSequence();
  const cv::Size window = Window();
  std::vector<cv::Mat> pyr;
  for (auto _ : state) {
    cv::buildOpticalFlowPyramid(seq.images[1], pyr, window, kOptions.pyramid_levels, true,
                                cv::BORDER_REFLECT_101, cv::BORDER_CONSTANT, false);
    benchmark::DoNotOptimize(pyr.data());
  }
}
BENCHMARK(BM_Pyramid)->Unit(benchmark::kMicrosecond);

void BM_LucasKanade150(benchmark::State& state) {
  cv::setNumThreads(1);
  const Sequence& seq = GetSequence();
  const cv::Size window = Window();
  std::vector<cv::Mat> p0, p1;
  cv::buildOpticalFlowPyramid(seq.images[0], p0, window, kOptions.pyramid_levels);
  cv::buildOpticalFlowPyramid(seq.images[1], p1, window, kOptions.pyramid_levels);
  const std::vector<cv::Point2f> pts = Corners(seq.images[0]);
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS,
                                  kOptions.max_iterations, kOptions.epsilon_px);
  std::vector<cv::Point2f> out;
  std::vector<unsigned char> status;
  for (auto _ : state) {
    out = pts;
    cv::calcOpticalFlowPyrLK(p0, p1, pts, out, status, cv::noArray(), window,
                             kOptions.pyramid_levels, criteria, cv::OPTFLOW_USE_INITIAL_FLOW,
                             kOptions.min_eigen);
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["points"] = static_cast<double>(pts.size());
}
BENCHMARK(BM_LucasKanade150)->Unit(benchmark::kMicrosecond);

void BM_DetectFullImage(benchmark::State& state) {
  cv::setNumThreads(1);
  const Sequence& seq = GetSequence();
  for (auto _ : state) benchmark::DoNotOptimize(Corners(seq.images[0]).data());
}
BENCHMARK(BM_DetectFullImage)->Unit(benchmark::kMicrosecond);

void BM_GeometryEssentialAndHomography150(benchmark::State& state) {
  cv::setNumThreads(1);
  const Sequence& seq = GetSequence();
  const test::GroundScene scene(cv::Mat(10, 10, CV_8UC1), 0.25, seq.camera);
  std::vector<cv::Point2d> x0, x1;
  for (const cv::Point2f& p : Corners(seq.images[0])) {
    const Eigen::Vector2d uv1 =
        scene.Transfer(Eigen::Vector2d(p.x, p.y), seq.poses[0], seq.poses[1]);
    const Eigen::Vector3d r0 = seq.camera.Unproject(Eigen::Vector2d(p.x, p.y));
    const Eigen::Vector3d r1 = seq.camera.Unproject(uv1);
    x0.emplace_back(r0.x(), r0.y());
    x1.emplace_back(r1.x(), r1.y());
  }
  const double thr = kOptions.ransac_threshold_px / 400.0;
  std::vector<unsigned char> mask;
  for (auto _ : state) {
    benchmark::DoNotOptimize(cv::findEssentialMat(x0, x1, cv::Mat::eye(3, 3, CV_64F), cv::RANSAC,
                                                  kOptions.ransac_confidence, thr,
                                                  kOptions.ransac_max_iterations, mask));
    benchmark::DoNotOptimize(cv::findHomography(
        x0, x1, cv::RANSAC, thr, mask, kOptions.ransac_max_iterations, kOptions.ransac_confidence));
  }
}
BENCHMARK(BM_GeometryEssentialAndHomography150)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace vigil

BENCHMARK_MAIN();
