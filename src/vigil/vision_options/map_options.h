// Options of map matching (issue 13): which map, how it differs from the world the camera sees,
// and how the matcher searches and scores (map/map_matcher.h, docs/map_matching.md). Plain
// OpenCV-free structs so that the run configuration (pipeline/config.h) holds and validates them.
#pragma once

#include <cstdint>
#include <string>

#include "vigil/core/enum_names.h"
#include "vigil/sensors/types.h"

namespace vigil {

/// The map the images are matched against: the renderer's own world texture (simulated flights;
/// degraded on request) or GeoTIFF files (an orthophoto and optionally an elevation model).
enum class MapSourceKind { kRenderTexture, kGeoTiff };
constexpr std::array<EnumName<MapSourceKind>, 2> EnumNames(MapSourceKind) {
  return {
      {{MapSourceKind::kRenderTexture, "render_texture"}, {MapSourceKind::kGeoTiff, "geotiff"}}};
}

/// How a real map differs from the world a flight sees, applied to the render texture when
/// map.degraded is true (map/texture_map.h). Deterministic for a seed: the same place always
/// looks the same in the map.
struct MapDegradationOptions {
  double resolution_m = 1.0;  ///< the map's texel: the world averaged over this, m
  double blur_m = 1.5;        ///< Gaussian blur σ on top (optics, resampling), m
  double gain = 0.8;          ///< radiometry: v' = 255 gain (v/255)^gamma + offset
  double gamma = 1.3;
  double offset = 20.0;      ///< grey levels
  double noise_sigma = 8.0;  ///< white noise per map texel, grey levels
  /// Seasonal change: a multiplicative field 1 + a·n(x) of low-frequency value noise n in [-1, 1].
  double seasonal_amplitude = 0.4;
  double seasonal_wavelength_m = 80.0;
  /// Objects that moved or were built since the map was made: a share of square cells replaced
  /// by a flat tone (roofs, vehicles, cut fields), and shadows: a share darkened.
  double changed_fraction = 0.15;
  double changed_size_m = 15.0;
  double shadow_fraction = 0.15;
  double shadow_depth = 0.5;  ///< a shadowed cell keeps this share of its brightness
  /// Georeferencing error: the map shows the world displaced by a smooth field of value noise of
  /// this amplitude per axis (|w| ≤ warp_m), m, varying over warp_wavelength_m.
  double warp_m = 1.0;
  double warp_wavelength_m = 500.0;
  std::uint64_t seed = 7;

  template <class V>
  void Visit(V& v) {
    v("resolution_m", resolution_m, "map texel: the world averaged over this, m");
    v("blur_m", blur_m, "Gaussian blur σ of the map, m");
    v("gain", gain, "radiometric gain (v' = 255 gain (v/255)^gamma + offset)");
    v("gamma", gamma, "radiometric gamma");
    v("offset", offset, "radiometric offset, grey levels");
    v("noise_sigma", noise_sigma, "white noise per map texel, grey levels");
    v("seasonal_amplitude", seasonal_amplitude, "seasonal change: multiplicative ±amplitude");
    v("seasonal_wavelength_m", seasonal_wavelength_m, "seasonal change wavelength, m");
    v("changed_fraction", changed_fraction, "share of cells whose content changed (moved objects)");
    v("changed_size_m", changed_size_m, "side of a changed or shadowed cell, m");
    v("shadow_fraction", shadow_fraction, "share of cells in shadow");
    v("shadow_depth", shadow_depth, "brightness kept in a shadow");
    v("warp_m", warp_m, "georeferencing error: smooth displacement of at most this per axis, m");
    v("warp_wavelength_m", warp_wavelength_m, "wavelength of the georeferencing error, m");
    v("seed", seed, "seed of the degradation");
  }
  void Validate(const std::string& where) const;
};

/// The matcher (map/map_matcher.h).
struct MapMatcherOptions {
  double rate_hz = 0.5;   ///< images matched at most this often, Hz
  double m_per_px = 1.0;  ///< resolution the image and the map are compared at, m
  /// Side of the orthorectified template as a share of the shorter side of the image's ground
  /// footprint (0.5 fits inside it at any heading for a nadir camera).
  double template_fraction = 0.5;
  int max_template_px = 128;
  double search_sigma = 3.0;    ///< the search area: this many σ of the predicted ground point
  double min_search_m = 10.0;   ///< ... at least, m
  double max_search_m = 400.0;  ///< ... at most (half side), m
  /// A search wider than this (half side, texels) is first done coarse_factor times coarser,
  /// then at full resolution within ±2 coarse texels of the coarse peak.
  int coarse_above_px = 32;
  int coarse_factor = 4;
  /// Images are matched as gradient magnitude (true) or grey levels (false). Grey levels: on a
  /// map twice as coarse and more changed, gradients matched no image of six flights and grey
  /// levels 41 % (tuning seeds 1–6, docs/benchmarks.md).
  bool gradient = false;
  double min_peak = 0.35;         ///< lowest correlation peak accepted
  double max_peak_ratio = 0.85;   ///< second peak / first peak above this: ambiguous, refused
  double min_template_std = 2.0;  ///< a template flatter than this (grey levels) is blank, refused
  double min_map_valid = 0.98;    ///< share of the map patch with data, else refused
  /// Over relief, the share of the template's ground points hidden from the camera by the map's
  /// own terrain (their line of sight passes under it) above which the match is refused; hidden
  /// texels take the template's mean. 1: no check.
  double max_occluded = 0.02;
  /// Covariance of the match: sigma_scale² · 2(1 − ρ)(N A)⁻¹ + sigma_floor_m² I (N template
  /// texels, A the correlation peak's curvature); docs/map_matching.md.
  double sigma_scale = 5.0;
  double sigma_floor_m = 0.035;
  /// Passes after the first that orthorectify the image again through the position the previous
  /// pass found and search a few texels around it: an image rectified through a displaced pose is
  /// warped, by parallax over relief and by perspective on flat ground. Default 1, chosen on
  /// tuning seeds 1–5 over the Davos relief and 1–3 on the flat straight flight.
  int refine_passes = 1;

