// The values of the MAVLink enums vigil's link uses, by their names in the definitions, in one
// place for the reader (mavlink_input), the writer (mavlink_output) and vigil replay.
#pragma once

#include <cstdint>

namespace vigil {

/// MAVLink enum values used (MAV_FRAME, MAV_ESTIMATOR_TYPE, MAV_SEVERITY, GPS_FIX_TYPE,
/// GLOBAL_POSITION_SRC, MAV_TYPE, MAV_AUTOPILOT, MAV_STATE, HIGHRES_IMU_UPDATED_FLAGS).
namespace mav_enum {
inline constexpr std::uint8_t kFrameLocalNed = 1, kFrameBodyFrd = 12;
inline constexpr std::uint8_t kEstimatorVio = 3;  // MAV_ESTIMATOR_TYPE_VIO
inline constexpr std::uint8_t kSeverityCritical = 2, kSeverityWarning = 4, kSeverityInfo = 6;
inline constexpr std::uint8_t kFixNone = 0, kFix3d = 3;
inline constexpr std::uint8_t kTypeOnboardController = 18, kAutopilotInvalid = 8;
inline constexpr std::uint8_t kStateStandby = 3, kStateActive = 4, kStateCritical = 5;
inline constexpr std::uint8_t kCompVisualInertialOdometry = 197;
// HIGHRES_IMU fields_updated: accelerometer, gyro, magnetometer (3 bits each), then differential
// pressure and pressure altitude.
inline constexpr std::uint16_t kHighresAcc = 0x7, kHighresGyro = 0x38, kHighresMag = 0x1c0;
inline constexpr std::uint16_t kHighresDiffPressure = 0x400, kHighresPressureAlt = 0x800;
}  // namespace mav_enum

}  // namespace vigil
