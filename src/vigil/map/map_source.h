// What the map matcher compares camera images against (issue 13): a georeferenced grey map laid
// in the navigation frame N, with the height of its ground. Two kinds: the world texture of the
// simulator's renderer, seen through a configurable degradation (map/texture_map.h), and
// GeoTIFF orthophotos and elevation models read with GDAL (map/geotiff_map.h).
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>

namespace vigil {

class MapSource {
 public:
  virtual ~MapSource() = default;

  /// A north-up patch of the map's grey levels (0–255), rows × cols, CV_32F: texel (r, c) is
  /// centred at x_N = centre_N.x() + ((rows - 1)/2 - r)·m_per_px, y_N = centre_N.y() +
  /// (c - (cols - 1)/2)·m_per_px (rows run south, columns east), each the map averaged over its
  /// texel's footprint. NaN where the map has no data (outside it, no-data cells).
  virtual cv::Mat Patch(const Eigen::Vector2d& centre_N, int rows, int cols,
                        double m_per_px) const = 0;

  /// Height of the ground above N's origin at (x_N, y_N) (the ground is at z_N = -height), m;
  /// NaN where the map does not know it.
  virtual double GroundHeight(double x_N, double y_N) const = 0;

  /// σ of GroundHeight, m (elevation model error; 0 for a world known exactly).
  virtual double ground_height_sigma_m() const = 0;

  /// The map's georeferencing error as the map states it: σ per axis, m, and the distance over
  /// which it stays correlated, m (estimator/map_update.h). 0: placed exactly.
  virtual double georeference_sigma_m() const { return 0.0; }
  virtual double georeference_correlation_m() const { return 500.0; }

  /// Whether the ground has relief (an elevation model); a map without it is level, so nothing on
  /// it hides the ground from the camera.
  virtual bool has_relief() const { return true; }

  /// The map's own resolution, m per texel.
  virtual double m_per_px() const = 0;

  /// What the map is, for reports ("texture: pix4d ... degraded", "geotiff: <path>").
  virtual std::string description() const = 0;
};

}  // namespace vigil
