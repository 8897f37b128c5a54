#include "vigil/sensors/dataset_options.h"

#include "vigil/core/validate.h"

namespace vigil {

void GpsAccuracyDefaults::Validate(const std::string& where) const {
  RequirePositive(sigma_h_m, where, "sigma_h_m");
  RequirePositive(sigma_v_m, where, "sigma_v_m");
  RequirePositive(sigma_vel_mps, where, "sigma_vel_mps");
}

ImuNoise MemsImuNoise() {
  // From the sample-to-sample spread of the UMN Thor log (50 Hz): at rest 0.003 rad/s and
  // 0.024 m/s² per sample, in flight 0.01-0.09 rad/s (with the aircraft's own motion) and
  // 0.2-0.6 m/s² (engine vibration). The densities are the in-flight spread per sample times
  // √Δt: 0.35 m/s² and 0.021 rad/s per sample at 50 Hz. The random walks are those of a MEMS
  // unit without temperature calibration (bias wander of ~0.1 m/s² and ~0.1 °/s over 10 min).
  ImuNoise n;
  n.accel_noise_density = 0.05;   // m/s²/√Hz
  n.gyro_noise_density = 3.0e-3;  // rad/s/√Hz
  n.accel_random_walk = 4.0e-3;   // m/s³/√Hz: 0.1 m/s² over 600 s
  n.gyro_random_walk = 7.0e-5;    // rad/s²/√Hz: 0.1 °/s over 600 s
  return n;
}

void DatasetOptions::Validate(const std::string& where) const {
  gps.Validate(where + ".gps");
  imu_noise.Validate(where + ".imu_noise");
}

}  // namespace vigil
