#include "vigil/link/mavlink_output.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

namespace vigil {
namespace {

constexpr double kPi = 3.14159265358979323846;

/// The upper triangle of a symmetric 6×6 matrix, row by row (MAVLink's 21-element layout).
std::array<float, 21> UpperTriangle(const Eigen::Matrix<double, 6, 6>& M) {
  std::array<float, 21> a{};
  int k = 0;
  for (int i = 0; i < 6; ++i) {
    for (int j = i; j < 6; ++j) a[k++] = static_cast<float>(M(i, j));
  }
  return a;
}

bool HasSolution(NavStatus s) { return s != NavStatus::kInitialising && s != NavStatus::kDiverged; }

std::uint64_t ToUs(TimeNs t_ns) { return t_ns > 0 ? static_cast<std::uint64_t>(t_ns / 1000) : 0; }

double HorizontalSigma(const Eigen::Matrix3d& P) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(P.topLeftCorner<2, 2>());
  return std::sqrt(std::max(es.eigenvalues()(1), 0.0));
}

}  // namespace

Eigen::Vector3d RollPitchYaw(const Eigen::Quaterniond& q_BN) {
  const Eigen::Matrix3d R_NB = q_BN.toRotationMatrix().transpose();
  const double pitch = std::asin(std::clamp(-R_NB(2, 0), -1.0, 1.0));
  const double roll = std::atan2(R_NB(2, 1), R_NB(2, 2));
  const double yaw = std::atan2(R_NB(1, 0), R_NB(0, 0));
  return {roll, pitch, yaw};
}

Eigen::Matrix3d RollPitchYawCovariance(const Eigen::Quaterniond& q_BN,
                                       const Eigen::Matrix3d& P_theta) {
  const Eigen::Vector3d rpy = RollPitchYaw(q_BN);
  const double sphi = std::sin(rpy(0)), cphi = std::cos(rpy(0));
  const double sth = std::sin(rpy(1)), cth = std::max(std::abs(std::cos(rpy(1))), 1e-6);
  // ω_B = W (φ̇, θ̇, ψ̇) for ZYX angles; W⁻¹ written out.
  Eigen::Matrix3d W_inv;
  W_inv << 1.0, sphi * sth / cth, cphi * sth / cth,  //
      0.0, cphi, -sphi,                              //
      0.0, sphi / cth, cphi / cth;
  Eigen::Matrix3d P = W_inv * P_theta * W_inv.transpose();
  P = 0.5 * (P + P.transpose());
  for (int i = 0; i < 3; ++i) P(i, i) = std::min(P(i, i), kPi * kPi);
  return P;
}

mavlink::Odometry MakeOdometry(const NavOutput& out, const Eigen::Vector3d& w_B,
                               std::uint8_t reset_counter, TimeNs t_autopilot_ns) {
  const EstimateSample& e = out.estimate;
  mavlink::Odometry m;
  m.time_usec = ToUs(t_autopilot_ns);
  m.frame_id = mav_enum::kFrameLocalNed;
  m.child_frame_id = mav_enum::kFrameBodyFrd;
  m.x = static_cast<float>(e.p_NB.x());
  m.y = static_cast<float>(e.p_NB.y());
  m.z = static_cast<float>(e.p_NB.z());
  const Eigen::Quaterniond q_NB = e.q_BN.conjugate().normalized();
  m.q = {static_cast<float>(q_NB.w()), static_cast<float>(q_NB.x()), static_cast<float>(q_NB.y()),
         static_cast<float>(q_NB.z())};
  const Eigen::Matrix3d R_BN = e.q_BN.toRotationMatrix();
  const Eigen::Vector3d v_B = R_BN * e.v_N;
  m.vx = static_cast<float>(v_B.x());
  m.vy = static_cast<float>(v_B.y());
  m.vz = static_cast<float>(v_B.z());
  m.rollspeed = static_cast<float>(w_B.x());
  m.pitchspeed = static_cast<float>(w_B.y());
  m.yawspeed = static_cast<float>(w_B.z());
  if (e.has_covariance && HasSolution(out.status)) {
    Eigen::Matrix<double, 6, 6> pose = Eigen::Matrix<double, 6, 6>::Zero();
    pose.topLeftCorner<3, 3>() = e.P_p;
    pose.bottomRightCorner<3, 3>() = RollPitchYawCovariance(e.q_BN, e.P_theta);
    Eigen::Matrix<double, 6, 6> twist = Eigen::Matrix<double, 6, 6>::Zero();
    twist.topLeftCorner<3, 3>() = R_BN * e.P_v_N * R_BN.transpose();
    twist.bottomRightCorner<3, 3>() = e.sigma_beta_w.cwiseAbs2().asDiagonal();
    m.pose_covariance = UpperTriangle(pose);
    m.velocity_covariance = UpperTriangle(twist);
  } else {
    m.pose_covariance.fill(0.0f);
    m.velocity_covariance.fill(0.0f);
    m.pose_covariance[0] = m.velocity_covariance[0] = std::nanf("");  // unknown
  }
  m.reset_counter = reset_counter;
  m.estimator_type = mav_enum::kEstimatorVio;
  // -1: failed; otherwise unknown (0): a percentage would be a number made up.
  m.quality = out.status == NavStatus::kDiverged ? -1 : 0;
  return m;
}

