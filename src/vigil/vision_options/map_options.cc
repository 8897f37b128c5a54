#include "vigil/vision_options/map_options.h"

#include "vigil/core/error.h"
#include "vigil/core/validate.h"

namespace vigil {

void MapDegradationOptions::Validate(const std::string& where) const {
  RequirePositive(resolution_m, where, "resolution_m");
  RequireNonNegative(blur_m, where, "blur_m");
  RequirePositive(gain, where, "gain");
  RequirePositive(gamma, where, "gamma");
  RequireFinite(offset, where, "offset");
  RequireNonNegative(noise_sigma, where, "noise_sigma");
  RequireInRange(seasonal_amplitude, 0.0, 1.0, where, "seasonal_amplitude");
  RequirePositive(seasonal_wavelength_m, where, "seasonal_wavelength_m");
  RequireInRange(changed_fraction, 0.0, 1.0, where, "changed_fraction");
  RequirePositive(changed_size_m, where, "changed_size_m");
  RequireInRange(shadow_fraction, 0.0, 1.0, where, "shadow_fraction");
  RequireInRange(shadow_depth, 0.0, 1.0, where, "shadow_depth");
  RequireNonNegative(warp_m, where, "warp_m");
  RequirePositive(warp_wavelength_m, where, "warp_wavelength_m");
}

void MapMatcherOptions::Validate(const std::string& where) const {
  RequirePositive(rate_hz, where, "rate_hz");
  RequirePositive(m_per_px, where, "m_per_px");
  RequireInRange(template_fraction, 0.05, 1.0, where, "template_fraction");
  RequireInRange(max_template_px, 16, 1024, where, "max_template_px");
  RequirePositive(search_sigma, where, "search_sigma");
  RequirePositive(min_search_m, where, "min_search_m");
  RequireInRange(max_search_m, min_search_m, 1e5, where, "max_search_m");
  RequireInRange(coarse_above_px, 1, 100000, where, "coarse_above_px");
  RequireInRange(coarse_factor, 2, 16, where, "coarse_factor");
  RequireInRange(min_peak, 0.0, 1.0, where, "min_peak");
  RequireInRange(max_peak_ratio, 0.0, 1.0, where, "max_peak_ratio");
  RequireNonNegative(min_template_std, where, "min_template_std");
  RequireInRange(min_map_valid, 0.0, 1.0, where, "min_map_valid");
  RequireInRange(max_occluded, 0.0, 1.0, where, "max_occluded");
  RequirePositive(sigma_scale, where, "sigma_scale");
  RequireNonNegative(sigma_floor_m, where, "sigma_floor_m");
  RequireInRange(refine_passes, 0, 5, where, "refine_passes");
}

void MapOptions::Validate(const std::string& where) const {
  degradation.Validate(where + ".degradation");
  matcher.Validate(where + ".matcher");
  RequireFinite(ground_height_m, where, "ground_height_m");
  RequireNonNegative(elevation_sigma_m, where, "elevation_sigma_m");
  if (enabled && source == MapSourceKind::kGeoTiff && orthophoto.empty()) {
    throw InputError(where + ".orthophoto: source geotiff needs an orthophoto file");
  }
}

}  // namespace vigil
