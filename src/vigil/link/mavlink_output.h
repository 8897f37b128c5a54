// What vigil tells the autopilot (issue 16). The navigator's output becomes the external-navigation
// messages PX4 and ArduPilot fuse, with velocity and honest variances (without them an autopilot
// does not fuse a source, or fails over): ODOMETRY (331) in the local NED frame N with the body
// FRD twist, GPS_INPUT (232) as a GPS substitute, GLOBAL_POSITION_SENSOR (296) as a global
// position source, and the integrity verdict as STATUSTEXT (253) on each change plus
// NAMED_VALUE_INT (252) "VGL_GPS" once a second.
//
// ODOMETRY: frame_id MAV_FRAME_LOCAL_NED, child_frame_id MAV_FRAME_BODY_FRD; q rotates body to
// N (q_NB, w x y z); velocity in the body frame; pose_covariance the upper triangle of
// [P_p 0; 0 P_rpy] (P_rpy: the attitude error's covariance mapped into roll, pitch, yaw — the
// filter's position–attitude cross terms are not in its output, so they are sent as 0);
// velocity_covariance [R_BN P_v R_BNᵀ 0; 0 Σ_ω] with Σ_ω the gyro bias's variance;
// reset_counter counts the navigator's restarts, so that a consumer knows the estimate jumped.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>

#include "vigil/geodesy/geodetic.h"
#include "vigil/link/mav_enum.h"
#include "vigil/mavlink/messages.h"
#include "vigil/navigator/navigator.h"

namespace vigil {

/// Roll, pitch, yaw (ZYX) of q_BN, rad.
Eigen::Vector3d RollPitchYaw(const Eigen::Quaterniond& q_BN);
/// The covariance of (roll, pitch, yaw) from the body-frame attitude error's P_theta (left
/// perturbation of R_BN): δ(φ, θ, ψ) = W⁻¹ δθ_B with ω_B = W (φ̇, θ̇, ψ̇). Near θ = ±90 deg the map
/// is singular; the yaw variance is then capped at π².
Eigen::Matrix3d RollPitchYawCovariance(const Eigen::Quaterniond& q_BN,
                                       const Eigen::Matrix3d& P_theta);

/// `t_autopilot_ns` is the output's time in the autopilot's clock; `w_B` the bias-corrected rate.
mavlink::Odometry MakeOdometry(const NavOutput& out, const Eigen::Vector3d& w_B,
                               std::uint8_t reset_counter, TimeNs t_autopilot_ns);
/// fix_type 3 while the navigator has a solution, 0 (ignore) before and when diverged; accuracy
/// fields are the 1-σ of the filter (horizontal: the larger axis of the horizontal covariance).
/// alt is MSL, as the field asks: the ellipsoidal height less `geoid_separation_m` (the
/// receiver's alt_ellipsoid − alt); without it the altitude is flagged to be ignored.
mavlink::GpsInput MakeGpsInput(const NavOutput& out, const LocalFrame& frame, TimeNs t_autopilot_ns,
                               std::optional<double> geoid_separation_m);
mavlink::GlobalPositionSensor MakeGlobalPositionSensor(const NavOutput& out,
                                                       const LocalFrame& frame,
                                                       TimeNs t_autopilot_ns,
                                                       std::uint32_t processing_time_us);
/// Text cut to the field's 50 characters.
mavlink::Statustext MakeStatustext(std::uint8_t severity, const std::string& text);
mavlink::NamedValueInt MakeNamedValueInt(const std::string& name, std::int32_t value,
                                         TimeNs t_autopilot_ns);
mavlink::Heartbeat MakeCompanionHeartbeat(NavStatus status);

}  // namespace vigil
