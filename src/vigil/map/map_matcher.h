// Absolute position from one camera image against a georeferenced map (issue 13;
// docs/map_matching.md). With the filter's prior pose the image is orthorectified onto the
// ground around the point its centre sees (a north-up template at matcher.m_per_px, its ground
// from the map's elevation), and searched for in the map only inside search_sigma of the
// predicted ground point's uncertainty (position and attitude of the prior); a wide area is first
// searched coarse_factor times coarser, then at full resolution around the coarse peak. The score
// is the normalised cross-correlation of grey levels (or of gradient magnitude). A match is refused
// when the template or the map is blank, the map has no data there, the peak is weak, at the edge
// of the search area (the truth may lie outside it), flat, or not unique (a second peak close to
// the first). An accepted match becomes a MapFix: the ground point seen along the image centre's
// line of sight, its covariance from the correlation peak's curvature (docs/map_matching.md), fused
// by the filter as a function of its own pose (estimator/map_update.h).
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <string>

#include "vigil/estimator/estimate.h"
#include "vigil/map/map_source.h"
#include "vigil/sensors/camera.h"
#include "vigil/sensors/types.h"
#include "vigil/vision_options/map_options.h"

namespace vigil {

/// Why a match was refused (MapMatch::refusal); "" text when accepted.
enum class MapRefusal {
  kNone,
  kBadImage,    ///< empty, wrong size or type, non-finite pixels
  kBadPrior,    ///< the prior's pose or covariance is not finite
  kNoGround,    ///< the line of sight misses the ground, or the map has no height there
  kTooHigh,     ///< the template would be smaller than 16 px (too low, too coarse)
  kOffImage,    ///< the template leaves the image
  kBlankImage,  ///< the template is flat (cloud, water, saturated)
  kOffMap,      ///< the map has no data over too much of the search area
  kBlankMap,    ///< the map is flat there
  kWeakPeak,    ///< correlation peak below min_peak
  kEdgePeak,    ///< the peak is on the edge of the search area
  kAmbiguous,   ///< a second peak within max_peak_ratio of the first
  kFlatPeak,    ///< the peak's curvature is not positive definite
  kOccluded,    ///< too much of the template's ground is hidden from the camera by the relief
};
const char* ToString(MapRefusal refusal);

/// One attempt.
struct MapMatch {
  MapRefusal refusal = MapRefusal::kNone;
  bool accepted() const { return refusal == MapRefusal::kNone; }
  MapFix fix;                  ///< set when accepted
  double peak = 0.0;           ///< correlation peak (when one was searched)
  double second_peak = 0.0;    ///< best correlation away from the peak
  double search_half_m = 0.0;  ///< half side of the area searched, m
  int template_px = 0;
  Eigen::Vector2d predicted_xy = Eigen::Vector2d::Zero();  ///< the prior's ground point, m
};

class MapMatcher {
 public:
  /// Validates `options` (where = "map.matcher"); `map` must not be null.
  MapMatcher(const MapMatcherOptions& options, const Camera& camera,
             std::shared_ptr<const MapSource> map);

  /// Matches `image` (8-bit grey or CV_32F, the camera's size) taken at t_ns, with `prior` the
  /// filter's estimate near that time (its position and attitude covariance set the search).
  MapMatch Match(const cv::Mat& image, TimeNs t_ns, const EstimateSample& prior) const;

  const MapSource& map() const { return *map_; }
  const MapMatcherOptions& options() const { return options_; }

 private:
  /// The correlation of the grey template `tmpl` (both as gradient magnitude when
  /// options.gradient) over the map
  /// patch of half side R texels around `centre`, at m per texel: its peak, the best away from
  /// it, and the refusals the search itself decides (map, peak, uniqueness).
  struct Search {
    MapRefusal refusal = MapRefusal::kNone;
    cv::Mat score;
    cv::Point at;
    double peak = 0.0, second_peak = 0.0;
  };
  Search SearchMap(const cv::Mat& tmpl, const Eigen::Vector2d& centre, int R, double m) const;

  MapMatcherOptions options_;
  Camera camera_;
  std::shared_ptr<const MapSource> map_;
};

}  // namespace vigil
