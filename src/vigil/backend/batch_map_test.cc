#include "vigil/backend/batch_map.h"

#include <gtest/gtest.h>

#include <ceres/autodiff_cost_function.h>
#include <ceres/autodiff_manifold.h>
#include <ceres/gradient_checker.h>
#include <cmath>

#include "vigil/backend/factors.h"
#include "vigil/core/error.h"
#include "vigil/core/so3.h"
#include "vigil/pipeline/config.h"
#include "vigil/pipeline/run.h"
#include "vigil/sim/simulator.h"

namespace vigil {
namespace {

using backend_detail::ImuResidual;
using backend_detail::LeftQuaternionPlus;
using backend_detail::ReprojectionResidual;
using backend_detail::StatePriorResidual;
using Eigen::Quaterniond;
using Eigen::Vector3d;

/// The truth of a simulated flight as an initial estimate with the filter's P0 (no error).
std::vector<EstimateSample> TruthAsEstimate(const Dataset& data, const InitialSigmas& s) {
  std::vector<EstimateSample> out;
  for (const TruthSample& t : data.truth) {
    EstimateSample e;
    e.t_ns = t.t_ns;
    e.p_NB = t.p_NB, e.q_BN = t.q_BN, e.v_N = t.v_N, e.beta_a = t.beta_a, e.beta_w = t.beta_w;
    e.P_p = Eigen::Matrix3d::Identity() * s.p_m * s.p_m;
    const double th = s.theta_deg * M_PI / 180.0;
    e.P_theta = Eigen::Matrix3d::Identity() * th * th;
    e.P_v_N = Eigen::Matrix3d::Identity() * s.v_mps * s.v_mps;
    e.sigma_beta_a = Vector3d::Constant(s.beta_a_mps2);
    e.sigma_beta_w = Vector3d::Constant(s.beta_w_rps);
    out.push_back(e);
  }
  return out;
}

BatchMapInput InputFor(const Dataset& data, const std::vector<EstimateSample>& initial,
                       const Config& config) {
  BatchMapInput in;
  in.imu = &data.imu;
  in.frames = &data.frames;
  in.gps = data.gps;
  in.initial = &initial;
  in.noise = data.imu_noise ? *data.imu_noise : config.estimator.imu_noise;
  in.g_N = data.g_N;
  in.camera = config.sim.camera_sim.camera;
  in.pixel_sigma_px = data.pixel_sigma_px;
  return in;
}

TEST(BatchMap, FactorJacobiansMatchNumericalDifferentiation) {
  // A banked turn, so that every term of the IMU step is exercised.
  Config config;
  config.sim.scenario = "zigzag_level";
  config.sim.trajectory.duration_s = 20.0;
  const Dataset data = Simulate(config.sim, 7);
  const std::size_t i0 = 1500, i1 = 1510;  // a 50 ms interval inside a corner
  ceres::AutoDiffManifold<LeftQuaternionPlus, 4, 3> qm;
  ceres::NumericDiffOptions nd;

  auto* imu = new ImuResidual;
  imu->imu.assign(data.imu.begin() + i0, data.imu.begin() + i1 + 1);
  imu->g_N = data.g_N;
  Eigen::Matrix<double, 9, 9> S = Eigen::Matrix<double, 9, 9>::Identity();
  S.block<3, 3>(0, 3) = Eigen::Matrix3d::Constant(0.3);  // a full whitening, not a diagonal
  imu->S = S;
  const ceres::AutoDiffCostFunction<ImuResidual, 9, 3, 4, 3, 6, 3, 4, 3> imu_cost(imu);
  const TruthSample &a = data.truth[i0], &b = data.truth[i1];
  Vector3d pa = a.p_NB, va = a.v_N + Vector3d(0.1, -0.2, 0.05), pb = b.p_NB, vb = b.v_N;
  Quaterniond qa = a.q_BN, qb = (ExpQ(Vector3d(0.01, -0.02, 0.03)) * b.q_BN).normalized();
  Eigen::Matrix<double, 6, 1> bias;
  bias << 0.4, -0.3, 0.2, 0.01, -0.02, 0.03;
  const std::vector<const ceres::Manifold*> imu_manifolds = {nullptr, &qm, nullptr, nullptr,
                                                             nullptr, &qm, nullptr};
  const double* imu_params[] = {pa.data(), qa.coeffs().data(), va.data(), bias.data(),
                                pb.data(), qb.coeffs().data(), vb.data()};
  ceres::GradientChecker imu_check(&imu_cost, &imu_manifolds, nd);
  ceres::GradientChecker::ProbeResults r;
  EXPECT_TRUE(imu_check.Probe(imu_params, 1e-6, &r)) << r.error_log;

  auto* cam = new ReprojectionResidual;
  cam->R_CB = Exp(Vector3d(0.02, -0.01, 0.3));
  cam->p_BC = Vector3d(0.2, -0.1, 0.05);
  cam->xn = Eigen::Vector2d(0.1, -0.2);
  cam->inv_sigma = 400.0 / 0.7;
  const ceres::AutoDiffCostFunction<ReprojectionResidual, 2, 3, 4, 3> cam_cost(cam);
  Vector3d l = a.p_NB + Vector3d(20.0, -30.0, 150.0);
  const std::vector<const ceres::Manifold*> cam_manifolds = {nullptr, &qm, nullptr};
  const double* cam_params[] = {pa.data(), qa.coeffs().data(), l.data()};
  ceres::GradientChecker cam_check(&cam_cost, &cam_manifolds, nd);
  EXPECT_TRUE(cam_check.Probe(cam_params, 1e-6, &r)) << r.error_log;

  auto* prior = new StatePriorResidual;
  prior->p = pb, prior->q = b.q_BN, prior->v = vb + Vector3d(0.3, 0.0, 0.0);
  prior->b = bias * 0.5;
  prior->S = Eigen::Matrix<double, 15, 15>::Identity();
  prior->S(3, 4) = 0.2;
  const ceres::AutoDiffCostFunction<StatePriorResidual, 15, 3, 4, 3, 6> prior_cost(prior);
  const std::vector<const ceres::Manifold*> prior_manifolds = {nullptr, &qm, nullptr, nullptr};
  const double* prior_params[] = {pa.data(), qa.coeffs().data(), va.data(), bias.data()};
  ceres::GradientChecker prior_check(&prior_cost, &prior_manifolds, nd);
  EXPECT_TRUE(prior_check.Probe(prior_params, 1e-6, &r)) << r.error_log;
}

TEST(BatchMap, NoiseFreeFlightIsRecoveredExactly) {
  // Straight and level: the nominal steps integrate the synthesised IMU exactly, so the only
  // error left would be the solver's. No GPS: the prior at the start holds the world frame.
  Config config;
  config.sim.trajectory.duration_s = 8.0;
  config.sim.imu.noise = ImuNoise{0.0, 0.0, 0.0, 0.0};
  config.sim.camera_sim.pixel_sigma_px = 0.0;
  const Dataset data = Simulate(config.sim, 11);
  const std::vector<EstimateSample> truth = TruthAsEstimate(data, config.estimator.initial);
  // The initial guess drifts away from the truth as a filter would: 2 m, 0.6°, 0.2 m/s, the
  // biases wrong by a third of their σ.
  std::vector<EstimateSample> guess = truth;
  const double T = ToSeconds(truth.back().t_ns - truth.front().t_ns);
  for (std::size_t k = 1; k < guess.size(); ++k) {
    const double f = ToSeconds(guess[k].t_ns - guess.front().t_ns) / T;
    guess[k].p_NB += f * Vector3d(1.5, -1.2, 0.4);
    guess[k].q_BN = (ExpQ(f * Vector3d(0.004, -0.006, 0.008)) * guess[k].q_BN).normalized();
    guess[k].v_N += f * Vector3d(0.2, 0.1, -0.05);
    guess[k].beta_a += Vector3d(0.15, -0.1, 0.1);
    guess[k].beta_w += Vector3d(0.01, 0.015, -0.01);
  }
  Config weights;  // the solver needs weights: the default noise model
  BatchMapInput in = InputFor(data, guess, weights);
  in.gps.clear();
  in.noise = weights.estimator.imu_noise;
  in.pixel_sigma_px = 0.7;
  // The prior's mean is the first estimate: the truth there.
  guess.front() = truth.front();
  const BatchMapResult res = SolveBatchMap(in);
  ASSERT_TRUE(res.converged) << res.termination;
  EXPECT_EQ(res.snapped, 0);
  EXPECT_GT(res.landmarks, 100);
  double max_p = 0.0, max_theta = 0.0;
  for (const EstimateSample& n : res.solution) {
    const auto it = std::lower_bound(data.truth.begin(), data.truth.end(), n.t_ns,
                                     [](const TruthSample& s, TimeNs t) { return s.t_ns < t; });
    max_p = std::max(max_p, (n.p_NB - it->p_NB).norm());
    max_theta = std::max(max_theta, AttitudeError(it->q_BN, n.q_BN).norm());
  }
  EXPECT_LT(max_p, 1e-4);
  EXPECT_LT(max_theta, 1e-7);
  EXPECT_LT(res.final_cost, 1e-6);
}

TEST(BatchMap, WithoutACameraSolvesTheInertialProblemWithItsFixes) {
  // No frames: no landmarks to eliminate, so the states' normal equations are solved directly.
  // Noise-free IMU, GPS to the millimetre: the truth is within millimetres of the optimum.
  Config config;
  config.sim.trajectory.duration_s = 8.0;
  config.sim.imu.noise = ImuNoise{0.0, 0.0, 0.0, 0.0};
  config.sim.gps.sigma_horizontal_m = config.sim.gps.sigma_vertical_m = 1e-3;  // millimetres
  Dataset data = Simulate(config.sim, 12);
  data.frames.clear();
  ASSERT_GT(data.gps.size(), 10u);
  const std::vector<EstimateSample> truth = TruthAsEstimate(data, config.estimator.initial);
  std::vector<EstimateSample> guess = truth;
  for (std::size_t k = 1; k < guess.size(); ++k) {
    guess[k].p_NB += Vector3d(1.0, -0.5, 0.3);
    guess[k].v_N += Vector3d(0.1, 0.1, -0.05);
  }
  Config weights;
  BatchMapInput in = InputFor(data, guess, weights);
  in.noise = weights.estimator.imu_noise;
  const BatchMapResult res = SolveBatchMap(in);
  ASSERT_TRUE(res.converged) << res.termination;
  EXPECT_EQ(res.landmarks, 0);
  EXPECT_EQ(res.gps_fixes, static_cast<int>(data.gps.size()));
  double max_p = 0.0;
  for (const EstimateSample& n : res.solution) {
    const auto it = std::lower_bound(data.truth.begin(), data.truth.end(), n.t_ns,
                                     [](const TruthSample& s, TimeNs t) { return s.t_ns < t; });
    max_p = std::max(max_p, (n.p_NB - it->p_NB).norm());
  }
  EXPECT_LT(max_p, 0.01);
}

TEST(BatchMap, OptimumCostIsChiSquareOnTheSimulator) {
  // The whitened residuals at the optimum of a linear-Gaussian problem sum to χ² with
  // (residuals − parameters) degrees of freedom. A noise model that is wrong anywhere (the IMU
  // interval's Q, the pixel σ, the GPS R, the prior) moves the sum out of its bounds by far more
  // than 3σ at this many degrees of freedom. The filter's own estimate is the initial guess.
  Config config;
  config.sim.trajectory.duration_s = 20.0;
  config.sim.gps.available_until_s = 10.0;
  config.estimator.baro.enabled = false;
  config.estimator.airspeed.enabled = false;
  config.estimator.mag.enabled = false;
  config.run.seed = 131;
  config.Validate();
  const Dataset data = Simulate(config.sim, 131);
  const RunRecord rec = RunFilter(data, config);
  BatchMapInput in = InputFor(data, rec.estimate, config);
  const BatchMapResult res = SolveBatchMap(in);
  ASSERT_TRUE(res.converged) << res.termination;
  EXPECT_GT(res.gps_fixes, 25);  // from the first estimate (the filter starts from its sensors)
  const double dof = res.residuals - res.parameters;
  const double chi2 = 2.0 * res.final_cost;
  EXPECT_LT(std::abs(chi2 - dof), 3.0 * std::sqrt(2.0 * dof)) << chi2 << " for " << dof << " dof";
  // And the optimum is at least as good as the filter at the end of the flight.
  const TruthSample& t_end = data.truth.back();
  const double e_map = (res.solution.back().p_NB - t_end.p_NB).head<2>().norm();
  const double e_filter = (res.initial.back().p_NB - t_end.p_NB).head<2>().norm();
  EXPECT_LT(e_map, e_filter + 0.05);
}

TEST(BatchMap, RefusesInputItCannotSolve) {
  BatchMapInput in;
  EXPECT_THROW(SolveBatchMap(in), InputError);  // no IMU
  std::vector<ImuSample> imu(2);
  imu[1].t_ns = 5'000'000;
  in.imu = &imu;
  EXPECT_THROW(SolveBatchMap(in), InputError);  // no estimate
  std::vector<EstimateSample> est(1);
  est[0].has_covariance = false;
  in.initial = &est;
  EXPECT_THROW(SolveBatchMap(in), InputError);  // no covariance for the prior
  est[0].has_covariance = true;
  EXPECT_THROW(SolveBatchMap(in), InputError);  // one node only (no frames, no fixes)
  BatchMapOptions bad;
  bad.min_observations = 1;
  EXPECT_THROW(SolveBatchMap(in, bad), InputError);
}

}  // namespace
}  // namespace vigil
