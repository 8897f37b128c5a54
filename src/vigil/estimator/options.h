// Options of the error-state Kalman filter (math.md §2–3, §7.1). Defaults are scenarios.md §1:
// the filter noise matches the simulator, P0 covers the true initial biases.
#pragma once

#include <Eigen/Core>
#include <string>

#include "vigil/estimator/state.h"
#include "vigil/estimator/visual_options.h"
#include "vigil/sensors/types.h"

namespace vigil {

struct InitialSigmas {
  double p_m = 0.1;
  double theta_deg = 0.1;
  double v_mps = 0.1;
  double beta_a_mps2 = 0.5;
  double beta_w_rps = 0.05;

  template <class V>
  void Visit(V& v) {
    v("p_m", p_m, "initial position σ per axis, m");
    v("theta_deg", theta_deg, "initial attitude σ per axis, deg");
    v("v_mps", v_mps, "initial velocity σ per axis, m/s");
    v("beta_a_mps2", beta_a_mps2, "initial accelerometer-bias σ per axis, m/s²");
    v("beta_w_rps", beta_w_rps, "initial gyro-bias σ per axis, rad/s");
  }
  void Validate(const std::string& where) const;
};

struct GpsUpdateOptions {
  bool enabled = true;
  bool use_velocity = false;         ///< fuse the fix's velocity when it has one
  double gate_probability = 0.9999;  ///< χ² gate quantile on every fix (dof 3); 1 disables the gate
  Eigen::Vector3d lever_arm_B = Eigen::Vector3d::Zero();  ///< antenna position in B, m (eq. 7.1)

  template <class V>
  void Visit(V& v) {
    v("enabled", enabled, "fuse GPS fixes");
    v("use_velocity", use_velocity, "also fuse GPS velocity when present");
    v("gate_probability", gate_probability, "χ² gate quantile per fix; 1 = no gate");
    v("lever_arm_B", lever_arm_B, "antenna position in the body frame, m");
  }
  void Validate(const std::string& where) const;
};

struct EstimatorOptions {
  /// Gravity in N, m/s². Not a config key: the world frame belongs to the data, so the runner
  /// sets it from the dataset (NED in the simulator, z-up in EuRoC); library users set it here.
  Eigen::Vector3d g_N = Eigen::Vector3d(0.0, 0.0, 9.81);
  ImuNoise imu_noise;                  ///< filter Q (matched to the simulator by default)
  bool imu_noise_from_dataset = true;  ///< use the dataset's noise model when it states one
  InitialSigmas initial;
  GpsUpdateOptions gps;
  int max_clones = 12;  ///< sliding-window size N of pose clones (math.md §6.4)
  VisualOptions visual;
  /// world (δv_N) | body (δv_b, math.md §3.1); state.h
  VelocityErrorFrame velocity_error = VelocityErrorFrame::kWorld;

  VelocityErrorFrame velocity_error_frame() const { return velocity_error; }

  template <class V>
  void Visit(V& v) {
    v("imu_noise", imu_noise, "filter IMU noise densities");
    v("imu_noise_from_dataset", imu_noise_from_dataset, "prefer the dataset's IMU noise model");
    v("initial", initial, "initial covariance P0");
    v("gps", gps, "GPS update");
    v("max_clones", max_clones, "sliding-window size (pose clones)");
    v("visual", visual, "visual update");
    v("velocity_error", velocity_error,
      "velocity error of the covariance: world (δv_N, default) | body (δv_b, math.md §3.1)");
  }
  void Validate(const std::string& where) const;
};

}  // namespace vigil
