// The full-batch maximum-a-posteriori estimate of a whole flight (issue 14, docs/backend.md "The
// accuracy limit"): every IMU sample, every camera observation and every GPS fix the filter used,
// in one Ceres problem, solved to convergence. It is a reference, not a navigator: it needs the
// whole flight in memory and minutes of solving, and it tells how close the filter's estimate is
// to the best one its measurements allow.
//
// The states are nodes at the camera frames and the GPS fixes, each (p_NB, q_BN, v_N) with the
// filter's error convention p_t = p + δp, R_t = Exp(δθ) R, v_t = v + δv (math.md §3.1, world
// velocity error), and the IMU biases, constant over segments of bias_segment_s and linked by
// their random walk. Landmarks are free 3-D points in N. The residuals, each whitened:
//   prior        [p − p̄; Log(R R̄ᵀ); v − v̄; β − β̄] at the first node, with the filter's P0
//   IMU          [p_j − p̂_j; Log(R_j R̂_jᵀ); v_j − v̂_j], x̂_j the filter's own nominal steps
//                (estimator/propagation.h: trapezoidal IMU input, mid-step attitude) from node i
//                with the segment's biases; whitened by the process noise accumulated over the
//                interval (Σ Φ Q_d Φᵀ at the initial estimate, fixed thereafter)
//   bias walk    (β_s+1 − β_s) / (N_β √T_segment)
//   camera       (x_C/z_C, y_C/z_C) − x̄n of p_C = R_CB (R_BN (l − p) − p_BC), σ = σ_px / f_x
//   GPS          p + R_BNᵀ ℓ − z, whitened by R_p
// A Gaussian problem with no robust loss: the flights it is meant for have no outliers, and the
// optimum of a robust cost would not be the MAP estimate the filter approximates.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "vigil/core/time.h"
#include "vigil/estimator/estimate.h"
#include "vigil/sensors/types.h"

namespace vigil {

struct BatchMapOptions {
  /// Bias segments, s: one bias block per segment, linked by the random walk. 0 or below: one
  /// block over the whole flight (also used when a random-walk density is 0).
  double bias_segment_s = 10.0;
  /// A landmark enters the problem when seen at least this often and its rays span at least
  /// min_parallax_deg (a landmark without parallax has no depth to solve for).
  int min_observations = 3;
  double min_parallax_deg = 0.5;
  int max_iterations = 100;
  int num_threads = 1;
  void Validate(const std::string& where) const;
};

/// What goes into the problem: the flight's IMU, the frames and fixes to use, the filter's
/// estimate (the initial guess at every node, and at its first sample the prior with its
/// marginal covariances), the noise model.
struct BatchMapInput {
  const std::vector<ImuSample>* imu = nullptr;
  const std::vector<CameraFrame>* frames = nullptr;  ///< may be empty
  std::vector<GpsFix> gps;  ///< the fixes to fuse (e.g. those the filter accepted)
  const std::vector<EstimateSample>* initial = nullptr;
  ImuNoise noise;
  Eigen::Vector3d g_N = Eigen::Vector3d(0.0, 0.0, 9.81);
  CameraOptions camera;
  double pixel_sigma_px = 0.7;
  Eigen::Vector3d gps_lever_arm_B = Eigen::Vector3d::Zero();
};

struct BatchMapResult {
  /// The nodes, at the camera frames and GPS fixes: the filter's estimate there, and the optimum.
  /// States only (has_covariance false): the solution is not given a covariance.
  std::vector<EstimateSample> initial, solution;
  int imu_factors = 0, camera_observations = 0, gps_fixes = 0, bias_segments = 0;
  int landmarks = 0;
  int landmarks_dropped = 0;     ///< seen too rarely or without parallax
  int observations_dropped = 0;  ///< the observations of those landmarks
  /// Measurements moved onto the IMU sample nearest their time (the nodes sit on IMU samples),
  /// and the largest such move, s; 0 for simulated flights, whose frames and fixes are on them.
  int snapped = 0;
  double snapped_max_s = 0.0;
  double initial_cost = 0.0, final_cost = 0.0;  ///< ½ Σ ‖r‖² (Ceres' cost)
  int residuals = 0, parameters = 0;            ///< scalar residuals and tangent-space parameters
  int iterations = 0;
  bool converged = false;
  double solve_s = 0.0;
  std::string termination;  ///< Ceres' termination message
};

/// Builds and solves the problem. Throws InputError when the input cannot make one (no IMU, no
/// initial estimate, an initial estimate without covariance, fewer than two nodes, a bad
/// camera or noise).
BatchMapResult SolveBatchMap(const BatchMapInput& input, const BatchMapOptions& options = {});

}  // namespace vigil
