// What a dataset reader assumes when a recorded log does not say it: the accuracy of GPS fixes
// without accuracy columns and the noise of an IMU without a sensor.yaml (config section
// `dataset`). Only the readers use it (io/euroc.h, io/geodetic_gps_csv.h); simulated data states
// everything itself.
#pragma once

#include <Eigen/Core>
#include <string>

#include "vigil/sensors/types.h"

namespace vigil {

/// GPS accuracy assumed for fixes of a file without accuracy columns (1-σ). The defaults are those
/// of a single-frequency standalone receiver (no SBAS/RTK): ~2.5 m CEP horizontally.
struct GpsAccuracyDefaults {
  double sigma_h_m = 2.0;      ///< per horizontal axis, m
  double sigma_v_m = 4.0;      ///< vertical, m
  double sigma_vel_mps = 0.2;  ///< per velocity axis, m/s

  template <class V>
  void Visit(V& v) {
    v("sigma_h_m", sigma_h_m, "GPS fixes without a sigma_h column: horizontal σ per axis, m");
    v("sigma_v_m", sigma_v_m, "GPS fixes without a sigma_v column: vertical σ, m");
    v("sigma_vel_mps", sigma_vel_mps,
      "GPS fixes without a sigma_vel column: velocity σ per axis, m/s");
  }
  void Validate(const std::string& where) const;
};

/// The IMU noise assumed for a dataset whose imu0/ has no sensor.yaml: a consumer-grade MEMS IMU
/// sampled at 50 Hz on a small fixed-wing aircraft (the class of the UMN Thor log's), in flight,
/// i.e. including airframe vibration. Stated in docs/benchmarks.md ("Real fixed-wing log").
ImuNoise MemsImuNoise();

struct DatasetOptions {
  GpsAccuracyDefaults gps;
  /// Used (as if read from imu0/sensor.yaml) when the dataset states no IMU noise.
  ImuNoise imu_noise = MemsImuNoise();
  /// The magnetometer's axes in the body's (x forward, y right, z down): three signed sensor
  /// axes, the body's x, y and z in turn. "x,y,z" (default): the sensor's are the body's;
  /// "x,-y,-z": a sensor with y left and z up (the UMN Thor log's, found by fitting its GPS-aided
  /// part, docs/benchmarks.md).
  std::string mag_axes = "x,y,z";

  template <class V>
  void Visit(V& v) {
    v("gps", gps, "accuracy of recorded GPS fixes that state none");
    v("imu_noise", imu_noise, "IMU noise of a recorded dataset without imu0/sensor.yaml");
    v("mag_axes", mag_axes,
      "mag0's axes as the body's x,y,z: signed sensor axes, e.g. x,-y,-z for y left, z up");
  }
  void Validate(const std::string& where) const;
};

/// The rotation (or reflection) R with m_B = R·m_sensor for a DatasetOptions::mag_axes string;
/// throws InputError naming `where` for anything but three distinct signed axes.
Eigen::Matrix3d SignedAxes(const std::string& axes, const std::string& where);

}  // namespace vigil
