// Alignment of an estimate that lives in its own gauge (a VIO run without GPS: position and yaw
// are unobservable) to the truth before its errors are measured: the 4-dof position + yaw
// least-squares fit that evo and ov_eval call "posyaw".
#pragma once

#include <Eigen/Core>
#include <vector>

#include "vigil/estimator/estimate.h"
#include "vigil/sensors/types.h"

namespace vigil {

/// The rotation about gravity (yaw) and translation that best map the estimate's positions onto
/// the truth's at the same times (least squares over every estimate sample inside the truth).
struct PosYawAlignment {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  ///< N_truth ← N_estimate, about g_N
  Eigen::Vector3d t = Eigen::Vector3d::Zero();      ///< m
  int samples = 0;
};

PosYawAlignment FitPosYaw(const std::vector<TruthSample>& truth,
                          const std::vector<EstimateSample>& estimate, const Eigen::Vector3d& g_N);

/// Applies the alignment to every sample: positions, velocities, attitudes and their covariances
/// (the body-frame attitude error is unchanged).
void ApplyPosYaw(const PosYawAlignment& a, std::vector<EstimateSample>& estimate);

}  // namespace vigil
