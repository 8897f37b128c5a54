// The simulator's map (issue 13): the renderer's own world texture laid in N, either as it is
// (the identical map: an upper bound on what matching can do) or seen through a degradation that
// makes it differ from the world the way a real map differs from a real flight: coarser texels,
// blur, another radiometry (gain, gamma, offset), seasonal change, objects that moved, shadows,
// noise and a georeferencing error (a smooth displacement of the whole content). The degraded map
// is defined on a fixed grid of its own resolution, seeded, so the same place always looks the same
// in it whichever patch is asked for.
#pragma once

#include <memory>

#include "vigil/map/map_source.h"
#include "vigil/render/ground_texture.h"
#include "vigil/render/world.h"
#include "vigil/vision_options/map_options.h"

namespace vigil {

class TextureMap : public MapSource {
 public:
  /// `world` gives the ground height (flat or relief; it must outlive the map). `degradation`
  /// null: the identical map. `height_sigma_m`: the σ the map states for its ground height.
  TextureMap(std::shared_ptr<const GroundTexture> texture, const World* world,
             const MapDegradationOptions* degradation, double height_sigma_m = 0.0);

  cv::Mat Patch(const Eigen::Vector2d& centre_N, int rows, int cols,
                double m_per_px) const override;
  double GroundHeight(double x_N, double y_N) const override;
  bool has_relief() const override;
  double ground_height_sigma_m() const override { return height_sigma_m_; }
  double m_per_px() const override;
  /// Degraded: the RMS per axis of the warp (what the map's maker would state), and its
  /// wavelength; identical: 0.
  double georeference_sigma_m() const override { return georeference_sigma_m_; }
  double georeference_correlation_m() const override;
  std::string description() const override;

  /// The degraded map's value at its grid texel (i, j) (centre x = i·r, y = j·r, r =
  /// resolution_m) before blur: radiometry, season, changes, shadows and noise applied to the
  /// world averaged over the texel the warp moves there.
  float DegradedTexel(std::int64_t i, std::int64_t j) const;

 private:
  std::shared_ptr<const GroundTexture> texture_;
  const World* world_;
  bool degraded_ = false;
  MapDegradationOptions d_;
  double height_sigma_m_ = 0.0;
  double georeference_sigma_m_ = 0.0;
  ValueNoise2 season_{0, 1.0, 1, 0.5};
  ValueNoise2 warp_x_{0, 1.0, 1, 0.5}, warp_y_{0, 1.0, 1, 0.5};
};

}  // namespace vigil
