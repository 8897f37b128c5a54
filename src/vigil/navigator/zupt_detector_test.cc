// The Navigator's zero-velocity update (navigator/zupt_detector.h, estimator/zupt.h): consistent
// on a simulated IMU at rest, silent in the simulated straight flight.
#include "vigil/navigator/zupt_detector.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "vigil/core/chi2.h"
#include "vigil/core/error.h"
#include "vigil/core/random.h"
#include "vigil/core/so3.h"
#include "vigil/navigator/navigator.h"
#include "vigil/pipeline/config.h"
#include "vigil/pipeline/run.h"

namespace vigil {
namespace {

using Eigen::Vector3d;
using I = ErrorIndex;

class ZuptSink : public NavigatorSink {
 public:
  void OnUpdate(const UpdateReport& r) override {
    if (r.kind == MeasurementKind::kZupt) zupts.push_back(r);
  }
  std::vector<UpdateReport> zupts;
};

// A vehicle exactly at rest, tilted, with gyro and accelerometer biases, z-up world (EuRoC's),
// 200 Hz IMU with the EuRoC noise densities; static start, then the ZUPT at 10 Hz. The vehicle
// does not move at all, so the honest σ of its v = 0 is ~0 (1e-5 m/s): a larger σ would make
// the NIS small by construction. The angular-rate rows carry the gyro's real noise.
TEST(Zupt, StationaryImuUpdatesAreConsistent) {
  const Vector3d g_N(0.0, 0.0, -9.81);
  ImuNoise noise;
  noise.accel_noise_density = 2e-3;
  noise.gyro_noise_density = 1.7e-4;
  noise.accel_random_walk = 1e-5;  // the simulated biases are constant
  noise.gyro_random_walk = 1e-6;
  EstimatorOptions eo;
  eo.g_N = g_N;
  eo.visual.mode = VisualMode::kNone;
  NavigatorOptions no;
  no.zupt.velocity_sigma_mps = 1e-5;
  const double dt = 0.005;
  double nis_sum = 0.0, nees_sum = 0.0, nis_v = 0.0, nis_w = 0.0;
  int nis_dof = 0, runs = 0, zupts = 0, rejected = 0;
  for (std::uint64_t seed = 101; seed <= 120; ++seed) {
    Rng rng(seed);
    const Eigen::Quaterniond q_BN = ExpQ(Vector3d(0.05, -0.03, 0.8) + 0.02 * rng.NormalVector<3>());
    const Vector3d beta_w = 2e-3 * rng.NormalVector<3>();
    const Vector3d beta_a = Vector3d::Zero();  // static alignment cannot separate it from tilt
    ZuptSink sink;
    Navigator nav(no, eo, noise, std::nullopt, 0.7, &sink);
    for (int k = 0; k < 800; ++k) {  // 4 s
      ImuSample s;
      s.t_ns = FromSeconds(k * dt);
      s.a_B = q_BN * (-g_N) + beta_a +
              noise.accel_noise_density / std::sqrt(dt) * rng.NormalVector<3>();
      s.w_B = beta_w + noise.gyro_noise_density / std::sqrt(dt) * rng.NormalVector<3>();
      nav.Push(s);
    }
    nav.Flush();
    ASSERT_EQ(nav.init_source(), InitSource::kStatic);
    for (const UpdateReport& r : sink.zupts) {
      ++zupts;
      rejected += !r.accepted;
      if (ToSeconds(r.t_ns) < 1.0) continue;  // past the start's transient
      nis_sum += r.nis;
      nis_dof += r.dof;
      ASSERT_EQ(r.dof, 6);
      const Eigen::Matrix3d Sv = r.S.topLeftCorner(3, 3), Sw = r.S.bottomRightCorner(3, 3);
      const Vector3d rv = r.innovation.head(3), rw = r.innovation.tail(3);
      nis_v += rv.dot(Sv.ldlt().solve(rv));
      nis_w += rw.dot(Sw.ldlt().solve(rw));
    }
    // Final velocity and gyro-bias errors against their covariance.
    const Estimator& est = *nav.estimator();
    Eigen::Matrix<double, 6, 1> e;
    e << est.state().v_N(), est.state().beta_w - beta_w;
    Eigen::Matrix<double, 6, 6> P;
    const Matrix15d& C = est.CoreCovariance();
    P << C.block<3, 3>(I::kV, I::kV), C.block<3, 3>(I::kV, I::kBetaW),
        C.block<3, 3>(I::kBetaW, I::kV), C.block<3, 3>(I::kBetaW, I::kBetaW);
    nees_sum += e.dot(P.ldlt().solve(e));
    ++runs;
  }
  ASSERT_GT(zupts, 20 * 30);  // ~39 per 4 s run
  EXPECT_EQ(rejected, 0);
  const double nis = nis_sum / nis_dof;
  const double nis_lo = ChiSquareQuantile(0.005, nis_dof) / nis_dof;
  const double nis_hi = ChiSquareQuantile(0.995, nis_dof) / nis_dof;
  const double nees = nees_sum / runs;
  const double nees_lo = ChiSquareQuantile(0.005, 6.0 * runs) / runs;
  const double nees_hi = ChiSquareQuantile(0.995, 6.0 * runs) / runs;
  std::printf(
      "ZUPT NIS/dof %.3f in [%.3f, %.3f] (%d dof); final (v, β_ω) NEES %.2f in "
      "[%.2f, %.2f] over %d seeds\n",
      nis, nis_lo, nis_hi, nis_dof, nees, nees_lo, nees_hi, runs);
  std::printf("  marginal NIS/dof: velocity rows %.3f, rate rows %.3f\n", 2.0 * nis_v / nis_dof,
              2.0 * nis_w / nis_dof);
  EXPECT_GT(nis, nis_lo);
  EXPECT_LT(nis, nis_hi);
  EXPECT_GT(nees, nees_lo);
  EXPECT_LT(nees, nees_hi);
}

// A fixed-wing in steady straight flight has a quiet IMU; the GPS speed (first 30 s) and the
// camera's flow (afterwards) must keep the detector silent even with mode always, and the
// default (static_start) never arms after a start from GPS in flight.
TEST(Zupt, NeverFiresInTheStraightLevelFlight) {
  for (const ZuptMode mode : {ZuptMode::kAlways, ZuptMode::kStaticStart}) {
    Config c;
    c.sim.scenario = "straight_level";
    c.sim.trajectory.duration_s = 60.0;
    c.integrity.mode = IntegrityMode::kNone;
    c.navigator.zupt.mode = mode;
    const RunRecord rec = RunScenario(c, 109);
    EXPECT_EQ(rec.metrics.zupt_updates, 0) << ToString(mode);
    EXPECT_GT(rec.metrics.camera_frames, 0) << ToString(mode);
    EXPECT_EQ(rec.metrics.status_final, "ok") << ToString(mode);
    for (const UpdateReport& u : rec.updates) {
      EXPECT_NE(u.kind, MeasurementKind::kZupt) << ToString(mode);
    }
  }
}

TEST(Zupt, OptionsAreValidated) {
  ZuptOptions o;
  o.velocity_sigma_mps = 0.0;
  EXPECT_THROW(o.Validate("navigator.zupt"), InputError);
  o = ZuptOptions{};
  o.gate_probability = 1.5;
  EXPECT_THROW(o.Validate("navigator.zupt"), InputError);
}

}  // namespace
}  // namespace vigil
