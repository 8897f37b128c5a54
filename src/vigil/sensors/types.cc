#include "vigil/sensors/types.h"

#include "vigil/core/validate.h"

namespace vigil {

void ImuNoise::Validate(const std::string& where) const {
  RequireNonNegative(accel_noise_density, where, "accel_noise_density");
  RequireNonNegative(gyro_noise_density, where, "gyro_noise_density");
  RequireNonNegative(accel_random_walk, where, "accel_random_walk");
  RequireNonNegative(gyro_random_walk, where, "gyro_random_walk");
}

}  // namespace vigil
