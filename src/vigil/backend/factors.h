// The pose graph's factors (pose_graph.h) as Ceres autodiff functors, and the quaternion
// manifold of the filter's left attitude error, R_t = Exp(δθ) R (math.md §3.1). Templated on the
// scalar so that Ceres differentiates them; exposed for their tests.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>

#include "vigil/navigator/keyframes.h"

namespace vigil {
namespace backend_detail {

using Eigen::Matrix;
using Eigen::Quaternion;

/// Exp_q(φ) (core/so3.h ExpQ) for any scalar.
template <typename T>
Quaternion<T> ExpQT(const T* phi) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  const T t2 = phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2];
  if (t2 < T(1e-20)) return Quaternion<T>(T(1), phi[0] / T(2), phi[1] / T(2), phi[2] / T(2));
  const T t = sqrt(t2);
  const T s = sin(t / T(2)) / t;
  return Quaternion<T>(cos(t / T(2)), s * phi[0], s * phi[1], s * phi[2]);
}

/// Log of a unit quaternion: φ with Exp_q(φ) = ±q, |φ| ≤ π.
template <typename T>
Matrix<T, 3, 1> LogQT(const Quaternion<T>& q_in) {
  using std::atan2;
  using std::sqrt;
  Quaternion<T> q = q_in;
  if (q.w() < T(0)) q.coeffs() = -q.coeffs();
  const T n2 = q.vec().squaredNorm();
  if (n2 < T(1e-20)) return T(2) * q.vec() / q.w();
  const T n = sqrt(n2);
  return (T(2) * atan2(n, q.w()) / n) * q.vec();
}

/// q ⊕ δθ = Exp_q(δθ) ⊗ q: the filter's left perturbation, on Eigen's (x, y, z, w) storage.
struct LeftQuaternionPlus {
  template <typename T>
  bool Plus(const T* x, const T* delta, T* x_plus_delta) const {
    const Eigen::Map<const Quaternion<T>> q(x);
    Eigen::Map<Quaternion<T>> out(x_plus_delta);
    out = (ExpQT(delta) * q).normalized();
    return true;
  }
  template <typename T>
  bool Minus(const T* y, const T* x, T* y_minus_x) const {
    const Eigen::Map<const Quaternion<T>> qy(y), qx(x);
    Eigen::Map<Matrix<T, 3, 1>> out(y_minus_x);
    out = LogQT(Quaternion<T>(qy * qx.conjugate()));
    return true;
  }
};

// ---- factors ---------------------------------------------------------------------------------

struct PriorResidual {
  Eigen::Vector3d p_lin;
  Eigen::Quaterniond q_lin;
  Matrix6d S;
  Eigen::Matrix<double, 6, 1> e;
  template <typename T>
  bool operator()(const T* p, const T* q, T* residual) const {
    const Eigen::Map<const Matrix<T, 3, 1>> p_NB(p);
    const Eigen::Map<const Quaternion<T>> q_BN(q);
    Matrix<T, 6, 1> d;
    d.template head<3>() = p_NB - p_lin.cast<T>();
    d.template tail<3>() = LogQT(Quaternion<T>(q_BN * q_lin.cast<T>().conjugate()));
    Eigen::Map<Matrix<T, 6, 1>> r(residual);
    r = S.cast<T>() * d + e.cast<T>();
    return true;
  }
};

struct BetweenResidual {
  Eigen::Vector3d dp_B;
  Eigen::Quaterniond dq;
  Matrix6d S;
  template <typename T>
  bool operator()(const T* p_i, const T* q_i, const T* p_j, const T* q_j, T* residual) const {
    const Eigen::Map<const Matrix<T, 3, 1>> pi(p_i), pj(p_j);
    const Eigen::Map<const Quaternion<T>> qi(q_i), qj(q_j);
    Matrix<T, 6, 1> d;
    const Matrix<T, 3, 1> p_ij_N = pj - pi;
    d.template head<3>() = qi * p_ij_N - dp_B.cast<T>();
    d.template tail<3>() = LogQT(Quaternion<T>(qj * qi.conjugate() * dq.cast<T>().conjugate()));
    Eigen::Map<Matrix<T, 6, 1>> r(residual);
    r = S.cast<T>() * d;
    return true;
  }
};

template <int kDims>
struct PositionResidual {
  Eigen::Vector3d offset_B;
  Eigen::Vector3d z_N;
  Matrix<double, kDims, kDims> S;
  template <typename T>
  bool operator()(const T* p, const T* q, T* residual) const {
    const Eigen::Map<const Matrix<T, 3, 1>> p_NB(p);
    const Eigen::Map<const Quaternion<T>> q_BN(q);
    const Matrix<T, 3, 1> o_B = offset_B.cast<T>();
    const Matrix<T, 3, 1> d = p_NB + q_BN.conjugate() * o_B - z_N.cast<T>();
    Eigen::Map<Matrix<T, kDims, 1>> r(residual);
    r = S.template cast<T>() * d.template head<kDims>();
    return true;
  }
};

}  // namespace backend_detail
}  // namespace vigil
