#include "vigil/estimator/zupt.h"

#include "vigil/core/error.h"
#include "vigil/core/so3.h"

namespace vigil {

using I = ErrorIndex;

LinearMeasurement ZeroVelocityMeasurement(const NominalState& x, VelocityErrorFrame frame, int n) {
  VIGIL_CHECK(n >= I::kCoreSize, "ZeroVelocityMeasurement: error state smaller than the core");
  const Eigen::Matrix3d R_NB = x.R_BN().transpose();
  LinearMeasurement m;
  m.H = Eigen::MatrixXd::Zero(3, n);
  if (frame == VelocityErrorFrame::kWorld) {
    m.H.block<3, 3>(0, I::kV) = Eigen::Matrix3d::Identity();
  } else {
    m.H.block<3, 3>(0, I::kTheta) = R_NB * Skew(x.v_B);
    m.H.block<3, 3>(0, I::kV) = R_NB;
  }
  m.r = -(R_NB * x.v_B);
  return m;
}

LinearMeasurement ZeroRateMeasurement(const NominalState& x, const Eigen::Vector3d& w_mean, int n) {
  VIGIL_CHECK(n >= I::kCoreSize, "ZeroRateMeasurement: error state smaller than the core");
  LinearMeasurement m;
  m.H = Eigen::MatrixXd::Zero(3, n);
  m.H.block<3, 3>(0, I::kBetaW) = Eigen::Matrix3d::Identity();
  m.r = w_mean - x.beta_w;
  return m;
}

}  // namespace vigil
