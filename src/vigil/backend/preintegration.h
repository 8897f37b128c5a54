// IMU preintegration between two back-end keyframes (issue 14, docs/backend.md): the rotation,
// velocity and position increments of the accelerometer and gyro samples from t_i to t_j in the
// body frame of node i, with their first-order dependence on the biases and the covariance of
// their errors, so that a factor between the two nodes can be evaluated without integrating again
// (the on-manifold preintegration of Forster et al., in the filter's conventions).
//
// With R_i = R_NB,i (body to N) and the filter's nominal step (estimator/propagation.h: mean of
// consecutive samples, the accelerometer rotated at mid-step), the increments are
//   ΔR = R_iᵀ R_j,   Δv = R_iᵀ (v_j − v_i − g Δt),   Δp = R_iᵀ (p_j − p_i − v_i Δt − ½ g Δt²),
// exact for the noise-free samples at the linearisation biases. For other biases b = b̄ + δb:
//   ΔR(b) ≈ ΔR Exp(J_R^ω δβ_ω),  Δv(b) ≈ Δv + J_v^a δβ_a + J_v^ω δβ_ω,  likewise Δp.
// The errors [δφ, δv, δp], with ΔR_true = ΔR Exp(δφ), have covariance `cov` from the sensors'
// noise densities.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "vigil/core/time.h"
#include "vigil/sensors/types.h"

namespace vigil {

struct ImuPreintegration {
  TimeNs t_i_ns = 0;
  TimeNs t_j_ns = 0;
  double dt_s = 0.0;
  Eigen::Vector3d beta_a_lin = Eigen::Vector3d::Zero();  ///< biases integrated with
  Eigen::Vector3d beta_w_lin = Eigen::Vector3d::Zero();
  Eigen::Quaterniond dR = Eigen::Quaterniond::Identity();  ///< ΔR = R_iᵀ R_j
  Eigen::Vector3d dv = Eigen::Vector3d::Zero();
  Eigen::Vector3d dp = Eigen::Vector3d::Zero();
  Eigen::Matrix3d dR_dbw = Eigen::Matrix3d::Zero();  ///< J_R^ω
  Eigen::Matrix3d dv_dba = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d dv_dbw = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d dp_dba = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d dp_dbw = Eigen::Matrix3d::Zero();
  Eigen::Matrix<double, 9, 9> cov = Eigen::Matrix<double, 9, 9>::Zero();  ///< of [δφ, δv, δp]
};

/// Preintegrates `imu` (time-ordered samples) over [t_i_ns, t_j_ns] with the biases β_a, β_ω;
/// the input at t_i and t_j is interpolated linearly between the samples around them. Throws
/// InputError when the samples do not cover the interval, are out of order or not finite, or
/// when t_j ≤ t_i.
ImuPreintegration Preintegrate(const std::vector<ImuSample>& imu, TimeNs t_i_ns, TimeNs t_j_ns,
                               const Eigen::Vector3d& beta_a, const Eigen::Vector3d& beta_w,
                               const ImuNoise& noise);

}  // namespace vigil
