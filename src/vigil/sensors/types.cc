#include "vigil/sensors/types.h"

#include <cmath>

#include "vigil/core/validate.h"

namespace vigil {

ImuSample InterpolateImu(const ImuSample& a, const ImuSample& b, double u) {
  ImuSample s;
  s.t_ns = a.t_ns + static_cast<TimeNs>(std::llround(u * static_cast<double>(b.t_ns - a.t_ns)));
  s.w_B = (1.0 - u) * a.w_B + u * b.w_B;
  s.a_B = (1.0 - u) * a.a_B + u * b.a_B;
  return s;
}

void ImuNoise::Validate(const std::string& where) const {
  RequireNonNegative(accel_noise_density, where, "accel_noise_density");
  RequireNonNegative(gyro_noise_density, where, "gyro_noise_density");
  RequireNonNegative(accel_random_walk, where, "accel_random_walk");
  RequireNonNegative(gyro_random_walk, where, "gyro_random_walk");
}

}  // namespace vigil
