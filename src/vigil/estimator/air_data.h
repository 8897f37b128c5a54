// Measurement models of the air data and the magnetometer (issue 12, docs/estimator.md "Air
// data"), with their Jacobians over the error state of estimator/state.h (left attitude
// perturbation R_t = Exp(δθ) R, additive auxiliary states). The Estimator's UpdateBaro,
// UpdateAirspeed and UpdateMag (estimator.h) use them; the tests check each Jacobian numerically.
#pragma once

#include <Eigen/Core>

#include "vigil/estimator/state.h"

namespace vigil {

/// The up direction -g_N/|g_N|.
Eigen::Vector3d UpDirection(const Eigen::Vector3d& g_N);

/// ρ/ρ₀ of the standard atmosphere (troposphere) at a pressure altitude, m.
double AirDensityRatio(double pressure_altitude_m);

/// Pressure altitude z = u·p + s·(u·p − h_ref) + b_h, s the scale error of height changes and
/// h_ref the height where b_h entered; H_p = (1 + s)·uᵀ, H_b = 1, H_s = u·p − h_ref.
double PredictBaro(const Eigen::Vector3d& up, const Eigen::Vector3d& p_NB, double offset_m,
                   double scale, double ref_height_m);

/// True airspeed |v_N − w| with the wind w = (w_x, w_y, 0) in N (gravity along z_N).
struct AirspeedPrediction {
  double tas_mps = 0.0;
  Eigen::RowVector3d H_theta = Eigen::RowVector3d::Zero();  ///< zero for the world velocity error
  Eigen::RowVector3d H_v = Eigen::RowVector3d::Zero();
  Eigen::RowVector2d H_w = Eigen::RowVector2d::Zero();
};
AirspeedPrediction PredictAirspeed(const NominalState& x, const Eigen::Vector2d& wind_xy,
                                   VelocityErrorFrame frame);

/// Sideslip of a fixed-wing in coordinated flight: s = e_yᵀ a_B / |a_B| = sin β, the body-y share
/// of the air-relative velocity a_B = R_BN (v_N − w), w = (w_x, w_y, 0) the wind state without the
/// gust (the aircraft turns into the air it flies in, not into a gust it passes through).
struct SideslipPrediction {
  double sin_beta = 0.0;
  double air_speed_mps = 0.0;  ///< |a_B|
  Eigen::RowVector3d H_theta = Eigen::RowVector3d::Zero();
  Eigen::RowVector3d H_v = Eigen::RowVector3d::Zero();
  Eigen::RowVector2d H_w = Eigen::RowVector2d::Zero();
};
SideslipPrediction PredictSideslip(const NominalState& x, const Eigen::Vector2d& wind_xy,
                                   VelocityErrorFrame frame);

/// Magnetometer reading R_BN m_N + b_m.
struct MagPrediction {
  Eigen::Vector3d m_B = Eigen::Vector3d::Zero();
  Eigen::Matrix3d H_theta = Eigen::Matrix3d::Zero();  ///< −[R m_N]_×
  Eigen::Matrix3d H_field = Eigen::Matrix3d::Zero();  ///< R_BN
  Eigen::Matrix3d H_bias = Eigen::Matrix3d::Identity();
};
MagPrediction PredictMag(const NominalState& x, const Eigen::Vector3d& m_N,
                         const Eigen::Vector3d& b_B);

/// Declination of the field m_N, rad east of north: atan2(m·east, m·north), with north and east
/// those of core/ned_axes.h NedAxesInWorld: the x and y axes of a NED world (g_N along +z) and y
/// and x of an ENU one (g_N along −z).
struct DeclinationPrediction {
  double rad = 0.0;
  Eigen::RowVector3d H_field = Eigen::RowVector3d::Zero();
};
DeclinationPrediction PredictDeclination(const Eigen::Vector3d& m_N, const Eigen::Vector3d& g_N);

}  // namespace vigil
