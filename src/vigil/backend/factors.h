// The pose graph's factors (pose_graph.h) as Ceres autodiff functors, and the quaternion
// manifold of the filter's left attitude error, R_t = Exp(δθ) R (math.md §3.1). Templated on the
// scalar so that Ceres differentiates them; exposed for their tests.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <cstddef>
#include <vector>

#include "vigil/backend/preintegration.h"
#include "vigil/core/time.h"
#include "vigil/navigator/keyframes.h"
#include "vigil/sensors/types.h"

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
  Eigen::Vector3d offset_N = Eigen::Vector3d::Zero();
  Eigen::Vector3d z_N;
  Matrix<double, kDims, kDims> S;
  template <typename T>
  bool operator()(const T* p, const T* q, T* residual) const {
    const Eigen::Map<const Matrix<T, 3, 1>> p_NB(p);
    const Eigen::Map<const Quaternion<T>> q_BN(q);
    const Matrix<T, 3, 1> o_B = offset_B.cast<T>();
    const Matrix<T, 3, 1> d = p_NB + q_BN.conjugate() * o_B + offset_N.cast<T>() - z_N.cast<T>();
    Eigen::Map<Matrix<T, kDims, 1>> r(residual);
    r = S.template cast<T>() * d.template head<kDims>();
    return true;
  }
};

/// The IMU between two keyframes from their preintegration (preintegration.h), node i's biases
/// b_i = [β_a; β_ω] corrected to first order:
///   r = S [Log(ΔR(b_i)ᵀ R_iᵀ R_j); R_iᵀ (v_j − v_i − g Δt) − Δv(b_i);
///          R_iᵀ (p_j − p_i − v_i Δt − ½ g Δt²) − Δp(b_i)],   R_i = R_NB,i.
struct PreintegratedImuResidual {
  ImuPreintegration pre;
  Eigen::Vector3d g_N;
  Matrix<double, 9, 9> S;
  template <typename T>
  bool operator()(const T* p_i, const T* q_i, const T* v_i, const T* b_i, const T* p_j,
                  const T* q_j, const T* v_j, T* residual) const {
    using V3 = Matrix<T, 3, 1>;
    const Eigen::Map<const V3> pi(p_i), vi(v_i), pj(p_j), vj(v_j);
    const Eigen::Map<const Quaternion<T>> qi(q_i), qj(q_j);  // q_BN: R_iᵀ x = q_i x
    const V3 dba = Eigen::Map<const V3>(b_i) - pre.beta_a_lin.cast<T>();
    const V3 dbw = Eigen::Map<const V3>(b_i + 3) - pre.beta_w_lin.cast<T>();
    const T dt = T(pre.dt_s);
    const V3 g = g_N.cast<T>();
    const V3 phi = pre.dR_dbw.cast<T>() * dbw;
    const Quaternion<T> dR = pre.dR.cast<T>() * ExpQT(phi.data());
    const V3 dv = pre.dv.cast<T>() + pre.dv_dba.cast<T>() * dba + pre.dv_dbw.cast<T>() * dbw;
    const V3 dp = pre.dp.cast<T>() + pre.dp_dba.cast<T>() * dba + pre.dp_dbw.cast<T>() * dbw;
    Matrix<T, 9, 1> d;
    d.template segment<3>(0) = LogQT(Quaternion<T>(dR.conjugate() * (qi * qj.conjugate())));
    d.template segment<3>(3) = qi * V3(vj - vi - g * dt) - dv;
    d.template segment<3>(6) = qi * V3(pj - pi - vi * dt - g * (T(0.5) * dt * dt)) - dp;
    Eigen::Map<Matrix<T, 9, 1>> r(residual);
    r = S.cast<T>() * d;
    return true;
  }
};

// ---- the full-batch problem's factors (batch_map.h) -------------------------------------------

