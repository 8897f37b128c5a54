// The local north/east/down directions in a world frame N given only its gravity: the one
// convention the simulator's air data and the estimator's magnetometer share.
#pragma once

#include <Eigen/Core>

namespace vigil {

/// The north, east and down axes as the columns of a matrix in N: down = g_N/|g_N|; north is
/// the x axis (g_N towards +z_N, NED) or the y axis (g_N towards -z_N, ENU) made perpendicular to
/// gravity; east = down × north. Exact NED (identity) or ENU for gravity along ±z_N.
Eigen::Matrix3d NedAxesInWorld(const Eigen::Vector3d& g_N);

/// A north/east/down vector expressed in N (NedAxesInWorld(g_N)·v_ned).
Eigen::Vector3d NedToWorld(const Eigen::Vector3d& v_ned, const Eigen::Vector3d& g_N);

}  // namespace vigil
