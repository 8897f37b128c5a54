// Rotation helpers in the paper's convention (math.md §1.2): Hamilton quaternions, scalar first,
// R(q) active. The filter stores q_BN (world -> body) and perturbs it on the left,
// R_t = Exp(δθ) R (math.md §3.1). Jacobians use rotation matrices; quaternions only store and
// integrate attitude.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace vigil {

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;

/// [v]_× such that [v]_× w = v × w.
Matrix3d Skew(const Vector3d& v);

/// SO(3) exponential: exp([φ]_×) (Rodrigues), exact near φ = 0.
Matrix3d Exp(const Vector3d& phi);

/// SO(3) logarithm, the inverse of Exp for angles in [0, π].
Vector3d Log(const Matrix3d& R);

/// Quaternion exponential Exp_q(φ) = [cos(|φ|/2); sin(|φ|/2) φ/|φ|], R(Exp_q(φ)) = Exp(φ).
Quaterniond ExpQ(const Vector3d& phi);

/// Right Jacobian of SO(3), J_r(φ): Exp(φ + δ) ≈ Exp(φ) Exp(J_r(φ) δ).
Matrix3d RightJacobian(const Vector3d& phi);

/// Attitude error δθ with R_true = Exp(δθ) R_est (the filter's left perturbation, body frame).
Vector3d AttitudeError(const Quaterniond& q_true, const Quaterniond& q_est);

}  // namespace vigil
