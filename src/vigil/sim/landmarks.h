// Simulated camera observations of ground landmarks (scenarios.md §1): landmarks uniform on the
// ground (flat, or with smooth relief for the "terrain" variant), generated lazily per grid cell
// from the seed so any flight area is covered; pinhole projection through the camera model with
// white pixel noise; visibility = in front of the camera and inside the image; perfect data
// association by landmark id; a cap on the number of tracks that keeps existing tracks first.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "vigil/sensors/camera.h"
#include "vigil/sensors/types.h"
#include "vigil/sim/height_grid.h"

namespace vigil {

struct CameraSimOptions {
  bool enabled = true;          ///< simulate camera frames
  double rate_hz = 20.0;        ///< frames on every (imu.rate_hz / rate_hz)-th IMU sample
  CameraOptions camera;         ///< intrinsics, distortion, extrinsics (scenarios.md §1)
  double pixel_sigma_px = 0.7;  ///< white pixel noise per axis
  double landmark_density_per_m2 = 1.0 / 400.0;
  double terrain_relief_m = 0.0;        ///< amplitude of smooth ground relief; 0 = flat z_N = 0
  double terrain_wavelength_m = 300.0;  ///< dominant wavelength of the relief
  int max_tracks = 150;  ///< most features reported per frame (existing tracks first)

  template <class V>
  void Visit(V& v) {
    v("enabled", enabled, "simulate camera observations of ground landmarks");
    v("rate_hz", rate_hz, "camera rate, Hz (a divisor of the IMU rate)");
    v("camera", camera, "camera model and extrinsics");
    v("pixel_sigma_px", pixel_sigma_px, "pixel noise per axis, px");
    v("landmark_density_per_m2", landmark_density_per_m2, "landmarks per m² of ground");
    v("terrain_relief_m", terrain_relief_m, "ground relief amplitude, m (0 = flat)");
    v("terrain_wavelength_m", terrain_wavelength_m, "ground relief wavelength, m");
    v("max_tracks", max_tracks, "most features per frame (existing tracks kept first)");
  }
  void Validate(const std::string& where) const;
};

/// Height of the ground above z_N = 0 (m, positive up) at (x_N, y_N): smooth deterministic relief.
double TerrainHeight(const CameraSimOptions& options, std::uint64_t seed, double x_N, double y_N);

/// The camera frames of SimulateCameraFrames one at a time, for a simulator that streams its
/// samples: Frame(truth) for each frame's truth sample, in time order, gives the same frames as
/// the batch function. Memory stays bounded over any flight length: the landmark cells that no
/// recent frame looked at are dropped (they are regenerated identically from the seed).
class CameraFrameSimulator {
 public:
  /// Throws InputError for invalid options. g_N (along ±z_N) says which side of the ground
  /// plane is up. With `ground` (an elevation model, sim/height_grid.h) the landmarks lie on it
  /// instead of the plane or the procedural relief (g_N must then be NED).
  CameraFrameSimulator(const CameraSimOptions& options, std::uint64_t seed,
                       const Eigen::Vector3d& g_N = Eigen::Vector3d(0.0, 0.0, 9.81),
                       std::shared_ptr<const HeightGrid> ground = nullptr);
  ~CameraFrameSimulator();
  CameraFrameSimulator(CameraFrameSimulator&&) noexcept;
  CameraFrameSimulator& operator=(CameraFrameSimulator&&) noexcept;

  CameraFrame Frame(const TruthSample& truth);
  /// Landmark grid cells held in memory (for tests of boundedness).
  std::size_t cells_held() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Camera frames at the truth samples whose index is a multiple of `every_n_samples`.
/// The ground is the plane z_N = 0; g_N (along ±z_N) says which side is up: heights and the
/// footprint are measured along gravity. Deterministic for (options, seed).
std::vector<CameraFrame> SimulateCameraFrames(
    const std::vector<TruthSample>& truth, int every_n_samples, const CameraSimOptions& options,
    std::uint64_t seed, const Eigen::Vector3d& g_N = Eigen::Vector3d(0.0, 0.0, 9.81),
    std::shared_ptr<const HeightGrid> ground = nullptr);

/// The landmark of a simulated track id (for tests and diagnostics): its position in N.
Eigen::Vector3d SimulatedLandmark(const CameraSimOptions& options, std::uint64_t seed,
                                  std::uint64_t id,
                                  std::shared_ptr<const HeightGrid> ground = nullptr);

}  // namespace vigil
