// The zero-velocity update (ZUPT) of a vehicle at rest (docs/estimator.md "Zero-velocity
// update"): two pseudo-measurements on the core error state, fused through Estimator::Update.
//   velocity:     z = v_N = R(q_BN)ᵀ v_B = 0,
//   angular rate: z = ω̄ (the mean gyro reading over the interval) = β_ω + n (ω = 0 at rest).
// The navigator decides when the vehicle is at rest (navigator/zupt_detector.h); these functions
// only give the residual and the Jacobian.
#pragma once

#include <Eigen/Core>

#include "vigil/estimator/state.h"

namespace vigil {

/// A linearised measurement r = H δx + n on an error state of `n` columns (core first).
struct LinearMeasurement {
  Eigen::VectorXd r;
  Eigen::MatrixXd H;
};

/// Zero velocity: r = 0 − R_NB v_B; H = [0 | 0 | I | 0 | 0] for the world velocity error and
/// [0 | R_NB[v_B]_× | R_NB | 0 | 0] for the body one (the GPS velocity Jacobian, math.md §7.1).
LinearMeasurement ZeroVelocityMeasurement(const NominalState& x, VelocityErrorFrame frame, int n);

/// Zero angular rate: r = ω̄ − β̂_ω, H = [0 | 0 | 0 | 0 | I] (ω̄ = β_ω + noise at rest; the
/// Earth's rate belongs in the caller's noise).
LinearMeasurement ZeroRateMeasurement(const NominalState& x, const Eigen::Vector3d& w_mean, int n);

}  // namespace vigil
