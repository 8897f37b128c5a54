// In-flight GPS + IMU alignment (see in_flight_alignment.h).
#include "vigil/navigator/in_flight_alignment.h"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <vector>

#include "vigil/core/so3.h"
#include "vigil/core/time.h"

namespace vigil {

using Eigen::Matrix3d;
using Eigen::MatrixXd;
using Eigen::Vector3d;
using Eigen::VectorXd;
using I = ErrorIndex;

namespace {

constexpr int kN = 15;  // [p_s, v_s, δθ_s, β_a, β_ω] (ErrorIndex order)
using Vector15 = Eigen::Matrix<double, kN, 1>;
using Matrix15 = Eigen::Matrix<double, kN, kN>;

/// The IMU's increments at one time, from the window's start t_s, with the biases removed.
struct Increment {
  double tau = 0.0;
  Matrix3d dR = Matrix3d::Identity();  ///< R_{B_s B(τ)}
  Vector3d alpha = Vector3d::Zero();   ///< ∫ ΔR f
  Vector3d beta = Vector3d::Zero();    ///< ∫∫ ΔR f
};

/// Advances `s` by dt with rate w and specific force f held over the step, f rotated at the
/// step's midpoint (the filter's own propagation, estimator/propagation.cc).
void Step(const Vector3d& w, const Vector3d& f_B, double dt, Increment* s) {
  const Vector3d f = s->dR * Exp(w * (0.5 * dt)) * f_B;
  s->beta += s->alpha * dt + 0.5 * f * dt * dt;
  s->alpha += f * dt;
  s->dR = s->dR * Exp(w * dt);
  s->tau += dt;
}

struct State {  // the unknowns, with R_s as a rotation
  Vector3d p, v, beta_a, beta_w;
  Matrix3d R_BN_s;  ///< R_BN at t_s
};

State Apply(const State& x0, const Vector15& dx) {
  State x = x0;
  x.p += dx.segment<3>(I::kP);
  x.R_BN_s = Exp(dx.segment<3>(I::kTheta)) * x0.R_BN_s;
  x.v += dx.segment<3>(I::kV);
  x.beta_a += dx.segment<3>(I::kBetaA);
  x.beta_w += dx.segment<3>(I::kBetaW);
  return x;
}

}  // namespace

std::optional<InFlightAlignment> AlignInFlight(const std::deque<GpsFix>& fixes,
                                               const std::deque<ImuSample>& imu,
                                               const InFlightAlignmentInputs& in) {
  if (fixes.empty() || imu.size() < 2) return std::nullopt;
  // The first IMU sample at or after the first fix starts the window; fixes before it are
  // dropped, fixes after the last sample use the last sample held (at most one IMU period).
  const auto first = std::find_if(imu.begin(), imu.end(),
                                  [&](const ImuSample& s) { return s.t_ns >= fixes.front().t_ns; });
  if (first == imu.end() || std::next(first) == imu.end()) return std::nullopt;
  const TimeNs t_s = first->t_ns;
  const TimeNs t_k = imu.back().t_ns;
  std::vector<const GpsFix*> used;
  for (const GpsFix& f : fixes) {
    if (f.t_ns >= t_s) used.push_back(&f);
  }
  if (used.size() < 4) return std::nullopt;

  // Increments at every used fix and at t_k, for biases b_a, b_w (Estimator::Propagate's mean
  // of two samples between samples, PropagateTo's held sample after the last one).
  auto integrate = [&](const Vector3d& b_a, const Vector3d& b_w, std::vector<Increment>* at,
                       Increment* end) {
    at->clear();
    Increment s;
    auto it = first;
    for (const GpsFix* f : used) {
      while (std::next(it) != imu.end() && std::next(it)->t_ns <= f->t_ns) {
        const ImuSample& u1 = *std::next(it);
        Step(0.5 * (it->w_B + u1.w_B) - b_w, 0.5 * (it->a_B + u1.a_B) - b_a,
             ToSeconds(u1.t_ns - it->t_ns), &s);
        ++it;
      }
      Increment here = s;
      const double rest = ToSeconds(f->t_ns - it->t_ns);
      if (rest > 0.0) Step(it->w_B - b_w, it->a_B - b_a, rest, &here);
      at->push_back(here);
    }
    while (std::next(it) != imu.end()) {
      const ImuSample& u1 = *std::next(it);
      Step(0.5 * (it->w_B + u1.w_B) - b_w, 0.5 * (it->a_B + u1.a_B) - b_a,
           ToSeconds(u1.t_ns - it->t_ns), &s);
      ++it;
    }
    *end = s;
  };

  const Vector3d& g = in.g_N;
  const Vector3d up = -g.normalized();
  const Eigen::LLT<Matrix3d> prior_w(in.P_beta_w);
  if (prior_w.info() != Eigen::Success) return std::nullopt;
  // End state at t_k of x.
  auto end_state = [&](const State& x, const Increment& e, Vector3d* p, Matrix3d* R_BN,
                       Vector3d* v) {
    const Matrix3d R_s = x.R_BN_s.transpose();
    *p = x.p + x.v * e.tau + R_s * e.beta + 0.5 * g * e.tau * e.tau;
    *v = x.v + R_s * e.alpha + g * e.tau;
    *R_BN = (R_s * e.dR).transpose();
  };
  // Whitened residuals L⁻¹ (z − h(x)): the fixes, the heading prior, the bias priors.
  std::vector<Increment> at;
  Increment end;
  auto residuals = [&](const State& x) {
    integrate(x.beta_a, x.beta_w, &at, &end);
    std::vector<double> r;
    const Matrix3d R_s = x.R_BN_s.transpose();  // R_NB at t_s
    for (std::size_t i = 0; i < used.size(); ++i) {
      const GpsFix& f = *used[i];
      const Increment& inc = at[i];
      const double tau = inc.tau;
      const Vector3d p =
          x.p + x.v * tau + R_s * inc.beta + 0.5 * g * tau * tau + R_s * inc.dR * in.lever_arm_B;
      const Vector3d e = Eigen::LLT<Matrix3d>(f.R_p).matrixL().solve(f.p_N - p);
      r.insert(r.end(), e.data(), e.data() + 3);
      if (f.v_N && in.use_velocity) {
        const Vector3d v = x.v + R_s * inc.alpha + g * tau;
        const Vector3d ev = Eigen::LLT<Matrix3d>(f.R_v).matrixL().solve(*f.v_N - v);
        r.insert(r.end(), ev.data(), ev.data() + 3);
      }
    }
    // Heading prior at t_k: the body x axis's horizontal direction along the horizontal velocity.
    Vector3d p_k, v_k;
    Matrix3d R_BN_k;
    end_state(x, end, &p_k, &R_BN_k, &v_k);
    const Vector3d x_N = R_BN_k.row(0).transpose();
    const Vector3d x_h = x_N - x_N.dot(up) * up;
    const Vector3d v_h = v_k - v_k.dot(up) * up;
    double d = 0.0;
    if (x_h.norm() > 1e-6 && v_h.norm() > 1e-6) {
      d = std::atan2(up.dot(x_h.cross(v_h)), x_h.dot(v_h));
    }
    r.push_back(d / in.sigma_heading_rad);
    for (int i = 0; i < 3; ++i) r.push_back(-x.beta_a[i] / in.sigma_beta_a_mps2);
    const Vector3d ew = prior_w.matrixL().solve(in.beta_w_prior - x.beta_w);
    r.insert(r.end(), ew.data(), ew.data() + 3);
    return VectorXd(Eigen::Map<VectorXd>(r.data(), static_cast<Eigen::Index>(r.size())));
  };
  constexpr double kStep = 1e-6;  // numerical Jacobians: rad, m, m/s, m/s², rad/s
  auto jacobian = [&](const State& x, const VectorXd& r0) {
    MatrixXd J(r0.size(), kN);
    for (int i = 0; i < kN; ++i) {
      Vector15 dx = Vector15::Zero();
      dx[i] = kStep;
      J.col(i) = (residuals(Apply(x, dx)) - r0) / dx[i];
    }
    return J;
  };

  // Start: the guess attitude, the prior biases, p_s at the first fix and v_s from the first
  // and last fixes (linear in p_s, v_s; Gauss-Newton does the rest).
  State x;
  x.beta_a.setZero();
  x.beta_w = in.beta_w_prior;
  integrate(x.beta_a, x.beta_w, &at, &end);
  x.R_BN_s = (end.dR * in.R_BN_guess).eval();  // R_BN(t_s) = R_{B_s B_k} R_BN(t_k)
  x.p = used.front()->p_N;
  {
    const Increment& i0 = at.front();
    const Increment& i1 = at.back();
    const Matrix3d R_s = x.R_BN_s.transpose();
    const double T = i1.tau - i0.tau;
    x.v = ((used.back()->p_N - used.front()->p_N) - R_s * (i1.beta - i0.beta) -
           0.5 * g * (i1.tau * i1.tau - i0.tau * i0.tau)) /
          T;
  }
  InFlightAlignment out;
  for (int iter = 0; iter < 10; ++iter) {
    const VectorXd r = residuals(x);
    const MatrixXd J = jacobian(x, r);  // ∂r/∂x = −∂h/∂x (whitened)
    const Matrix15 H = J.transpose() * J;
    const Eigen::LDLT<Matrix15> ldlt(H);
    if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return std::nullopt;
    const Vector15 dx = -ldlt.solve(J.transpose() * r);
    if (!dx.allFinite()) return std::nullopt;
    x = Apply(x, dx);
    out.iterations = iter + 1;
    if (dx.segment<3>(I::kTheta).norm() < 1e-7 && dx.segment<3>(I::kV).norm() < 1e-6) break;
  }
  const VectorXd r = residuals(x);
  const MatrixXd J = jacobian(x, r);
  const Eigen::FullPivLU<Matrix15> lu(J.transpose() * J);
  if (!lu.isInvertible()) return std::nullopt;
  Matrix15 P_s = lu.inverse();
  // Residual degrees of freedom: all rows (fixes and priors) minus the unknowns.
  out.chi2 = r.squaredNorm();
  out.dof = static_cast<int>(r.size()) - kN;
  if (out.dof > 0) P_s *= std::max(1.0, out.chi2 / out.dof);

  // To the state at t_k (numerically, δθ_k in the filter's convention R_BN,t = Exp(δθ) R_BN).
  Vector3d p_k, v_k;
  Matrix3d R_BN_k;
  integrate(x.beta_a, x.beta_w, &at, &end);
  end_state(x, end, &p_k, &R_BN_k, &v_k);
  Matrix15 G;
  for (int i = 0; i < kN; ++i) {
    Vector15 dx = Vector15::Zero();
    dx[i] = kStep;
    const State y = Apply(x, dx);
    Increment e;
    integrate(y.beta_a, y.beta_w, &at, &e);
    Vector3d p, v;
    Matrix3d R;
    end_state(y, e, &p, &R, &v);
    Vector15 d;
    d.segment<3>(I::kP) = (p - p_k) / dx[i];
    d.segment<3>(I::kTheta) = Log(R * R_BN_k.transpose()) / dx[i];
    d.segment<3>(I::kV) = (v - v_k) / dx[i];
    d.segment<3>(I::kBetaA) = (y.beta_a - x.beta_a) / dx[i];
    d.segment<3>(I::kBetaW) = (y.beta_w - x.beta_w) / dx[i];
    G.col(i) = d;
  }
  out.P = G * P_s * G.transpose();
  out.P = 0.5 * (out.P + out.P.transpose()).eval();
  out.v_N = v_k;
  out.x.t_ns = t_k;
  out.x.q_BN = Eigen::Quaterniond(R_BN_k).normalized();
  out.x.p_NB = p_k;
  out.x.v_B = R_BN_k * v_k;
  out.x.beta_a = x.beta_a;
  out.x.beta_w = x.beta_w;
  if (!out.x.p_NB.allFinite() || !out.x.v_B.allFinite() || !out.P.allFinite()) return std::nullopt;
  return out;
}

}  // namespace vigil
