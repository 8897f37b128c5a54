#include "vigil/eval/metrics.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>

#include "vigil/core/chi2.h"
#include "vigil/core/error.h"
#include "vigil/core/random.h"
#include "vigil/core/so3.h"

namespace vigil {
namespace {

Eigen::Vector3d GravityNed() { return {0.0, 0.0, 9.81}; }
Eigen::Vector3d GravityZUp() { return {0.0, 0.0, -9.81}; }

/// Truth flying at 25 m/s along `dir_N` (unit, horizontal) while moving vertically at `climb`
/// m/s, sampled every `dt_s` seconds for `duration_s`.
std::vector<TruthSample> StraightTruth(const Eigen::Vector3d& dir_N, const Eigen::Vector3d& climb,
                                       double dt_s, double duration_s) {
  std::vector<TruthSample> truth;
  const int n = static_cast<int>(std::lround(duration_s / dt_s));
  for (int k = 0; k <= n; ++k) {
    const double t = k * dt_s;
    TruthSample s;
    s.t_ns = FromSeconds(t);
    s.p_NB = Eigen::Vector3d(10.0, -20.0, -150.0) + 25.0 * t * dir_N + t * climb;
    s.v_N = 25.0 * dir_N + climb;
    s.q_BN = ExpQ(Eigen::Vector3d(0.0, 0.0, 0.3));
    truth.push_back(s);
  }
  return truth;
}

/// Estimates at the truth samples, offset by a constant position error.
std::vector<EstimateSample> OffsetEstimate(const std::vector<TruthSample>& truth,
                                           const Eigen::Vector3d& err_p_N) {
  std::vector<EstimateSample> est;
  for (const TruthSample& s : truth) {
    EstimateSample e;
    e.t_ns = s.t_ns;
    e.p_NB = s.p_NB + err_p_N;
    e.v_N = s.v_N;
    e.q_BN = s.q_BN;
    e.P_p = Eigen::Matrix3d::Identity();
    e.P_theta = Eigen::Matrix3d::Identity() * 1e-4;
    e.P_v_N = Eigen::Matrix3d::Identity() * 0.01;
    est.push_back(e);
  }
  return est;
}

TEST(Metrics, ConstantOffsetGivesExactE2dDriftAndAte) {
  // North at 25 m/s, descending 1.25 m/s (vertical motion is not path length): d(100 s) = 2500 m.
  const auto truth = StraightTruth({1, 0, 0}, {0, 0, 1.25}, 1.0, 100.0);
  const auto est = OffsetEstimate(truth, {3.0, 4.0, 7.0});
  const Metrics m = ComputeMetrics(truth, est, {}, GravityNed(), std::nan(""));
  EXPECT_NEAR(m.flight_s, 100.0, 1e-12);
  EXPECT_NEAR(m.distance_m, 2500.0, 1e-9);
  EXPECT_NEAR(m.e2d_final_m, 5.0, 1e-9);
  EXPECT_NEAR(m.e2d_max_m, 5.0, 1e-9);
  EXPECT_NEAR(m.e3d_final_m, std::sqrt(74.0), 1e-9);
  EXPECT_NEAR(m.drift_pct_final, 100.0 * 5.0 / 2500.0, 1e-12);
  EXPECT_NEAR(m.ate_m, std::sqrt(74.0), 1e-9);
  EXPECT_NEAR(m.rpe_100m_m, 0.0, 1e-9);  // a constant error does not grow
  EXPECT_TRUE(std::isnan(m.drift_pct_from_gps_loss));
  EXPECT_TRUE(std::isnan(m.gps_loss_t_s));

  const auto errors = ComputeErrors(truth, est, GravityNed());
  ASSERT_EQ(errors.size(), truth.size());
  EXPECT_TRUE(std::isnan(errors.front().drift_pct));  // d = 0 at the start
  EXPECT_NEAR(errors[40].d_m, 1000.0, 1e-9);
  EXPECT_NEAR(errors[40].drift_pct, 0.5, 1e-12);
}

TEST(Metrics, RpeMeasuresErrorGrowthPer100m) {
  // East error growing by 1 m per 100 m flown: every pair 100 m apart differs by exactly 1 m.
  const auto truth = StraightTruth({1, 0, 0}, {0, 0, 0}, 1.0, 100.0);
  auto est = OffsetEstimate(truth, Eigen::Vector3d::Zero());
  for (std::size_t k = 0; k < est.size(); ++k) est[k].p_NB.y() += 0.01 * 25.0 * k;
  const Metrics m = ComputeMetrics(truth, est, {}, GravityNed(), std::nan(""));
  EXPECT_NEAR(m.rpe_100m_m, 1.0, 1e-9);
  EXPECT_NEAR(m.drift_pct_final, 1.0, 1e-9);
  // The mean square of 0.25 k over k = 0..100.
  double sum_sq = 0.0;
  for (int k = 0; k <= 100; ++k) sum_sq += (0.25 * k) * (0.25 * k);
  EXPECT_NEAR(m.ate_m, std::sqrt(sum_sq / 101.0), 1e-9);
}

TEST(Metrics, HorizontalIsPerpendicularToGravityInNedAndZUp) {
  // z-up world: flying along x, climbing along +z. Vertical error and climb are not horizontal.
  const auto truth = StraightTruth({1, 0, 0}, {0, 0, 2.0}, 0.5, 40.0);
  const auto est = OffsetEstimate(truth, {3.0, 4.0, 7.0});
  for (const Eigen::Vector3d& g : {GravityNed(), GravityZUp()}) {
    const Metrics m = ComputeMetrics(truth, est, {}, g, std::nan(""));
    EXPECT_NEAR(m.distance_m, 1000.0, 1e-9);
    EXPECT_NEAR(m.e2d_final_m, 5.0, 1e-9);
    EXPECT_NEAR(m.drift_pct_final, 0.5, 1e-12);
  }
  // A tilted gravity direction: the horizontal part is orthogonal to it, whatever its sign.
  const Eigen::Vector3d g_tilted(1.0, 0.0, 1.0);
  const Eigen::Vector3d h = HorizontalPart(Eigen::Vector3d(1.0, 2.0, 3.0), g_tilted);
  EXPECT_NEAR(h.dot(g_tilted), 0.0, 1e-12);
  EXPECT_NEAR((h - Eigen::Vector3d(-1.0, 2.0, 1.0)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((HorizontalPart(Eigen::Vector3d(1.0, 2.0, 3.0), -g_tilted) - h).norm(), 0.0, 1e-12);
}

TEST(Metrics, TruthIsInterpolatedAtOffGridTimes) {
  // Truth at 1 Hz turning at a constant yaw rate with linear position and velocity; estimates at
  // off-grid instants equal to the exact truth there must have zero error.
  const double yaw_rate = 0.2;  // rad/s
  const auto truth_at = [&](double t) {
    TruthSample s;
    s.t_ns = FromSeconds(t);
    s.p_NB = Eigen::Vector3d(3.0 * t, -2.0 * t, -100.0 + 0.5 * t);
    s.v_N = Eigen::Vector3d(1.0 + 0.1 * t, 2.0, -0.3 * t);
    s.q_BN = ExpQ(Eigen::Vector3d(0.0, 0.0, -yaw_rate * t)) * ExpQ(Eigen::Vector3d(0.1, 0, 0));
    return s;
  };
  std::vector<TruthSample> truth;
  for (int k = 0; k <= 10; ++k) truth.push_back(truth_at(k));
  std::vector<EstimateSample> est;
  for (double t : {-0.5, 0.25, 3.7, 9.999, 10.0, 10.5}) {
    const TruthSample s = truth_at(t);
    EstimateSample e;
    e.t_ns = s.t_ns;
    e.p_NB = s.p_NB;
    e.v_N = s.v_N;
    e.q_BN = s.q_BN;
    e.P_p = e.P_theta = e.P_v_N = Eigen::Matrix3d::Identity();
    est.push_back(e);
  }
  const auto errors = ComputeErrors(truth, est, GravityNed());
  ASSERT_EQ(errors.size(), 4u);  // -0.5 s and 10.5 s lie outside the truth
  EXPECT_EQ(errors[0].t_ns, FromSeconds(0.25));
  EXPECT_EQ(errors[3].t_ns, FromSeconds(10.0));
  for (const ErrorSample& e : errors) {
    EXPECT_LT(e.err_p_N.norm(), 1e-9);
    EXPECT_LT(e.err_v_N.norm(), 1e-9);
    EXPECT_LT(e.err_theta_B.norm(), 1e-9);  // a constant-rate rotation is exactly a slerp
  }
  EXPECT_NEAR(errors[1].d_m, 3.7 * std::sqrt(13.0), 1e-9);
  // Asked directly outside the user's truth span (or of an empty truth): InputError, no abort.
  EXPECT_THROW(InterpolateTruth(truth, FromSeconds(10.5)), InputError);
  EXPECT_THROW(InterpolateTruth(truth, FromSeconds(-0.5)), InputError);
  EXPECT_THROW(InterpolateTruth({}, 0), InputError);
}

TEST(Metrics, NeesEqualsHandComputedValue) {
  TruthSample s;
  s.t_ns = 0;
  s.q_BN = ExpQ(Eigen::Vector3d(0.2, -0.1, 1.0));
  const std::vector<TruthSample> truth{s};
  const Eigen::Vector3d dtheta(0.01, -0.02, 0.03);
  EstimateSample e;
  e.t_ns = 0;
  e.p_NB = Eigen::Vector3d(1.0, 1.0, 1.0);
  e.q_BN = ExpQ(-dtheta) * s.q_BN;  // R_true = Exp(δθ) R̂
  e.P_p << 2, 1, 0, 1, 2, 0, 0, 0, 1;
  e.P_theta = Eigen::Vector3d(1e-4, 4e-4, 9e-4).asDiagonal();
  e.P_v_N = Eigen::Vector3d(0.04, 0.09, 0.16).asDiagonal();

  auto errors = ComputeErrors(truth, {e}, GravityNed());
  ASSERT_EQ(errors.size(), 1u);
  // [1 1 1] [[2 1 0][1 2 0][0 0 1]]⁻¹ [1 1 1]ᵀ = (2 - 1 - 1 + 2)/3 + 1 = 5/3.
  EXPECT_NEAR(errors[0].nees_pos, 5.0 / 3.0, 1e-12);
  EXPECT_NEAR((errors[0].err_theta_B - dtheta).norm(), 0.0, 1e-12);
  EXPECT_NEAR(errors[0].nees_att, 3.0, 1e-9);
  EXPECT_NEAR((errors[0].sigma_v_N - Eigen::Vector3d(0.2, 0.3, 0.4)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((errors[0].sigma_theta_B - Eigen::Vector3d(0.01, 0.02, 0.03)).norm(), 0.0, 1e-15);

  e.P_p << 1, 1, 0, 1, 1, 0, 0, 0, 1;  // singular
  errors = ComputeErrors(truth, {e}, GravityNed());
  EXPECT_TRUE(std::isnan(errors[0].nees_pos));
  EXPECT_TRUE(std::isfinite(errors[0].nees_att));

  e.has_covariance = false;
  errors = ComputeErrors(truth, {e}, GravityNed());
  EXPECT_TRUE(std::isnan(errors[0].nees_pos));
  EXPECT_TRUE(std::isnan(errors[0].nees_att));
  EXPECT_TRUE(std::isnan(errors[0].sigma_p_N.x()));
  const Metrics m = ComputeMetrics(truth, {e}, {}, GravityNed(), std::nan(""));
  EXPECT_TRUE(std::isnan(m.nees_pos_mean));
  EXPECT_TRUE(std::isnan(m.nees_att_mean));
}

TEST(Metrics, MeanNeesOfCorrectCovarianceIsInsideChiSquareBounds) {
  // Estimates = truth + errors drawn from the stated covariance: the mean of N independent
  // 3-dof NEES values must lie inside the two-sided bounds of the mean of N χ²(3). The test's
  // false-alarm level is alpha = 1e-3 (±3.3σ of the mean), not the 5 % of a benchmark table: at
  // 5 % one seed in twenty fails a correct implementation (this seed's position mean is at -2.7σ;
  // over seeds 0..199 the mean of means is 2.997, checked when the test was written).
  Rng rng(20240611);
  Eigen::Matrix3d P_p;
  P_p << 4.0, 1.2, -0.5, 1.2, 2.0, 0.3, -0.5, 0.3, 9.0;
  Eigen::Matrix3d P_theta;
  P_theta << 1e-4, 2e-5, 0, 2e-5, 3e-4, -1e-5, 0, -1e-5, 5e-5;
  const Eigen::Matrix3d L_p = P_p.llt().matrixL();
  const Eigen::Matrix3d L_theta = P_theta.llt().matrixL();
  const int n = 2000;
  std::vector<TruthSample> truth;
  std::vector<EstimateSample> est;
  for (int k = 0; k < n; ++k) {
    TruthSample s;
    s.t_ns = static_cast<TimeNs>(k) * 50'000'000;
    s.p_NB = Eigen::Vector3d(25.0 * 0.05 * k, 0.0, -150.0);
    s.q_BN = ExpQ(Eigen::Vector3d(0.0, 0.0, 0.001 * k));
    truth.push_back(s);
    EstimateSample e;
    e.t_ns = s.t_ns;
    e.p_NB = s.p_NB + L_p * rng.NormalVector<3>();
    e.q_BN = ExpQ(-(L_theta * rng.NormalVector<3>())) * s.q_BN;
    e.P_p = P_p;
    e.P_theta = P_theta;
    e.P_v_N = Eigen::Matrix3d::Identity();
    est.push_back(e);
  }
  const Metrics m = ComputeMetrics(truth, est, {}, GravityNed(), std::nan(""));
  const ChiSquareBounds b = MeanChiSquareBounds(3.0, n, 1e-3);
  EXPECT_GT(m.nees_pos_mean, b.lower);
  EXPECT_LT(m.nees_pos_mean, b.upper);
  EXPECT_GT(m.nees_att_mean, b.lower);
  EXPECT_LT(m.nees_att_mean, b.upper);
  // An overconfident filter (covariance 4x too small) must fall outside.
  for (auto& e : est) e.P_p /= 4.0;
  EXPECT_GT(ComputeMetrics(truth, est, {}, GravityNed(), std::nan("")).nees_pos_mean, b.upper);
}

TEST(Metrics, DriftFromGpsLossCountsPathSinceTheLoss) {
  const auto truth = StraightTruth({0, 1, 0}, {0, 0, 0}, 1.0, 100.0);
  const auto est = OffsetEstimate(truth, {3.0, 4.0, 0.0});
  Metrics m = ComputeMetrics(truth, est, {}, GravityNed(), 30.0);
  EXPECT_DOUBLE_EQ(m.gps_loss_t_s, 30.0);
  EXPECT_NEAR(m.drift_pct_from_gps_loss, 100.0 * 5.0 / (2500.0 - 750.0), 1e-12);
  m = ComputeMetrics(truth, est, {}, GravityNed(), 30.5);  // between truth samples
  EXPECT_NEAR(m.drift_pct_from_gps_loss, 100.0 * 5.0 / (2500.0 - 762.5), 1e-12);
  m = ComputeMetrics(truth, est, {}, GravityNed(), 100.0);  // lost at the very end
  EXPECT_TRUE(std::isnan(m.drift_pct_from_gps_loss));
}

TEST(Metrics, CountsGpsFixesAndAveragesAcceptedNis) {
  const auto truth = StraightTruth({1, 0, 0}, {0, 0, 0}, 1.0, 10.0);
  const auto est = OffsetEstimate(truth, Eigen::Vector3d::Zero());
  std::vector<UpdateReport> updates;
  const auto add = [&](MeasurementKind kind, double nis, bool accepted) {
    UpdateReport u;
    u.kind = kind;
    u.nis = nis;
    u.dof = 3;
    u.accepted = accepted;
    updates.push_back(u);
  };
  add(MeasurementKind::kGpsPosition, 2.0, true);
  add(MeasurementKind::kGpsPosition, 4.0, true);
  add(MeasurementKind::kGpsPosition, 90.0, false);
  add(MeasurementKind::kCamera, 50.0, true);
  add(MeasurementKind::kGpsVelocity, 7.0, true);
  const Metrics m = ComputeMetrics(truth, est, updates, GravityNed(), std::nan(""));
  EXPECT_EQ(m.gps_fixes_accepted, 2);
  EXPECT_EQ(m.gps_fixes_rejected, 1);
  EXPECT_DOUBLE_EQ(m.nis_gps_mean, 3.0);
  EXPECT_TRUE(std::isnan(ComputeMetrics(truth, est, {}, GravityNed(), std::nan("")).nis_gps_mean));
}

TEST(Metrics, NoTruthGivesNaNAccuracyAndNoErrors) {
  const auto truth = StraightTruth({1, 0, 0}, {0, 0, 0}, 1.0, 10.0);
  const auto est = OffsetEstimate(truth, Eigen::Vector3d::Zero());
  EXPECT_TRUE(ComputeErrors({}, est, GravityNed()).empty());
  const Metrics m = ComputeMetrics({}, est, {}, GravityNed(), std::nan(""));
  EXPECT_NEAR(m.flight_s, 10.0, 1e-12);
  EXPECT_TRUE(std::isnan(m.drift_pct_final));
  EXPECT_TRUE(std::isnan(m.ate_m));
  EXPECT_TRUE(std::isnan(m.distance_m));
}

TEST(Metrics, RejectsUnorderedTruthAndZeroGravity) {
  auto truth = StraightTruth({1, 0, 0}, {0, 0, 0}, 1.0, 10.0);
  const auto est = OffsetEstimate(truth, Eigen::Vector3d::Zero());
  EXPECT_THROW(ComputeErrors(truth, est, Eigen::Vector3d::Zero()), InputError);
  std::swap(truth[3], truth[4]);
  EXPECT_THROW(ComputeErrors(truth, est, GravityNed()), InputError);
}

TEST(Metrics, SummarizeDriftGivesMeanMedianWorst) {
  DriftSummary s = SummarizeDrift({0.5, 1.5, 0.2, 0.9});
  EXPECT_EQ(s.runs, 4);
  EXPECT_EQ(s.non_finite, 0);
  EXPECT_DOUBLE_EQ(s.mean, 0.775);
  EXPECT_DOUBLE_EQ(s.median, 0.7);
  EXPECT_DOUBLE_EQ(s.worst, 1.5);
  s = SummarizeDrift({0.5, std::nan(""), 0.2});
  EXPECT_EQ(s.runs, 3);
  EXPECT_EQ(s.non_finite, 1);
  EXPECT_DOUBLE_EQ(s.median, 0.35);
  EXPECT_DOUBLE_EQ(s.worst, 0.5);
  s = SummarizeDrift({});
  EXPECT_EQ(s.runs, 0);
  EXPECT_TRUE(std::isnan(s.mean));
}

TEST(Metrics, MonteCarloNeesAveragesRunsOverTheCommonPrefix) {
  const auto run = [](double nees, std::size_t n) {
    std::vector<ErrorSample> r(n);
    for (std::size_t k = 0; k < n; ++k) {
      r[k].t_ns = static_cast<TimeNs>(k) * 500'000'000 + 7;
      r[k].nees_pos = nees;
      r[k].nees_att = 2.0 * nees;
    }
    return r;
  };
  std::vector<std::vector<ErrorSample>> runs{run(2.0, 5), run(4.0, 4)};
  runs[1][2].nees_att = std::nan("");
  const McNees mc = MonteCarloNees(runs);
  ASSERT_EQ(mc.t_s.size(), 4u);
  EXPECT_DOUBLE_EQ(mc.t_s[3], 1.5);
  const ChiSquareBounds b = MeanChiSquareBounds(3.0, 2);
  EXPECT_DOUBLE_EQ(mc.lower, b.lower);
  EXPECT_DOUBLE_EQ(mc.upper, b.upper);
  for (double v : mc.nees_pos_mean) EXPECT_DOUBLE_EQ(v, 3.0);
  EXPECT_TRUE(std::isnan(mc.nees_att_mean[2]));
  EXPECT_DOUBLE_EQ(mc.nees_att_mean[0], 6.0);
  EXPECT_DOUBLE_EQ(mc.grand_mean_pos, 3.0);
  EXPECT_DOUBLE_EQ(mc.grand_mean_att, 6.0);
  EXPECT_DOUBLE_EQ(mc.fraction_pos_inside, 3.0 >= b.lower && 3.0 <= b.upper ? 1.0 : 0.0);
  EXPECT_DOUBLE_EQ(mc.fraction_att_inside, 6.0 >= b.lower && 6.0 <= b.upper ? 1.0 : 0.0);
  EXPECT_TRUE(MonteCarloNees({}).t_s.empty());
}

}  // namespace
}  // namespace vigil
