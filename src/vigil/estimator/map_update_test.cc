// The map-matched position update (estimator/map_update.h): the analytic Jacobian against its
// numerical twin, the geometry of the prediction, refusals, and the update's consistency: fixes
// drawn from the filter's own covariance give a mean NIS inside the χ² bounds of 2 dof.
#include "vigil/estimator/map_update.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <limits>

#include "vigil/core/chi2.h"
#include "vigil/core/numerical_jacobian.h"
#include "vigil/core/random.h"
#include "vigil/core/so3.h"
#include "vigil/estimator/estimator.h"

namespace vigil {
namespace {

using Eigen::Matrix2d;
using Eigen::Matrix3d;
using Eigen::Vector3d;
using Eigen::VectorXd;
using I = ErrorIndex;

NominalState Flying() {
  NominalState x;
  x.t_ns = 0;
  x.p_NB = Vector3d(120.0, -40.0, -150.0);    // 150 m above the datum
  x.q_BN = ExpQ(Vector3d(0.08, -0.05, 0.9));  // banked, pitched, heading ~52°
  x.v_B = Vector3d(25.0, 0.0, 0.0);
  return x;
}

MapFix OffNadirFix() {
  MapFix f;
  f.ray_B = Vector3d(0.2, -0.15, 1.0);  // ahead and left of nadir in a body-down camera
  f.p_BC = Vector3d(0.3, 0.05, 0.1);
  f.ground_N = Vector3d(0.0, 0.0, 12.0);  // ground 12 m below the datum
  f.R_xy = Matrix2d::Identity() * 4.0;
  f.ground_height_sigma_m = 2.0;
  return f;
}

NominalState Perturb(const NominalState& x, const VectorXd& d) {
  NominalState t = x;
  t.p_NB += d.segment<3>(0);
  t.q_BN = (ExpQ(d.segment<3>(3)) * x.q_BN).normalized();
  return t;
}

/// The prediction's Jacobians against their numerical twins: pose, and the ground height by
/// moving the plane.
void ExpectJacobiansMatchNumericalTwins(const NominalState& x, const MapFix& fix) {
  const auto pred = PredictMapFix(x, fix);
  ASSERT_TRUE(pred.has_value());
  auto h = [&](const NominalState& s) -> VectorXd { return PredictMapFix(s, fix)->g_xy; };
  const Eigen::MatrixXd H_num = NumericalJacobian(h, x, Perturb, 6);
  EXPECT_LT((H_num.leftCols<3>() - pred->H_p).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT((H_num.rightCols<3>() - pred->H_theta).cwiseAbs().maxCoeff(), 1e-5);
  MapFix up = fix, down = fix;
  up.ground_N.z() += 1e-4;
  down.ground_N.z() -= 1e-4;
  const Eigen::Vector2d dz = (PredictMapFix(x, up)->g_xy - PredictMapFix(x, down)->g_xy) / 2e-4;
  EXPECT_LT((dz - pred->dg_dz_ground).cwiseAbs().maxCoeff(), 1e-7);
}

TEST(MapUpdate, JacobianMatchesNumericalTwin) {
  ExpectJacobiansMatchNumericalTwins(Flying(), OffNadirFix());
}

TEST(MapUpdate, OnASlopeTheLineOfSightMeetsTheTangentPlane) {
  const NominalState x = Flying();
  MapFix fix = OffNadirFix();
  fix.ground_slope = Eigen::Vector2d(0.45, -0.3);
  const auto pred = PredictMapFix(x, fix);
  ASSERT_TRUE(pred.has_value());
  // The predicted point lies on the plane through ground_N with that slope.
  const Matrix3d R_NB = x.q_BN.toRotationMatrix().transpose();
  const Vector3d c = x.p_NB + R_NB * fix.p_BC, d = R_NB * fix.ray_B;
  const Vector3d g = c + pred->range_scale * d;
  EXPECT_NEAR(g.z(), fix.ground_N.z() - fix.ground_slope.dot(g.head<2>() - fix.ground_N.head<2>()),
              1e-9);
  EXPECT_LT((g.head<2>() - pred->g_xy).norm(), 1e-9);
  ExpectJacobiansMatchNumericalTwins(x, fix);
  // It differs from the level plane's: the slope changes how the point moves with the pose.
  const auto level = PredictMapFix(x, OffNadirFix());
  EXPECT_GT((level->H_p - pred->H_p).cwiseAbs().maxCoeff(), 0.05);
  // A slope the line of sight grazes, and one that is not finite, are refused.
  fix.ground_slope = -8.0 * d.head<2>().normalized();
  EXPECT_FALSE(PredictMapFix(x, fix).has_value());
  fix.ground_slope.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(ValidateMapFix(fix).find("slope"), std::string::npos);
}

TEST(MapUpdate, NadirLineOfSightFallsBelowTheCamera) {
  NominalState x;
  x.p_NB = Vector3d(10.0, 20.0, -150.0);
  MapFix fix;
  fix.ray_B = Vector3d::UnitZ();
  const auto pred = PredictMapFix(x, fix);
  ASSERT_TRUE(pred.has_value());
  EXPECT_NEAR(pred->g_xy.x(), 10.0, 1e-12);
  EXPECT_NEAR(pred->g_xy.y(), 20.0, 1e-12);
  EXPECT_NEAR(pred->range_scale, 150.0, 1e-9);
  // A roll of 1 mrad moves the point 0.15 m sideways: the attitude column is the range.
  EXPECT_NEAR(std::abs(pred->H_theta(1, 0)), 150.0, 1e-9);
}

TEST(MapUpdate, RefusesWhatCannotBeFused) {
  Estimator est(EstimatorOptions{}, ImuNoise{}, Flying());
  MapFix fix = OffNadirFix();
  fix.t_ns = 1;
  fix.ray_B = Vector3d(0.0, 0.0, -1.0);  // looking up
  UpdateReport r = UpdateMapFix(est, fix);
  EXPECT_FALSE(r.accepted);
  EXPECT_NE(r.reason.find("ground"), std::string::npos) << r.reason;
  fix = OffNadirFix();
  fix.t_ns = 1;
  fix.R_xy(0, 0) = -1.0;
  r = UpdateMapFix(est, fix);
  EXPECT_FALSE(r.accepted);
  EXPECT_NE(r.reason.find("positive definite"), std::string::npos) << r.reason;
  fix = OffNadirFix();
  fix.t_ns = 1;
  fix.ground_N.x() = std::numeric_limits<double>::quiet_NaN();
  r = UpdateMapFix(est, fix);
  EXPECT_FALSE(r.accepted);
  EXPECT_NE(r.reason.find("non-finite"), std::string::npos) << r.reason;
}

// Truth drawn from the filter's prior, a fix of the truth's ground point with the stated noise:
// the NIS of the update is χ²(2) if the model and its Jacobian are right.
TEST(MapUpdate, NisOfFixesFromThePriorIsChiSquareTwo) {
  constexpr int kRuns = 400;
  Rng rng(20261224);
  EstimatorOptions o;
  o.initial.p_m = 30.0;
  o.initial.theta_deg = 1.0;
  const NominalState x0 = Flying();
  double nis_sum = 0.0;
  int n = 0;
  for (int k = 0; k < kRuns; ++k) {
    Estimator est(o, ImuNoise{}, x0);
    const Eigen::MatrixXd P = est.Covariance().topLeftCorner<6, 6>();
    const Eigen::MatrixXd L = Eigen::LLT<Eigen::MatrixXd>(P).matrixL();
    VectorXd w(6);
    for (int i = 0; i < 6; ++i) w(i) = rng.Normal();
    const NominalState truth = Perturb(x0, L * w);
    MapFix fix = OffNadirFix();
    fix.R_xy << 9.0, 2.0, 2.0, 4.0;
    fix.ground_height_sigma_m = 0.0;
    const Eigen::Vector2d e =
        Eigen::LLT<Matrix2d>(fix.R_xy).matrixL() * Eigen::Vector2d(rng.Normal(), rng.Normal());
    fix.ground_N.head<2>() = PredictMapFix(truth, fix)->g_xy + e;
    const UpdateReport r = UpdateMapFix(est, fix);
    ASSERT_EQ(r.dof, 2);
    nis_sum += r.nis;
    ++n;
  }
  const ChiSquareBounds b = MeanChiSquareBounds(2.0, n);
  const double mean = nis_sum / n;
  EXPECT_GT(mean, b.lower);
  EXPECT_LT(mean, b.upper);
}

// A stated georeferencing error enters as the map-bias state: N(0, σ_b² I), correlated over the
// stated distance at the current speed; the fix's innovation covariance carries it.
TEST(MapUpdate, StatedGeoreferencingErrorBecomesAMapBiasState) {
  Estimator est(EstimatorOptions{}, ImuNoise{}, Flying());  // 25 m/s
  MapFix fix = OffNadirFix();
  fix.t_ns = 1;
  fix.georeference_sigma_m = 0.8;
  fix.georeference_correlation_m = 500.0;
  fix.ground_N.head<2>() = PredictMapFix(est.state(), fix)->g_xy;
  const UpdateReport r = UpdateMapFix(est, fix);
  ASSERT_GE(est.AuxIndex(AuxKind::kMapBias), 0);
  for (const AuxBlock& b : est.aux()) {
    if (b.kind != AuxKind::kMapBias) continue;
    EXPECT_NEAR(b.tau_s, 20.0, 1e-9);                            // 500 m at 25 m/s
    EXPECT_NEAR(b.walk * std::sqrt(b.tau_s / 2.0), 0.8, 1e-12);  // stationary σ_b
  }
  // S = H P Hᵀ + R + σ_b² I: larger than without the state by σ_b² on the diagonal.
  Estimator plain(EstimatorOptions{}, ImuNoise{}, Flying());
  MapFix no_bias = fix;
  no_bias.georeference_sigma_m = 0.0;
  const UpdateReport q = UpdateMapFix(plain, no_bias);
  EXPECT_NEAR(r.S(0, 0) - q.S(0, 0), 0.64, 1e-6);
  EXPECT_NEAR(r.S(1, 1) - q.S(1, 1), 0.64, 1e-6);
}

}  // namespace
}  // namespace vigil
