// Building blocks of the simulator's truth trajectories (scenarios.md §2): coordinated-flight
// attitude (math.md eq. 8.1 plus the angle-of-attack pitch), the straight and zig-zag flight
// paths, and the smoothing B-spline through a pose file. MakeTrajectory (simulator.h) picks one
// per scenario; these factories are exposed for tests and for the io module's file scenario.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "vigil/sim/simulator.h"

namespace vigil {

/// R_NB of coordinated flight with zero sideslip, math.md (8.1): x_B along v_N, z_B opposite
/// to the part of the specific force f_N = a_N - g_N normal to x_B; then the constant angle of
/// attack as a nose-up pitch about y_B: R_NB = R_NW R_y(alpha). In a constant wind w_N, v_N is
/// the air-relative velocity v_ground - w_N (the aircraft crabs into the wind; a_N is unchanged).
Eigen::Matrix3d CoordinatedFlightAttitude(const Eigen::Vector3d& v_N, const Eigen::Vector3d& a_N,
                                          const Eigen::Vector3d& g_N, double alpha_rad);

/// Constant-velocity flight from p0_N (straight_level, straight_descending), v_N over the ground,
/// with zero sideslip relative to the mean wind wind_N (zero: body x along the ground track).
std::unique_ptr<Trajectory> MakeStraightTrajectory(const Eigen::Vector3d& p0_N,
                                                   const Eigen::Vector3d& v_N, double alpha_rad,
                                                   const Eigen::Vector3d& g_N,
                                                   const Eigen::Vector3d& wind_N,
                                                   double duration_s);

/// Level zig-zag at constant ground speed (zigzag_level), starting at p0_N heading east of
/// north; geometry in trajectory.cc; zero sideslip relative to wind_N. Throws InputError when the
/// corners cannot fit the legs.
std::unique_ptr<Trajectory> MakeZigzagTrajectory(const TrajectoryOptions& options,
                                                 const Eigen::Vector3d& p0_N,
                                                 const Eigen::Vector3d& g_N,
                                                 const Eigen::Vector3d& wind_N, double duration_s);

/// Smoothing B-spline through poses (from_file); see spline_trajectory.cc. Applies
/// file_speed_scale, file_lift_m (against g_N), file_smoothing_knot_s and duration_s.
std::unique_ptr<Trajectory> MakeSplineTrajectory(const TrajectoryOptions& options,
                                                 const std::vector<PoseSample>& poses,
                                                 const Eigen::Vector3d& g_N);

/// The flight of `base` over sim.terrain's elevation model (terrain.grid must be set): with
/// altitude constant, raised by the greatest terrain height near the nadir along the path; with
/// follow, also following the terrain smoothed by follow_smoothing_m (a C² cubic B-spline of the
/// smoothed grid), raised so that its least height over the terrain near the nadir is the base
/// path's height above z_N = 0, in coordinated flight at alpha_rad relative to the wind wind_N
/// (`parametric` flights only: InputError otherwise).
std::unique_ptr<Trajectory> LiftOverTerrain(std::unique_ptr<Trajectory> base,
                                            const SimTerrainOptions& terrain, bool parametric,
                                            double alpha_rad, const Eigen::Vector3d& g_N,
                                            const Eigen::Vector3d& wind_N);

}  // namespace vigil
