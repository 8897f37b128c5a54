#include "vigil/core/so3.h"

#include <cmath>

namespace vigil {

Matrix3d Skew(const Vector3d& v) {
  Matrix3d S;
  S << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return S;
}

Matrix3d Exp(const Vector3d& phi) {
  const double theta2 = phi.squaredNorm();
  const Matrix3d K = Skew(phi);
  if (theta2 < 1e-16) {
    return Matrix3d::Identity() + K + 0.5 * K * K;
  }
  const double theta = std::sqrt(theta2);
  return Matrix3d::Identity() + (std::sin(theta) / theta) * K +
         ((1.0 - std::cos(theta)) / theta2) * K * K;
}

Vector3d Log(const Matrix3d& R) {
  // Through the quaternion: robust at both small angles and angles near π.
  Quaterniond q(R);
  q.normalize();
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  const double n = q.vec().norm();
  if (n < 1e-12) return 2.0 * q.vec() / q.w();
  const double theta = 2.0 * std::atan2(n, q.w());
  return (theta / n) * q.vec();
}

Quaterniond ExpQ(const Vector3d& phi) {
  const double theta = phi.norm();
  if (theta < 1e-12) {
    Quaterniond q(1.0, 0.5 * phi.x(), 0.5 * phi.y(), 0.5 * phi.z());
    return q.normalized();
  }
  const double s = std::sin(0.5 * theta) / theta;
  return Quaterniond(std::cos(0.5 * theta), s * phi.x(), s * phi.y(), s * phi.z());
}

Matrix3d RightJacobian(const Vector3d& phi) {
  const double theta2 = phi.squaredNorm();
  const Matrix3d K = Skew(phi);
  if (theta2 < 1e-12) return Matrix3d::Identity() - 0.5 * K + K * K / 6.0;
  const double theta = std::sqrt(theta2);
  return Matrix3d::Identity() - ((1.0 - std::cos(theta)) / theta2) * K +
         ((theta - std::sin(theta)) / (theta2 * theta)) * K * K;
}

Vector3d AttitudeError(const Quaterniond& q_true, const Quaterniond& q_est) {
  return Log((q_true * q_est.conjugate()).toRotationMatrix());
}

}  // namespace vigil
