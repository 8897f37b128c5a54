// In-flight alignment from a window of GPS fixes and the IMU samples over it (docs/estimator.md
// "Initialisation"). The gyro carries the body's rotation over the window and the accelerometer
// its velocity and position increments, so the fixes constrain the attitude at the window's start
// through how those increments line up with the flown path: in a turn this observes roll, pitch
// and heading with no assumption that the acceleration was constant, which a polynomial fit of
// the fixes needs (a circling glider turns ~1 rad in a 4 s window and the quadratic fit's end
// velocity and tilt are then metres per second and tens of degrees off). The heading of straight
// flight is not observable that way; a prior ties the body's x axis to the course (coordinated
// flight, zero sideslip) at the end of the window.
//
// Model, τ = t − t_s from the first IMU sample at or after the first fix, R_s = R_NB(t_s),
// ΔR(τ) = R_{B_s B(τ)} and the increments α(τ) = ∫ ΔR f, β(τ) = ∫∫ ΔR f:
//   antenna(τ) = p_s + v_s τ + R_s β(τ) + ½ g τ² + R_s ΔR(τ) ℓ,
//   v(τ)       = v_s + R_s α(τ) + g τ,
// with f and ΔR integrated from the bias-corrected samples, solved by Gauss-Newton for
// x = [p_s, δθ_s, v_s, β_a, β_ω] (δθ_s the filter's left perturbation of R_BN at t_s) with priors
// on both biases (a consumer MEMS gyro's bias turns the window's attitude by tenths of a radian).
#pragma once

#include <Eigen/Core>
#include <deque>
#include <optional>

#include "vigil/estimator/state.h"
#include "vigil/sensors/types.h"

namespace vigil {

struct InFlightAlignmentInputs {
  Eigen::Vector3d g_N = Eigen::Vector3d(0.0, 0.0, 9.80665);  ///< gravity in N, m/s²
  Eigen::Vector3d lever_arm_B = Eigen::Vector3d::Zero();     ///< GPS antenna in B, m
  bool use_velocity = false;        ///< fit the fixes' velocities when they carry one
  double sigma_beta_a_mps2 = 0.05;  ///< prior σ of the accelerometer bias, per axis
  /// Prior of the gyro bias: mean and covariance (e.g. the window's mean rate minus the flight
  /// path's rotation, or zero with the configured σ).
  Eigen::Vector3d beta_w_prior = Eigen::Vector3d::Zero();
  Eigen::Matrix3d P_beta_w = Eigen::Matrix3d::Identity() * 1e-4;
  double sigma_heading_rad = 0.035;  ///< σ of "body x axis along the course" at the end
  Eigen::Matrix3d R_BN_guess = Eigen::Matrix3d::Identity();  ///< attitude at the IMU's end
};

struct InFlightAlignment {
  NominalState x;  ///< at the last IMU sample
  /// Covariance of [δp, δθ, δv_N, δβ_a, δβ_ω] at x.t_ns (ErrorIndex order, the velocity error
  /// in N).
  Matrix15d P = Matrix15d::Identity();
  Eigen::Vector3d v_N = Eigen::Vector3d::Zero();  ///< velocity at x.t_ns in N
  double chi2 = 0.0;  ///< weighted residual of the fixes at the solution
  int dof = 0;        ///< residual rows (fixes and priors) minus the 15 unknowns
  int iterations = 0;
};

/// The alignment over `fixes` (ascending, at least 4 inside the IMU span) and `imu` (ascending,
/// covering the fixes); nullopt when the samples do not cover the fixes or the normal equations
/// are singular. The covariance is scaled by the reduced χ² when that is above 1, so that a model
/// error (vibration, a wrong lever arm, non-white GPS noise) widens the start instead of hiding.
std::optional<InFlightAlignment> AlignInFlight(const std::deque<GpsFix>& fixes,
                                               const std::deque<ImuSample>& imu,
                                               const InFlightAlignmentInputs& in);

}  // namespace vigil