/// The IMU between two nodes: the filter's nominal steps (estimator/propagation.h
/// PropagateNominal, trapezoidal input) from node i with the segment's biases b = [β_a; β_ω],
/// compared with node j; r = S [p_j − p̂; Log(R_j R̂ᵀ); v_j − v̂].
struct ImuResidual {
  std::vector<ImuSample> imu;  ///< the samples from node i's time to node j's, both included
  Eigen::Vector3d g_N;
  Matrix<double, 9, 9> S;
  template <typename T>
  bool operator()(const T* p_i, const T* q_i, const T* v_i, const T* b, const T* p_j, const T* q_j,
                  const T* v_j, T* residual) const {
    using V3 = Matrix<T, 3, 1>;
    V3 p = Eigen::Map<const V3>(p_i);
    V3 v = Eigen::Map<const V3>(v_i);
    Quaternion<T> q = Eigen::Map<const Quaternion<T>>(q_i);
    const V3 beta_a = Eigen::Map<const V3>(b);
    const V3 beta_w = Eigen::Map<const V3>(b + 3);
    const V3 g = g_N.cast<T>();
    for (std::size_t k = 1; k < imu.size(); ++k) {
      const T dt = T(ToSeconds(imu[k].t_ns - imu[k - 1].t_ns));
      const V3 w = (0.5 * (imu[k - 1].w_B + imu[k].w_B)).cast<T>() - beta_w;
      const V3 a = (0.5 * (imu[k - 1].a_B + imu[k].a_B)).cast<T>() - beta_a;
      const V3 half = w * (-dt / T(2)), full = w * (-dt);
      const Quaternion<T> q_half = ExpQT(half.data()) * q;
      const V3 a_N = q_half.conjugate() * a + g;
      p += v * dt + a_N * (dt * dt / T(2));
      v += a_N * dt;
      q = (ExpQT(full.data()) * q).normalized();
    }
    const Eigen::Map<const V3> pj(p_j), vj(v_j);
    const Eigen::Map<const Quaternion<T>> qj(q_j);
    Matrix<T, 9, 1> d;
    d.template segment<3>(0) = pj - p;
    d.template segment<3>(3) = LogQT(Quaternion<T>(qj * q.conjugate()));
    d.template segment<3>(6) = vj - v;
    Eigen::Map<Matrix<T, 9, 1>> r(residual);
    r = S.cast<T>() * d;
    return true;
  }
};

/// A Gaussian prior on a whole state (the batch problem's first node; a pose graph's with motion,
/// first or left by marginalisation): r = S [p − p̄; Log(R R̄ᵀ); v − v̄; b − b̄] + e.
struct StatePriorResidual {
  Eigen::Vector3d p, v;
  Eigen::Quaterniond q;
  Matrix<double, 6, 1> b;
  Matrix<double, 15, 15> S;
  Matrix<double, 15, 1> e = Matrix<double, 15, 1>::Zero();
  template <typename T>
  bool operator()(const T* p_x, const T* q_x, const T* v_x, const T* b_x, T* residual) const {
    using V3 = Matrix<T, 3, 1>;
    Matrix<T, 15, 1> d;
    d.template segment<3>(0) = Eigen::Map<const V3>(p_x) - p.cast<T>();
    d.template segment<3>(3) =
        LogQT(Quaternion<T>(Eigen::Map<const Quaternion<T>>(q_x) * q.cast<T>().conjugate()));
    d.template segment<3>(6) = Eigen::Map<const V3>(v_x) - v.cast<T>();
    d.template segment<6>(9) = Eigen::Map<const Matrix<T, 6, 1>>(b_x) - b.cast<T>();
    Eigen::Map<Matrix<T, 15, 1>> r(residual);
    r = S.cast<T>() * d + e.cast<T>();
    return true;
  }
};

/// The biases' random walk from one segment to the next: r = W (b_next − b), W diagonal.
struct BiasWalkResidual {
  Matrix<double, 6, 1> w;
  template <typename T>
  bool operator()(const T* b, const T* b_next, T* residual) const {
    for (int i = 0; i < 6; ++i) residual[i] = T(w[i]) * (b_next[i] - b[i]);
    return true;
  }
};

/// One camera observation of a landmark: r = ((x_C, y_C) / z_C − x̄n) / σ_n,
/// p_C = R_CB (R_BN (l − p) − p_BC). Fails (Ceres rejects the step) behind the camera.
struct ReprojectionResidual {
  Eigen::Matrix3d R_CB;
  Eigen::Vector3d p_BC;
  Eigen::Vector2d xn;
  double inv_sigma = 1.0;
  template <typename T>
  bool operator()(const T* p_x, const T* q_x, const T* l_x, T* residual) const {
    using V3 = Matrix<T, 3, 1>;
    const Eigen::Map<const V3> p(p_x), l(l_x);
    const Eigen::Map<const Quaternion<T>> q(q_x);
    const V3 p_C = R_CB.cast<T>() * (q * (l - p) - p_BC.cast<T>());
    if (!(p_C.z() > T(1e-6))) return false;
    residual[0] = (p_C.x() / p_C.z() - T(xn.x())) * T(inv_sigma);
    residual[1] = (p_C.y() / p_C.z() - T(xn.y())) * T(inv_sigma);
    return true;
  }
};

}  // namespace backend_detail
}  // namespace vigil
