// The normalised pinhole projection π(p) = (x/z, y/z) of a camera-frame point and its Jacobian
// ∂π/∂p (math.md §4.4): one helper for LOST, the MSCKF, the paper's update and the camera model.
#pragma once

#include <Eigen/Core>

namespace vigil {

struct NormalisedProjection {
  Eigen::Vector2d xn;             ///< π(p_C)
  Eigen::Matrix<double, 2, 3> J;  ///< ∂π/∂p_C = [1/z 0 −x/z²; 0 1/z −y/z²]
};

/// π(p_C) and its Jacobian. p_C.z() must be non-zero: callers check the depth first.
inline NormalisedProjection ProjectNormalised(const Eigen::Vector3d& p_C) {
  const double iz = 1.0 / p_C.z();
  NormalisedProjection out;
  out.xn = Eigen::Vector2d(p_C.x() * iz, p_C.y() * iz);
  out.J << iz, 0.0, -p_C.x() * iz * iz, 0.0, iz, -p_C.y() * iz * iz;
  return out;
}

/// ∂π/∂p_C alone.
inline Eigen::Matrix<double, 2, 3> NormalisedProjectionJacobian(const Eigen::Vector3d& p_C) {
  return ProjectNormalised(p_C).J;
}

}  // namespace vigil
