// Field validation for options structs: each helper throws InputError naming "<where>.<field>"
// and the offending value, so that a bad config value is reported where the user wrote it.
#pragma once

#include <Eigen/Core>
#include <string>

namespace vigil {

void RequireFinite(double value, const std::string& where, const char* field);
void RequireNonNegative(double value, const std::string& where, const char* field);
void RequirePositive(double value, const std::string& where, const char* field);
void RequireInRange(double value, double lo, double hi, const std::string& where,
                    const char* field);
void RequireFinite(const Eigen::Vector3d& value, const std::string& where, const char* field);

/// The longest time a config may give, s (about 31.7 years): every time option converts to
/// integer nanoseconds (FromSeconds) without overflow.
inline constexpr double kMaxConfigSeconds = 1e9;
/// A time of the flight (may be negative, e.g. "-1: never"), s: finite and |value| ≤
/// kMaxConfigSeconds.
void RequireTime(double value, const std::string& where, const char* field);
/// A duration, s: in [0, kMaxConfigSeconds].
void RequireDuration(double value, const std::string& where, const char* field);
/// A duration that must be positive, s: in (0, kMaxConfigSeconds].
void RequirePositiveDuration(double value, const std::string& where, const char* field);

/// "<where>.<field>", or just the field at the top level: the dotted key of a config value.
inline std::string FieldName(const std::string& where, const char* field) {
  return where.empty() ? std::string(field) : where + "." + field;
}

}  // namespace vigil
