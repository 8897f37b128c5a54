#include "vigil/sensors/dataset_options.h"

#include <algorithm>

#include "vigil/core/error.h"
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
  SignedAxes(mag_axes, where + ".mag_axes");
}

Eigen::Matrix3d SignedAxes(const std::string& axes, const std::string& where) {
  const auto fail = [&] {
    return InputError(where + ": expected three distinct signed axes such as x,-y,-z, got '" +
                      axes + "'");
  };
  Eigen::Matrix3d R = Eigen::Matrix3d::Zero();
  std::size_t pos = 0;
  bool used[3] = {false, false, false};
  for (int row = 0; row < 3; ++row) {
    const std::size_t end = std::min(axes.find(',', pos), axes.size());
    std::string token = axes.substr(pos, end - pos);
    pos = end + 1;
    double sign = 1.0;
    if (!token.empty() && (token[0] == '-' || token[0] == '+')) {
      sign = token[0] == '-' ? -1.0 : 1.0;
      token = token.substr(1);
    }
    if (token.size() != 1 || token[0] < 'x' || token[0] > 'z') throw fail();
    const int col = token[0] - 'x';
    if (used[col]) throw fail();
    used[col] = true;
    R(row, col) = sign;
    if (row < 2 && end == axes.size()) throw fail();
  }
  if (pos <= axes.size()) throw fail();  // a fourth field
  return R;
}

}  // namespace vigil