mavlink::GpsInput MakeGpsInput(const NavOutput& out, const LocalFrame& frame, TimeNs t_autopilot_ns,
                               std::optional<double> geoid_separation_m) {
  const GeodeticEstimate g = frame.ToGeodetic(out.estimate);
  mavlink::GpsInput m;
  m.time_usec = ToUs(t_autopilot_ns);
  m.gps_id = 0;
  // GPS_INPUT_IGNORE_FLAGS: HDOP (2), VDOP (4); the accuracies below are the filter's.
  m.ignore_flags = 2 | 4;
  m.fix_type = HasSolution(out.status) ? mav_enum::kFix3d : mav_enum::kFixNone;
  m.lat = static_cast<std::int32_t>(std::llround(g.position.lat_deg * 1e7));
  m.lon = static_cast<std::int32_t>(std::llround(g.position.lon_deg * 1e7));
  m.alt = static_cast<float>(g.position.h_m - geoid_separation_m.value_or(0.0));
  if (!geoid_separation_m) m.ignore_flags |= 1;  // ALT: no MSL height without the geoid
  m.vn = static_cast<float>(g.v_NED.x());
  m.ve = static_cast<float>(g.v_NED.y());
  m.vd = static_cast<float>(g.v_NED.z());
  m.horiz_accuracy = static_cast<float>(HorizontalSigma(g.P_p_NED));
  m.vert_accuracy = static_cast<float>(std::sqrt(std::max(g.P_p_NED(2, 2), 0.0)));
  m.speed_accuracy = static_cast<float>(std::sqrt(std::max(g.P_v_NED.trace() / 3.0, 0.0)));
  m.satellites_visible = 0;
  return m;
}

mavlink::GlobalPositionSensor MakeGlobalPositionSensor(const NavOutput& out,
                                                       const LocalFrame& frame,
                                                       TimeNs t_autopilot_ns,
                                                       std::uint32_t processing_time_us) {
  const GeodeticEstimate g = frame.ToGeodetic(out.estimate);
  mavlink::GlobalPositionSensor m;
  m.target_system = 0;
  m.target_component = 0;
  m.id = 0;
  m.time_usec = ToUs(t_autopilot_ns);
  m.processing_time = processing_time_us;
  m.source = 6;  // GLOBAL_POSITION_SRC_ESTIMATOR: a fused solution, not one sensor's
  // GLOBAL_POSITION_UNHEALTHY while there is no solution.
  m.flags = HasSolution(out.status) ? 0 : 1;
  if (HasSolution(out.status)) {
    m.lat = static_cast<std::int32_t>(std::llround(g.position.lat_deg * 1e7));
    m.lon = static_cast<std::int32_t>(std::llround(g.position.lon_deg * 1e7));
    m.alt_ellipsoid = static_cast<float>(g.position.h_m);
    m.eph = static_cast<float>(HorizontalSigma(g.P_p_NED));
    m.epv = static_cast<float>(std::sqrt(std::max(g.P_p_NED(2, 2), 0.0)));
  } else {
    m.lat = m.lon = INT32_MAX;  // invalid
    m.alt_ellipsoid = m.eph = m.epv = std::nanf("");
  }
  m.alt = std::nanf("");  // no MSL height: vigil navigates on the ellipsoid
  return m;
}

mavlink::Statustext MakeStatustext(std::uint8_t severity, const std::string& text) {
  mavlink::Statustext m;
  m.severity = severity;
  m.text.fill('\0');
  std::copy_n(text.begin(), std::min(text.size(), m.text.size()), m.text.begin());
  return m;
}

mavlink::NamedValueInt MakeNamedValueInt(const std::string& name, std::int32_t value,
                                         TimeNs t_autopilot_ns) {
  mavlink::NamedValueInt m;
  m.time_boot_ms = static_cast<std::uint32_t>(std::max<TimeNs>(t_autopilot_ns, 0) / 1'000'000);
  m.name.fill('\0');
  std::copy_n(name.begin(), std::min(name.size(), m.name.size()), m.name.begin());
  m.value = value;
  return m;
}

mavlink::Heartbeat MakeCompanionHeartbeat(NavStatus status) {
  mavlink::Heartbeat m;
  m.type = mav_enum::kTypeOnboardController;
  m.autopilot = mav_enum::kAutopilotInvalid;
  m.base_mode = 0;
  m.custom_mode = 0;
  m.system_status = status == NavStatus::kDiverged       ? mav_enum::kStateCritical
                    : status == NavStatus::kInitialising ? mav_enum::kStateStandby
                                                         : mav_enum::kStateActive;
  m.mavlink_version = 3;
  return m;
}

}  // namespace vigil
