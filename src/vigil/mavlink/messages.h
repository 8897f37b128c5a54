// The MAVLink messages vigil reads and writes, one struct per message with the XML's field names
// and C types (extensions included, all zero-initialised), and their encoding into whole frames
// and decoding from the parser's frames (codec.h). Units are those the XML states (common.xml);
// "degE7" is degrees × 10⁷, "cdeg" degrees × 100, "cdegC" °C × 100, "mG" 10⁻³ g.
//
// Each struct lists its fields once, in XML order, in Visit(v): v(name, field) per field and
// v.Extensions() where the XML's <extensions/> stands. The wire order (fields sorted by element
// size, largest first, stable; extensions after, unsorted), the payload lengths and CRC_EXTRA are
// derived from that list (ForEachWireField, below), so they cannot drift from the fields.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <string_view>
#include <variant>
#include <vector>

#include "vigil/mavlink/codec.h"

namespace vigil::mavlink {

/// HEARTBEAT: a system or component is present; its type, autopilot and state.
struct Heartbeat {
  static constexpr std::uint32_t kId = 0;
  static constexpr const char* kName = "HEARTBEAT";
  std::uint8_t type = 0;             ///< MAV_TYPE
  std::uint8_t autopilot = 0;        ///< MAV_AUTOPILOT
  std::uint8_t base_mode = 0;        ///< MAV_MODE_FLAG bitmap
  std::uint32_t custom_mode = 0;     ///< autopilot-specific bitfield
  std::uint8_t system_status = 0;    ///< MAV_STATE
  std::uint8_t mavlink_version = 0;  ///< protocol version of the sender (3 for MAVLink 2); the XML
                                     ///< type uint8_t_mavlink_version is a uint8_t on the wire
  bool operator==(const Heartbeat&) const = default;
  template <class V>
  constexpr void Visit(V& v) {
    v("type", type);
    v("autopilot", autopilot);
    v("base_mode", base_mode);
    v("custom_mode", custom_mode);
    v("system_status", system_status);
    v("mavlink_version", mavlink_version);
  }
};

/// SYSTEM_TIME: the sender's clock.
struct SystemTime {
  static constexpr std::uint32_t kId = 2;
  static constexpr const char* kName = "SYSTEM_TIME";
  std::uint64_t time_unix_usec = 0;  ///< µs, UNIX epoch
  std::uint32_t time_boot_ms = 0;    ///< ms since boot
  bool operator==(const SystemTime&) const = default;
  template <class V>
  constexpr void Visit(V& v) {
    v("time_unix_usec", time_unix_usec);
    v("time_boot_ms", time_boot_ms);
  }
};

/// GPS_RAW_INT: the raw GPS fix (not the fused position).
struct GpsRawInt {
  static constexpr std::uint32_t kId = 24;
  static constexpr const char* kName = "GPS_RAW_INT";
  std::uint64_t time_usec = 0;          ///< µs, UNIX epoch or since boot
  std::uint8_t fix_type = 0;            ///< GPS_FIX_TYPE
  std::int32_t lat = 0;                 ///< degE7, WGS-84
  std::int32_t lon = 0;                 ///< degE7, WGS-84
  std::int32_t alt = 0;                 ///< mm, MSL, up
  std::uint16_t eph = 0;                ///< HDOP × 100 (unitless); UINT16_MAX unknown
  std::uint16_t epv = 0;                ///< VDOP × 100 (unitless); UINT16_MAX unknown
  std::uint16_t vel = 0;                ///< cm/s ground speed; UINT16_MAX unknown
  std::uint16_t cog = 0;                ///< cdeg course over ground; UINT16_MAX unknown
  std::uint8_t satellites_visible = 0;  ///< UINT8_MAX unknown
  std::int32_t alt_ellipsoid = 0;       ///< mm above the WGS-84 ellipsoid, up (extension)
  std::uint32_t h_acc = 0;              ///< mm, position uncertainty (extension)
  std::uint32_t v_acc = 0;              ///< mm, altitude uncertainty (extension)
  std::uint32_t vel_acc = 0;            ///< mm/s, speed uncertainty (extension)
  std::uint32_t hdg_acc = 0;            ///< degE5, heading uncertainty (extension)
  std::uint16_t yaw = 0;                ///< cdeg from north; 0 not provided (extension)
  bool operator==(const GpsRawInt&) const = default;
  template <class V>
  constexpr void Visit(V& v) {
    v("time_usec", time_usec);
    v("fix_type", fix_type);
    v("lat", lat);
    v("lon", lon);
    v("alt", alt);
    v("eph", eph);
    v("epv", epv);
    v("vel", vel);
    v("cog", cog);
    v("satellites_visible", satellites_visible);
    v.Extensions();
    v("alt_ellipsoid", alt_ellipsoid);
    v("h_acc", h_acc);
    v("v_acc", v_acc);
    v("vel_acc", vel_acc);
    v("hdg_acc", hdg_acc);
    v("yaw", yaw);
  }
};

/// SCALED_IMU: a 9-axis IMU in scaled integer units.
struct ScaledImu {
  static constexpr std::uint32_t kId = 26;
  static constexpr const char* kName = "SCALED_IMU";
  std::uint32_t time_boot_ms = 0;  ///< ms since boot
  std::int16_t xacc = 0;           ///< mG
  std::int16_t yacc = 0;           ///< mG
  std::int16_t zacc = 0;           ///< mG
  std::int16_t xgyro = 0;          ///< mrad/s
  std::int16_t ygyro = 0;          ///< mrad/s
  std::int16_t zgyro = 0;          ///< mrad/s
  std::int16_t xmag = 0;           ///< mgauss
  std::int16_t ymag = 0;           ///< mgauss
  std::int16_t zmag = 0;           ///< mgauss
  std::int16_t temperature = 0;    ///< cdegC; 0 not provided (extension)
  bool operator==(const ScaledImu&) const = default;
  template <class V>
  constexpr void Visit(V& v) {
    v("time_boot_ms", time_boot_ms);
    v("xacc", xacc);
    v("yacc", yacc);
    v("zacc", zacc);
    v("xgyro", xgyro);
    v("ygyro", ygyro);
    v("zgyro", zgyro);
    v("xmag", xmag);
    v("ymag", ymag);
    v("zmag", zmag);
    v.Extensions();
    v("temperature", temperature);
  }
};

/// SCALED_PRESSURE: one absolute and one differential pressure sensor.
struct ScaledPressure {
  static constexpr std::uint32_t kId = 29;
  static constexpr const char* kName = "SCALED_PRESSURE";
  std::uint32_t time_boot_ms = 0;           ///< ms since boot
  float press_abs = 0;                      ///< hPa
  float press_diff = 0;                     ///< hPa
  std::int16_t temperature = 0;             ///< cdegC, of the absolute sensor
  std::int16_t temperature_press_diff = 0;  ///< cdegC; 0 not provided (extension)
  bool operator==(const ScaledPressure&) const = default;
  template <class V>
  constexpr void Visit(V& v) {
    v("time_boot_ms", time_boot_ms);
    v("press_abs", press_abs);
    v("press_diff", press_diff);
    v("temperature", temperature);
    v.Extensions();
    v("temperature_press_diff", temperature_press_diff);
  }
};

/// ATTITUDE: roll, pitch, yaw (aeronautical frame: X front, Y right, Z down; ZYX intrinsic).
struct Attitude {
  static constexpr std::uint32_t kId = 30;
  static constexpr const char* kName = "ATTITUDE";
  std::uint32_t time_boot_ms = 0;  ///< ms since boot
  float roll = 0;                  ///< rad
  float pitch = 0;                 ///< rad
  float yaw = 0;                   ///< rad
  float rollspeed = 0;             ///< rad/s
  float pitchspeed = 0;            ///< rad/s
  float yawspeed = 0;              ///< rad/s
  bool operator==(const Attitude&) const = default;
  template <class V>
  constexpr void Visit(V& v) {
    v("time_boot_ms", time_boot_ms);
    v("roll", roll);
    v("pitch", pitch);
    v("yaw", yaw);
    v("rollspeed", rollspeed);
    v("pitchspeed", pitchspeed);
    v("yawspeed", yawspeed);
  }
};

/// GLOBAL_POSITION_INT: the fused global position.
struct GlobalPositionInt {
  static constexpr std::uint32_t kId = 33;
  static constexpr const char* kName = "GLOBAL_POSITION_INT";
  std::uint32_t time_boot_ms = 0;  ///< ms since boot
  std::int32_t lat = 0;            ///< degE7
  std::int32_t lon = 0;            ///< degE7
  std::int32_t alt = 0;            ///< mm, MSL
  std::int32_t relative_alt = 0;   ///< mm above home
  std::int16_t vx = 0;             ///< cm/s, north
  std::int16_t vy = 0;             ///< cm/s, east
  std::int16_t vz = 0;             ///< cm/s, down
  std::uint16_t hdg = 0;           ///< cdeg; UINT16_MAX unknown
  bool operator==(const GlobalPositionInt&) const = default;
  template <class V>
  constexpr void Visit(V& v) {
    v("time_boot_ms", time_boot_ms);
    v("lat", lat);
    v("lon", lon);
    v("alt", alt);
    v("relative_alt", relative_alt);
    v("vx", vx);
    v("vy", vy);
    v("vz", vz);
    v("hdg", hdg);
  }
};

/// VFR_HUD: the values of a fixed-wing head-up display.
struct VfrHud {
  static constexpr std::uint32_t kId = 74;
  static constexpr const char* kName = "VFR_HUD";
  float airspeed = 0;          ///< m/s (calibrated airspeed for a fixed-wing aircraft)
  float groundspeed = 0;       ///< m/s
  std::int16_t heading = 0;    ///< deg, 0 = north
  std::uint16_t throttle = 0;  ///< %
  float alt = 0;               ///< m, MSL
  float climb = 0;             ///< m/s
  bool operator==(const VfrHud&) const = default;
  template <class V>
  constexpr void Visit(V& v) {
    v("airspeed", airspeed);
    v("groundspeed", groundspeed);
    v("heading", heading);
    v("throttle", throttle);
    v("alt", alt);
    v("climb", climb);
  }
};

/// VISION_POSITION_ESTIMATE: a local pose from a vision source.
struct VisionPositionEstimate {
  static constexpr std::uint32_t kId = 102;
  static constexpr const char* kName = "VISION_POSITION_ESTIMATE";
  std::uint64_t usec = 0;              ///< µs, UNIX epoch or since boot
  float x = 0;                         ///< m, local
  float y = 0;                         ///< m, local
  float z = 0;                         ///< m, local
  float roll = 0;                      ///< rad
  float pitch = 0;                     ///< rad
  float yaw = 0;                       ///< rad
  std::array<float, 21> covariance{};  ///< upper triangle of the 6×6 pose covariance (x, y, z,
                                       ///< roll, pitch, yaw), row-major; NaN first: unknown
                                       ///< (extension)
  std::uint8_t reset_counter = 0;      ///< incremented at every estimate reset (extension)
  bool operator==(const VisionPositionEstimate&) const = default;
  template <class V>
  constexpr void Visit(V& v) {
    v("usec", usec);
    v("x", x);
    v("y", y);
    v("z", z);
    v("roll", roll);
    v("pitch", pitch);
    v("yaw", yaw);
    v.Extensions();
    v("covariance", covariance);
    v("reset_counter", reset_counter);
  }
};

/// HIGHRES_IMU: IMU, magnetometer and air data in SI units, NED body frame.
struct HighresImu {
  static constexpr std::uint32_t kId = 105;
  static constexpr const char* kName = "HIGHRES_IMU";
  std::uint64_t time_usec = 0;       ///< µs, UNIX epoch or since boot
  float xacc = 0;                    ///< m/s²
  float yacc = 0;                    ///< m/s²
  float zacc = 0;                    ///< m/s²
  float xgyro = 0;                   ///< rad/s
  float ygyro = 0;                   ///< rad/s
  float zgyro = 0;                   ///< rad/s
  float xmag = 0;                    ///< gauss
  float ymag = 0;                    ///< gauss
  float zmag = 0;                    ///< gauss
  float abs_pressure = 0;            ///< hPa
  float diff_pressure = 0;           ///< hPa
  float pressure_alt = 0;            ///< altitude from pressure (the XML states no unit; m in use)
  float temperature = 0;             ///< °C
  std::uint16_t fields_updated = 0;  ///< HIGHRES_IMU_UPDATED_FLAGS bitmap
  std::uint8_t id = 0;               ///< IMU instance, from 0 (extension)
  bool operator==(const HighresImu&) const = default;
  template <class V>
  constexpr void Visit(V& v) {
    v("time_usec", time_usec);
    v("xacc", xacc);
    v("yacc", yacc);
    v("zacc", zacc);
    v("xgyro", xgyro);
    v("ygyro", ygyro);
    v("zgyro", zgyro);
    v("xmag", xmag);
    v("ymag", ymag);
    v("zmag", zmag);
    v("abs_pressure", abs_pressure);
    v("diff_pressure", diff_pressure);
    v("pressure_alt", pressure_alt);
    v("temperature", temperature);
    v("fields_updated", fields_updated);
    v.Extensions();
    v("id", id);
  }
};

/// TIMESYNC: request (tc1 = 0) and response of the clock synchronisation.
struct Timesync {
  static constexpr std::uint32_t kId = 111;
  static constexpr const char* kName = "TIMESYNC";
  std::int64_t tc1 = 0;               ///< ns, of the responder; 0 in a request
  std::int64_t ts1 = 0;               ///< ns, of the requester (mirrored in the response)
  std::uint8_t target_system = 0;     ///< (extension)
  std::uint8_t target_component = 0;  ///< (extension)
  bool operator==(const Timesync&) const = default;
  template <class V>
  constexpr void Visit(V& v) {
    v("tc1", tc1);
    v("ts1", ts1);
    v.Extensions();
    v("target_system", target_system);
    v("target_component", target_component);
  }
};

/// GPS_INPUT: a raw GPS fix sent to the autopilot (e.g. by vigil as a GPS substitute).
struct GpsInput {
  static constexpr std::uint32_t kId = 232;
  static constexpr const char* kName = "GPS_INPUT";
  std::uint64_t time_usec = 0;     ///< µs, UNIX epoch or since boot
  std::uint8_t gps_id = 0;         ///< GPS instance
  std::uint16_t ignore_flags = 0;  ///< GPS_INPUT_IGNORE_FLAGS bitmap
  std::uint32_t time_week_ms = 0;  ///< ms into the GPS week
  std::uint16_t time_week = 0;     ///< GPS week number
  std::uint8_t fix_type = 0;       ///< GPS_FIX_TYPE
  std::int32_t lat = 0;            ///< degE7, WGS-84
  std::int32_t lon = 0;            ///< degE7, WGS-84
  float alt = 0;                   ///< m, MSL, up
  float hdop = 0;                  ///< unitless
  float vdop = 0;                  ///< unitless
  float vn = 0;                    ///< m/s, north
  float ve = 0;                    ///< m/s, east
  float vd = 0;                    ///< m/s, down
  float speed_accuracy = 0;        ///< m/s
  float horiz_accuracy = 0;        ///< m
  float vert_accuracy = 0;         ///< m
  std::uint8_t satellites_visible = 0;
  std::uint16_t yaw = 0;  ///< cdeg from north; 0 not available, 36000 north
                          ///< (extension)
  bool operator==(const GpsInput&) const = default;
  template <class V>
  constexpr void Visit(V& v) {
    v("time_usec", time_usec);
    v("gps_id", gps_id);
    v("ignore_flags", ignore_flags);
    v("time_week_ms", time_week_ms);
    v("time_week", time_week);
    v("fix_type", fix_type);
    v("lat", lat);
    v("lon", lon);
    v("alt", alt);
    v("hdop", hdop);
    v("vdop", vdop);
    v("vn", vn);
    v("ve", ve);
    v("vd", vd);
    v("speed_accuracy", speed_accuracy);
    v("horiz_accuracy", horiz_accuracy);
    v("vert_accuracy", vert_accuracy);
    v("satellites_visible", satellites_visible);
    v.Extensions();
    v("yaw", yaw);
  }
};

/// HOME_POSITION: where the autopilot set home (at arming or take-off): vigil's origin of N
/// when none is given, so that the local frame is the autopilot's.
struct HomePosition {
  static constexpr std::uint32_t kId = 242;
  static constexpr const char* kName = "HOME_POSITION";
  std::int32_t latitude = 0;   ///< degE7, WGS-84
  std::int32_t longitude = 0;  ///< degE7, WGS-84
  std::int32_t altitude = 0;   ///< mm, MSL, up
  float x = 0;                 ///< m, in the autopilot's local NED frame
  float y = 0;
  float z = 0;
  std::array<float, 4> q{};  ///< world to surface normal and heading; NaN: unknown
  float approach_x = 0;      ///< m, end of the approach vector, local NED
  float approach_y = 0;
  float approach_z = 0;
  std::uint64_t time_usec = 0;  ///< µs, UNIX epoch or since boot (extension)
  bool operator==(const HomePosition&) const = default;
  template <class V>
  constexpr void Visit(V& v) {
    v("latitude", latitude);
    v("longitude", longitude);
    v("altitude", altitude);
    v("x", x);
    v("y", y);
    v("z", z);
    v("q", q);
    v("approach_x", approach_x);
    v("approach_y", approach_y);
    v("approach_z", approach_z);
    v.Extensions();
    v("time_usec", time_usec);
  }
};

/// NAMED_VALUE_INT: a named integer (debug output).
struct NamedValueInt {
  static constexpr std::uint32_t kId = 252;
  static constexpr const char* kName = "NAMED_VALUE_INT";
  std::uint32_t time_boot_ms = 0;  ///< ms since boot
  std::array<char, 10> name{};     ///< not NUL-terminated when all 10 characters are used
  std::int32_t value = 0;
  bool operator==(const NamedValueInt&) const = default;
  template <class V>
  constexpr void Visit(V& v) {
    v("time_boot_ms", time_boot_ms);
    v("name", name);
    v("value", value);
  }
};

/// STATUSTEXT: a text message, possibly one chunk of a longer one.
struct Statustext {
  static constexpr std::uint32_t kId = 253;
  static constexpr const char* kName = "STATUSTEXT";
  std::uint8_t severity = 0;    ///< MAV_SEVERITY (RFC 5424)
  std::array<char, 50> text{};  ///< UTF-8, not NUL-terminated when all 50 bytes are used
  std::uint16_t id = 0;         ///< ties the chunks of one long text together (extension)
  std::uint8_t chunk_seq = 0;   ///< chunk index from 0 (extension)
  bool operator==(const Statustext&) const = default;
  template <class V>
  constexpr void Visit(V& v) {
    v("severity", severity);
    v("text", text);
    v.Extensions();
    v("id", id);
    v("chunk_seq", chunk_seq);
  }
};

/// AIRSPEED: one airspeed sensor.
struct Airspeed {
  static constexpr std::uint32_t kId = 295;
  static constexpr const char* kName = "AIRSPEED";
  std::uint8_t id = 0;           ///< sensor instance
  float airspeed = 0;            ///< m/s, calibrated (CAS)
  std::int16_t temperature = 0;  ///< cdegC; INT16_MAX unknown
  float raw_press = 0;           ///< hPa, raw differential pressure; NaN unknown
  std::uint8_t flags = 0;        ///< AIRSPEED_SENSOR_FLAGS
  bool operator==(const Airspeed&) const = default;
  template <class V>
  constexpr void Visit(V& v) {
    v("id", id);
    v("airspeed", airspeed);
    v("temperature", temperature);
    v("raw_press", raw_press);
    v("flags", flags);
  }
};

/// GLOBAL_POSITION_SENSOR: a global position from a sensor or an external estimator (vigil's
/// natural output to an autopilot).
struct GlobalPositionSensor {
  static constexpr std::uint32_t kId = 296;
  static constexpr const char* kName = "GLOBAL_POSITION_SENSOR";
  std::uint8_t target_system = 0;
  std::uint8_t target_component = 0;
  std::uint8_t id = 0;                ///< sensor instance
  std::uint64_t time_usec = 0;        ///< µs, of transmission (UNIX epoch or since boot)
  std::uint32_t processing_time = 0;  ///< µs spent computing the position (its latency)
  std::uint8_t source = 0;            ///< GLOBAL_POSITION_SRC
  std::uint8_t flags = 0;             ///< GLOBAL_POSITION_FLAGS
  std::int32_t lat = 0;               ///< degE7, WGS-84; INT32_MAX unknown
  std::int32_t lon = 0;               ///< degE7, WGS-84; INT32_MAX unknown
  float alt_ellipsoid = 0;            ///< m above the WGS-84 ellipsoid; NaN unknown
  float alt = 0;                      ///< m, MSL; NaN unknown
  float eph = 0;                      ///< m, horizontal standard deviation; NaN unknown
  float epv = 0;                      ///< m, vertical standard deviation; NaN unknown
  bool operator==(const GlobalPositionSensor&) const = default;
  template <class V>
  constexpr void Visit(V& v) {
    v("target_system", target_system);
    v("target_component", target_component);
    v("id", id);
    v("time_usec", time_usec);
    v("processing_time", processing_time);
    v("source", source);
    v("flags", flags);
    v("lat", lat);
    v("lon", lon);
    v("alt_ellipsoid", alt_ellipsoid);
    v("alt", alt);
    v("eph", eph);
    v("epv", epv);
  }
};

/// ODOMETRY: pose and twist with covariances (ROS REP 147).
struct Odometry {
  static constexpr std::uint32_t kId = 331;
  static constexpr const char* kName = "ODOMETRY";
  std::uint64_t time_usec = 0;                  ///< µs, UNIX epoch or since boot
  std::uint8_t frame_id = 0;                    ///< MAV_FRAME of the pose
  std::uint8_t child_frame_id = 0;              ///< MAV_FRAME of the twist
  float x = 0;                                  ///< m
  float y = 0;                                  ///< m
  float z = 0;                                  ///< m
  std::array<float, 4> q{};                     ///< quaternion w, x, y, z (1 0 0 0: identity)
  float vx = 0;                                 ///< m/s
  float vy = 0;                                 ///< m/s
  float vz = 0;                                 ///< m/s
  float rollspeed = 0;                          ///< rad/s
  float pitchspeed = 0;                         ///< rad/s
  float yawspeed = 0;                           ///< rad/s
  std::array<float, 21> pose_covariance{};      ///< upper triangle of the 6×6 pose covariance,
                                                ///< row-major; NaN first: unknown
  std::array<float, 21> velocity_covariance{};  ///< the same for the twist
  std::uint8_t reset_counter = 0;               ///< incremented at every reset (extension)
  std::uint8_t estimator_type = 0;              ///< MAV_ESTIMATOR_TYPE (extension)
  std::int8_t quality = 0;                      ///< %; -1 failed, 0 unknown (extension)
  bool operator==(const Odometry&) const = default;
  template <class V>
  constexpr void Visit(V& v) {
    v("time_usec", time_usec);
    v("frame_id", frame_id);
    v("child_frame_id", child_frame_id);
    v("x", x);
    v("y", y);
    v("z", z);
    v("q", q);
    v("vx", vx);
    v("vy", vy);
    v("vz", vz);
    v("rollspeed", rollspeed);
    v("pitchspeed", pitchspeed);
    v("yawspeed", yawspeed);
    v("pose_covariance", pose_covariance);
    v("velocity_covariance", velocity_covariance);
    v.Extensions();
    v("reset_counter", reset_counter);
    v("estimator_type", estimator_type);
    v("quality", quality);
  }
};

/// Every message vigil knows, by increasing id (KnownMessages() follows this order).
using Message =
    std::variant<Heartbeat, SystemTime, GpsRawInt, ScaledImu, ScaledPressure, Attitude,
                 GlobalPositionInt, VfrHud, VisionPositionEstimate, HighresImu, Timesync, GpsInput,
                 HomePosition, NamedValueInt, Statustext, Airspeed, GlobalPositionSensor, Odometry>;

std::uint32_t IdOf(const Message& m);
/// A whole MAVLink 2 frame of `m` (EncodeFrame: trailing zeros truncated, no signature).
std::vector<std::uint8_t> Encode(const Message& m, const Header& header);
/// The message of a frame; nullopt for an id not in Message. Payload bytes missing from
/// `frame.payload` count as zero, bytes past the message's max_length are ignored.
std::optional<Message> Decode(const RawFrame& frame);

/// Parser + Decode: every decoded message with its header.
struct Received {
  Header header;
  Message message;
};
/// Feeds `bytes` to `parser` and returns the messages of the frames it completed, in order.
std::vector<Received> Receive(Parser& parser, std::span<const std::uint8_t> bytes);

// ---- the field lists turned into the wire layout -------------------------------------------

namespace detail {

/// The element type and the array length (0 for a scalar) of a field.
template <class T>
struct Element {
  using type = T;
  static constexpr std::size_t kCount = 0;
};
template <class T, std::size_t N>
struct Element<std::array<T, N>> {
  using type = T;
  static constexpr std::size_t kCount = N;
};

/// The XML name of an element type, as it enters the CRC_EXTRA seed; empty: not a MAVLink type.
template <class T>
inline constexpr std::string_view kTypeName = {};
template <>
inline constexpr std::string_view kTypeName<char> = "char";
template <>
inline constexpr std::string_view kTypeName<std::int8_t> = "int8_t";
template <>
inline constexpr std::string_view kTypeName<std::uint8_t> = "uint8_t";
template <>
inline constexpr std::string_view kTypeName<std::int16_t> = "int16_t";
template <>
inline constexpr std::string_view kTypeName<std::uint16_t> = "uint16_t";
template <>
inline constexpr std::string_view kTypeName<std::int32_t> = "int32_t";
template <>
inline constexpr std::string_view kTypeName<std::uint32_t> = "uint32_t";
template <>
inline constexpr std::string_view kTypeName<std::int64_t> = "int64_t";
template <>
inline constexpr std::string_view kTypeName<std::uint64_t> = "uint64_t";
template <>
inline constexpr std::string_view kTypeName<float> = "float";
template <>
inline constexpr std::string_view kTypeName<double> = "double";
static_assert(sizeof(float) == 4 && sizeof(double) == 8 && std::numeric_limits<float>::is_iec559 &&
              std::numeric_limits<double>::is_iec559);

// One pass over a Visit list: hands on the fields of one element size before the extensions
// (size != 0), or the extension fields (size == 0).
template <class F>
struct WirePass {
  F& f;
  std::size_t size;
  bool in_extensions = false;
  constexpr void Extensions() { in_extensions = true; }
  template <class T>
  constexpr void operator()(std::string_view name, T& field) {
    static_assert(!kTypeName<typename Element<T>::type>.empty(), "not a MAVLink field type");
    if (size == 0 ? in_extensions : !in_extensions && sizeof(typename Element<T>::type) == size) {
      f(name, field, in_extensions);
    }
  }
};

}  // namespace detail

/// Calls f(name, field, is_extension) for every field of message `m` in wire order: the fields
/// before the extensions sorted by element size, largest first, keeping their order among equal
/// sizes; then the extensions in their order.
template <class M, class F>
constexpr void ForEachWireField(M& m, F& f) {
  for (const std::size_t size : {8, 4, 2, 1, 0}) {
    detail::WirePass<F> pass{f, size};
    m.Visit(pass);
  }
}

}  // namespace vigil::mavlink
