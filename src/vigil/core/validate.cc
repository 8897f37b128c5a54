#include "vigil/core/validate.h"

#include <cmath>
#include <sstream>

#include "vigil/core/error.h"

namespace vigil {
namespace {

[[noreturn]] void Fail(const std::string& where, const char* field, const std::string& need,
                       double value) {
  std::ostringstream os;
  os << (where.empty() ? std::string() : where + ".") << field << ": must be " << need << ", got "
     << value;
  throw InputError(os.str());
}

}  // namespace

void RequireFinite(double value, const std::string& where, const char* field) {
  if (!std::isfinite(value)) Fail(where, field, "finite", value);
}

void RequireNonNegative(double value, const std::string& where, const char* field) {
  if (!std::isfinite(value) || value < 0.0) Fail(where, field, "finite and >= 0", value);
}

void RequirePositive(double value, const std::string& where, const char* field) {
  if (!std::isfinite(value) || value <= 0.0) Fail(where, field, "finite and > 0", value);
}

void RequireInRange(double value, double lo, double hi, const std::string& where,
                    const char* field) {
  if (!std::isfinite(value) || value < lo || value > hi) {
    std::ostringstream need;
    need << "in [" << lo << ", " << hi << "]";
    Fail(where, field, need.str(), value);
  }
}

void RequireTime(double value, const std::string& where, const char* field) {
  RequireInRange(value, -kMaxConfigSeconds, kMaxConfigSeconds, where, field);
}

void RequireDuration(double value, const std::string& where, const char* field) {
  RequireInRange(value, 0.0, kMaxConfigSeconds, where, field);
}

void RequirePositiveDuration(double value, const std::string& where, const char* field) {
  if (!std::isfinite(value) || value <= 0.0 || value > kMaxConfigSeconds) {
    std::ostringstream need;
    need << "in (0, " << kMaxConfigSeconds << "] s";
    Fail(where, field, need.str(), value);
  }
}

void RequireFinite(const Eigen::Vector3d& value, const std::string& where, const char* field) {
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(value[i])) Fail(where, field, "finite in every component", value[i]);
  }
}

}  // namespace vigil
