// End-to-end check of the run report: build it from a synthetic run, render it with headless
// Chromium to a PNG, and check that the plots were actually drawn (ink spread down the page, the
// run's colours present). Skips visibly when Chromium is not installed.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>
#include <unistd.h>

#include "vigil/core/so3.h"
#include "vigil/core/units.h"
#include "vigil/eval/metrics.h"
#include "vigil/io/report_file.h"

namespace vigil {
namespace {

namespace fs = std::filesystem;

std::string FindOnPath(const std::string& program) {
  const char* path = std::getenv("PATH");
  if (path == nullptr) return {};
  std::stringstream dirs(path);
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    const fs::path candidate = fs::path(dir) / program;
    if (!dir.empty() && access(candidate.c_str(), X_OK) == 0) return candidate.string();
  }
  return {};
}

/// A fresh, empty directory under the system temp dir.
fs::path MakeTempDir(const std::string& stem) {
  std::string pattern = (fs::temp_directory_path() / (stem + "XXXXXX")).string();
  char* made = mkdtemp(pattern.data());
  if (made == nullptr) return {};
  return fs::path(made);
}

/// A zig-zag flight (NED) with GPS for 30 s, then a growing along-track error.
RunRecord ZigzagRun() {
  RunRecord r;
  r.label = "msckf, known landmarks";
  r.scenario = "zigzag_level";
  r.seed = 3;
  r.resolved_config_yaml = "scenario: zigzag_level\ngps:\n  denied_after_s: 30\n";
  const double duration_s = 120.0;
  const auto truth_at = [](double t) {
    TruthSample s;
    s.t_ns = FromSeconds(t);
    const double w = 2.0 * kPi / 24.0;  // one 300 m leg per 12 s at 25 m/s
    s.p_NB = Eigen::Vector3d(24.5 * t, 50.0 * std::sin(w * t), -150.0);
    s.v_N = Eigen::Vector3d(24.5, 50.0 * w * std::cos(w * t), 0.0);
    const double yaw = std::atan2(s.v_N.y(), s.v_N.x());
    s.q_BN = ExpQ(Eigen::Vector3d(0.0, 0.0, -yaw));
    s.beta_a = Eigen::Vector3d(0.5, -0.4, 0.4);
    s.beta_w = Eigen::Vector3d(0.04, -0.05, -0.05);
    return s;
  };
  for (int k = 0; k <= static_cast<int>(duration_s * 200.0); ++k) {
    r.truth.push_back(truth_at(k / 200.0));
  }
  for (int k = 0; k <= static_cast<int>(duration_s * 20.0); ++k) {
    const double t = k / 20.0;
    const TruthSample s = truth_at(t);
    const double lost = std::max(0.0, t - 30.0);
    const double sigma = 0.3 + 0.05 * lost;
    EstimateSample e;
    e.t_ns = s.t_ns;
    e.p_NB = s.p_NB +
             Eigen::Vector3d(0.002 * lost * lost + 0.3 * std::sin(t), 0.5 * std::sin(0.2 * t), 0.1);
    e.v_N = s.v_N + Eigen::Vector3d(0.004 * lost, 0.05 * std::cos(0.3 * t), 0.0);
    e.q_BN =
        ExpQ(Eigen::Vector3d(0.001, -0.002 * std::sin(0.1 * t), 0.0005 * lost / 10.0)) * s.q_BN;
    const double c = 1.0 - std::exp(-t / 8.0);
    e.beta_a = s.beta_a * c;
    e.beta_w = s.beta_w * c;
    e.P_p = Eigen::Vector3d(sigma * sigma, sigma * sigma, 0.3).asDiagonal();
    e.P_v_N = Eigen::Matrix3d::Identity() * std::pow(0.05 + 0.005 * lost, 2);
    e.P_theta = Eigen::Matrix3d::Identity() * 1e-5;
    e.sigma_beta_a = Eigen::Vector3d::Constant(0.5 * std::exp(-t / 15.0) + 0.02);
    e.sigma_beta_w = Eigen::Vector3d::Constant(0.05 * std::exp(-t / 15.0) + 0.002);
    r.estimate.push_back(e);
  }
  for (int k = 0; k < 150; ++k) {
    UpdateReport u;
    u.t_ns = FromSeconds(k * 0.2);
    u.kind = MeasurementKind::kGpsPosition;
    u.dof = 3;
    u.accepted = k % 40 != 20;
    u.nis = u.accepted ? 0.5 + 4.0 * std::fabs(std::sin(0.7 * k)) : 60.0;
    r.updates.push_back(u);
  }
  r.metrics = ComputeMetrics(r.truth, r.estimate, r.updates, r.g_N, 30.0);
  return r;
}

TEST(ReportRender, ChromiumDrawsThePlots) {
  const std::string chromium = FindOnPath("chromium");
  if (chromium.empty()) GTEST_SKIP() << "chromium not installed: run scripts/setup.sh";

  const fs::path dir = MakeTempDir("vigil_report_render_");
  ASSERT_FALSE(dir.empty());
  const fs::path profile = dir / "profile";
  fs::create_directory(profile);
  const fs::path html = dir / "report.html";
  const fs::path png = dir / "report.png";
  ReportOptions options;
  options.title = "zigzag_level: render test";
  options.reference_drift_pct = PaperDriftPct("zigzag_level");
  WriteReport({ZigzagRun()}, options, html.string());

  const std::string command =
      "timeout 60 '" + chromium +
      "' --headless --no-sandbox --disable-gpu --disable-quic --no-first-run"
      " --disable-background-networking --disable-component-update --disable-sync"
      " --user-data-dir='" +
      profile.string() + "' --window-size=1280,4000 --screenshot='" + png.string() + "' 'file://" +
      html.string() + "' > '" + (dir / "chromium.log").string() + "' 2>&1";
  const int status = std::system(command.c_str());
  ASSERT_TRUE(fs::exists(png)) << "chromium exit status " << status << "; log in " << dir;

  const cv::Mat image = cv::imread(png.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty());
  EXPECT_EQ(image.cols, 1280);
  EXPECT_EQ(image.rows, 4000);

  // Ink: pixels clearly darker than white, counted per horizontal strip of 400 px. The eight
  // figures fill roughly the first 3400 px, so every strip down to there must hold ink.
  const int strip = 400;
  std::vector<double> ink_fraction(image.rows / strip, 0.0);
  std::map<int, int> colours;  // 4-bit-per-channel colour -> pixel count
  long ink_total = 0;
  for (int y = 0; y < image.rows; ++y) {
    for (int x = 0; x < image.cols; ++x) {
      const cv::Vec3b& bgr = image.at<cv::Vec3b>(y, x);
      if (bgr[0] + bgr[1] + bgr[2] < 3 * 235) {
        ink_fraction[y / strip] += 1.0;
        ++ink_total;
      }
      ++colours[(bgr[2] >> 4) << 8 | (bgr[1] >> 4) << 4 | (bgr[0] >> 4)];
    }
  }
  for (double& f : ink_fraction) f /= static_cast<double>(strip) * image.cols;
  for (int s = 0; s < 8; ++s) {
    EXPECT_GT(ink_fraction[s], 0.01) << "strip " << s << " (y " << s * strip << "…) is blank";
  }
  EXPECT_GT(static_cast<double>(ink_total) / (image.rows * image.cols), 0.03);

  int distinct = 0;
  for (const auto& [colour, count] : colours) distinct += count >= 200;
  EXPECT_GE(distinct, 8);
  // The run's colour (#0072B2) and the GPS-rejected red (#D00000) are drawn.
  const auto near = [&](int r, int g, int b) {
    int n = 0;
    for (int y = 0; y < image.rows; ++y) {
      for (int x = 0; x < image.cols; ++x) {
        const cv::Vec3b& p = image.at<cv::Vec3b>(y, x);
        n += std::abs(p[2] - r) + std::abs(p[1] - g) + std::abs(p[0] - b) < 60;
      }
    }
    return n;
  };
  EXPECT_GT(near(0x00, 0x72, 0xB2), 2000);
  EXPECT_GT(near(0xD0, 0x00, 0x00), 50);

  if (!HasFailure()) fs::remove_all(dir);  // kept for inspection when a check failed
}

}  // namespace
}  // namespace vigil
