#include "vigil/eval/outage_metrics.h"

#include <gtest/gtest.h>

#include <cmath>

#include "vigil/core/error.h"
#include "vigil/core/error_test_util.h"
#include "vigil/core/units.h"
#include "vigil/pipeline/run.h"

namespace vigil {
namespace {

using test::MessageOf;

TEST(GpsOutages, ParseAndRefuseNamingTheKey) {
  const std::vector<GpsOutage> o = ParseGpsOutages("212:30,300.5:60", "run.gps_outages");
  ASSERT_EQ(o.size(), 2u);
  EXPECT_EQ(o[0].start_s, 212.0);
  EXPECT_EQ(o[0].length_s, 30.0);
  EXPECT_EQ(o[1].start_s, 300.5);
  EXPECT_EQ(o[1].length_s, 60.0);
  EXPECT_TRUE(ParseGpsOutages("", "k").empty());
  for (const char* bad : {"212", "212:", ":30", "a:30", "212:30,", "212:0", "-1:30", "212:-5",
                          "212:30,220:10", "300:10,200:10", "1e999:3"}) {
    const std::string e = MessageOf([&] { ParseGpsOutages(bad, "run.gps_outages"); });
    EXPECT_EQ(e.rfind("run.gps_outages: ", 0), 0u) << bad << " -> '" << e << "'";
  }
}

TEST(GpsOutages, MaskWindowsAreHalfOpenFromTheFirstImuSample) {
  const GpsOutageMask mask({{10.0, 5.0}, {20.0, 1.0}}, 1'000'000'000);
  EXPECT_EQ(mask.OutageAt(10'999'999'999), -1);
  EXPECT_EQ(mask.OutageAt(11'000'000'000), 0);
  EXPECT_EQ(mask.OutageAt(15'999'999'999), 0);
  EXPECT_EQ(mask.OutageAt(16'000'000'000), -1);
  EXPECT_EQ(mask.OutageAt(21'500'000'000), 1);
  EXPECT_EQ(mask.OutageAt(22'000'000'000), -1);
}

// The estimate drifts east at 1 m/s from the start of the outage; masked fixes sit on the true
// path (x north at 10 m/s) at whole seconds, estimate samples at 0.3 s: the errors are exact.
TEST(OutageEvaluator, ErrorAgainstMaskedFixesIsInterpolatedAndHorizontal) {
  const GpsOutageMask mask({{2.0, 4.0}, {50.0, 5.0}}, 0);
  OutageEvaluator eval(mask, Eigen::Vector3d(0, 0, 9.81));
  auto truth = [](double t) { return Eigen::Vector3d(10.0 * t, 0.0, -100.0); };
  auto estimate = [&](double t) {
    // east drift plus a vertical error, which must not count
    return Eigen::Vector3d(truth(t) + Eigen::Vector3d(0.0, std::max(0.0, t - 2.0), 7.0));
  };
  int next_fix = 0;
  for (int k = 0; k <= 30; ++k) {
    const double t = 0.3 * k;
    while (next_fix <= 9 && next_fix <= t) {
      GpsFix f;
      f.t_ns = FromSeconds(next_fix);
      f.p_N = truth(next_fix);
      if (const int o = mask.OutageAt(f.t_ns); o >= 0) eval.AddMaskedFix(o, f);
      ++next_fix;
    }
    eval.AddEstimate(FromSeconds(t), estimate(t));
  }
  const OutageMetrics m = eval.Result();
  ASSERT_EQ(m.e2d_max_m.size(), 2u);
  EXPECT_EQ(m.fixes_masked[0], 4);  // t = 2, 3, 4, 5
  EXPECT_EQ(m.fixes_compared[0], 4);
  EXPECT_NEAR(m.e2d_max_m[0], 3.0, 1e-9);
  EXPECT_NEAR(m.e2d_end_m[0], 3.0, 1e-9);
  EXPECT_EQ(m.fixes_masked[1], 0);
  EXPECT_TRUE(std::isnan(m.e2d_max_m[1]));
  EXPECT_TRUE(std::isnan(m.e2d_end_m[1]));
  EXPECT_EQ(m.start_s, (std::vector<double>{2.0, 50.0}));
  EXPECT_EQ(m.length_s, (std::vector<double>{4.0, 5.0}));
}

TEST(OnboardComparator, RmsOfHorizontalAndVerticalDifferences) {
  std::vector<TruthSample> onboard(11);
  for (int i = 0; i <= 10; ++i) {
    onboard[i].t_ns = FromSeconds(i);
    onboard[i].p_NB = Eigen::Vector3d(10.0 * i, 0.0, -50.0);
  }
  OnboardComparator c(onboard, Eigen::Vector3d(0, 0, 9.81));
  c.AddEstimate(FromSeconds(-1.0), Eigen::Vector3d::Zero());  // before the solution: skipped
  c.AddEstimate(FromSeconds(2.5), Eigen::Vector3d(25.0, 3.0, -46.0));  // 3 east, 4 down
  c.AddEstimate(FromSeconds(7.0), Eigen::Vector3d(70.0, 0.0, -50.0));  // agrees
  c.AddEstimate(FromSeconds(11.0), Eigen::Vector3d::Zero());           // after: skipped
  const OnboardComparison r = c.Result();
  EXPECT_EQ(r.samples, 2);
  EXPECT_NEAR(r.rms_h_m, std::sqrt(9.0 / 2.0), 1e-12);
  EXPECT_NEAR(r.rms_v_m, std::sqrt(16.0 / 2.0), 1e-12);
  EXPECT_TRUE(std::isnan(r.rms_yaw_deg));  // compared by position only
  const std::vector<TruthSample> none;
  EXPECT_TRUE(std::isnan(OnboardComparator(none, Eigen::Vector3d::UnitZ()).Result().rms_h_m));
}

// The heading about gravity: an estimate turned 3° to the right (NED, about +z down) of a
// solution that turns from 0° to 10° over the interval, interpolated between its samples; a
// pitch of the estimate changes nothing.
TEST(OnboardComparator, HeadingDifferenceAboutGravity) {
  std::vector<TruthSample> onboard(2);
  auto yawed = [](double deg) {  // q_BN of a body yawed by deg
    return Eigen::Quaterniond(Eigen::AngleAxisd(deg * kDegToRad, Eigen::Vector3d::UnitZ()))
        .conjugate();
  };
  onboard[0].t_ns = 0;
  onboard[0].q_BN = yawed(0.0);
  onboard[1].t_ns = FromSeconds(10.0);
  onboard[1].q_BN = yawed(10.0);
  OnboardComparator c(onboard, Eigen::Vector3d(0, 0, 9.81));
  const Eigen::Quaterniond pitch(Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitY()));
  c.AddEstimate(FromSeconds(5.0), Eigen::Vector3d::Zero(), yawed(8.0));             // +3°
  const Eigen::Quaterniond pitched = (yawed(2.0).conjugate() * pitch).conjugate();  // −3°
  c.AddEstimate(FromSeconds(5.0), Eigen::Vector3d::Zero(), pitched);
  const OnboardComparison r = c.Result();
  EXPECT_NEAR(r.mean_yaw_deg, 0.0, 1e-9);
  EXPECT_NEAR(r.rms_yaw_deg, 3.0, 1e-9);
}

// A simulated flight with GPS throughout and a 30 s outage: the masked fixes are neither fused
// nor seen by the gate, the error grows during the outage and is measured against them.
TEST(GpsOutages, MaskedOnASimulatedFlight) {
  Config config;
  config.sim.scenario = "straight_level";
  config.sim.trajectory.duration_s = 90.0;
  config.sim.gps.available_until_s = -1.0;  // the whole flight
  config.estimator.visual.mode = VisualMode::kNone;
  config.integrity.mode = IntegrityMode::kNone;
  config.run.gps_outages = "40:30";
  const RunRecord rec = RunScenario(config, 101);
  ASSERT_EQ(rec.outage.e2d_max_m.size(), 1u);
  const double rate = config.sim.gps.rate_hz;
  EXPECT_NEAR(rec.outage.fixes_masked[0], 30.0 * rate, 1.0);
  EXPECT_EQ(rec.outage.fixes_compared[0], rec.outage.fixes_masked[0]);
  for (const UpdateReport& u : rec.updates) {
    if (u.kind != MeasurementKind::kGpsPosition) continue;
    const double t = ToSeconds(u.t_ns);
    EXPECT_FALSE(t >= 40.0 && t < 70.0) << "a masked fix was fused at " << t << " s";
  }
  // Inertial only for 30 s with the simulator's biases: metres, not the GPS-aided decimetres.
  EXPECT_GT(rec.outage.e2d_max_m[0], 1.0);
  EXPECT_LE(rec.outage.e2d_end_m[0], rec.outage.e2d_max_m[0]);
  // The largest error is at (or near) the end of the outage, where the drift is largest.
  EXPECT_GT(rec.outage.e2d_end_m[0], 0.5 * rec.outage.e2d_max_m[0]);
  // The truth-based error at the end of the outage agrees with the error against the fix
  // (the fixes' own noise is 0.3 m per axis).
  double e2d_truth = NAN;
  for (const ErrorSample& e : rec.errors) {
    if (ToSeconds(e.t_ns) <= 69.8) e2d_truth = e.e2d_m;
  }
  EXPECT_NEAR(rec.outage.e2d_end_m[0], e2d_truth, 1.5 + 0.1 * e2d_truth);
  // GPS is back after the outage and the filter converges again.
  EXPECT_LT(rec.metrics.e2d_final_m, 2.0);
}

}  // namespace
}  // namespace vigil
