// Central-difference Jacobians for the numerical twin of every analytic Jacobian (style.md §5):
// one helper instead of a hand-written loop per test. Header-only; used by tests.
#pragma once

#include <Eigen/Core>

namespace vigil {

/// J(:, i) = (f(x ⊕ eps e_i) - f(x ⊕ -eps e_i)) / (2 eps), i = 0..n-1, where `perturb(x, d)`
/// applies the error-state increment d (size n) to x — the filter's own ⊕, so that J is the
/// Jacobian with respect to the error state. f returns a fixed-size or dynamic Eigen vector.
/// Truncation error O(eps²); with eps = 1e-6 and unit-scale f, agreement to ~1e-8 is expected.
template <typename State, typename F, typename Perturb>
Eigen::MatrixXd NumericalJacobian(const F& f, const State& x, const Perturb& perturb, int n,
                                  double eps = 1e-6) {
  const Eigen::VectorXd f0 = f(x);
  Eigen::MatrixXd J(f0.size(), n);
  for (int i = 0; i < n; ++i) {
    Eigen::VectorXd d = Eigen::VectorXd::Zero(n);
    d[i] = eps;
    const Eigen::VectorXd plus = f(perturb(x, d));
    const Eigen::VectorXd minus = f(perturb(x, Eigen::VectorXd(-d)));
    J.col(i) = (plus - minus) / (2.0 * eps);
  }
  return J;
}

/// The same for a plain vector argument (x ⊕ d = x + d).
template <typename F>
Eigen::MatrixXd NumericalJacobian(const F& f, const Eigen::VectorXd& x, double eps = 1e-6) {
  return NumericalJacobian(
      f, x,
      [](const Eigen::VectorXd& v, const Eigen::VectorXd& d) -> Eigen::VectorXd { return v + d; },
      static_cast<int>(x.size()), eps);
}

}  // namespace vigil
