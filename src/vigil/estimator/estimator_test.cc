// Numerical twins of every analytic Jacobian of the ESKF (style.md §5 (a), (b)): the error-state
// transition against perturbed nominal propagation, the noise Jacobian G, the GPS Jacobians, and
// the lazily propagated cross terms against a dense reference.
#include "vigil/estimator/estimator.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <cmath>
#include <limits>

#include "vigil/core/error.h"
#include "vigil/core/numerical_jacobian.h"
#include "vigil/core/random.h"
#include "vigil/core/so3.h"
#include "vigil/estimator/propagation.h"

namespace vigil {
namespace {

using Eigen::Matrix3d;
using Eigen::MatrixXd;
using Eigen::Vector3d;
using Eigen::VectorXd;
using I = ErrorIndex;

Vector3d GravityNed() { return {0.0, 0.0, 9.81}; }

NominalState TurningState() {
  NominalState x;
  x.p_NB = Vector3d(100.0, -20.0, -150.0);
  x.q_BN = ExpQ(Vector3d(0.2, -0.1, 0.8));
  x.v_B = Vector3d(25.0, 0.5, -0.8);
  x.beta_a = Vector3d(0.3, -0.2, 0.1);
  x.beta_w = Vector3d(0.01, -0.02, 0.015);
  return x;
}

constexpr VelocityErrorFrame kFrames[] = {VelocityErrorFrame::kWorld, VelocityErrorFrame::kBody};

const char* Name(VelocityErrorFrame f) {
  return f == VelocityErrorFrame::kWorld ? "world" : "body";
}

/// x ⊕ δx with the filter's conventions (math.md §3.1; velocity error per `frame`).
NominalState Perturb(const NominalState& x, const Vector15d& dx,
                     VelocityErrorFrame frame = VelocityErrorFrame::kBody) {
  NominalState t = x;
  t.p_NB += dx.segment<3>(I::kP);
  t.q_BN = (ExpQ(dx.segment<3>(I::kTheta)) * x.q_BN).normalized();
  if (frame == VelocityErrorFrame::kWorld) {
    t.v_B = t.R_BN() * (x.v_N() + dx.segment<3>(I::kV));
  } else {
    t.v_B += dx.segment<3>(I::kV);
  }
  t.beta_a += dx.segment<3>(I::kBetaA);
  t.beta_w += dx.segment<3>(I::kBetaW);
  return t;
}

/// true ⊖ nominal.
Vector15d Difference(const NominalState& t, const NominalState& x,
                     VelocityErrorFrame frame = VelocityErrorFrame::kBody) {
  Vector15d d;
  d.segment<3>(I::kP) = t.p_NB - x.p_NB;
  d.segment<3>(I::kTheta) = AttitudeError(t.q_BN, x.q_BN);
  d.segment<3>(I::kV) =
      frame == VelocityErrorFrame::kWorld ? Vector3d(t.v_N() - x.v_N()) : Vector3d(t.v_B - x.v_B);
  d.segment<3>(I::kBetaA) = t.beta_a - x.beta_a;
  d.segment<3>(I::kBetaW) = t.beta_w - x.beta_w;
  return d;
}

ImuStepInput InputFor(const NominalState& x, const Vector3d& w_m, const Vector3d& a_m, double dt) {
  return ImuStepInput{w_m - x.beta_w, a_m - x.beta_a, dt};
}

/// Central-difference Jacobian of one nominal step with respect to the error state.
Matrix15d NumericStepJacobian(const NominalState& x, const Vector3d& w_m, const Vector3d& a_m,
                              double dt, VelocityErrorFrame frame) {
  const double eps = 1e-6;
  Matrix15d J;
  const NominalState x1 = PropagateNominal(x, InputFor(x, w_m, a_m, dt), GravityNed());
  for (int i = 0; i < 15; ++i) {
    Vector15d d = Vector15d::Zero();
    d[i] = eps;
    const NominalState tp = Perturb(x, d, frame);
    const NominalState tm = Perturb(x, -d, frame);
    J.col(i) =
        (Difference(PropagateNominal(tp, InputFor(tp, w_m, a_m, dt), GravityNed()), x1, frame) -
         Difference(PropagateNominal(tm, InputFor(tm, w_m, a_m, dt), GravityNed()), x1, frame)) /
        (2 * eps);
  }
  return J;
}

TEST(ErrorTransition, MatchesNumericJacobianOfTheNominalStepToThirdOrder) {
  // Φ is a truncated series of the exact transition: its mismatch with the Jacobian of the
  // nominal step must shrink as Δt³ (halving Δt divides it by 8), and be a small fraction of the
  // step's own change Φ - I at the IMU rate.
  const NominalState x = TurningState();
  const Vector3d w_m(0.05, -0.1, 0.3);
  const Vector3d a_m(0.4, 2.0, -9.5);
  for (const VelocityErrorFrame frame : kFrames) {
    double previous = 0.0;
    for (const double dt : {0.02, 0.01, 0.005}) {
      const ImuStepInput u = InputFor(x, w_m, a_m, dt);
      const Matrix15d F =
          ComputeErrorTransition(x, PropagateNominal(x, u, GravityNed()), u, GravityNed(), frame)
              .ToDense();
      const double mismatch = (NumericStepJacobian(x, w_m, a_m, dt, frame) - F).norm();
      EXPECT_LT(mismatch, 1e-3 * (F - Matrix15d::Identity()).norm()) << Name(frame) << " dt " << dt;
      if (previous > 0.0) {
        EXPECT_GT(previous / mismatch, 6.0) << Name(frame) << " dt " << dt;
      }
      previous = mismatch;
    }
  }
}

TEST(ErrorTransition, ComposedTransitionMatchesOneSecondOfPropagation) {
  for (const VelocityErrorFrame frame : kFrames) {
    NominalState x = TurningState();
    Rng rng(5);
    const Vector15d dx0 = 1e-6 * rng.NormalVector<15>();
    NominalState t = Perturb(x, dx0, frame);
    ErrorTransition phi_acc = ErrorTransition::Identity();
    const double dt = 0.005;
    for (int k = 0; k < 200; ++k) {
      const double s = k * dt;
      const Vector3d w_m(0.05 * std::sin(s), -0.1, 0.3 * std::cos(2 * s));
      const Vector3d a_m(0.4, 2.0 * std::cos(s), -9.5);
      const ImuStepInput u = InputFor(x, w_m, a_m, dt);
      const NominalState x_next = PropagateNominal(x, u, GravityNed());
      phi_acc = Compose(ComputeErrorTransition(x, x_next, u, GravityNed(), frame), phi_acc);
      x = x_next;
      t = PropagateNominal(t, InputFor(t, w_m, a_m, dt), GravityNed());
    }
    const Vector15d predicted = phi_acc.ToDense() * dx0;
    const Vector15d actual = Difference(t, x, frame);
    // Global error O(Δt²) plus the O(|δx|²) linearisation error.
    EXPECT_LT((actual - predicted).norm(), 1e-4 * actual.norm()) << Name(frame);
  }
}

TEST(ErrorTransition, SecondOrderBlocksEqualDenseSeries) {
  const NominalState x = TurningState();
  const ImuStepInput u{Vector3d(0.1, -0.2, 0.3), Vector3d(1.0, 2.0, -9.0), 0.01};
  for (const VelocityErrorFrame frame : kFrames) {
    const Matrix15d A = ContinuousErrorDynamics(x, u, GravityNed(), frame) * u.dt_s;
    const Matrix15d expected = Matrix15d::Identity() + A + 0.5 * A * A;
    EXPECT_LT((ComputeErrorTransition(x, x, u, GravityNed(), frame).ToDense() - expected).norm(),
              1e-13)
        << Name(frame);
  }
}

TEST(ErrorTransition, ComposeAndApplyLeftMatchDenseProducts) {
  const NominalState x = TurningState();
  const ErrorTransition a = ComputeErrorTransition(
      x, x, ImuStepInput{Vector3d(0.1, -0.2, 0.3), Vector3d(1.0, 2.0, -9.0), 0.01}, GravityNed(),
      VelocityErrorFrame::kBody);
  const ErrorTransition b = ComputeErrorTransition(
      x, x, ImuStepInput{Vector3d(-0.3, 0.2, 0.1), Vector3d(0.5, -1.0, -9.8), 0.02}, GravityNed(),
      VelocityErrorFrame::kBody);
  EXPECT_LT((Compose(b, a).ToDense() - b.ToDense() * a.ToDense()).norm(), 1e-12);
  Rng rng(1);
  MatrixXd M(15, 7);
  for (int i = 0; i < M.size(); ++i) M.data()[i] = rng.Normal();
  const MatrixXd expected = a.ToDense() * M;
  ApplyTransitionLeft(a, M);
  EXPECT_LT((M - expected).norm(), 1e-12);
}

TEST(ProcessNoise, NoiseJacobianMatchesPerturbedInputs) {
  // δx₁ ≈ Φ δx₀ + G η Δt with η = [η_a, η_ω] entering as a_t = a_m - β - η_a, ω_t = ω_m - β - η_ω
  // (math.md 2.1); checks the E1-corrected -[v_b]_× η_ω term.
  const NominalState x = TurningState();
  const Vector3d w_m(0.05, -0.1, 0.3);
  const Vector3d a_m(0.4, 2.0, -9.5);
  const double dt = 0.005;
  const NominalState x1 = PropagateNominal(x, InputFor(x, w_m, a_m, dt), GravityNed());
  const Matrix3d Vx = Skew(x.v_B);
  Rng rng(9);
  for (int trial = 0; trial < 10; ++trial) {
    const Vector3d eta_a = 1e-4 * rng.NormalVector<3>();
    const Vector3d eta_w = 1e-5 * rng.NormalVector<3>();
    const NominalState t1 = PropagateNominal(
        x, ImuStepInput{w_m - x.beta_w - eta_w, a_m - x.beta_a - eta_a, dt}, GravityNed());
    const Vector15d d = Difference(t1, x1);
    Vector15d expected = Vector15d::Zero();
    expected.segment<3>(I::kTheta) = eta_w * dt;
    expected.segment<3>(I::kV) = (-eta_a - Vx * eta_w) * dt;
    // δp picks up only second-order terms (½Δt² Rᵀ(...)), so compare θ and v blocks.
    EXPECT_LT((d.segment<6>(I::kTheta) - expected.segment<6>(I::kTheta)).norm(),
              0.02 * expected.segment<6>(I::kTheta).norm());
  }
}

TEST(ProcessNoise, WorldVelocityNoiseJacobianMatchesPerturbedInputs) {
  // World velocity error: δv_N ≈ -Rᵀ η_a Δt (no gyro-noise term), δθ ≈ η_ω Δt.
  const NominalState x = TurningState();
  const Vector3d w_m(0.05, -0.1, 0.3);
  const Vector3d a_m(0.4, 2.0, -9.5);
  const double dt = 0.005;
  const VelocityErrorFrame world = VelocityErrorFrame::kWorld;
  const NominalState x1 = PropagateNominal(x, InputFor(x, w_m, a_m, dt), GravityNed());
  Rng rng(19);
  for (int trial = 0; trial < 10; ++trial) {
    const Vector3d eta_a = 1e-4 * rng.NormalVector<3>();
    const Vector3d eta_w = 1e-5 * rng.NormalVector<3>();
    const NominalState t1 = PropagateNominal(
        x, ImuStepInput{w_m - x.beta_w - eta_w, a_m - x.beta_a - eta_a, dt}, GravityNed());
    const Vector15d d = Difference(t1, x1, world);
    Vector15d expected = Vector15d::Zero();
    expected.segment<3>(I::kTheta) = eta_w * dt;
    expected.segment<3>(I::kV) = -x.R_BN().transpose() * eta_a * dt;
    EXPECT_LT((d.segment<6>(I::kTheta) - expected.segment<6>(I::kTheta)).norm(),
              0.02 * expected.segment<6>(I::kTheta).norm());
  }
  ImuNoise n;
  const Matrix15d Q = DiscreteProcessNoise(x, n, dt, world);
  EXPECT_LT((Q.block<3, 3>(I::kV, I::kV) -
             n.accel_noise_density * n.accel_noise_density * dt * Matrix3d::Identity())
                .norm(),
            1e-18);
  EXPECT_EQ((Q.block<3, 3>(I::kTheta, I::kV)), Matrix3d::Zero());
}

TEST(ProcessNoise, ExplicitBlocksEqualGQiGt) {
  const Vector3d v_B(25.0, 0.5, -0.8);
  ImuNoise n;
  const double dt = 0.005;
  Eigen::Matrix<double, 15, 12> G = Eigen::Matrix<double, 15, 12>::Zero();
  G.block<3, 3>(I::kTheta, 3) = Matrix3d::Identity();
  G.block<3, 3>(I::kV, 0) = -Matrix3d::Identity();
  G.block<3, 3>(I::kV, 3) = -Skew(v_B);
  G.block<3, 3>(I::kBetaA, 6) = Matrix3d::Identity();
  G.block<3, 3>(I::kBetaW, 9) = Matrix3d::Identity();
  Eigen::Matrix<double, 12, 1> qi;
  qi << Vector3d::Constant(n.accel_noise_density * n.accel_noise_density * dt),
      Vector3d::Constant(n.gyro_noise_density * n.gyro_noise_density * dt),
      Vector3d::Constant(n.accel_random_walk * n.accel_random_walk * dt),
      Vector3d::Constant(n.gyro_random_walk * n.gyro_random_walk * dt);
  const Matrix15d expected = G * qi.asDiagonal() * G.transpose();
  NominalState x;
  x.v_B = v_B;
  EXPECT_LT((DiscreteProcessNoise(x, n, dt, VelocityErrorFrame::kBody) - expected).norm(), 1e-15);
}

NominalState PerturbDynamic(const NominalState& x, const VectorXd& dx) {
  return Perturb(x, Vector15d(dx));
}

EstimatorOptions DefaultOptions() {
  EstimatorOptions o;
  o.gps.gate_probability = 1.0;  // no gate: the Jacobian tests use large residuals
  return o;
}

TEST(GpsUpdate, PositionJacobianWithLeverArmMatchesNumeric) {
  const NominalState x = TurningState();
  const Vector3d l(0.3, -0.2, -0.1);
  auto h = [&](const NominalState& s) { return Vector3d(s.p_NB + s.R_BN().transpose() * l); };
  const MatrixXd H_num = NumericalJacobian(h, x, PerturbDynamic, 15);
  Eigen::Matrix<double, 3, 15> H = Eigen::Matrix<double, 3, 15>::Zero();
  H.block<3, 3>(0, I::kP) = Matrix3d::Identity();
  H.block<3, 3>(0, I::kTheta) = x.R_BN().transpose() * Skew(l);
  EXPECT_LT((H - H_num).norm(), 1e-7);
}

TEST(GpsUpdate, VelocityJacobianMatchesNumeric) {
  const NominalState x = TurningState();
  auto h = [](const NominalState& s) { return Vector3d(s.R_BN().transpose() * s.v_B); };
  const MatrixXd H_num = NumericalJacobian(h, x, PerturbDynamic, 15);
  Eigen::Matrix<double, 3, 15> H = Eigen::Matrix<double, 3, 15>::Zero();
  H.block<3, 3>(0, I::kTheta) = x.R_BN().transpose() * Skew(x.v_B);
  H.block<3, 3>(0, I::kV) = x.R_BN().transpose();
  EXPECT_LT((H - H_num).norm(), 1e-6);
}

TEST(GpsUpdate, LeverArmFixIsFusedAtTheAntenna) {
  EstimatorOptions o = DefaultOptions();
  o.gps.lever_arm_B = Vector3d(1.0, 0.0, -0.5);
  NominalState x0 = TurningState();
  Estimator est(o, ImuNoise{}, x0);
  GpsFix fix;
  fix.t_ns = x0.t_ns;
  fix.p_N = x0.p_NB + x0.R_BN().transpose() * o.gps.lever_arm_B;
  fix.R_p = 0.01 * Matrix3d::Identity();
  const auto reports = est.UpdateGps(fix);
  ASSERT_EQ(reports.size(), 1u);
  EXPECT_TRUE(reports[0].accepted);
  EXPECT_LT(reports[0].innovation.norm(), 1e-12);
  EXPECT_LT((est.state().p_NB - x0.p_NB).norm(), 1e-12);
}

TEST(GpsUpdate, InvalidFixesAreRejectedWithAReasonAndNeverFused) {
  const NominalState x0 = TurningState();
  Estimator est(DefaultOptions(), ImuNoise{}, x0);
  const Matrix15d P0 = est.CoreCovariance();
  auto expect_rejected = [&](const GpsFix& fix, const std::string& what) {
    const auto reports = est.UpdateGps(fix);
    ASSERT_EQ(reports.size(), 1u) << what;
    EXPECT_FALSE(reports[0].accepted) << what;
    EXPECT_FALSE(reports[0].reason.empty()) << what;
    EXPECT_EQ(est.state().p_NB, x0.p_NB) << what;
    EXPECT_EQ(est.CoreCovariance(), P0) << what;
  };
  GpsFix good;
  good.t_ns = x0.t_ns;
  good.p_N = x0.p_NB + Vector3d(1, 1, 1);
  good.R_p = Matrix3d::Identity();
  GpsFix nan_fix = good;
  nan_fix.p_N.x() = std::nan("");
  expect_rejected(nan_fix, "NaN position");
  GpsFix zero_cov = good;
  zero_cov.R_p.setZero();
  expect_rejected(zero_cov, "zero covariance");
  GpsFix nan_cov = good;
  nan_cov.R_p(1, 1) = std::nan("");
  expect_rejected(nan_cov, "NaN covariance");
  GpsFix huge_cov = good;
  huge_cov.R_p *= 1e12;
  expect_rejected(huge_cov, "absurd covariance");
  GpsFix negative = good;
  negative.R_p(2, 2) = -1.0;
  expect_rejected(negative, "negative variance");
  GpsFix old = good;
  old.t_ns = x0.t_ns - 1;
  expect_rejected(old, "out of order");
}

TEST(GpsUpdate, GateRejectsOutliersAndReportsNis) {
  EstimatorOptions o;
  o.gps.gate_probability = 0.999;
  const NominalState x0 = TurningState();
  Estimator est(o, ImuNoise{}, x0);
  GpsFix fix;
  fix.t_ns = x0.t_ns;
  fix.p_N = x0.p_NB + Vector3d(50.0, 0.0, 0.0);  // 50 m against σ ≈ 0.3 m
  fix.R_p = 0.09 * Matrix3d::Identity();
  const auto rep = est.UpdateGps(fix).front();
  EXPECT_FALSE(rep.accepted);
  EXPECT_EQ(rep.reason, "gate");
  EXPECT_GT(rep.nis, rep.gate);
  EXPECT_NEAR(rep.gate, 16.266, 1e-2);
  EXPECT_EQ(est.state().p_NB, x0.p_NB);
}

// A rows × cols matrix of standard normal entries, drawn in storage order.
MatrixXd NormalMatrix(Rng& rng, int rows, int cols) {
  MatrixXd A(rows, cols);
  for (int i = 0; i < A.size(); ++i) A.data()[i] = rng.Normal();
  return A;
}

// A well-conditioned random n × n covariance, L Lᵀ + I.
MatrixXd RandomCovariance(Rng& rng, int n) {
  const MatrixXd L = NormalMatrix(rng, n, n);
  return L * L.transpose() + MatrixXd::Identity(n, n);
}

TEST(Update, ExpandedJosephEqualsTextbookForm) {
  Rng rng(2);
  const int n = 27;
  const MatrixXd P0 = RandomCovariance(rng, n);
  const MatrixXd H = NormalMatrix(rng, 4, n);
  const MatrixXd R = 0.3 * MatrixXd::Identity(4, 4);
  VectorXd r(4);
  r << 0.1, -0.2, 0.3, 0.05;
  MatrixXd P = P0;
  const UpdateSolution sol = EkfUpdate(P, H, r, R, 1e9, 0, MeasurementKind::kCamera);
  ASSERT_TRUE(sol.report.accepted);
  const MatrixXd S = H * P0 * H.transpose() + R;
  const MatrixXd K = P0 * H.transpose() * S.inverse();
  const MatrixXd IKH = MatrixXd::Identity(n, n) - K * H;
  const MatrixXd joseph = IKH * P0 * IKH.transpose() + K * R * K.transpose();
  EXPECT_LT((P - joseph).norm(), 1e-9 * joseph.norm());
  EXPECT_LT((sol.dx - K * r).norm(), 1e-12);
  EXPECT_NEAR(sol.report.nis, r.dot(S.inverse() * r), 1e-12);
}

// A random m-row measurement over the columns `cols` of an n-state: H_c over those columns
// (square upper-triangular when m is their count, like the MSCKF's QR factor), H the same
// zero-padded to n columns, r ~ N(0, 1) and R = noise_var I.
struct ColumnMeasurement {
  MatrixXd H_c, H, R;
  VectorXd r;
};
ColumnMeasurement RandomColumnMeasurement(Rng& rng, int n, const std::vector<int>& cols, int m,
                                          double noise_var) {
  const int c = static_cast<int>(cols.size());
  ColumnMeasurement z;
  z.H_c = NormalMatrix(rng, m, c);
  if (m == c) z.H_c = z.H_c.triangularView<Eigen::Upper>().toDenseMatrix().eval();
  z.H = MatrixXd::Zero(m, n);
  for (int k = 0; k < c; ++k) z.H.col(cols[k]) = z.H_c.col(k);
  z.R = noise_var * MatrixXd::Identity(m, m);
  z.r = NormalMatrix(rng, m, 1);
  return z;
}

TEST(Update, ColumnFormEqualsTheDenseUpdate) {
  // The MSCKF passes only the columns where its H is not zero, and after its QR compression a
  // square upper-triangular H (which takes the triangular products): both must give the dense
  // update on the zero-padded H.
  Rng rng(3);
  const int n = 27;
  const MatrixXd P0 = RandomCovariance(rng, n);
  const std::vector<int> cols = {3, 4, 5, 15, 16, 17, 18, 19, 20, 26};
  const int c = static_cast<int>(cols.size());
  for (const int m : {4, c}) {
    const auto [H_c, H, R, r] = RandomColumnMeasurement(rng, n, cols, m, 0.3);
    MatrixXd P_dense = P0;
    MatrixXd P_cols = P0;
    const UpdateSolution dense = EkfUpdate(P_dense, H, r, R, 1e9, 0, MeasurementKind::kCamera);
    const UpdateSolution sparse =
        EkfUpdate(P_cols, H_c, cols, r, R, 1e9, 0, MeasurementKind::kCamera);
    ASSERT_TRUE(dense.report.accepted && sparse.report.accepted) << "m = " << m;
    EXPECT_LT((P_cols - P_dense).norm(), 1e-12 * P_dense.norm()) << "m = " << m;
    EXPECT_LT((sparse.dx - dense.dx).norm(), 1e-12 * (1.0 + dense.dx.norm())) << "m = " << m;
    EXPECT_NEAR(sparse.report.nis, dense.report.nis, 1e-12 * dense.report.nis) << "m = " << m;
  }
}

TEST(Update, OptimalGainFormEqualsTheJosephFormForTheOptimalGain) {
  // The two covariance forms differ only in how the computed gain's rounding enters P: on a
  // well-conditioned covariance they give the same posterior, state correction and NIS, through
  // the dense update, the column form and its triangular (QR-compressed) path.
  Rng rng(4);
  const int n = 31;
  const MatrixXd P0 = RandomCovariance(rng, n);
  const std::vector<int> cols = {0, 1, 2, 6, 7, 8, 21, 22, 23, 24, 30};
  const int c = static_cast<int>(cols.size());
  for (const int m : {1, 5, c}) {
    const auto [H_c, H, R, r] = RandomColumnMeasurement(rng, n, cols, m, 0.2);
    MatrixXd P_joseph = P0, P_dense = P0, P_cols = P0;
    const UpdateSolution joseph = EkfUpdate(P_joseph, H, r, R, 1e9, 0, MeasurementKind::kCamera);
    const UpdateSolution dense =
        EkfUpdate(P_dense, H, r, R, 1e9, 0, MeasurementKind::kCamera, CovarianceForm::kOptimalGain);
    const UpdateSolution sparse = EkfUpdate(P_cols, H_c, cols, r, R, 1e9, 0,
                                            MeasurementKind::kCamera, CovarianceForm::kOptimalGain);
    ASSERT_TRUE(joseph.report.accepted && dense.report.accepted && sparse.report.accepted);
    for (const auto* P : {&P_dense, &P_cols}) {
      EXPECT_LT((*P - P_joseph).norm(), 1e-11 * P_joseph.norm()) << "m = " << m;
      EXPECT_TRUE(P->isApprox(P->transpose(), 0.0)) << "m = " << m << ": not exactly symmetric";
    }
    EXPECT_LT((dense.dx - joseph.dx).norm(), 1e-12 * (1.0 + joseph.dx.norm())) << "m = " << m;
    EXPECT_LT((sparse.dx - joseph.dx).norm(), 1e-12 * (1.0 + joseph.dx.norm())) << "m = " << m;
    EXPECT_NEAR(sparse.report.nis, joseph.report.nis, 1e-12 * joseph.report.nis) << "m = " << m;
  }
}

TEST(Update, BlockAfterBlockEqualsTheStackedUpdate) {
  // The MSCKF's two blocks: a square upper-triangular one over some columns (its features'
  // QR-compressed rows) and a short one over others, overlapping in two (the current pose that
  // both see). Fused block after block they must give the stacked dense update: posterior, δx̂,
  // NIS (the sum) and dof, in either covariance form.
  Rng rng(5);
  const int n = 33;
  const MatrixXd P0 = RandomCovariance(rng, n);
  const std::vector<int> cols_a = {0, 1, 2, 9, 10, 11, 12, 13, 14, 15};
  const std::vector<int> cols_b = {1, 2, 27, 28, 29, 30};
  const int ma = static_cast<int>(cols_a.size());
  const int mb = 4;
  UpdateBlock a{NormalMatrix(rng, ma, ma).triangularView<Eigen::Upper>().toDenseMatrix(), cols_a,
                NormalMatrix(rng, ma, 1), 0.3 * MatrixXd::Identity(ma, ma)};
  UpdateBlock b{NormalMatrix(rng, mb, static_cast<int>(cols_b.size())), cols_b,
                NormalMatrix(rng, mb, 1), 0.5 * MatrixXd::Identity(mb, mb)};
  MatrixXd H = MatrixXd::Zero(ma + mb, n);
  for (int k = 0; k < ma; ++k) H.block(0, cols_a[k], ma, 1) = a.H_c.col(k);
  for (int k = 0; k < static_cast<int>(cols_b.size()); ++k) {
    H.block(ma, cols_b[k], mb, 1) = b.H_c.col(k);
  }
  VectorXd r(ma + mb);
  r << a.r, b.r;
  MatrixXd R = MatrixXd::Zero(ma + mb, ma + mb);
  R.topLeftCorner(ma, ma) = a.R;
  R.bottomRightCorner(mb, mb) = b.R;
  MatrixXd P_stacked = P0;
  const UpdateSolution stacked = EkfUpdate(P_stacked, H, r, R, 1e9, 0, MeasurementKind::kCamera);
  ASSERT_TRUE(stacked.report.accepted);
  for (const CovarianceForm form : {CovarianceForm::kJoseph, CovarianceForm::kOptimalGain}) {
    MatrixXd P = P0;
    const UpdateSolution blocks = EkfUpdate(P, {a, b}, 1e9, 7, MeasurementKind::kCamera, form);
    ASSERT_TRUE(blocks.report.accepted) << ToString(form);
    EXPECT_LT((P - P_stacked).norm(), 1e-11 * P_stacked.norm()) << ToString(form);
    EXPECT_LT((blocks.dx - stacked.dx).norm(), 1e-11 * (1.0 + stacked.dx.norm())) << ToString(form);
    EXPECT_NEAR(blocks.report.nis, stacked.report.nis, 1e-10 * stacked.report.nis);
    EXPECT_EQ(blocks.report.dof, ma + mb);
    EXPECT_EQ(blocks.report.t_ns, 7);
  }
  // The gate applies to the stack's NIS, and a rejected or ill-posed stack leaves P alone.
  MatrixXd P = P0;
  const UpdateSolution gated =
      EkfUpdate(P, {a, b}, 0.5 * stacked.report.nis, 0, MeasurementKind::kCamera);
  EXPECT_FALSE(gated.report.accepted);
  EXPECT_EQ(gated.report.reason, "gate");
  EXPECT_EQ(P, P0);
  UpdateBlock broken = b;
  broken.R(0, 0) = -1e6;  // S not positive definite in the second block
  const UpdateSolution bad = EkfUpdate(P, {a, broken}, 1e9, 0, MeasurementKind::kCamera);
  EXPECT_FALSE(bad.report.accepted);
  EXPECT_EQ(bad.report.reason, "innovation covariance not positive definite");
  EXPECT_EQ(P, P0);
}

TEST(Update, IsCovarianceRejectsAsymmetricIndefiniteAndNonFinite) {
  Matrix3d P = Matrix3d::Identity();
  EXPECT_TRUE(IsCovariance(P));
  P(0, 1) = 1e-3;
  EXPECT_FALSE(IsCovariance(P));  // not symmetric
  P(1, 0) = 1e-3;
  EXPECT_TRUE(IsCovariance(P));
  P(0, 1) = P(1, 0) = 2.0;  // eigenvalues 3 and -1
  EXPECT_FALSE(IsCovariance(P));
  P = Matrix3d::Identity();
  P(2, 2) = std::nan("");
  EXPECT_FALSE(IsCovariance(P));
  EXPECT_FALSE(IsCovariance(MatrixXd::Identity(3, 2)));
}

TEST(Update, JosephKeepsAnIllConditionedCovariancePositiveSemiDefinite) {
  // Eigenvalues from 1e4 to 1e-10 (metres² against radians² of a converged bias) and a precise
  // measurement of a near-null direction: the regime where P - K S Kᵀ loses definiteness to
  // rounding. The Joseph result must stay a covariance and match the exact posterior.
  Rng rng(101);
  const int n = 21;
  MatrixXd Q(n, n);
  for (int i = 0; i < Q.size(); ++i) Q.data()[i] = rng.Normal();
  const Eigen::HouseholderQR<MatrixXd> qr(Q);
  const MatrixXd U = qr.householderQ();
  VectorXd lambda(n);
  for (int i = 0; i < n; ++i) lambda(i) = std::pow(10.0, 4.0 - 14.0 * i / (n - 1));
  const MatrixXd P0 = U * lambda.asDiagonal() * U.transpose();
  MatrixXd H(3, n);
  for (int i = 0; i < H.size(); ++i) H.data()[i] = rng.Normal();
  H.row(0) = 1e3 * U.col(n - 1).transpose();
  const MatrixXd R = 1e-12 * MatrixXd::Identity(3, 3);
  MatrixXd P = 0.5 * (P0 + P0.transpose());
  const UpdateSolution sol =
      EkfUpdate(P, H, VectorXd::Zero(3), R, 1e9, 0, MeasurementKind::kCamera);
  ASSERT_TRUE(sol.report.accepted);
  EXPECT_TRUE(IsCovariance(P));
  // Definite to 1e-13 of the largest variance (rounding is ~1e-16 of it), and the measured
  // near-null direction is now known to about its measurement precision.
  EXPECT_TRUE(IsCovariance(P, 1e-13));
  const VectorXd u = U.col(n - 1);
  EXPECT_LT(u.dot(P * u), 1e-2 * lambda(n - 1));
  EXPECT_LT((sol.dx).norm(), 1e-12);
}

TEST(CloneWindow, LazyCrossTermsEqualDensePropagation) {
  // Reference: propagate the full (15 + 6N) covariance densely with blkdiag(Φ, I) every step.
  EstimatorOptions o;
  NominalState x0 = TurningState();
  Estimator est(o, ImuNoise{}, x0);
  MatrixXd P_ref = est.Covariance();
  NominalState x_ref = x0;
  ImuSample last{0, Vector3d(0.05, -0.1, 0.3), Vector3d(0.4, 2.0, -9.5)};
  est.Propagate(last);
  const TimeNs dt_ns = 5'000'000;
  for (int k = 1; k <= 60; ++k) {
    ImuSample imu{k * dt_ns, Vector3d(0.05, -0.1 + 0.001 * k, 0.3), Vector3d(0.4, 2.0, -9.5)};
    const ImuStepInput u{0.5 * (last.w_B + imu.w_B) - x_ref.beta_w,
                         0.5 * (last.a_B + imu.a_B) - x_ref.beta_a, 0.005};
    const int n = static_cast<int>(P_ref.rows());
    MatrixXd F = MatrixXd::Identity(n, n);
    const NominalState x_next = PropagateNominal(x_ref, u, o.g_N);
    F.topLeftCorner<15, 15>() =
        ComputeErrorTransition(x_ref, x_next, u, o.g_N, o.velocity_error_frame()).ToDense();
    MatrixXd Q = MatrixXd::Zero(n, n);
    Q.topLeftCorner<15, 15>() =
        DiscreteProcessNoise(x_ref, ImuNoise{}, 0.005, o.velocity_error_frame());
    P_ref = F * P_ref * F.transpose() + Q;
    x_ref = x_next;
    est.Propagate(imu);
    last = imu;
    if (k % 10 == 0) {
      est.AugmentClone();
      MatrixXd J = MatrixXd::Zero(n + 6, n);
      J.topRows(n).setIdentity();
      J.block<3, 3>(n, I::kP).setIdentity();
      J.block<3, 3>(n + 3, I::kTheta).setIdentity();
      P_ref = J * P_ref * J.transpose();
    }
  }
  const MatrixXd P = est.Covariance();
  ASSERT_EQ(P.rows(), P_ref.rows());
  EXPECT_LT((P - P_ref).norm(), 1e-10 * P_ref.norm());
  EXPECT_EQ(est.num_clones(), 6);
}

/// A turning estimator propagated 150 ms with a clone every 50 ms (three clones).
Estimator EstimatorWithThreeClones() {
  Estimator est(EstimatorOptions{}, ImuNoise{}, TurningState());
  est.Propagate(ImuSample{0, Vector3d(0.1, 0, 0), Vector3d(0, 0, -9.81)});
  for (int k = 1; k <= 3; ++k) {
    for (int s = 0; s < 10; ++s) {
      est.Propagate(ImuSample{(10 * (k - 1) + s + 1) * 5'000'000LL, Vector3d(0.1, 0, 0),
                              Vector3d(0, 0, -9.81)});
    }
    est.AugmentClone();
  }
  return est;
}

TEST(CloneWindow, MarginalizeRemovesExactlyThatBlock) {
  Estimator est = EstimatorWithThreeClones();
  const MatrixXd before = est.Covariance();
  est.MarginalizeClone(1);
  const MatrixXd after = est.Covariance();
  ASSERT_EQ(after.rows(), before.rows() - 6);
  std::vector<int> keep;
  for (int i = 0; i < before.rows(); ++i) {
    if (i < I::Clone(1) || i >= I::Clone(2)) keep.push_back(i);
  }
  for (std::size_t a = 0; a < keep.size(); ++a) {
    for (std::size_t b = 0; b < keep.size(); ++b) {
      EXPECT_EQ(after(a, b), before(keep[a], keep[b]));
    }
  }
}

TEST(CloneWindow, SetMaxClonesChangesOnlyTheWindowAndRefusesOneNoTrackFits) {
  // The integrity monitor runs a copy of the navigation filter in a shorter window.
  Estimator est = EstimatorWithThreeClones();
  const MatrixXd before = est.Covariance();
  est.SetMaxClones(5);
  EXPECT_EQ(est.options().max_clones, 5);
  EXPECT_EQ(est.num_clones(), 3);
  EXPECT_EQ((est.Covariance() - before).norm(), 0.0);
  // Below visual.min_clones_per_feature (3): no MSCKF track would ever be used.
  try {
    est.SetMaxClones(2);
    ADD_FAILURE() << "a window of 2 clones was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("estimator.max_clones"), std::string::npos) << e.what();
  }
  EXPECT_EQ(est.options().max_clones, 5);
}

TEST(CloneWindow, InflationAddsACommonTranslationAndVelocityNoise) {
  Estimator est = EstimatorWithThreeClones();
  const MatrixXd before = est.Covariance();
  constexpr double kFactor = 9.0;
  est.InflatePositionVelocity(kFactor);
  const MatrixXd after = est.Covariance();
  const Eigen::Matrix3d Q_p = (kFactor - 1.0) * before.block<3, 3>(I::kP, I::kP);
  // Position and velocity variances are kFactor times larger.
  EXPECT_LT((after.block<3, 3>(I::kP, I::kP) - kFactor * before.block<3, 3>(I::kP, I::kP)).norm(),
            1e-12 * after.norm());
  EXPECT_LT((after.block<3, 3>(I::kV, I::kV) - kFactor * before.block<3, 3>(I::kV, I::kV)).norm(),
            1e-12 * after.norm());
  // The translation is common to the pose and every clone: their relative covariance is kept.
  for (int j = 0; j < est.num_clones(); ++j) {
    const int c = I::Clone(j) + I::kCloneP;
    EXPECT_LT((after.block<3, 3>(c, c) - before.block<3, 3>(c, c) - Q_p).norm(),
              1e-12 * after.norm());
    EXPECT_LT((after.block<3, 3>(I::kP, c) - before.block<3, 3>(I::kP, c) - Q_p).norm(),
              1e-12 * after.norm());
  }
  // Attitude and biases, and their correlations with position and velocity, are unchanged.
  for (const int a : {I::kTheta, I::kBetaA, I::kBetaW}) {
    for (const int b : {I::kP, I::kTheta, I::kV, I::kBetaA, I::kBetaW}) {
      EXPECT_EQ((after.block<3, 3>(a, b) - before.block<3, 3>(a, b)).norm(), 0.0);
    }
  }
  // A positive semi-definite addition: no eigenvalue decreases (the clone window of this test is
  // singular to round-off, the core and its first clone being equal).
  const auto min_eig = [](const MatrixXd& P) {
    return Eigen::SelfAdjointEigenSolver<MatrixXd>(P).eigenvalues().minCoeff();
  };
  EXPECT_GE(min_eig(after), min_eig(before) - 1e-12 * before.norm());
  EXPECT_THROW(est.InflatePositionVelocity(0.5), InputError);
  EXPECT_THROW(est.InflatePositionVelocity(std::numeric_limits<double>::quiet_NaN()), InputError);
  EXPECT_THROW(est.InflatePositionVelocity(std::numeric_limits<double>::infinity()), InputError);
}

TEST(Landmarks, AugmentationEqualsAnUninformedLandmarkUpdatedByItsMeasurement) {
  // Reference: the joint Gaussian of [δx; δf] with an uninformative prior on δf (σ 1e4 m),
  // updated by r = H_x δx + H_f δf + n. It must leave P_xx unchanged (the measurement only
  // locates the landmark) and give the P_ff, P_fx and estimate of the closed form.
  Estimator est = EstimatorWithThreeClones();
  const int n = est.ErrorSize();
  Rng rng(21);
  MatrixXd H_x(3, n);
  for (int i = 0; i < H_x.size(); ++i) H_x(i) = 0.01 * rng.Normal();
  Matrix3d H_f;
  H_f << 2.0, 0.3, -0.1, 0.0, 1.5, 0.4, 0.0, 0.0, 1.2;
  const Vector3d r(0.02, -0.01, 0.03);
  const Matrix3d R = 1e-6 * Matrix3d::Identity();
  const Vector3d p_f(40.0, 10.0, 0.0);
  const MatrixXd P = est.Covariance();
  est.AugmentLandmark(7, p_f, H_x, H_f, r, R);

  constexpr double kPriorVar = 1e8;
  MatrixXd P_joint = MatrixXd::Zero(n + 3, n + 3);
  P_joint.topLeftCorner(n, n) = P;
  P_joint.bottomRightCorner<3, 3>() = kPriorVar * Matrix3d::Identity();
  MatrixXd H(3, n + 3);
  H << H_x, H_f;
  const MatrixXd S = H * P_joint * H.transpose() + R;
  const MatrixXd K = P_joint * H.transpose() * S.inverse();
  const MatrixXd P_post = P_joint - K * S * K.transpose();
  const VectorXd dx = K * r;

  ASSERT_EQ(est.num_landmarks(), 1);
  ASSERT_EQ(est.ErrorSize(), n + 3);
  EXPECT_EQ(est.LandmarkIndex(0), n);
  EXPECT_EQ(est.FindLandmark(7), 0);
  EXPECT_EQ(est.FindLandmark(8), -1);
  const MatrixXd P_aug = est.Covariance();
  EXPECT_LT((P_aug.topLeftCorner(n, n) - P).norm(), 1e-15 * P.norm());
  EXPECT_LT((P_aug - P_post).norm(), 1e-5 * P_aug.norm());
  EXPECT_LT((est.landmarks()[0].p_N - (p_f + dx.tail<3>())).norm(), 1e-6);
  EXPECT_THROW(est.AugmentLandmark(7, p_f, MatrixXd::Zero(3, n + 3), H_f, r, R), InputError);
  EXPECT_THROW(est.AugmentLandmark(9, p_f, H_x, H_f, r, R), InputError);  // wrong width
  EXPECT_THROW(est.AugmentLandmark(9, p_f, MatrixXd::Zero(3, n + 3), Matrix3d::Zero(), r, R),
               InputError);  // singular H_f
}

/// EstimatorWithThreeClones() plus one landmark correlated with the pose and the clones.
Estimator EstimatorWithClonesAndALandmark() {
  Estimator est = EstimatorWithThreeClones();
  MatrixXd H_x = MatrixXd::Zero(3, est.ErrorSize());
  H_x.block<3, 3>(0, I::kP) = -Matrix3d::Identity();
  H_x.block<3, 3>(0, I::Clone(1) + I::kCloneTheta) = 0.3 * Matrix3d::Identity();
  est.AugmentLandmark(3, Vector3d(30, -5, 0), H_x, Matrix3d::Identity(), Vector3d::Zero(),
                      0.01 * Matrix3d::Identity());
  return est;
}

TEST(Update, ColumnUpdateOnTheStoredBlocksEqualsTheDenseUpdate) {
  // Estimator::Update over columns works on the stored core, cross and clone blocks (with cross
  // terms still pending from propagation) and never assembles P: it must give the dense update
  // over the whole state, with the same injection and attitude reset, in both covariance forms.
  for (const CovarianceForm form : {CovarianceForm::kJoseph, CovarianceForm::kOptimalGain}) {
    Estimator a = EstimatorWithClonesAndALandmark();
    a.AddIndependentAux(AuxKind::kWind, Eigen::Vector2d(1.0, -2.0),
                        4.0 * Eigen::Matrix2d::Identity(), 0.1);
    for (int s = 1; s <= 7; ++s) {  // the cross terms are stale from here
      a.Propagate(ImuSample{150'000'000LL + s * 5'000'000LL, Vector3d(0.1, 0.02, 0),
                            Vector3d(0.1, 0, -9.81)});
    }
    a.SetCovarianceForm(form);
    Estimator b = a;
    const int n = a.ErrorSize();
    const int landmark = a.LandmarkIndex(0);
    const int wind = a.AuxIndex(AuxKind::kWind);
    const std::vector<int> cols = {I::kP + 2,
                                   I::kTheta,
                                   I::kTheta + 1,
                                   I::kTheta + 2,
                                   I::kV,
                                   I::Clone(1) + I::kCloneTheta,
                                   I::Clone(2) + I::kCloneP,
                                   landmark,
                                   landmark + 2,
                                   wind,
                                   wind + 1};
    Rng rng(form == CovarianceForm::kJoseph ? 11 : 12);
    for (const int m : {1, 3}) {
      const auto [H_c, H, R, r] = RandomColumnMeasurement(rng, n, cols, m, 0.05);
      const UpdateReport blocks = a.Update(H_c, cols, r, R, 1e9, MeasurementKind::kAirspeed);
      const UpdateReport dense = b.Update(H, r, R, 1e9, MeasurementKind::kAirspeed);
      ASSERT_TRUE(blocks.accepted && dense.accepted) << "m = " << m;
      EXPECT_NEAR(blocks.nis, dense.nis, 1e-12 * dense.nis) << "m = " << m;
      const MatrixXd P_a = a.Covariance(), P_b = b.Covariance();
      EXPECT_LT((P_a - P_b).norm(), 1e-12 * P_b.norm()) << "m = " << m;
      EXPECT_TRUE(P_a.isApprox(P_a.transpose(), 0.0)) << "m = " << m << ": not exactly symmetric";
      EXPECT_LT((a.state().p_NB - b.state().p_NB).norm(), 1e-12) << "m = " << m;
      EXPECT_LT(AttitudeError(a.state().q_BN, b.state().q_BN).norm(), 1e-14) << "m = " << m;
      EXPECT_LT(AttitudeError(a.clones()[1].q_BN, b.clones()[1].q_BN).norm(), 1e-14);
      EXPECT_LT((a.landmarks()[0].p_N - b.landmarks()[0].p_N).norm(), 1e-12);
      EXPECT_LT((*a.Aux(AuxKind::kWind) - *b.Aux(AuxKind::kWind)).norm(), 1e-12);
    }
  }
}

TEST(Landmarks, AugmentationGoesInFrontOfTheAuxiliaryStates) {
  // With a landmark and an auxiliary state already in, and cross terms pending, the new landmark
  // enters between them: its rows and columns are the closed form's (P_fx = −H_f⁻¹ H_x P,
  // P_ff = H_f⁻¹(H_x P H_xᵀ + R)H_f⁻ᵀ) and every other entry keeps its value.
  Estimator est = EstimatorWithClonesAndALandmark();
  est.AddIndependentAux(AuxKind::kWind, Eigen::Vector2d(1.0, -2.0),
                        4.0 * Eigen::Matrix2d::Identity(), 0.1);
  for (int s = 1; s <= 5; ++s) {
    est.Propagate(
        ImuSample{150'000'000LL + s * 5'000'000LL, Vector3d(0.1, 0, 0), Vector3d(0, 0, -9.81)});
  }
  const int n = est.ErrorSize();
  const MatrixXd P = est.Covariance();
  MatrixXd H_x = MatrixXd::Zero(3, n);
  Rng rng(22);
  for (const int col : {I::kP, I::kP + 1, I::Clone(0) + 2, I::Clone(2) + 4, n - 1}) {
    H_x.col(col) = 0.1 * rng.NormalVector<3>();
  }
  Matrix3d H_f;
  H_f << 1.5, 0.2, 0.0, -0.1, 1.1, 0.3, 0.0, 0.2, 0.9;
  const Matrix3d R = 1e-4 * Matrix3d::Identity();
  est.AugmentLandmark(8, Vector3d(10, 20, 0), H_x, H_f, Vector3d(0.1, 0, -0.1), R);
  const Matrix3d H_f_inv = H_f.inverse();
  const MatrixXd P_fx = -H_f_inv * H_x * P;
  const Matrix3d P_ff = H_f_inv * (H_x * P * H_x.transpose() + R) * H_f_inv.transpose();
  const int at = est.LandmarkIndex(1);
  ASSERT_EQ(at, n - 2);  // in front of the two wind states
  ASSERT_EQ(est.AuxIndex(AuxKind::kWind), n + 1);
  std::vector<int> old;  // the old states' indices in the new layout
  for (int k = 0; k < n + 3; ++k) {
    if (k < at || k >= at + 3) old.push_back(k);
  }
  const MatrixXd P_new = est.Covariance();
  EXPECT_LT((MatrixXd(P_new(old, old)) - P).norm(), 1e-15 * P.norm());
  EXPECT_LT((MatrixXd(P_new(Eigen::seqN(at, 3), old)) - P_fx).norm(), 1e-13 * P_fx.norm());
  EXPECT_LT((P_new.block<3, 3>(at, at) - P_ff).norm(), 1e-13 * P_ff.norm());
  EXPECT_TRUE(P_new.isApprox(P_new.transpose(), 0.0));
  EXPECT_EQ(est.FindLandmark(8), 1);
}

TEST(Landmarks, CloneOperationsKeepTheLandmarkBlockLast) {
  // A clone taken, moved or marginalised with a landmark in the state: the landmark's rows and
  // columns move with it, unchanged, and the clone blocks behave as without a landmark.
  Estimator est = EstimatorWithClonesAndALandmark();
  Estimator ref = EstimatorWithThreeClones();  // the same without the landmark
  auto expect_clone_part_equal = [&] {
    const MatrixXd P = est.Covariance();
    const MatrixXd Q = ref.Covariance();
    const int n = static_cast<int>(Q.rows());
    EXPECT_LT((P.topLeftCorner(n, n) - Q).norm(), 1e-15 * Q.norm());
    EXPECT_EQ(est.LandmarkIndex(0), n);
  };
  const MatrixXd before = est.Covariance();
  const int l0 = est.LandmarkIndex(0);
  const Matrix3d P_ff = before.block<3, 3>(l0, l0);
  const Eigen::Matrix<double, 3, 3> P_fp = before.block<3, 3>(l0, I::kP);
  for (Estimator* e : {&est, &ref}) {
    for (int s = 0; s < 10; ++s) {
      e->Propagate(ImuSample{(31 + s) * 5'000'000LL, Vector3d(0.1, 0, 0), Vector3d(0, 0, -9.81)});
    }
    e->AugmentClone();
  }
  expect_clone_part_equal();
  const MatrixXd after = est.Covariance();
  const int l1 = est.LandmarkIndex(0);
  EXPECT_EQ(l1, l0 + I::kCloneSize);
  EXPECT_EQ((after.block<3, 3>(l1, l1) - P_ff).norm(), 0.0);  // landmarks do not propagate
  // The new clone copies the pose's correlation with the landmark at the clone time.
  const int c = I::Clone(3) + I::kCloneP;
  EXPECT_LT((after.block<3, 3>(l1, c) - after.block<3, 3>(l1, I::kP)).norm(), 1e-15);
  EXPECT_GT(P_fp.norm(), 0.0);
  est.MoveCloneToBack(0);
  ref.MoveCloneToBack(0);
  expect_clone_part_equal();
  est.MarginalizeClone(1);
  ref.MarginalizeClone(1);
  expect_clone_part_equal();
  EXPECT_EQ(
      (est.Covariance().block<3, 3>(est.LandmarkIndex(0), est.LandmarkIndex(0)) - P_ff).norm(),
      0.0);
}

TEST(Landmarks, MarginalizeInjectAndInflate) {
  Estimator est = EstimatorWithClonesAndALandmark();
  // Removing the landmark leaves exactly the covariance without it.
  {
    Estimator copy = est;
    const MatrixXd before = copy.Covariance();
    const int n = copy.LandmarkIndex(0);
    copy.MarginalizeLandmark(0);
    EXPECT_EQ(copy.num_landmarks(), 0);
    EXPECT_EQ((copy.Covariance() - before.topLeftCorner(n, n)).norm(), 0.0);
  }
  // An update observing the landmark moves it, and the correlated pose.
  const int l = est.LandmarkIndex(0);
  MatrixXd H = MatrixXd::Zero(3, est.ErrorSize());
  H.block<3, 3>(0, l).setIdentity();
  const Vector3d p_before = est.landmarks()[0].p_N;
  const Vector3d body_before = est.state().p_NB;
  const Vector3d r(0.5, -0.2, 0.1);
  ASSERT_TRUE(
      est.Update(H, r, 1e-6 * MatrixXd::Identity(3, 3), 1e9, MeasurementKind::kCamera).accepted);
  EXPECT_LT((est.landmarks()[0].p_N - (p_before + r)).norm(), 1e-3);
  EXPECT_GT((est.state().p_NB - body_before).norm(), 1e-3);
  // Inflation translates the landmark with the trajectory.
  const MatrixXd before = est.Covariance();
  est.InflatePositionVelocity(4.0);
  const MatrixXd after = est.Covariance();
  const Matrix3d Q_p = 3.0 * before.block<3, 3>(I::kP, I::kP);
  EXPECT_LT((after.block<3, 3>(l, l) - before.block<3, 3>(l, l) - Q_p).norm(),
            1e-12 * after.norm());
  EXPECT_LT((after.block<3, 3>(l, I::kP) - before.block<3, 3>(l, I::kP) - Q_p).norm(),
            1e-12 * after.norm());
}

TEST(Reset, CloneAttitudeInjectionKeepsClonesConsistent) {
  // An update that observes clone 0's position moves the clone and the correlated core state.
  Estimator est(EstimatorOptions{}, ImuNoise{}, TurningState());
  est.AugmentClone();
  const int n = I::Size(1);
  MatrixXd H = MatrixXd::Zero(3, n);
  H.block<3, 3>(0, I::Clone(0) + I::kCloneP).setIdentity();
  const VectorXd r = Vector3d(0.05, -0.02, 0.01);
  const UpdateReport rep =
      est.Update(H, r, 1e-4 * MatrixXd::Identity(3, 3), 1e9, MeasurementKind::kCamera);
  ASSERT_TRUE(rep.accepted);
  // Clone and body start identical and fully correlated: both move by ≈ r.
  EXPECT_LT((est.clones()[0].p_NB - (TurningState().p_NB + r)).norm(), 1e-3);
  EXPECT_LT((est.state().p_NB - est.clones()[0].p_NB).norm(), 1e-9);
  const MatrixXd P = est.Covariance();
  EXPECT_LT((P - P.transpose()).norm(), 1e-15);
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<MatrixXd>(P).eigenvalues().minCoeff(), -1e-12);
}

}  // namespace
}  // namespace vigil
