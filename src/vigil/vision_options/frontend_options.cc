#include "vigil/vision_options/frontend_options.h"

#include <sstream>

#include "vigil/core/error.h"
#include "vigil/core/validate.h"

namespace vigil {
namespace {

void RequireIntInRange(int value, int lo, int hi, const std::string& where, const char* field) {
  if (value < lo || value > hi) {
    throw InputError(FieldName(where, field) + ": must be an integer in [" + std::to_string(lo) +
                     ", " + std::to_string(hi) + "], got " + std::to_string(value));
  }
}

}  // namespace

void FrontEndOptions::Validate(const std::string& where) const {
  RequireIntInRange(grid_cols, 1, 256, where, "grid_cols");
  RequireIntInRange(grid_rows, 1, 256, where, "grid_rows");
  RequireIntInRange(max_features, 1, 100000, where, "max_features");
  RequireInRange(redetect_fraction, 0.0, 1.0, where, "redetect_fraction");
  RequirePositive(redetect_fraction, where, "redetect_fraction");
  RequireNonNegative(min_distance_px, where, "min_distance_px");
  RequireInRange(quality_level, 0.0, 1.0, where, "quality_level");
  RequirePositive(quality_level, where, "quality_level");
  RequireIntInRange(block_size_px, 1, 31, where, "block_size_px");
  RequireNonNegative(border_px, where, "border_px");
  RequireNonNegative(min_image_std, where, "min_image_std");
  RequireIntInRange(pyramid_levels, 0, 8, where, "pyramid_levels");
  RequireIntInRange(window_size_px, 3, 101, where, "window_size_px");
  if (window_size_px % 2 == 0) {
    throw InputError(where + ".window_size_px: must be odd, got " + std::to_string(window_size_px));
  }
  RequireIntInRange(max_iterations, 1, 1000, where, "max_iterations");
  RequirePositive(epsilon_px, where, "epsilon_px");
  RequireNonNegative(min_eigen, where, "min_eigen");
  RequirePositive(fb_threshold_px, where, "fb_threshold_px");
  RequirePositive(ransac_threshold_px, where, "ransac_threshold_px");
  RequireInRange(ransac_confidence, 0.5, 1.0, where, "ransac_confidence");
  if (ransac_confidence >= 1.0) {
    throw InputError(where + ".ransac_confidence: must be < 1, got 1");
  }
  RequireIntInRange(ransac_max_iterations, 1, 1000000, where, "ransac_max_iterations");
  // Minimal samples: 5 points (essential), 8 (fundamental, RANSAC on the 8-point solver).
  RequireIntInRange(ransac_min_points, geometric_model == GeometricModel::kFundamental ? 8 : 5,
                    100000, where, "ransac_min_points");
  RequireNonNegative(min_parallax_px, where, "min_parallax_px");
  RequireInRange(planar_inlier_ratio, 0.0, 1.0, where, "planar_inlier_ratio");
  RequirePositive(planar_inlier_ratio, where, "planar_inlier_ratio");
  RequireInRange(corrupt_fraction, 0.0, 1.0, where, "corrupt_fraction");
  RequireNonNegative(corrupt_min_px, where, "corrupt_min_px");
  RequireNonNegative(corrupt_max_px, where, "corrupt_max_px");
  if (corrupt_max_px < corrupt_min_px) {
    std::ostringstream os;
    os << where << ".corrupt_max_px: must be >= corrupt_min_px (" << corrupt_min_px << "), got "
       << corrupt_max_px;
    throw InputError(os.str());
  }
}

}  // namespace vigil
