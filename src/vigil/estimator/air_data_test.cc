// The air-data and magnetometer updates (estimator/air_data.h): each Jacobian against its
// numerical twin, the delayed initialisation of the auxiliary states, their place after the
// clones and landmarks, refusals of broken samples, and the heading a known declination gives.
#include "vigil/estimator/air_data.h"

#include <gtest/gtest.h>

#include <cmath>

#include "vigil/core/numerical_jacobian.h"
#include "vigil/core/so3.h"
#include "vigil/core/units.h"
#include "vigil/estimator/estimator.h"

namespace vigil {
namespace {

using Eigen::Matrix3d;
using Eigen::MatrixXd;
using Eigen::Vector2d;
using Eigen::Vector3d;
using Eigen::VectorXd;
using I = ErrorIndex;

constexpr VelocityErrorFrame kFrames[] = {VelocityErrorFrame::kWorld, VelocityErrorFrame::kBody};

NominalState TurningState() {
  NominalState x;
  x.p_NB = Vector3d(100.0, -20.0, -150.0);
  x.q_BN = ExpQ(Vector3d(0.2, -0.1, 0.8));
  x.v_B = Vector3d(25.0, 0.5, -0.8);
  return x;
}

/// x ⊕ δx over [core (15) | extra], the filter's conventions; `extra` gets dx's tail.
struct Augmented {
  NominalState x;
  VectorXd extra;
};
Augmented Perturb(const Augmented& a, const VectorXd& dx, VelocityErrorFrame frame) {
  Augmented t = a;
  t.x.p_NB += dx.segment<3>(I::kP);
  t.x.q_BN = (ExpQ(dx.segment<3>(I::kTheta)) * a.x.q_BN).normalized();
  if (frame == VelocityErrorFrame::kWorld) {
    t.x.v_B = t.x.R_BN() * (a.x.v_N() + dx.segment<3>(I::kV));
  } else {
    t.x.v_B += dx.segment<3>(I::kV);
  }
  t.x.beta_a += dx.segment<3>(I::kBetaA);
  t.x.beta_w += dx.segment<3>(I::kBetaW);
  t.extra += dx.tail(a.extra.size());
  return t;
}

const Vector2d kWind(3.0, -4.0);

/// The Jacobian of a scalar prediction over [core (15) | wind (2)] of TurningState() against
/// its numerical twin, in both velocity-error frames. `predict(x, wind, frame)` returns the
/// prediction (a struct with H_theta, H_v, H_w); `value` takes the predicted scalar from it.
template <class Predict, class Value>
void ExpectWindJacobianMatchesNumeric(Predict predict, Value value, double tol) {
  for (const VelocityErrorFrame frame : kFrames) {
    const Augmented a{TurningState(), kWind};
    auto h = [&](const Augmented& s) {
      return VectorXd::Constant(1, value(predict(s.x, s.extra, frame)));
    };
    auto perturb = [&](const Augmented& s, const VectorXd& d) { return Perturb(s, d, frame); };
    const MatrixXd H_num = NumericalJacobian(h, a, perturb, 17);
    const auto p = predict(a.x, a.extra, frame);
    MatrixXd H = MatrixXd::Zero(1, 17);
    H.block<1, 3>(0, I::kTheta) = p.H_theta;
    H.block<1, 3>(0, I::kV) = p.H_v;
    H.block<1, 2>(0, 15) = p.H_w;
    EXPECT_LT((H - H_num).norm(), tol) << "frame " << static_cast<int>(frame);
  }
}

TEST(AirData, AirspeedJacobianMatchesNumericInBothVelocityFrames) {
  ExpectWindJacobianMatchesNumeric(
      PredictAirspeed, [](const AirspeedPrediction& p) { return p.tas_mps; }, 1e-7);
  // The prediction is the air-relative speed.
  const Vector3d air = TurningState().v_N() - Vector3d(kWind.x(), kWind.y(), 0.0);
  EXPECT_NEAR(PredictAirspeed(TurningState(), kWind, VelocityErrorFrame::kWorld).tas_mps,
              air.norm(), 1e-12);
}

TEST(AirData, SideslipJacobianMatchesNumericInBothVelocityFrames) {
  ExpectWindJacobianMatchesNumeric(
      PredictSideslip, [](const SideslipPrediction& p) { return p.sin_beta; }, 1e-8);
  // The prediction is the body-y share of the air-relative velocity.
  const NominalState x = TurningState();
  const Vector3d air_B = x.R_BN() * (x.v_N() - Vector3d(kWind.x(), kWind.y(), 0.0));
  const SideslipPrediction p = PredictSideslip(x, kWind, VelocityErrorFrame::kBody);
  EXPECT_NEAR(p.sin_beta, air_B.y() / air_B.norm(), 1e-12);
  EXPECT_NEAR(p.air_speed_mps, air_B.norm(), 1e-12);
}

TEST(AirData, MagnetometerJacobianMatchesNumeric) {
  const Augmented a{TurningState(),
                    (VectorXd(6) << 0.21, 0.01, 0.43, 0.02, -0.03, 0.015).finished()};
  auto h = [](const Augmented& s) {
    return VectorXd(PredictMag(s.x, s.extra.head<3>(), s.extra.tail<3>()).m_B);
  };
  auto perturb = [](const Augmented& s, const VectorXd& d) {
    return Perturb(s, d, VelocityErrorFrame::kWorld);
  };
  const MatrixXd H_num = NumericalJacobian(h, a, perturb, 21);
  const MagPrediction p = PredictMag(a.x, a.extra.head<3>(), a.extra.tail<3>());
  MatrixXd H = MatrixXd::Zero(3, 21);
  H.block<3, 3>(0, I::kTheta) = p.H_theta;
  H.block<3, 3>(0, 15) = p.H_field;
  H.block<3, 3>(0, 18) = p.H_bias;
  EXPECT_LT((H - H_num).norm(), 1e-8);
}

TEST(AirData, BaroAndDeclinationJacobiansMatchNumeric) {
  for (const Vector3d& g : {Vector3d(0, 0, 9.81), Vector3d(0, 0, -9.81)}) {
    const Vector3d m(0.21, 0.05, 0.43);
    auto d = [&](const VectorXd& v) { return VectorXd::Constant(1, PredictDeclination(v, g).rad); };
    const MatrixXd H_num = NumericalJacobian(d, VectorXd(m));
    EXPECT_LT((PredictDeclination(m, g).H_field - H_num).norm(), 1e-8);
    const Vector3d up = UpDirection(g);
    // Over (p, b_h, s), with h_ref = 40 m.
    const double h_ref = 40.0;
    auto b = [&](const VectorXd& v) {
      return VectorXd::Constant(1, PredictBaro(up, v.head<3>(), v(3), v(4), h_ref));
    };
    const VectorXd pb = (VectorXd(5) << 10.0, -5.0, -150.0, 488.0, 0.02).finished();
    const double s = pb(4);
    MatrixXd H(1, 5);
    H << (1.0 + s) * up.transpose(), 1.0, up.dot(pb.head<3>()) - h_ref;
    EXPECT_LT((H - NumericalJacobian(b, pb)).norm(), 1e-7);
  }
  // North is x and east y in NED; in ENU north is y and east x.
  EXPECT_NEAR(PredictDeclination(Vector3d(1, 1, 1), Vector3d(0, 0, 9.81)).rad, kPi / 4, 1e-12);
  EXPECT_NEAR(PredictDeclination(Vector3d(1, 0, 1), Vector3d(0, 0, -9.81)).rad, kPi / 2, 1e-12);
}

TEST(AirData, StandardAtmosphereDensity) {
  EXPECT_DOUBLE_EQ(AirDensityRatio(0.0), 1.0);
  EXPECT_NEAR(AirDensityRatio(1000.0), 0.9075, 1e-3);  // ISA table: 1.1117 / 1.225
  EXPECT_NEAR(AirDensityRatio(3000.0), 0.7423, 1e-3);  // 0.9093 / 1.225
}

Estimator MakeEstimator(EstimatorOptions o = {}) {
  NominalState x = TurningState();
  return Estimator(o, ImuNoise{}, x);
}

TEST(AirData, FirstBaroSampleSetsTheOffsetAndAddsNoHeightInformation) {
  Estimator est = MakeEstimator();
  const Matrix3d P_pp = est.CoreCovariance().block<3, 3>(I::kP, I::kP);
  const UpdateReport r0 = est.UpdateBaro(BaroSample{0, 650.0, {}});
  EXPECT_TRUE(r0.accepted);
  EXPECT_EQ(r0.dof, 0);
  ASSERT_GE(est.AuxIndex(AuxKind::kBaroOffset), 0);
  EXPECT_DOUBLE_EQ((*est.Aux(AuxKind::kBaroOffset))(0), 650.0 - 150.0);  // height 150 m
  const Matrix3d P_pp_after = est.CoreCovariance().block<3, 3>(I::kP, I::kP);
  EXPECT_TRUE(P_pp_after.isApprox(P_pp, 1e-12));
  // The same reading again says the height has not changed: no innovation, the height σ shrinks
  // only by what the second sample's noise adds (two samples of the same offset).
  const UpdateReport r1 = est.UpdateBaro(BaroSample{0, 650.0, {}});
  EXPECT_TRUE(r1.accepted);
  EXPECT_NEAR(r1.innovation(0), 0.0, 1e-12);
  EXPECT_EQ(r1.kind, MeasurementKind::kBaro);
  // Broken samples are refused with a reason and change nothing.
  const Eigen::MatrixXd P = est.Covariance();
  for (const double bad : {std::nan(""), 1e6, -5000.0}) {
    const UpdateReport r = est.UpdateBaro(BaroSample{0, bad, {}});
    EXPECT_FALSE(r.accepted);
    EXPECT_FALSE(r.reason.empty());
  }
  EXPECT_TRUE(est.Covariance().isApprox(P, 0.0));
}

TEST(AirData, AirspeedBelowThePitotRangeOrAbsurdIsRefused) {
  Estimator est = MakeEstimator();
  for (const double bad : {std::nan(""), 3.0, -1.0, 400.0}) {
    const UpdateReport r = est.UpdateAirspeed(AirspeedSample{0, bad}, 300.0);
    EXPECT_FALSE(r.accepted) << bad;
    EXPECT_FALSE(r.reason.empty());
  }
  EXPECT_LT(est.AuxIndex(AuxKind::kWind), 0);
  // A good one adds the wind states and is fused; a pitot reading half the airspeed (blocked) is
  // gated, not fused.
  const double tas = TurningState().v_B.norm();
  const UpdateReport ok = est.UpdateAirspeed(AirspeedSample{0, tas}, 0.0);
  EXPECT_TRUE(ok.accepted);
  EXPECT_EQ(est.AuxIndex(AuxKind::kWind), I::kCoreSize);
  const UpdateReport blocked = est.UpdateAirspeed(AirspeedSample{0, 0.2 * tas + 8.0}, 0.0);
  EXPECT_FALSE(blocked.accepted);
  EXPECT_EQ(blocked.reason, "gate");
}

// The sideslip needs the wind state; with it, a crosswind the pitot alone cannot see (it reads
// the same airspeed) is what the sideslip measures.
TEST(AirData, SideslipTellsTheCrosswindThePitotCannot) {
  EstimatorOptions o;
  o.airspeed.gust_sigma_mps = 0.0;
  o.airspeed.sideslip_sigma_deg = 1.0;
  Estimator est = MakeEstimator(o);
  const UpdateReport none = est.UpdateSideslip(0);
  EXPECT_FALSE(none.accepted);
  EXPECT_FALSE(none.reason.empty());
  // The state's body velocity has a body-y part of 0.5 m/s at 25 m/s: with no wind, a sideslip
  // of 1.1°. Wind that makes the air-relative velocity lie along x_B is 0.5 m/s along y_B, in N.
  const NominalState x = TurningState();
  const double tas = x.v_B.norm();
  ASSERT_TRUE(est.UpdateAirspeed(AirspeedSample{0, tas}, 0.0).accepted);
  const Eigen::Matrix2d P_w0 = est.AuxCovariance(AuxKind::kWind);
  for (int k = 0; k < 20; ++k) {
    const UpdateReport r = est.UpdateSideslip(0);
    ASSERT_TRUE(r.accepted) << r.reason;
    EXPECT_EQ(r.kind, MeasurementKind::kSideslip);
  }
  const Vector3d y_N = x.R_BN().transpose().col(1);
  const Vector2d w = *est.Aux(AuxKind::kWind);
  // The wind moved towards the body's y axis, and its variance across the air-relative velocity
  // shrank.
  EXPECT_GT(Vector2d(y_N.head<2>()).dot(w), 0.1);
  EXPECT_LT(est.AuxCovariance(AuxKind::kWind).trace(), P_w0.trace());
}

TEST(AirData, AuxiliaryStatesStayBehindClonesAndLandmarks) {
  Estimator est = MakeEstimator();
  est.UpdateBaro(BaroSample{0, 650.0, {}});
  est.UpdateAirspeed(AirspeedSample{0, 25.0}, 0.0);
  const MatrixXd A_before = est.AuxCovariance(AuxKind::kWind);
  const int n_aux = est.aux_size();
  EXPECT_EQ(n_aux, 6);  // b_h, s, wind, gust
  est.AugmentClone();
  est.AugmentClone();
  EXPECT_EQ(est.AuxIndex(AuxKind::kBaroOffset), I::Size(2));
  const MatrixXd H_x = MatrixXd::Zero(3, est.ErrorSize());
  est.AugmentLandmark(7, Vector3d(1, 2, 0), H_x, Matrix3d::Identity(), Vector3d::Zero(),
                      Matrix3d::Identity());
  EXPECT_EQ(est.LandmarkIndex(0), I::Size(2));
  EXPECT_EQ(est.AuxIndex(AuxKind::kBaroOffset), I::Size(2, 1));
  EXPECT_EQ(est.AuxIndex(AuxKind::kWind), I::Size(2, 1) + 2);
  EXPECT_EQ(est.AuxIndex(AuxKind::kGust), I::Size(2, 1) + 4);
  EXPECT_EQ(est.ErrorSize(), I::Size(2, 1) + n_aux);
  EXPECT_TRUE(est.AuxCovariance(AuxKind::kWind).isApprox(A_before, 1e-12));
  // The baro offset keeps its correlation with the height through the clone and landmark moves.
  const MatrixXd P = est.Covariance();
  const int ib = est.AuxIndex(AuxKind::kBaroOffset);
  EXPECT_GT(P(ib, I::kP + 2), 0.0);  // NED: b = z − u·p = z + p_z
  est.MarginalizeClone(0);
  est.MarginalizeLandmark(0);
  EXPECT_EQ(est.AuxIndex(AuxKind::kBaroOffset), I::Size(1));
  EXPECT_TRUE(est.AuxCovariance(AuxKind::kWind).isApprox(A_before, 1e-12));
}

// Removing an auxiliary state takes its rows and columns and nothing else; it can enter again.
TEST(AirData, RemovingAnAuxiliaryStateKeepsTheRestAsItWas) {
  Estimator est = MakeEstimator();
  est.UpdateBaro(BaroSample{0, 650.0, {}});
  est.UpdateMag(MagSample{0, Vector3d(0.2, 0.05, 0.4)});
  est.UpdateAirspeed(AirspeedSample{0, 25.0}, 0.0);
  est.AugmentClone();
  const MatrixXd P = est.Covariance();
  const int im = est.AuxIndex(AuxKind::kMagField), n = est.ErrorSize();
  est.RemoveAux(AuxKind::kMagField);
  EXPECT_LT(est.AuxIndex(AuxKind::kMagField), 0);
  EXPECT_EQ(est.ErrorSize(), n - 3);
  std::vector<int> keep;
  for (int i = 0; i < n; ++i) {
    if (i < im || i >= im + 3) keep.push_back(i);
  }
  EXPECT_TRUE(est.Covariance().isApprox(P(keep, keep), 1e-12));
  est.RemoveAux(AuxKind::kMagField);  // absent: nothing happens
  EXPECT_EQ(est.ErrorSize(), n - 3);
  est.RemoveAux(AuxKind::kMagBias);
  est.UpdateMag(MagSample{0, Vector3d(0.2, 0.05, 0.4)});  // enters again from its sample
  EXPECT_GE(est.AuxIndex(AuxKind::kMagField), 0);
  EXPECT_EQ(est.ErrorSize(), n);
}

TEST(AirData, RandomWalkGrowsTheAuxiliaryVariance) {
  EstimatorOptions o;
  o.baro.offset_walk_m_per_sqrt_s = 0.1;
  Estimator est = MakeEstimator(o);
  ImuSample imu;
  imu.t_ns = 0;
  imu.a_B = TurningState().R_BN() * Vector3d(0, 0, -9.81);
  est.Propagate(imu);
  est.UpdateBaro(BaroSample{0, 650.0, {}});
  const double v0 = est.AuxCovariance(AuxKind::kBaroOffset)(0, 0);
  for (int k = 1; k <= 100; ++k) {
    imu.t_ns = FromSeconds(0.01 * k);
    est.Propagate(imu);
  }
  EXPECT_NEAR(est.AuxCovariance(AuxKind::kBaroOffset)(0, 0) - v0, 0.01 * 1.0, 1e-9);
}

// A Gauss–Markov state decays towards zero with its correlation time and its variance towards
// the stationary σ², exactly (the discrete transition of the continuous process), and its
// correlation with the core decays with it.
TEST(AirData, GaussMarkovStateDecaysToItsStationaryVariance) {
  ImuSample imu;
  imu.t_ns = 0;
  imu.a_B = TurningState().R_BN() * Vector3d(0, 0, -9.81);
  auto start = [&]() {
    Estimator e = MakeEstimator();
    e.Propagate(imu);
    e.UpdateBaro(BaroSample{0, 650.0, {}});  // an offset correlated with the height
    return e;
  };
  Estimator est = start(), without = start();
  const double sigma = 1.5, tau = 4.0;
  est.AddIndependentAux(AuxKind::kGust, Eigen::Vector2d(2.0, -1.0),
                        Eigen::Matrix2d::Identity() * 9.0 * sigma * sigma,
                        sigma * std::sqrt(2.0 / tau), tau);
  const int ig = est.AuxIndex(AuxKind::kGust);
  for (int k = 1; k <= 200; ++k) {
    imu.t_ns = FromSeconds(0.01 * k);
    est.Propagate(imu);
    without.Propagate(imu);
  }
  const double f = std::exp(-2.0 / tau);
  EXPECT_NEAR((*est.Aux(AuxKind::kGust))(0), 2.0 * f, 1e-9);
  EXPECT_NEAR((*est.Aux(AuxKind::kGust))(1), -1.0 * f, 1e-9);
  const MatrixXd P = est.Covariance();
  const double expected = f * f * 9.0 * sigma * sigma + sigma * sigma * (1.0 - f * f);
  EXPECT_NEAR(P(ig, ig), expected, 1e-9);
  EXPECT_NEAR(P(ig + 1, ig + 1), expected, 1e-9);
  EXPECT_NEAR(P(ig, ig + 1), 0.0, 1e-12);
  // The rest of the state is untouched by its decay.
  const int n = without.ErrorSize();
  EXPECT_TRUE(P.topLeftCorner(n, n).isApprox(without.Covariance(), 1e-12));
}

// The gust enters the airspeed as the wind does: after one sample both take part of the
// innovation, in proportion to their variances.
TEST(AirData, AirspeedSharesItsInnovationBetweenWindAndGust) {
  EstimatorOptions o;
  o.airspeed.wind_sigma0_mps = 2.0;
  o.airspeed.gust_sigma_mps = 1.0;
  Estimator est = MakeEstimator(o);
  const double tas = TurningState().v_B.norm();
  ASSERT_TRUE(est.UpdateAirspeed(AirspeedSample{0, tas + 1.0}, 0.0).accepted);
  const Eigen::Vector2d w = *est.Aux(AuxKind::kWind), g = *est.Aux(AuxKind::kGust);
  EXPECT_GT(w.norm(), 0.0);
  EXPECT_NEAR(g.norm() / w.norm(), 0.25, 1e-6);  // σ_g² / σ_w²
  o.airspeed.gust_sigma_mps = 0.0;
  Estimator no_gust = MakeEstimator(o);
  no_gust.UpdateAirspeed(AirspeedSample{0, tas}, 0.0);
  EXPECT_LT(no_gust.AuxIndex(AuxKind::kGust), 0);
}

TEST(AirData, AKnownDeclinationGivesTheHeading) {
  EstimatorOptions o;
  o.mag.bias_sigma0_relative = 1e-3;  // a calibrated sensor: the mismatch is the heading's
  o.mag.sigma_relative = 0.02;
  o.mag.declination_deg = 3.0;
  o.mag.declination_sigma_deg = 0.2;
  const NominalState truth = TurningState();
  NominalState x = truth;
  const double yaw_error = 10.0 * kDegToRad;
  // A yaw error about the world's vertical (left perturbation of q_BN is body-frame; the world
  // rotation is applied on the right).
  x.q_BN = (truth.q_BN * ExpQ(Vector3d(0, 0, yaw_error))).normalized();
  Matrix15d P0 = Matrix15d::Identity() * 1e-4;
  // Tilt known from gravity to 1°, the heading to 20° (world axes; δθ is a body-frame error).
  const Eigen::Vector3d sigma_N(1.0 * kDegToRad, 1.0 * kDegToRad, 20.0 * kDegToRad);
  P0.block<3, 3>(I::kTheta, I::kTheta) =
      truth.R_BN() * sigma_N.array().square().matrix().asDiagonal() * truth.R_BN().transpose();
  Estimator est(o, ImuNoise{}, x, P0);
  const double D = 3.0 * kDegToRad, inc = 63.5 * kDegToRad;
  const Vector3d m_N =
      0.48 * Vector3d(std::cos(inc) * std::cos(D), std::cos(inc) * std::sin(D), std::sin(inc));
  const Vector3d z = truth.R_BN() * m_N;
  const std::vector<UpdateReport> first = est.UpdateMag(MagSample{0, z});
  ASSERT_EQ(first.size(), 2u);
  EXPECT_EQ(first[1].kind, MeasurementKind::kMagDeclination);
  EXPECT_TRUE(first[1].accepted);
  for (int k = 0; k < 5; ++k) est.UpdateMag(MagSample{0, z});
  const Vector3d e = AttitudeError(truth.q_BN, est.state().q_BN);
  const Vector3d e_N = truth.R_BN().transpose() * e;  // the error as a world rotation
  EXPECT_LT(std::abs(e_N.z()), 0.5 * kDegToRad);
  EXPECT_NEAR(PredictDeclination(*est.Aux(AuxKind::kMagField), o.g_N).rad, D, 0.5 * kDegToRad);
  // Refusals.
  EXPECT_FALSE(est.UpdateMag(MagSample{0, Vector3d(std::nan(""), 0, 0)}).front().accepted);
  EXPECT_FALSE(est.UpdateMag(MagSample{0, Vector3d::Zero()}).front().accepted);
}

}  // namespace
}  // namespace vigil
