#include "vigil/vision_options/render_options.h"

#include <cmath>

#include "vigil/core/error.h"
#include "vigil/core/validate.h"

namespace vigil {
namespace {

constexpr int kPyramidMultiple =
    16;  // the texture's pyramid halves exactly 4 times (ground_texture.cc)

}  // namespace

void GroundTextureOptions::Validate(const std::string& where) const {
  RequirePositive(procedural_m_per_px, where, "procedural_m_per_px");
  RequireInRange(procedural_size_px, 16, 8192, where, "procedural_size_px");
  if (procedural_size_px % kPyramidMultiple != 0) {
    throw InputError(where + ".procedural_size_px: must be a multiple of 16, got " +
                     std::to_string(procedural_size_px));
  }
}

void TerrainOptions::Validate(const std::string& where) const {
  RequireInRange(relief_m, 0.0, 1000.0, where, "relief_m");
  RequirePositive(wavelength_m, where, "wavelength_m");
  RequireInRange(octaves, 1, 12, where, "octaves");
}

void CityOptions::Validate(const std::string& where) const {
  RequirePositive(lot_m, where, "lot_m");
  RequirePositive(block_m, where, "block_m");
  const double lots = block_m / lot_m;
  if (std::abs(lots - std::round(lots)) > 1e-9 * lots || std::round(lots) < 1.0) {
    throw InputError(where + ".block_m: must be a whole multiple of lot_m (" +
                     std::to_string(lot_m) + "), got " + std::to_string(block_m));
  }
  RequirePositive(street_min_m, where, "street_min_m");
  RequireInRange(street_max_m, street_min_m, lot_m, where, "street_max_m");
  RequirePositive(height_min_m, where, "height_min_m");
  RequireInRange(height_max_m, height_min_m, 1000.0, where, "height_max_m");
  RequireInRange(setback_max_m, 0.5, 0.5 * lot_m, where, "setback_max_m");
  RequireInRange(empty_lot_fraction, 0.0, 1.0, where, "empty_lot_fraction");
}

void RenderOptions::Validate(const std::string& where) const {
  texture.Validate(where + ".texture");
  terrain.Validate(where + ".terrain");
  city.Validate(where + ".city");
  RequireInRange(sky_intensity, 0.0, 255.0, where, "sky_intensity");
  RequirePositive(max_range_m, where, "max_range_m");
  RequireInRange(footprint_scale, 0.25, 16.0, where, "footprint_scale");
  RequireNonNegative(sensor_noise_sigma, where, "sensor_noise_sigma");
  RequirePositive(exposure_gain_min, where, "exposure_gain_min");
  RequireInRange(exposure_gain_max, exposure_gain_min, 1e3, where, "exposure_gain_max");
  RequirePositiveDuration(exposure_period_s, where, "exposure_period_s");
  RequireInRange(exposure_time_s, 0.0, 1.0, where, "exposure_time_s");
  RequireInRange(motion_blur_samples, 1, 64, where, "motion_blur_samples");
}

}  // namespace vigil
