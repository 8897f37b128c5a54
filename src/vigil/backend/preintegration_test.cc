// IMU preintegration (preintegration.h): exact against the filter's own nominal steps, its bias
// Jacobians against integrating again with other biases, its covariance against Monte Carlo
// draws of the sensor noise, the factor's autodiff Jacobian against numerical differentiation on
// the manifold, and the input it refuses.
#include "vigil/backend/preintegration.h"

#include <gtest/gtest.h>

#include <ceres/autodiff_cost_function.h>
#include <ceres/autodiff_manifold.h>
#include <ceres/gradient_checker.h>
#include <cmath>

#include "vigil/backend/factors.h"
#include "vigil/core/chi2.h"
#include "vigil/core/error.h"
#include "vigil/core/random.h"
#include "vigil/core/so3.h"
#include "vigil/estimator/propagation.h"
#include "vigil/pipeline/config.h"
#include "vigil/sim/simulator.h"

namespace vigil {
namespace {

using backend_detail::LeftQuaternionPlus;
using backend_detail::PreintegratedImuResidual;
using backend_detail::StatePriorResidual;
using Eigen::Quaterniond;
using Eigen::Vector3d;
using Vector9d = Eigen::Matrix<double, 9, 1>;

/// A 20 s zigzag flight (banked turns: every term of the step is exercised).
Dataset Zigzag(std::uint64_t seed, bool noise) {
  Config config;
  config.sim.scenario = "zigzag_level";
  config.sim.trajectory.duration_s = 20.0;
  if (!noise) config.sim.imu.noise = ImuNoise{0.0, 0.0, 0.0, 0.0};
  return Simulate(config.sim, seed);
}

/// The residual [δφ, δv, δp] of `pre` between states (p, q, v) i and j with biases b (no
/// whitening).
Vector9d Residual(const ImuPreintegration& pre, const Vector3d& g_N, const NominalState& i,
                  const NominalState& j, const Eigen::Matrix<double, 6, 1>& b) {
  PreintegratedImuResidual f{pre, g_N, Eigen::Matrix<double, 9, 9>::Identity()};
  const Vector3d vi = i.v_N(), vj = j.v_N();
  Vector9d r;
  f(i.p_NB.data(), i.q_BN.coeffs().data(), vi.data(), b.data(), j.p_NB.data(),
    j.q_BN.coeffs().data(), vj.data(), r.data());
  return r;
}

NominalState StateAt(const TruthSample& t) {
  NominalState x;
  x.t_ns = t.t_ns;
  x.p_NB = t.p_NB;
  x.q_BN = t.q_BN;
  x.v_B = t.q_BN * t.v_N;
  x.beta_a = t.beta_a;
  x.beta_w = t.beta_w;
  return x;
}

TEST(Preintegration, IsTheFiltersNominalStepsExactly) {
  const Dataset data = Zigzag(3, true);
  const std::size_t i0 = 1000, i1 = 1800;  // 4 s, through a corner
  // The interval's ends between samples: the input interpolated there.
  const TimeNs t_i = data.imu[i0].t_ns + 1'234'567, t_j = data.imu[i1].t_ns + 2'000'001;
  const Vector3d ba(0.05, -0.03, 0.02), bw(0.002, -0.001, 0.003);
  const ImuPreintegration pre = Preintegrate(data.imu, t_i, t_j, ba, bw, ImuNoise{});
  // The filter's steps over the same input from an arbitrary state.
  NominalState x;
  x.t_ns = t_i;
  x.p_NB = Vector3d(10.0, -20.0, -300.0);
  x.q_BN = ExpQ(Vector3d(0.1, -0.2, 1.3));
  x.v_B = Vector3d(25.0, 0.5, -0.3);
  x.beta_a = ba;
  x.beta_w = bw;
  const NominalState x_i = x;
  auto at = [](const ImuSample& a, const ImuSample& b, TimeNs t) {
    ImuSample s = InterpolateImu(
        a, b, static_cast<double>(t - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns));
    s.t_ns = t;
    return s;
  };
  std::vector<ImuSample> s = {at(data.imu[i0], data.imu[i0 + 1], t_i)};
  for (std::size_t k = i0 + 1; k <= i1; ++k) s.push_back(data.imu[k]);
  s.push_back(at(data.imu[i1], data.imu[i1 + 1], t_j));
  for (std::size_t k = 1; k < s.size(); ++k) {
    ImuStepInput u;
    u.w_hat = 0.5 * (s[k - 1].w_B + s[k].w_B) - bw;
    u.a_hat = 0.5 * (s[k - 1].a_B + s[k].a_B) - ba;
    u.dt_s = ToSeconds(s[k].t_ns - s[k - 1].t_ns);
    x = PropagateNominal(x, u, data.g_N);
  }
  Eigen::Matrix<double, 6, 1> b;
  b << ba, bw;
  const Vector9d r = Residual(pre, data.g_N, x_i, x, b);
  EXPECT_LT(r.head<3>().norm(), 1e-10) << r.transpose();
  EXPECT_LT(r.segment<3>(3).norm(), 1e-9) << r.transpose();
  EXPECT_LT(r.tail<3>().norm(), 1e-8) << r.transpose();
  EXPECT_NEAR(pre.dt_s, ToSeconds(t_j - t_i), 1e-12);
}

TEST(Preintegration, NoiseFreeTruthHasASmallResidual) {
  // Against the simulator's continuous motion: only the steps' discretisation is left.
  const Dataset data = Zigzag(5, false);
  const std::size_t i0 = 600, i1 = 1400;
  ASSERT_EQ(data.truth[i0].t_ns, data.imu[i0].t_ns);
  ASSERT_EQ(data.truth[i1].t_ns, data.imu[i1].t_ns);
  const TruthSample &a = data.truth[i0], &c = data.truth[i1];
  const ImuPreintegration pre =
      Preintegrate(data.imu, a.t_ns, c.t_ns, a.beta_a, a.beta_w, ImuNoise{});
  Eigen::Matrix<double, 6, 1> b;
  b << a.beta_a, a.beta_w;
  const Vector9d r = Residual(pre, data.g_N, StateAt(a), StateAt(c), b);
  EXPECT_LT(r.head<3>().norm(), 1e-5) << r.transpose();      // rad
  EXPECT_LT(r.segment<3>(3).norm(), 2e-3) << r.transpose();  // m/s
  EXPECT_LT(r.tail<3>().norm(), 5e-3) << r.transpose();      // m
}

TEST(Preintegration, BiasJacobiansMatchIntegratingAgain) {
  const Dataset data = Zigzag(7, true);
  const TimeNs t_i = data.imu[500].t_ns, t_j = data.imu[1300].t_ns;
  const Vector3d ba(0.1, -0.05, 0.08), bw(0.003, 0.002, -0.004);
  const ImuPreintegration pre = Preintegrate(data.imu, t_i, t_j, ba, bw, ImuNoise{});
  const double h = 1e-6;
  for (int c = 0; c < 6; ++c) {
    Vector3d ba2 = ba, bw2 = bw;
    (c < 3 ? ba2 : bw2)[c % 3] += h;
    const ImuPreintegration p2 = Preintegrate(data.imu, t_i, t_j, ba2, bw2, ImuNoise{});
    const Vector3d dphi = Log((pre.dR.conjugate() * p2.dR).toRotationMatrix()) / h;
    const Vector3d dv = (p2.dv - pre.dv) / h, dp = (p2.dp - pre.dp) / h;
    const Vector3d J_phi = c < 3 ? Vector3d::Zero() : Vector3d(pre.dR_dbw.col(c % 3));
    const Vector3d J_v = c < 3 ? pre.dv_dba.col(c) : pre.dv_dbw.col(c % 3);
    const Vector3d J_p = c < 3 ? pre.dp_dba.col(c) : pre.dp_dbw.col(c % 3);
    // Relative to the column's size (the accelerometer's ~Δt²/2 = 8 s², the gyro's larger).
    EXPECT_LT((dphi - J_phi).norm(), 1e-4 * std::max(1.0, J_phi.norm())) << "column " << c;
    EXPECT_LT((dv - J_v).norm(), 1e-4 * std::max(1.0, J_v.norm())) << "column " << c;
    EXPECT_LT((dp - J_p).norm(), 1e-4 * std::max(1.0, J_p.norm())) << "column " << c;
  }
}

TEST(Preintegration, CovarianceTellsTheTruthOfTheSensorNoise) {
  // The noise-free samples of a flight, and draws of white noise of the stated densities added
  // to each: the errors of the increments must fill the covariance (NEES, 9 dims).
  const Dataset data = Zigzag(9, false);
  const std::size_t i0 = 400, i1 = 1200;
  std::vector<ImuSample> clean(data.imu.begin() + i0, data.imu.begin() + i1 + 1);
  const TimeNs t_i = clean.front().t_ns, t_j = clean.back().t_ns;
  ImuNoise noise;  // the defaults (the paper's Table 2), about 20× a tactical grade
  const ImuPreintegration ref =
      Preintegrate(clean, t_i, t_j, Vector3d::Zero(), Vector3d::Zero(), noise);
  const Eigen::LLT<Eigen::Matrix<double, 9, 9>> llt(ref.cov);
  ASSERT_EQ(llt.info(), Eigen::Success);
  Rng rng(2024);
  const int n = 400;
  double nees = 0.0;
  const double dt = ToSeconds(clean[1].t_ns - clean[0].t_ns);
  for (int m = 0; m < n; ++m) {
    std::vector<ImuSample> noisy = clean;
    for (ImuSample& s : noisy) {
      s.w_B += noise.gyro_noise_density / std::sqrt(dt) * rng.NormalVector<3>();
      s.a_B += noise.accel_noise_density / std::sqrt(dt) * rng.NormalVector<3>();
    }
    const ImuPreintegration p =
        Preintegrate(noisy, t_i, t_j, Vector3d::Zero(), Vector3d::Zero(), noise);
    Vector9d e;
    e.head<3>() = Log((p.dR.conjugate() * ref.dR).toRotationMatrix());
    e.segment<3>(3) = ref.dv - p.dv;
    e.tail<3>() = ref.dp - p.dp;
    nees += e.dot(llt.solve(e));
  }
  // The mean of n NEES of 9 dims: χ²(9n)/n, two-sided 99 %.
  const double mean = nees / n;
  EXPECT_GT(mean, ChiSquareQuantile(0.005, 9 * n) / n) << mean;
  EXPECT_LT(mean, ChiSquareQuantile(0.995, 9 * n) / n) << mean;
}

TEST(Preintegration, FactorJacobiansMatchNumericalDifferentiation) {
  const Dataset data = Zigzag(3, true);
  const std::size_t i0 = 1000, i1 = 1800;
  const TruthSample &a = data.truth[i0], &c = data.truth[i1];
  const ImuPreintegration pre = Preintegrate(data.imu, a.t_ns, c.t_ns, Vector3d(0.02, 0.01, -0.03),
                                             Vector3d(0.001, -0.002, 0.001), ImuNoise{});
  // A full whitening: every row mixes every error (a skew matrix's zero diagonal would otherwise
  // leave entries the numerical derivative gets only to 1e-14, which the relative test rejects).
  Rng rng(41);
  Eigen::Matrix<double, 9, 9> S = Eigen::Matrix<double, 9, 9>::Identity();
  for (int r = 0; r < 9; ++r) S.row(r) += 0.2 * rng.NormalVector<9>().transpose();
  ceres::AutoDiffManifold<LeftQuaternionPlus, 4, 3> qm;
  ceres::NumericDiffOptions nd;
  const ceres::AutoDiffCostFunction<PreintegratedImuResidual, 9, 3, 4, 3, 6, 3, 4, 3> cost(
      new PreintegratedImuResidual{pre, data.g_N, S});
  Vector3d pa = a.p_NB, va = a.v_N + Vector3d(0.1, -0.2, 0.05), pc = c.p_NB, vc = c.v_N;
  Quaterniond qa = a.q_BN, qc = (ExpQ(Vector3d(0.01, -0.02, 0.03)) * c.q_BN).normalized();
  Eigen::Matrix<double, 6, 1> bias;
  bias << 0.4, -0.3, 0.2, 0.01, -0.02, 0.03;
  const std::vector<const ceres::Manifold*> manifolds = {nullptr, &qm, nullptr, nullptr,
                                                         nullptr, &qm, nullptr};
  const double* params[] = {pa.data(), qa.coeffs().data(), va.data(), bias.data(),
                            pc.data(), qc.coeffs().data(), vc.data()};
  ceres::GradientChecker check(&cost, &manifolds, nd);
  ceres::GradientChecker::ProbeResults r;
  EXPECT_TRUE(check.Probe(params, 1e-6, &r)) << r.error_log;

  Eigen::Matrix<double, 15, 15> Sp = Eigen::Matrix<double, 15, 15>::Identity();
  Sp(3, 4) = 0.2;
  Sp(7, 12) = -0.4;
  Eigen::Matrix<double, 15, 1> e = Eigen::Matrix<double, 15, 1>::Constant(0.1);
  const ceres::AutoDiffCostFunction<StatePriorResidual, 15, 3, 4, 3, 6> prior_cost(
      new StatePriorResidual{pc, vc + Vector3d(0.3, 0.0, 0.0), c.q_BN, bias * 0.5, Sp, e});
  const std::vector<const ceres::Manifold*> prior_manifolds = {nullptr, &qm, nullptr, nullptr};
  const double* prior_params[] = {pa.data(), qa.coeffs().data(), va.data(), bias.data()};
  ceres::GradientChecker prior_check(&prior_cost, &prior_manifolds, nd);
  EXPECT_TRUE(prior_check.Probe(prior_params, 1e-6, &r)) << r.error_log;
}

TEST(Preintegration, RefusesWhatItCannotIntegrate) {
  const Dataset data = Zigzag(3, true);
  const TimeNs t0 = data.imu.front().t_ns, t1 = data.imu.back().t_ns;
  auto message = [&](TimeNs a, TimeNs b, const std::vector<ImuSample>& imu) {
    try {
      Preintegrate(imu, a, b, Vector3d::Zero(), Vector3d::Zero(), ImuNoise{});
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(t0 + 10, t0 + 10, data.imu).find("empty"), std::string::npos);
  EXPECT_NE(message(t0 - 1, t0 + 1000, data.imu).find("do not cover"), std::string::npos);
  EXPECT_NE(message(t1 - 1000, t1 + 1, data.imu).find("do not cover"), std::string::npos);
  std::vector<ImuSample> broken(data.imu.begin(), data.imu.begin() + 100);
  broken[50].a_B.x() = std::nan("");
  EXPECT_NE(message(broken.front().t_ns, broken.back().t_ns, broken).find("not finite"),
            std::string::npos);
  std::swap(broken[50], broken[51]);
  broken[51].a_B.x() = 0.0;
  EXPECT_NE(message(broken.front().t_ns, broken.back().t_ns, broken).find("out of order"),
            std::string::npos);
}

}  // namespace
}  // namespace vigil
