// The front end on real pixels: the 95 frames of EuRoC V1_01 cam0 in /work/shared/data (skipped
// when absent), with and without a gyro rotation prior integrated from imu0.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <opencv2/imgcodecs.hpp>

#include "vigil/frontend/klt_tracker.h"
#include "vigil/frontend/track_stats.h"
#include "vigil/io/camera_yaml.h"
#include "vigil/io/csv.h"

namespace vigil {
namespace {

std::string Mav0Dir() { return std::string(VIGIL_SHARED_DATA_DIR) + "/euroc_v101_micro/mav0"; }

struct GyroSample {
  TimeNs t_ns;
  Eigen::Vector3d w_B;
};

std::vector<GyroSample> ReadGyro() {
  const Table t = Table::Read(Mav0Dir() + "/imu0/data.csv", {Separator::kComma, 7});
  std::vector<GyroSample> out;
  out.reserve(t.rows());
  for (std::size_t r = 0; r < t.rows(); ++r) {
    out.push_back({t.Int64(r, 0), Eigen::Vector3d(t.Double(r, 1), t.Double(r, 2), t.Double(r, 3))});
  }
  return out;
}

/// R_B1B0 from the gyro between t0 and t1: R_NB1 = R_NB0 Π Exp(ω Δt), so R_B1B0 = (Π Exp(ω Δt))ᵀ.
Eigen::Matrix3d GyroRotation(const std::vector<GyroSample>& gyro, TimeNs t0, TimeNs t1) {
  Eigen::Matrix3d R_B0B1 = Eigen::Matrix3d::Identity();
  for (std::size_t i = 0; i + 1 < gyro.size(); ++i) {
    const TimeNs a = std::max(t0, gyro[i].t_ns);
    const TimeNs b = std::min(t1, gyro[i + 1].t_ns);
    if (b <= a) continue;
    const Eigen::Vector3d phi = gyro[i].w_B * ToSeconds(b - a);
    R_B0B1 = R_B0B1 * Eigen::AngleAxisd(phi.norm(), phi.normalized()).toRotationMatrix();
  }
  return R_B0B1.transpose();
}

TEST(KltFrontEndEuroc, TracksThroughAllFramesWithHighInlierRatio) {
  if (!std::filesystem::exists(Mav0Dir() + "/cam0/data.csv")) {
    GTEST_SKIP() << "EuRoC snippet not found at " << Mav0Dir()
                 << " (see /work/shared/data/README.md)";
  }
  const Camera camera(ReadEurocCameraYaml(Mav0Dir() + "/cam0/sensor.yaml"));
  const Table list = Table::Read(Mav0Dir() + "/cam0/data.csv", {Separator::kComma, 2});
  ASSERT_EQ(list.rows(), 95u);
  const std::vector<GyroSample> gyro = ReadGyro();
  std::vector<cv::Mat> images;
  std::vector<TimeNs> times;
  for (std::size_t r = 0; r < list.rows(); ++r) {
    times.push_back(list.Int64(r, 0));
    images.push_back(cv::imread(Mav0Dir() + "/cam0/data/" + list.Text(r, 1), cv::IMREAD_GRAYSCALE));
    ASSERT_FALSE(images.back().empty()) << list.Where(r);
  }

  for (bool use_prior : {false, true}) {
    KltFrontEnd fe(FrontEndOptions{}, camera);
    std::vector<double> inlier_ratio;
    std::size_t features = 0;
    for (std::size_t k = 0; k < images.size(); ++k) {
      std::optional<Eigen::Matrix3d> prior;
      if (use_prior && k > 0) {
        // math: R_C1C0 = R_CB R_B1B0 R_CBᵀ (klt_tracker.h)
        prior =
            camera.R_CB() * GyroRotation(gyro, times[k - 1], times[k]) * camera.R_CB().transpose();
      }
      const CameraFrame frame = fe.Process(times[k], images[k], prior);
      features += frame.features.size();
      EXPECT_GE(frame.features.size(), 100u) << "frame " << k;
      const FrameReport& r = fe.last_report();
      if (k == 0) continue;
      EXPECT_TRUE(r.geometry == GeometryCheck::kEssential || r.geometry == GeometryCheck::kPlanar ||
                  r.geometry == GeometryCheck::kHomography)
          << "frame " << k;
      inlier_ratio.push_back(static_cast<double>(r.geometry_inliers) / r.geometry_tested);
    }
    const TrackLengthDistribution d = SummariseTrackLengths(fe.TrackLengthHistogram(true));
    std::vector<double> sorted = inlier_ratio;
    std::sort(sorted.begin(), sorted.end());
    const TrackStats& s = fe.stats();
    std::cout << "[ metric ] EuRoC V1_01 95 frames, prior " << use_prior << ": "
              << static_cast<double>(features) / images.size() << " features/frame; inlier ratio "
              << "median " << sorted[sorted.size() / 2] << " min " << sorted.front()
              << "; ended lost " << s.Ended(TrackEnd::kLost) << " fb "
              << s.Ended(TrackEnd::kForwardBackward) << " border " << s.Ended(TrackEnd::kBorder)
              << " ransac " << s.Ended(TrackEnd::kRansac) << "\n"
              << TrackLengthMarkdown(d);
    EXPECT_GT(d.median, 10);
    EXPECT_GE(sorted[sorted.size() / 2], 0.9);
    EXPECT_GE(sorted.front(), 0.75);
  }
}

}  // namespace
}  // namespace vigil
