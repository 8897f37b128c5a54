#include "vigil/backend/preintegration.h"

#include <string>

#include "vigil/core/error.h"
#include "vigil/core/so3.h"

namespace vigil {
namespace {

/// The input at t_ns, interpolated linearly between samples a and b (a.t_ns ≤ t_ns ≤ b.t_ns).
ImuSample At(const ImuSample& a, const ImuSample& b, TimeNs t_ns) {
  if (b.t_ns == a.t_ns) return a;
  ImuSample s = InterpolateImu(
      a, b, static_cast<double>(t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns));
  s.t_ns = t_ns;  // exactly, whatever the rounding
  return s;
}

}  // namespace

ImuPreintegration Preintegrate(const std::vector<ImuSample>& imu, TimeNs t_i_ns, TimeNs t_j_ns,
                               const Eigen::Vector3d& beta_a, const Eigen::Vector3d& beta_w,
                               const ImuNoise& noise) {
  const std::string where =
      "IMU preintegration over [" + std::to_string(t_i_ns) + ", " + std::to_string(t_j_ns) + "] ns";
  if (t_j_ns <= t_i_ns) throw InputError(where + ": the interval is empty");
  if (!beta_a.allFinite() || !beta_w.allFinite()) throw InputError(where + ": biases not finite");
  if (imu.empty() || imu.front().t_ns > t_i_ns || imu.back().t_ns < t_j_ns) {
    throw InputError(where + ": the IMU samples do not cover the interval");
  }
  for (std::size_t k = 0; k < imu.size(); ++k) {
    if (!imu[k].w_B.allFinite() || !imu[k].a_B.allFinite()) {
      throw InputError(where + ": an IMU sample is not finite");
    }
    if (k > 0 && imu[k].t_ns <= imu[k - 1].t_ns) {
      throw InputError(where + ": IMU samples out of order");
    }
  }
  // The samples of the interval, with the input at its two ends interpolated: lo is the last
  // sample at or before t_i, hi the first at or after t_j.
  std::size_t lo = 0, hi = imu.size() - 1;
  while (lo + 1 < imu.size() && imu[lo + 1].t_ns <= t_i_ns) ++lo;
  while (hi > 0 && imu[hi - 1].t_ns >= t_j_ns) --hi;
  std::vector<ImuSample> s;
  s.reserve(hi - lo + 1);
  s.push_back(imu[lo].t_ns == t_i_ns ? imu[lo] : At(imu[lo], imu[lo + 1], t_i_ns));
  for (std::size_t k = lo + 1; k < hi; ++k) s.push_back(imu[k]);
  s.push_back(imu[hi].t_ns == t_j_ns ? imu[hi] : At(imu[hi - 1], imu[hi], t_j_ns));

  ImuPreintegration pre;
  pre.t_i_ns = t_i_ns;
  pre.t_j_ns = t_j_ns;
  pre.dt_s = ToSeconds(t_j_ns - t_i_ns);
  pre.beta_a_lin = beta_a;
  pre.beta_w_lin = beta_w;
  Matrix3d dR = Matrix3d::Identity();
  Vector3d dv = Vector3d::Zero(), dp = Vector3d::Zero();
  Matrix3d J_R = Matrix3d::Zero(), J_va = Matrix3d::Zero(), J_vw = Matrix3d::Zero();
  Matrix3d J_pa = Matrix3d::Zero(), J_pw = Matrix3d::Zero();
  Eigen::Matrix<double, 9, 9> P = Eigen::Matrix<double, 9, 9>::Zero();
  const Matrix3d I = Matrix3d::Identity();
  constexpr int kPhi = 0, kV = 3, kP = 6;
  for (std::size_t k = 1; k < s.size(); ++k) {
    const double dt = ToSeconds(s[k].t_ns - s[k - 1].t_ns);
    // The filter's nominal step: the mean input, the accelerometer rotated at mid-step.
    const Vector3d w = 0.5 * (s[k - 1].w_B + s[k].w_B) - beta_w;
    const Vector3d a = 0.5 * (s[k - 1].a_B + s[k].a_B) - beta_a;
    const Matrix3d E_half = Exp(w * (0.5 * dt)), E_full = Exp(w * dt);
    const Matrix3d R_half = dR * E_half;
    const Vector3d a_i = R_half * a;
    const Matrix3d Jr_half = RightJacobian(w * (0.5 * dt)), Jr_full = RightJacobian(w * dt);
    // ∂(mid-step attitude)/∂β_ω, as a right perturbation of R_half.
    const Matrix3d J_half = E_half.transpose() * J_R - Jr_half * (0.5 * dt);
    const Matrix3d Ra_x = R_half * Skew(a);

    // The error's transition and the noise's input (ΔR_true = ΔR Exp(δφ)).
    Eigen::Matrix<double, 9, 9> A = Eigen::Matrix<double, 9, 9>::Identity();
    A.block<3, 3>(kPhi, kPhi) = E_full.transpose();
    A.block<3, 3>(kV, kPhi) = -Ra_x * E_half.transpose() * dt;
    A.block<3, 3>(kP, kPhi) = -0.5 * Ra_x * E_half.transpose() * dt * dt;
    A.block<3, 3>(kP, kV) = I * dt;
    Eigen::Matrix<double, 9, 6> B = Eigen::Matrix<double, 9, 6>::Zero();  // [n_ω, n_a]
    B.block<3, 3>(kPhi, 0) = -Jr_full * dt;
    B.block<3, 3>(kV, 0) = Ra_x * Jr_half * (0.5 * dt) * dt;
    B.block<3, 3>(kP, 0) = 0.5 * Ra_x * Jr_half * (0.5 * dt) * dt * dt;
    B.block<3, 3>(kV, 3) = -R_half * dt;
    B.block<3, 3>(kP, 3) = -0.5 * R_half * dt * dt;
    // Discrete noise of the mean input over a step: the densities' N²/Δt (a sum of such steps
    // integrates white noise of density N exactly over the interval).
    Eigen::Matrix<double, 6, 1> q;
    q << Vector3d::Constant(noise.gyro_noise_density * noise.gyro_noise_density / dt),
        Vector3d::Constant(noise.accel_noise_density * noise.accel_noise_density / dt);
    P = A * P * A.transpose() + B * q.asDiagonal() * B.transpose();

    // The bias Jacobians (old values on the right-hand sides).
    J_pa += J_va * dt - 0.5 * R_half * dt * dt;
    J_pw += J_vw * dt - 0.5 * Ra_x * J_half * dt * dt;
    J_va += -R_half * dt;
    J_vw += -Ra_x * J_half * dt;
    J_R = E_full.transpose() * J_R - Jr_full * dt;

    dp += dv * dt + 0.5 * a_i * dt * dt;
    dv += a_i * dt;
    dR = dR * E_full;
  }
  pre.dR = Eigen::Quaterniond(dR).normalized();
  pre.dv = dv;
  pre.dp = dp;
  pre.dR_dbw = J_R;
  pre.dv_dba = J_va;
  pre.dv_dbw = J_vw;
  pre.dp_dba = J_pa;
  pre.dp_dbw = J_pw;
  pre.cov = 0.5 * (P + P.transpose());
  return pre;
}

}  // namespace vigil