  template <class V>
  void Visit(V& v) {
    v("rate_hz", rate_hz, "images matched at most this often, Hz");
    v("m_per_px", m_per_px, "resolution of the comparison, m");
    v("template_fraction", template_fraction,
      "template side / shorter side of the image footprint");
    v("max_template_px", max_template_px, "largest template side, px");
    v("search_sigma", search_sigma, "search area: this many σ of the predicted ground point");
    v("min_search_m", min_search_m, "smallest search half side, m");
    v("max_search_m", max_search_m, "largest search half side, m");
    v("coarse_above_px", coarse_above_px,
      "searches wider than this (half side, texels) go coarse first");
    v("coarse_factor", coarse_factor, "the coarse pass's texel, in full-resolution texels");
    v("gradient", gradient, "match gradient magnitude (true) or grey levels (false)");
    v("min_peak", min_peak, "lowest correlation peak accepted");
    v("max_peak_ratio", max_peak_ratio, "second / first peak above this: ambiguous, refused");
    v("min_template_std", min_template_std, "template std below this (grey levels): blank");
    v("min_map_valid", min_map_valid, "share of the map patch with data required");
    v("max_occluded", max_occluded,
      "share of the template hidden by the relief above which a match is refused; 1 = no check");
    v("sigma_scale", sigma_scale, "scale of the match's curvature covariance");
    v("sigma_floor_m", sigma_floor_m, "σ added to every match, m");
    v("refine_passes", refine_passes,
      "passes re-rectifying the image through the position found (relief parallax)");
  }
  void Validate(const std::string& where) const;
};

struct MapOptions {
  bool enabled = false;  ///< make map fixes from the images (simulated flights: rendered)
  MapSourceKind source = MapSourceKind::kRenderTexture;
  /// render_texture: the world's own texture seen through `degradation` (false: the identical
  /// map, the upper bound).
  bool degraded = false;
  MapDegradationOptions degradation;
  MapMatcherOptions matcher;
  /// geotiff: the orthophoto and (optional) elevation model files, and N's geodetic origin.
  std::string orthophoto;
  std::string elevation;
  GeodeticPoint origin;
  double ground_height_m = 0.0;    ///< ground height in N without an elevation model, m
  double elevation_sigma_m = 2.0;  ///< σ of the elevation model, m

  template <class V>
  void Visit(V& v) {
    v("enabled", enabled, "match camera images against a map and fuse the fixes");
    v("source", source, "render_texture (the simulator's world texture) | geotiff (files)");
    v("degraded", degraded, "render_texture: the map differs from the world (map.degradation)");
    v("degradation", degradation, "how the map differs from the world");
    v("matcher", matcher, "image-to-map matcher");
    v("orthophoto", orthophoto, "geotiff: orthophoto file");
    v("elevation", elevation, "geotiff: elevation model file (empty: ground_height_m)");
    v("origin", origin, "geotiff: geodetic origin of the local frame N");
    v("ground_height_m", ground_height_m, "ground height in N without an elevation model, m");
    v("elevation_sigma_m", elevation_sigma_m, "σ of the elevation model, m");
  }
  void Validate(const std::string& where) const;
};

}  // namespace vigil
