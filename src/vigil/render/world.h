// Geometry of the rendered worlds and exact ray casting against it: the ground z_N = -h(x_N, y_N)
// of the NED world frame (h = 0, a smooth relief of value noise within ±relief_m, or an elevation
// model's height grid, sim/height_grid.h), and an
// optional procedural city of box buildings on a grid of blocks separated by streets, all derived
// from seeds by hashing (infinite, stateless, independent of the flight's heading). Surfaces are
// shaded from the ground texture (roofs), window patterns (walls) and asphalt (streets), each
// box-filtered to the pixel footprint.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "vigil/render/ground_texture.h"
#include "vigil/render/noise.h"
#include "vigil/vision_options/render_options.h"

namespace vigil {

/// An axis-aligned box building in N: footprint [x0, x1] × [y0, y1] (m), roof at z_N = z_roof,
/// walls reaching down below the ground.
struct Building {
  double x0 = 0.0, x1 = 0.0, y0 = 0.0, y1 = 0.0;
  double z_roof = 0.0;    ///< NED: negative above the datum, m
  double height_m = 0.0;  ///< above the ground at the footprint centre, m
  float tone = 1.0f;      ///< brightness factor of its walls and roof
  Eigen::Vector2d roof_texture_offset =
      Eigen::Vector2d::Zero();  ///< m, where its roof samples the texture
};

enum class Surface { kGround, kStreet, kRoof, kWall };

/// Where a ray meets the world. The ray is p(t) = c_N + t·d_N (d_N need not be unit).
struct RayHit {
  double t = 0.0;                                 ///< ray parameter
  Eigen::Vector3d p_N = Eigen::Vector3d::Zero();  ///< hit point, m
  /// Unit surface normal, towards the camera side (up for the ground, relief included).
  Eigen::Vector3d n_N = -Eigen::Vector3d::UnitZ();
  Surface surface = Surface::kGround;
  std::optional<Building> building;  ///< for roofs and walls
};

class World {
 public:
  /// kind: ground or city. Options must be valid (the renderer validates them).
  World(RenderWorld kind, const TerrainOptions& terrain, const CityOptions& city);

  /// Height of the ground above the datum at (x_N, y_N), m (ground at z_N = -h).
  double GroundHeight(double x_N, double y_N) const;
  bool flat() const { return relief_m_ == 0.0 && !grid_; }
  bool has_city() const { return city_enabled_; }

  /// The building of lot (i, j) (lot = [i·lot_m, (i+1)·lot_m) × [j·lot_m, (j+1)·lot_m)), if any.
  std::optional<Building> LotBuilding(std::int64_t i, std::int64_t j) const;
  /// Whether a ground point lies on a street of the city (false without a city).
  bool OnStreet(double x_N, double y_N) const;

  /// First intersection of c_N + t·d_N, t > 0, with the ground or a building, up to t_max;
  /// nullopt when the ray misses (sky).
  std::optional<RayHit> Intersect(const Eigen::Vector3d& c_N, const Eigen::Vector3d& d_N,
                                  double t_max) const;

  /// Grey level of a hit, with every pattern box-filtered to `footprint_m` (the side of the
  /// surface patch one pixel covers, m).
  float Shade(const RayHit& hit, const GroundTexture& texture, double footprint_m) const;

 private:
  std::optional<double> IntersectGround(const Eigen::Vector3d& c_N, const Eigen::Vector3d& d_N,
                                        double t_max) const;
  std::optional<double> IntersectGrid(const Eigen::Vector3d& c_N, const Eigen::Vector3d& d_N,
                                      double t_max) const;
  double StreetWidth(int axis, std::int64_t k) const;

  double relief_m_ = 0.0;
  std::shared_ptr<const HeightGrid> grid_;  ///< the elevation model, when given (replaces relief)
  double top_m_ = 0.0;                      ///< the highest ground, m
  ValueNoise2 relief_;
  double relief_slope_bound_ = 0.0;
  bool city_enabled_ = false;
  CityOptions city_;
};

}  // namespace vigil
