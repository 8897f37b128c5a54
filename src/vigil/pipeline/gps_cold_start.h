// A cold start from GPS and the IMU for RunFilter on a dataset without ground truth (a recorded
// flight log). A stop-gap kept apart from the runner until the streaming Navigator's own
// initialisation replaces it (issue 11, item 2); used only when the dataset has no truth.
//
// At the first usable fix (not masked by an outage, GPS ground speed >= min_ground_speed_mps):
//   position   the fix, moved along the GPS velocity to the first IMU sample at or after it;
//   velocity   the fix's NED velocity (the difference of the last two fixes when it has none);
//   heading    the GPS course over ground (on a runway the wheels hold the nose on the track;
//              in the air the wind crab makes it wrong by up to ~15°, hence theta σ);
//   roll/pitch from the specific force averaged between the previous fix and this one, compared
//              with the apparent gravity a_N - g_N over the same interval, a_N the difference of
//              the two GPS velocities (so a take-off run's acceleration does not read as pitch);
//              without a previous fix, f_B over accel_average_s and a_N = 0;
//   biases     zero, with the configured estimator.initial σ.
// The σ are isotropic (estimator.initial): position from the fix's largest σ, velocity
// velocity_sigma_mps, attitude theta_sigma_deg (dominated by the unknown crab angle).
#pragma once

#include <cstddef>

#include "vigil/estimator/options.h"
#include "vigil/estimator/state.h"
#include "vigil/eval/outage_metrics.h"
#include "vigil/sensors/types.h"

namespace vigil {

struct GpsColdStartOptions {
  double min_ground_speed_mps = 5.0;  ///< a course good enough for a heading
  double accel_average_s = 0.5;       ///< without a previous fix: f_B averaged this long, s
  double theta_sigma_deg = 15.0;      ///< attitude σ per axis (heading from course, crab unknown)
  double velocity_sigma_mps = 0.5;    ///< GPS velocity σ plus timing
};

struct GpsColdStart {
  std::size_t imu_index = 0;  ///< the first IMU sample of the run
  NominalState x0;
  InitialSigmas sigmas;       ///< for estimator.initial
  TimeNs fix_t_ns = 0;        ///< the fix it started from
};

/// Throws InputError naming the dataset when no fix outside `mask` reaches the speed (or there is
/// no IMU data around it).
GpsColdStart ColdStartFromGps(const Dataset& data, const GpsOutageMask& mask,
                              const InitialSigmas& configured,
                              const GpsColdStartOptions& options = {});

/// Roll and pitch (R_NB = Rz(yaw) Ry(pitch) Rx(roll)) for which R_BN maps the apparent gravity
/// u_N = a_N - g_N onto the measured specific force f_B's direction at the given yaw.
/// Returns {roll, pitch} in rad.
Eigen::Vector2d RollPitchFromSpecificForce(const Eigen::Vector3d& f_B, const Eigen::Vector3d& u_N,
                                           double yaw_rad);

}  // namespace vigil
