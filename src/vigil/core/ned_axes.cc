#include "vigil/core/ned_axes.h"

#include <Eigen/Geometry>

#include "vigil/core/error.h"

namespace vigil {

Eigen::Matrix3d NedAxesInWorld(const Eigen::Vector3d& g_N) {
  VIGIL_CHECK(g_N.norm() > 0.0, "gravity must not be zero");
  const Eigen::Vector3d down = g_N.normalized();
  // NED: north is x_N; ENU (z up): north is y_N. Either made horizontal; a world whose north axis
  // is vertical takes the other one.
  const Eigen::Vector3d first =
      g_N.z() >= 0.0 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d second =
      g_N.z() >= 0.0 ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitX();
  Eigen::Vector3d north = first - first.dot(down) * down;
  if (north.norm() < 1e-9) north = second - second.dot(down) * down;
  north.normalize();
  Eigen::Matrix3d axes;
  axes.col(0) = north;
  axes.col(1) = down.cross(north);
  axes.col(2) = down;
  return axes;
}

Eigen::Vector3d NedToWorld(const Eigen::Vector3d& v_ned, const Eigen::Vector3d& g_N) {
  return NedAxesInWorld(g_N) * v_ned;
}

}  // namespace vigil
