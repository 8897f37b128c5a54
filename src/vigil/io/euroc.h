// EuRoC/ASL dataset folders (mav0/<sensor>/data.csv) read into and written from a Dataset.
// Read: imu0/data.csv (required), imu0/sensor.yaml (noise densities), gps0/data.csv (vigil's own
// GPS format, below), state_groundtruth_estimate0/data.csv, and vigil.yaml (name and g_N; without
// it, as in real EuRoC, g_N = [0, 0, -9.81] in the z-up world and the name is the folder's).
//
// gps0/data.csv is either a geodetic GPS file (io/geodetic_gps_csv.h: latitude, longitude,
// altitude, optional NED velocity and accuracy, as in recorded logs), converted into N, the local
// NED tangent frame at vigil.yaml's `origin` or else at the first fix (Dataset.geo_origin; g_N is
// then WGS-84 normal gravity there, pointing down, unless vigil.yaml states g_N), or vigil's
// older local file (header without "latitude") with 7 columns
//   #timestamp [ns],p_N_x [m],p_N_y [m],p_N_z [m],sigma_x [m],sigma_y [m],sigma_z [m]
// or 13, adding velocity: ...,v_N_x [m s^-1],v_N_y [m s^-1],v_N_z [m s^-1],
//   sigma_vx [m s^-1],sigma_vy [m s^-1],sigma_vz [m s^-1]
// where a fix without velocity leaves the six velocity fields empty. The covariances are
// diagonal: R_p = diag(sigma²), R_v = diag(sigma_v²).
//
// onboard_ekf0/data.csv, when present: a recorded solution (the aircraft's own EKF; geodetic
// position, NED velocity, roll/pitch/yaw in rad, gyro and accelerometer biases) read into
// Dataset.onboard in N, for comparison only. imu0: a sample repeating the previous one exactly
// (all six values) is dropped and its stamp kept in Dataset.imu_repeats_dropped. A recorded log
// with neither imu0/sensor.yaml nor vigil.yaml gets DatasetOptions::imu_noise (MEMS defaults) as
// its IMU noise.
//
// Air data and magnetometer, each read when its data.csv is present, stamps in the IMU's time
// base, strictly increasing, every sample kept (repeated values are a slow or quantised sensor,
// not a stale sample):
//   baro0/data.csv      #timestamp [ns],static pressure [kPa],pressure altitude [m]
//   airspeed0/data.csv  #timestamp [ns],indicated airspeed [m s^-1],dynamic pressure [kPa]
//   mag0/data.csv       #timestamp [ns],h_x,h_y,h_z
// Dataset.baro: static_pressure_kpa as read; pressure_altitude_m is the static pressure's
// altitude in the ICAO standard atmosphere, not the file's altitude column, which loggers re-zero
// on the field (the UMN Thor log 4 s after its start): a departure of that column by more than
// 1 m + 1 % is reported in Dataset.notes. A static pressure outside 22.632-120 kPa (the
// troposphere model's 11 km to -1.45 km) is an error (not kPa). Dataset.airspeed: the indicated
// airspeed as read, negative values near zero at rest included (the navigator decides what to
// fuse); the dynamic pressure is checked but not kept. Dataset.mag: body-frame (x forward, y
// right, z down, as the IMU) field in the file's units, uncalibrated. The writer writes these
// three in the same columns (the baro's static pressure from its pressure altitude, the dynamic
// pressure from the indicated airspeed), mag0/sensor.yaml with `declination_deg` and
// `sigma_relative`, baro0/sensor.yaml with `sigma_m` and airspeed0/sensor.yaml with `sigma_mps`
// and `zero_sideslip` (true | false) when the Dataset states them (vigil-specific; read back into
// Dataset.mag_declination_deg, mag_sigma_relative, baro_sigma_m, airspeed_sigma_mps,
// zero_sideslip). Other sensor
// folders are listed in Dataset.notes as unused.
//
// Camera: cam0/sensor.yaml (Kalibr calibration, io/camera_yaml.h) sets Dataset.camera. Tracked
// features (vigil-specific) are in cam0/features.csv, one row per observation, grouped by frame
// in time order:
//   #timestamp [ns],id,u [px],v [px],x_n,y_n
// u, v are the measured (distorted) pixel, x_n, y_n its undistorted normalised coordinates. The
// writer writes all 6 columns (exact round trip); a 4-column file (t, id, u, v) is accepted and
// x_n, y_n are then recomputed through the calibration. A row "t,,,,," is a frame without
// features. The frames' pixel noise σ is pixel_sigma_px in vigil.yaml. A real EuRoC folder
// (cam0/data.csv + data/*.png, no features.csv) gets its camera and no frames: the image
// pipeline (imaging/image_pipeline.h) makes them from the images.
#pragma once

#include <string>

#include "vigil/sensors/dataset_options.h"
#include "vigil/sensors/types.h"

namespace vigil {

/// Reads the folder holding mav0/, or mav0/ itself. Throws InputError naming file:line for a
/// missing folder or imu0/data.csv, malformed or truncated rows, NaN/inf samples, timestamps
/// that are not strictly increasing, a static pressure outside 22.632-120 kPa, features.csv
/// without cam0/sensor.yaml, a frame listing an id twice, or a pixel the calibration cannot
/// undistort.
/// `options` supplies what a recorded log does not state (GPS accuracy, IMU noise).
Dataset ReadAslDataset(const std::string& dir, const DatasetOptions& options);
Dataset ReadAslDataset(const std::string& dir);  ///< with DatasetOptions{}

/// Writes dir/mav0/{imu0/data.csv, imu0/sensor.yaml (if imu_noise), gps0/data.csv (if fixes),
/// (geodetic, io/geodetic_gps_csv.h, when geo_origin is set, with the attack labels; else the
/// local file) state_groundtruth_estimate0/data.csv (if truth), cam0/sensor.yaml (if camera),
/// cam0/features.csv (if frames), vigil.yaml}; numbers in shortest round-trip form. Optional files
/// of an earlier write that this dataset does not have are removed. Throws InputError when a fix's
/// covariance is not diagonal (the format stores per-axis σ only).
void WriteAslDataset(const Dataset& dataset, const std::string& dir);

}  // namespace vigil
