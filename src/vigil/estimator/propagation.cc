#include "vigil/estimator/propagation.h"

#include "vigil/core/so3.h"

namespace vigil {

using Eigen::Matrix3d;
using Eigen::Vector3d;
using I = ErrorIndex;

NominalState PropagateNominal(const NominalState& x, const ImuStepInput& u, const Vector3d& g_N) {
  // math.md (2.3)
  const double dt = u.dt_s;
  const Matrix3d R_k = x.R_BN();
  const Matrix3d R_half = Exp(-u.w_hat * (0.5 * dt)) * R_k;
  const Vector3d v_N = R_k.transpose() * x.v_B;
  const Vector3d a_N = R_half.transpose() * u.a_hat + g_N;

  NominalState next = x;
  next.t_ns = x.t_ns + FromSeconds(dt);
  next.q_BN = (ExpQ(-u.w_hat * dt) * x.q_BN).normalized();
  next.p_NB = x.p_NB + v_N * dt + 0.5 * a_N * dt * dt;
  next.v_B = next.q_BN.toRotationMatrix() * (v_N + a_N * dt);
  return next;
}

ErrorTransition ErrorTransition::Identity() { return ErrorTransition{}; }

Matrix15d ErrorTransition::ToDense() const {
  Matrix15d F = Matrix15d::Identity();
  F.block<3, 3>(I::kP, I::kTheta) = p_theta;
  F.block<3, 3>(I::kP, I::kV) = p_v;
  F.block<3, 3>(I::kP, I::kBetaA) = p_ba;
  F.block<3, 3>(I::kP, I::kBetaW) = p_bw;
  F.block<3, 3>(I::kTheta, I::kTheta) = theta_theta;
  F.block<3, 3>(I::kTheta, I::kBetaW) = theta_bw;
  F.block<3, 3>(I::kV, I::kTheta) = v_theta;
  F.block<3, 3>(I::kV, I::kV) = v_v;
  F.block<3, 3>(I::kV, I::kBetaA) = v_ba;
  F.block<3, 3>(I::kV, I::kBetaW) = v_bw;
  return F;
}

Matrix15d ContinuousErrorDynamics(const NominalState& x, const ImuStepInput& u, const Vector3d& g_N,
                                  VelocityErrorFrame frame) {
  const Matrix3d R = x.R_BN();
  const Matrix3d Id = Matrix3d::Identity();
  Matrix15d A = Matrix15d::Zero();
  A.block<3, 3>(I::kTheta, I::kTheta) = -Skew(u.w_hat);
  A.block<3, 3>(I::kTheta, I::kBetaW) = Id;
  if (frame == VelocityErrorFrame::kWorld) {
    A.block<3, 3>(I::kP, I::kV) = Id;
    A.block<3, 3>(I::kV, I::kTheta) = R.transpose() * Skew(u.a_hat);
    A.block<3, 3>(I::kV, I::kBetaA) = -R.transpose();
    return A;
  }
  // math.md (3.5)
  A.block<3, 3>(I::kP, I::kTheta) = R.transpose() * Skew(x.v_B);
  A.block<3, 3>(I::kP, I::kV) = R.transpose();
  A.block<3, 3>(I::kV, I::kTheta) = -Skew(R * g_N);
  A.block<3, 3>(I::kV, I::kV) = -Skew(u.w_hat);
  A.block<3, 3>(I::kV, I::kBetaA) = -Id;
  A.block<3, 3>(I::kV, I::kBetaW) = -Skew(x.v_B);
  return A;
}

namespace {

/// The nine non-trivial blocks of A (rows δp, δθ, δv); A_θ,βω = I always.
struct ABlocks {
  Matrix3d p_theta, p_v, p_ba, th_th, v_theta, v_v, v_ba, v_bw;
};

/// Φ = I + AΔt + ½(AΔt)² for A in the pattern of ErrorTransition with A_θ,βω = I and zero rows
/// δβ (so A² has the same pattern), written block by block.
ErrorTransition SecondOrderTransition(const ABlocks& A, double dt) {
  const double h = 0.5 * dt * dt;
  const Matrix3d Id = Matrix3d::Identity();
  ErrorTransition F;
  F.p_theta = A.p_theta * dt + h * (A.p_theta * A.th_th + A.p_v * A.v_theta);
  F.p_v = A.p_v * dt + h * (A.p_v * A.v_v);
  F.p_ba = A.p_ba * dt + h * (A.p_v * A.v_ba);
  F.p_bw = h * (A.p_theta + A.p_v * A.v_bw);
  F.theta_theta = Id + A.th_th * dt + h * (A.th_th * A.th_th);
  F.theta_bw = Id * dt + h * A.th_th;
  F.v_theta = A.v_theta * dt + h * (A.v_theta * A.th_th + A.v_v * A.v_theta);
  F.v_v = Id + A.v_v * dt + h * (A.v_v * A.v_v);
  F.v_ba = A.v_ba * dt + h * (A.v_v * A.v_ba);
  F.v_bw = A.v_bw * dt + h * (A.v_theta + A.v_v * A.v_bw);
  return F;
}

}  // namespace

ErrorTransition ComputeErrorTransition(const NominalState& x0, const NominalState& x1,
                                       const ImuStepInput& u, const Vector3d& g_N,
                                       VelocityErrorFrame frame) {
  // Blocks of A averaged over the step ends (see the header); A_p_ba = 0 in both forms.
  const Matrix3d R0 = x0.R_BN();
  const Matrix3d R1 = x1.R_BN();
  const Matrix3d R_mean_T = 0.5 * (R0 + R1).transpose();
  ABlocks A;
  A.p_ba.setZero();
  A.th_th = -Skew(u.w_hat);
  if (frame == VelocityErrorFrame::kWorld) {
    A.p_theta.setZero();
    A.p_v.setIdentity();
    A.v_theta = 0.5 * (R0.transpose() + R1.transpose()) * Skew(u.a_hat);
    A.v_v.setZero();
    A.v_ba = -R_mean_T;
    A.v_bw.setZero();
  } else {
    A.p_theta = 0.5 * (R0.transpose() * Skew(x0.v_B) + R1.transpose() * Skew(x1.v_B));
    A.p_v = R_mean_T;
    A.v_theta = -Skew(0.5 * (R0 + R1) * g_N);
    A.v_v = A.th_th;
    A.v_ba = -Matrix3d::Identity();
    A.v_bw = -Skew(0.5 * (x0.v_B + x1.v_B));
  }
  return SecondOrderTransition(A, u.dt_s);
}

ErrorTransition Compose(const ErrorTransition& b, const ErrorTransition& a) {
  // (B A) with both in the block pattern of ErrorTransition; see the header.
  ErrorTransition c;
  c.p_theta = a.p_theta + b.p_theta * a.theta_theta + b.p_v * a.v_theta;
  c.p_v = a.p_v + b.p_v * a.v_v;
  c.p_ba = a.p_ba + b.p_v * a.v_ba + b.p_ba;
  c.p_bw = a.p_bw + b.p_theta * a.theta_bw + b.p_v * a.v_bw + b.p_bw;
  c.theta_theta = b.theta_theta * a.theta_theta;
  c.theta_bw = b.theta_theta * a.theta_bw + b.theta_bw;
  c.v_theta = b.v_theta * a.theta_theta + b.v_v * a.v_theta;
  c.v_v = b.v_v * a.v_v;
  c.v_ba = b.v_v * a.v_ba + b.v_ba;
  c.v_bw = b.v_theta * a.theta_bw + b.v_v * a.v_bw + b.v_bw;
  return c;
}

namespace {

template <class Derived>
void ApplyLeftImpl(const ErrorTransition& F, Eigen::MatrixBase<Derived>& M) {
  const auto M_p = M.template middleRows<3>(I::kP);
  const auto M_th = M.template middleRows<3>(I::kTheta);
  const auto M_v = M.template middleRows<3>(I::kV);
  const auto M_ba = M.template middleRows<3>(I::kBetaA);
  const auto M_bw = M.template middleRows<3>(I::kBetaW);
  using Rows3 = Eigen::Matrix<double, 3, Derived::ColsAtCompileTime, Eigen::ColMajor, 3,
                              Derived::MaxColsAtCompileTime>;
  const Rows3 new_p = M_p + F.p_theta * M_th + F.p_v * M_v + F.p_ba * M_ba + F.p_bw * M_bw;
  const Rows3 new_v = F.v_theta * M_th + F.v_v * M_v + F.v_ba * M_ba + F.v_bw * M_bw;
  const Rows3 new_th = F.theta_theta * M_th + F.theta_bw * M_bw;
  M.template middleRows<3>(I::kP) = new_p;
  M.template middleRows<3>(I::kTheta) = new_th;
  M.template middleRows<3>(I::kV) = new_v;
}

}  // namespace

void ApplyTransitionLeft(const ErrorTransition& phi, Eigen::Ref<Eigen::MatrixXd> M) {
  ApplyLeftImpl(phi, M);
}

void PropagateCoreCovariance(const ErrorTransition& phi, const Matrix15d& Q_d, Matrix15d& P) {
  // P ← Φ (Φ P)ᵀ + Q: P is symmetric, so (Φ P)ᵀ = P Φᵀ.
  ApplyLeftImpl(phi, P);
  Matrix15d PT = P.transpose();
  ApplyLeftImpl(phi, PT);
  P = 0.5 * (PT + PT.transpose()) + Q_d;
}

Matrix15d DiscreteProcessNoise(const NominalState& x, const ImuNoise& noise, double dt_s,
                               VelocityErrorFrame frame) {
  // math.md §3.3: Q_d = G Q_i Gᵀ. Body form: explicit blocks with the E1 correction.
  const double qa = noise.accel_noise_density * noise.accel_noise_density * dt_s;
  const double qw = noise.gyro_noise_density * noise.gyro_noise_density * dt_s;
  const double qba = noise.accel_random_walk * noise.accel_random_walk * dt_s;
  const double qbw = noise.gyro_random_walk * noise.gyro_random_walk * dt_s;
  const Matrix3d Id = Matrix3d::Identity();
  Matrix15d Q = Matrix15d::Zero();
  Q.block<3, 3>(I::kTheta, I::kTheta) = qw * Id;
  if (frame == VelocityErrorFrame::kWorld) {
    Q.block<3, 3>(I::kV, I::kV) = qa * Id;
  } else {
    const Matrix3d V = Skew(x.v_B);
    Q.block<3, 3>(I::kV, I::kV) = qa * Id - qw * V * V;
    Q.block<3, 3>(I::kTheta, I::kV) = qw * V;
    Q.block<3, 3>(I::kV, I::kTheta) = qw * V.transpose();
  }
  Q.block<3, 3>(I::kBetaA, I::kBetaA) = qba * Id;
  Q.block<3, 3>(I::kBetaW, I::kBetaW) = qbw * Id;
  return Q;
}

}  // namespace vigil
