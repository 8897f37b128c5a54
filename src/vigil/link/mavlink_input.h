// What the autopilot's MAVLink stream says about the sensors (issue 16): decoded messages become
// the samples the Navigator consumes, in the autopilot's clock, with the GPS in the local NED frame
// N anchored at a configured origin or at the first 3-D fix.
//
// Sources, by message (units as the definitions state them):
//   HIGHRES_IMU (105)  IMU (m/s², rad/s, body FRD) when its accelerometer and gyro bits are set;
//                      magnetometer (gauss), pressure altitude (m) and differential pressure (hPa,
//                      → indicated airspeed) by their fields_updated bits. PX4 sends it.
//   SCALED_IMU (26)    IMU in mG and mrad/s, magnetometer in mgauss (ArduPilot), time in ms.
//   GPS_RAW_INT (24)   the receiver's fix: lat/lon in degE7, height above the ellipsoid
//                      (alt_ellipsoid, mm; the MSL alt only when that is 0, with a note), accuracy
//                      h_acc / v_acc (mm; the configured σ when 0), fix_type ≥ min_fix_type.
//   SCALED_PRESSURE (29)  static pressure (hPa → pressure altitude, standard atmosphere) and
//                      differential pressure (→ indicated airspeed).
//   AIRSPEED (295), VFR_HUD (74)  airspeed without a time stamp of its own: stamped on arrival.
//   ATTITUDE (30)      the autopilot's own attitude: kept for the status (never fused).
// Messages of another system than the autopilot's (the first to send an IMU) are counted and
// ignored. A sample that cannot be used (non-finite, a time that does not increase, a fix without
// position) is counted with its reason, never passed on.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "vigil/geodesy/geodetic.h"
#include "vigil/link/clock_sync.h"
#include "vigil/mavlink/messages.h"
#include "vigil/sensors/stream.h"

namespace vigil {

struct MavlinkInputOptions {
  /// Origin of N; none: the autopilot's HOME_POSITION when it comes before the first valid 3-D
  /// fix (use_home_position), else that fix.
  std::optional<GeodeticPoint> origin;
  bool use_home_position = true;
  double gps_sigma_h_m = 2.5;  ///< σ per horizontal axis when the fix states no accuracy, m
  double gps_sigma_v_m = 5.0;  ///< σ vertical when the fix states none, m
  /// σ per horizontal axis of GPS_RAW_INT's velocity (vel, cog) when it states no vel_acc, m/s.
  /// The message has no vertical velocity: its σ is gps_sigma_vel_down_mps, large enough that
  /// a fused velocity (estimator.gps.use_velocity) is in effect horizontal.
  double gps_sigma_vel_mps = 0.5;
  double gps_sigma_vel_down_mps = 100.0;
  int gps_min_fix_type = 3;  ///< GPS_FIX_TYPE: 3 = 3-D fix
  /// The autopilot's system id; 0: the first system that sends an IMU message.
  std::uint8_t autopilot_sysid = 0;
};

/// Counters of what came in and what became of it.
struct MavlinkInputStats {
  std::map<std::uint32_t, std::uint64_t> messages;  ///< by message id, the autopilot's only
  std::uint64_t other_system = 0;                   ///< messages of another system id
  std::uint64_t imu = 0, gps = 0, baro = 0, airspeed = 0, mag = 0;
  std::uint64_t imu_not_increasing = 0;  ///< IMU time stamps that did not increase: dropped
  std::uint64_t imu_invalid = 0;         ///< non-finite IMU values: dropped
  std::uint64_t gps_no_fix = 0;          ///< fix_type below gps_min_fix_type: not a fix
  std::uint64_t gps_invalid = 0;         ///< refused by ValidateGeodeticFix
  std::uint64_t gps_msl_height = 0;      ///< fixes without alt_ellipsoid: MSL height used
  std::uint64_t gps_velocity = 0;        ///< fixes with a velocity (vel and cog both known)
  bool origin_from_home = false;         ///< N's origin is the autopilot's HOME_POSITION
  std::uint64_t home_ignored = 0;  ///< HOME_POSITION after the origin was set, or not a position
  std::uint64_t air_invalid = 0;   ///< non-finite or negative air data: dropped
  std::string last_problem;        ///< the last reason a sample was dropped
};

/// The autopilot's own attitude (ATTITUDE), for the status line.
struct AutopilotAttitude {
  TimeNs t_ns = 0;
  double roll_rad = 0.0, pitch_rad = 0.0, yaw_rad = 0.0;
};

class MavlinkSensorDecoder {
 public:
  explicit MavlinkSensorDecoder(const MavlinkInputOptions& options);

  /// One message received at companion time `now_ns`; appends the samples it yields (kinds imu,
  /// gps, baro, airspeed, mag), in the autopilot's clock. `clock` learns from the stamped
  /// messages (ClockSync::OnArrival) and stamps the messages without a time of their own.
  void Decode(const mavlink::Received& received, TimeNs now_ns, ClockSync& clock,
              std::vector<StreamSample>& out);

  /// The local frame, once the origin is known.
  const std::optional<LocalFrame>& frame() const { return frame_; }
  const MavlinkInputStats& stats() const { return stats_; }
  std::uint8_t autopilot_sysid() const { return sysid_; }
  const std::optional<AutopilotAttitude>& attitude() const { return attitude_; }
  /// Ellipsoidal minus MSL height of the last fix that stated both, m (the geoid undulation).
  std::optional<double> geoid_separation_m() const { return geoid_separation_m_; }

 private:
  void OnImu(TimeNs t_ns, const Eigen::Vector3d& f_B, const Eigen::Vector3d& w_B,
             std::vector<StreamSample>& out);
  void OnGps(const mavlink::GpsRawInt& m, std::vector<StreamSample>& out);
  void OnHome(const mavlink::HomePosition& m);
  void OnBaro(TimeNs t_ns, double pressure_altitude_m, std::vector<StreamSample>& out);
  void OnAirspeed(TimeNs t_ns, double indicated_mps, std::vector<StreamSample>& out);
  void OnMag(TimeNs t_ns, const Eigen::Vector3d& m_B, std::vector<StreamSample>& out);
  /// A time in ms since boot (SCALED_*) extended past the 49.7-day wrap of uint32.
  TimeNs FromBootMs(std::uint32_t ms) const;
  void Drop(std::uint64_t& counter, const std::string& why);

  MavlinkInputOptions options_;
  std::uint8_t sysid_ = 0;
  std::optional<LocalFrame> frame_;
  std::optional<TimeNs> last_imu_ns_;
  std::optional<AutopilotAttitude> attitude_;
  std::optional<double> geoid_separation_m_;
  MavlinkInputStats stats_;
};

/// Pressure altitude of a static pressure, standard atmosphere (ICAO, troposphere), m.
double PressureAltitudeM(double static_pressure_hpa);
/// Static pressure at a pressure altitude (the inverse), hPa.
double StaticPressureHpa(double pressure_altitude_m);
/// Indicated airspeed of a differential (pitot) pressure, sea-level density, m/s; 0 for Δp ≤ 0.
double IndicatedAirspeedMps(double differential_pressure_hpa);
/// The inverse, hPa.
double DifferentialPressureHpa(double indicated_mps);

}  // namespace vigil
