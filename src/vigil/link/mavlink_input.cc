#include "vigil/link/mavlink_input.h"

#include <cmath>
#include <type_traits>

#include "vigil/core/error.h"
#include "vigil/link/mav_enum.h"

namespace vigil {
namespace {

constexpr double kSeaLevelHpa = 1013.25;
constexpr double kSeaLevelK = 288.15;
constexpr double kLapseKpm = 0.0065;
constexpr double kBaroExponent = 0.190263;  // R L / (g M) of the ICAO standard atmosphere
constexpr double kSeaLevelDensity = 1.225;  // kg/m³
constexpr double kG0 = 9.80665;             // m/s² per g (SCALED_IMU's mG)

constexpr std::uint16_t kImuBits = mav_enum::kHighresAcc | mav_enum::kHighresGyro;

TimeNs UsToNs(std::uint64_t us) { return static_cast<TimeNs>(us) * 1000; }

}  // namespace

double PressureAltitudeM(double p_hpa) {
  return kSeaLevelK / kLapseKpm * (1.0 - std::pow(p_hpa / kSeaLevelHpa, kBaroExponent));
}
double StaticPressureHpa(double h_m) {
  return kSeaLevelHpa * std::pow(1.0 - kLapseKpm * h_m / kSeaLevelK, 1.0 / kBaroExponent);
}
double IndicatedAirspeedMps(double dp_hpa) {
  return dp_hpa > 0.0 ? std::sqrt(2.0 * dp_hpa * 100.0 / kSeaLevelDensity) : 0.0;
}
double DifferentialPressureHpa(double v_mps) {
  return 0.5 * kSeaLevelDensity * v_mps * v_mps / 100.0;
}

MavlinkSensorDecoder::MavlinkSensorDecoder(const MavlinkInputOptions& options)
    : options_(options), sysid_(options.autopilot_sysid) {
  if (!(options.gps_sigma_h_m > 0.0) || !(options.gps_sigma_v_m > 0.0)) {
    throw InputError("mavlink input: gps_sigma_h_m and gps_sigma_v_m must be > 0");
  }
  if (options.origin) frame_.emplace(*options.origin);  // throws for an invalid origin
}

void MavlinkSensorDecoder::Drop(std::uint64_t& counter, const std::string& why) {
  ++counter;
  stats_.last_problem = why;
}

TimeNs MavlinkSensorDecoder::FromBootMs(std::uint32_t ms) const {
  // The wrap is after 49.7 days; a flight's IMU time in µs tells which lap it is.
  constexpr TimeNs kLapNs = (TimeNs{1} << 32) * 1'000'000;
  TimeNs t = static_cast<TimeNs>(ms) * 1'000'000;
  if (last_imu_ns_) t += (*last_imu_ns_ / kLapNs) * kLapNs;
  return t;
}

void MavlinkSensorDecoder::Decode(const mavlink::Received& r, TimeNs now_ns, ClockSync& clock,
                                  std::vector<StreamSample>& out) {
  const bool imu_message = std::holds_alternative<mavlink::HighresImu>(r.message) ||
                           std::holds_alternative<mavlink::ScaledImu>(r.message);
  if (sysid_ == 0 && imu_message) sysid_ = r.header.sysid;  // the autopilot: the first IMU
  if (sysid_ != 0 && r.header.sysid != sysid_) {
    ++stats_.other_system;
    return;
  }
  ++stats_.messages[mavlink::IdOf(r.message)];
  std::visit(
      [&](const auto& m) {
        using M = std::decay_t<decltype(m)>;
        if constexpr (std::is_same_v<M, mavlink::HighresImu>) {
          const TimeNs t = UsToNs(m.time_usec);
          clock.OnArrival(t, now_ns);
          if ((m.fields_updated & kImuBits) == kImuBits) {
            OnImu(t, Eigen::Vector3d(m.xacc, m.yacc, m.zacc),
                  Eigen::Vector3d(m.xgyro, m.ygyro, m.zgyro), out);
          }
          if ((m.fields_updated & mav_enum::kHighresMag) == mav_enum::kHighresMag) {
            OnMag(t, Eigen::Vector3d(m.xmag, m.ymag, m.zmag), out);
          }
          if (m.fields_updated & mav_enum::kHighresPressureAlt) OnBaro(t, m.pressure_alt, out);
          if (m.fields_updated & mav_enum::kHighresDiffPressure) {
            if (std::isfinite(m.diff_pressure)) {
              OnAirspeed(t, IndicatedAirspeedMps(m.diff_pressure), out);
            } else {
              Drop(stats_.air_invalid, "HIGHRES_IMU diff_pressure is not finite");
            }
          }
        } else if constexpr (std::is_same_v<M, mavlink::ScaledImu>) {
          const TimeNs t = FromBootMs(m.time_boot_ms);
          clock.OnArrival(t, now_ns);
          OnImu(t, Eigen::Vector3d(m.xacc, m.yacc, m.zacc) * (kG0 / 1000.0),
                Eigen::Vector3d(m.xgyro, m.ygyro, m.zgyro) / 1000.0, out);
          if (m.xmag != 0 || m.ymag != 0 || m.zmag != 0) {
            OnMag(t, Eigen::Vector3d(m.xmag, m.ymag, m.zmag) / 1000.0, out);
          }
        } else if constexpr (std::is_same_v<M, mavlink::GpsRawInt>) {
          OnGps(m, out);
        } else if constexpr (std::is_same_v<M, mavlink::HomePosition>) {
          OnHome(m);
        } else if constexpr (std::is_same_v<M, mavlink::ScaledPressure>) {
          const TimeNs t = FromBootMs(m.time_boot_ms);
          if (std::isfinite(m.press_abs) && m.press_abs > 0.0f) {
            OnBaro(t, PressureAltitudeM(m.press_abs), out);
          } else {
            Drop(stats_.air_invalid, "SCALED_PRESSURE press_abs is not a pressure");
          }
          if (std::isfinite(m.press_diff) && m.press_diff != 0.0f) {
            OnAirspeed(t, IndicatedAirspeedMps(m.press_diff), out);
          }
        } else if constexpr (std::is_same_v<M, mavlink::Airspeed>) {
          if (clock.known()) OnAirspeed(clock.ToAutopilot(now_ns), m.airspeed, out);
        } else if constexpr (std::is_same_v<M, mavlink::VfrHud>) {
          // Only when nothing better carries airspeed: VFR_HUD is a display message.
          if (clock.known() && stats_.airspeed == 0 && stats_.messages[295] == 0) {
            OnAirspeed(clock.ToAutopilot(now_ns), m.airspeed, out);
          }
        } else if constexpr (std::is_same_v<M, mavlink::Attitude>) {
          attitude_ = AutopilotAttitude{FromBootMs(m.time_boot_ms), m.roll, m.pitch, m.yaw};
        }
      },
      r.message);
}

void MavlinkSensorDecoder::OnImu(TimeNs t_ns, const Eigen::Vector3d& f_B,
                                 const Eigen::Vector3d& w_B, std::vector<StreamSample>& out) {
  if (!f_B.allFinite() || !w_B.allFinite()) {
    Drop(stats_.imu_invalid, "IMU sample at " + std::to_string(t_ns) + " ns is not finite");
    return;
  }
  if (last_imu_ns_ && t_ns <= *last_imu_ns_) {
    // A repeated or reordered datagram: the filter integrates forward in time only.
    Drop(stats_.imu_not_increasing, "IMU time " + std::to_string(t_ns) + " ns does not follow " +
                                        std::to_string(*last_imu_ns_));
    return;
  }
  last_imu_ns_ = t_ns;
  StreamSample s;
  s.kind = SampleKind::kImu;
  s.imu.t_ns = t_ns;
  s.imu.a_B = f_B;
  s.imu.w_B = w_B;
  out.push_back(s);
  ++stats_.imu;
}

void MavlinkSensorDecoder::OnGps(const mavlink::GpsRawInt& m, std::vector<StreamSample>& out) {
  if (m.fix_type < options_.gps_min_fix_type) {
    Drop(stats_.gps_no_fix, "GPS fix_type " + std::to_string(m.fix_type));
    return;
  }
  GeodeticPoint p;
  p.lat_deg = m.lat * 1e-7;
  p.lon_deg = m.lon * 1e-7;
  if (m.alt_ellipsoid != 0) {
    p.h_m = m.alt_ellipsoid * 1e-3;
    geoid_separation_m_ = (m.alt_ellipsoid - m.alt) * 1e-3;
  } else {
    // No ellipsoidal height: the MSL height is off by the geoid undulation, a constant over a
    // flight, which the filter absorbs like a datum offset.
    p.h_m = m.alt * 1e-3;
    ++stats_.gps_msl_height;
  }
  const double sigma_h = m.h_acc > 0 ? m.h_acc * 1e-3 : options_.gps_sigma_h_m;
  const double sigma_v = m.v_acc > 0 ? m.v_acc * 1e-3 : options_.gps_sigma_v_m;
  GeodeticFix fix = MakeGeodeticFix(UsToNs(m.time_usec), p, sigma_h, sigma_v);
  if (m.vel != UINT16_MAX && m.cog != UINT16_MAX) {
    // Ground speed along the course over ground, north and east; no vertical velocity in the
    // message (a large σ down keeps a fused velocity horizontal).
    const double speed = m.vel * 1e-2, course = m.cog * 1e-2 * M_PI / 180.0;
    const double sigma = m.vel_acc > 0 ? m.vel_acc * 1e-3 : options_.gps_sigma_vel_mps;
    fix.v_NED = Eigen::Vector3d(speed * std::cos(course), speed * std::sin(course), 0.0);
    fix.R_v_NED = Eigen::Vector3d(sigma * sigma, sigma * sigma,
                                  options_.gps_sigma_vel_down_mps * options_.gps_sigma_vel_down_mps)
                      .asDiagonal();
  }
  if (const std::string why = ValidateGeodeticFix(fix); !why.empty()) {
    Drop(stats_.gps_invalid, "GPS_RAW_INT: " + why);
    return;
  }
  if (!frame_) frame_.emplace(p);
  StreamSample s;
  s.kind = SampleKind::kGps;
  s.gps = frame_->ToLocal(fix);
  out.push_back(s);
  ++stats_.gps;
  if (fix.v_NED) ++stats_.gps_velocity;
}

void MavlinkSensorDecoder::OnHome(const mavlink::HomePosition& m) {
  if (frame_ || !options_.use_home_position) {
    ++stats_.home_ignored;  // the origin is set (given, or the first fix): N does not move
    return;
  }
  GeodeticPoint p;
  p.lat_deg = m.latitude * 1e-7;
  p.lon_deg = m.longitude * 1e-7;
  // HOME_POSITION states the MSL altitude only: N's origin sits at it, off the ellipsoid by the
  // geoid undulation, which is a constant offset of N's down axis and nothing else.
  p.h_m = m.altitude * 1e-3;
  if (const std::string why = ValidateGeodeticPoint(p); !why.empty()) {
    Drop(stats_.home_ignored, "HOME_POSITION: " + why);
    return;
  }
  frame_.emplace(p);
  stats_.origin_from_home = true;
}

void MavlinkSensorDecoder::OnBaro(TimeNs t_ns, double h_m, std::vector<StreamSample>& out) {
  if (!std::isfinite(h_m)) {
    Drop(stats_.air_invalid, "pressure altitude is not finite");
    return;
  }
  StreamSample s;
  s.kind = SampleKind::kBaro;
  s.baro.t_ns = t_ns;
  s.baro.pressure_altitude_m = h_m;
  out.push_back(s);
  ++stats_.baro;
}

void MavlinkSensorDecoder::OnAirspeed(TimeNs t_ns, double v_mps, std::vector<StreamSample>& out) {
  if (!std::isfinite(v_mps) || v_mps < 0.0) {
    Drop(stats_.air_invalid, "airspeed " + std::to_string(v_mps) + " m/s");
    return;
  }
  StreamSample s;
  s.kind = SampleKind::kAirspeed;
  s.airspeed.t_ns = t_ns;
  s.airspeed.indicated_mps = v_mps;
  out.push_back(s);
  ++stats_.airspeed;
}

void MavlinkSensorDecoder::OnMag(TimeNs t_ns, const Eigen::Vector3d& m_B,
                                 std::vector<StreamSample>& out) {
  if (!m_B.allFinite()) {
    Drop(stats_.air_invalid, "magnetometer sample is not finite");
    return;
  }
  StreamSample s;
  s.kind = SampleKind::kMag;
  s.mag.t_ns = t_ns;
  s.mag.m_B = m_B;
  out.push_back(s);
  ++stats_.mag;
}

}  // namespace vigil
