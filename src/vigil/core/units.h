// Angle-unit constants. Config fields in degrees carry a _deg suffix and are converted here,
// once, where they are read.
#pragma once

namespace vigil {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kDegToRad = kPi / 180.0;
inline constexpr double kRadToDeg = 180.0 / kPi;

}  // namespace vigil
