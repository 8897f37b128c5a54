// IMU propagation of the ESKF: the discrete nominal step (math.md 2.3), the error-state
// transition Φ = I + AΔt + ½(AΔt)² and the discrete process noise Q_d = G Q_i Gᵀ (3.6), for the
// body velocity error of math.md (3.4)-(3.5) with the E1 correction (-[v_b]_× η_ω in δv̇_b) or
// for the world velocity error (state.h), whose dynamics are
//   δṗ = δv_N,  δθ̇ = -[ω]_× δθ + δβ_ω + η_ω,  δv̇_N = Rᵀ[â]_× δθ - Rᵀ δβ_a - Rᵀ η_a.
// Φ is kept in its block-sparse form: the bias rows are identity and the δp column is [I 0 0 0 0]ᵀ,
// so products with Φ cost a fraction of dense 15×15 products and compose exactly.
#pragma once

#include <Eigen/Core>

#include "vigil/estimator/state.h"
#include "vigil/sensors/types.h"

namespace vigil {

/// Bias-corrected IMU input held constant over one step: ω̂ = ω_m - β_ω, â = a_m - β_a.
struct ImuStepInput {
  Eigen::Vector3d w_hat = Eigen::Vector3d::Zero();  ///< rad/s
  Eigen::Vector3d a_hat = Eigen::Vector3d::Zero();  ///< m/s²
  double dt_s = 0.0;
};

/// Nominal step (math.md 2.3): world-frame step, attitude by Exp(-ω̂Δt), acceleration rotated
/// with the mid-step attitude. Biases are constant. Returns the state at t + dt.
NominalState PropagateNominal(const NominalState& x, const ImuStepInput& u,
                              const Eigen::Vector3d& g_N);

/// Block-sparse error-state transition. Rows δβ_a, δβ_ω are identity; the δp column is
/// [I 0 0 0 0]ᵀ; the δθ row has no δv or δβ_a entries. Blocks are named row_col.
struct ErrorTransition {
  Eigen::Matrix3d p_theta = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d p_v = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d p_ba = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d p_bw = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d theta_theta = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d theta_bw = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d v_theta = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d v_v = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d v_ba = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d v_bw = Eigen::Matrix3d::Zero();

  /// The identity transition.
  static ErrorTransition Identity();
  /// Dense 15×15 form, for tests and diagnostics.
  Matrix15d ToDense() const;
};

/// Φ = I + ĀΔt + ½(ĀΔt)² with Ā the mean of A (math.md 3.5) at the nominal states before (x0)
/// and after (x1) the step. math.md §3.3 allows the pre-step A (pass x1 = x0); the trapezoidal Ā
/// makes Φ agree with the exact transition to O(Δt³) per step instead of O(Δt²), at the cost of
/// a few 3×3 products (A varies along the step through R and v_b).
ErrorTransition ComputeErrorTransition(const NominalState& x0, const NominalState& x1,
                                       const ImuStepInput& u, const Eigen::Vector3d& g_N,
                                       VelocityErrorFrame frame);

/// Φ₂ Φ₁ (apply Φ₁ first); the block structure is closed under products.
ErrorTransition Compose(const ErrorTransition& second, const ErrorTransition& first);

/// M ← Φ M for a matrix with 15 rows (the core rows of P, or the cross terms P_IC).
void ApplyTransitionLeft(const ErrorTransition& phi, Eigen::Ref<Eigen::MatrixXd> M);

/// P ← Φ P Φᵀ + Q_d on the 15×15 core covariance, symmetrised.
void PropagateCoreCovariance(const ErrorTransition& phi, const Matrix15d& Q_d, Matrix15d& P);

/// Q_d = G Q_i Gᵀ (math.md 3.6) at the pre-step state: for kBody the explicit blocks of §3.3
/// (E1-corrected, they depend on v_B); for kWorld Q_vv = N_a²Δt I (Rᵀ R = I) and Q_θv = 0.
Matrix15d DiscreteProcessNoise(const NominalState& x, const ImuNoise& noise, double dt_s,
                               VelocityErrorFrame frame);

/// Continuous-time A (math.md (3.5) for kBody; the header's equations for kWorld), dense, for
/// tests.
Matrix15d ContinuousErrorDynamics(const NominalState& x, const ImuStepInput& u,
                                  const Eigen::Vector3d& g_N, VelocityErrorFrame frame);

}  // namespace vigil
