// The navigation estimate at one instant, as the estimator and the Navigator hand it out: state
// with the marginal covariances that outputs and consistency checks need. Lives in the estimator
// layer so that the estimator depends on no evaluation or pipeline header (issue 15); eval and io
// consume it.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "vigil/core/time.h"

namespace vigil {

/// The filter's estimate at one instant with the marginal covariances needed for consistency.
struct EstimateSample {
  TimeNs t_ns = 0;
  Eigen::Vector3d p_NB = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_BN = Eigen::Quaterniond::Identity();
  Eigen::Vector3d v_N = Eigen::Vector3d::Zero();
  Eigen::Vector3d beta_a = Eigen::Vector3d::Zero();
  Eigen::Vector3d beta_w = Eigen::Vector3d::Zero();
  Eigen::Matrix3d P_p = Eigen::Matrix3d::Zero();      ///< position covariance in N, m²
  Eigen::Matrix3d P_theta = Eigen::Matrix3d::Zero();  ///< attitude-error covariance (left, B), rad²
  Eigen::Matrix3d P_v_N = Eigen::Matrix3d::Zero();    ///< velocity covariance in N, (m/s)²
  Eigen::Vector3d sigma_beta_a = Eigen::Vector3d::Zero();  ///< m/s²
  Eigen::Vector3d sigma_beta_w = Eigen::Vector3d::Zero();  ///< rad/s
  bool has_covariance = true;  ///< false for estimates read from a plain TUM file
};

}  // namespace vigil
