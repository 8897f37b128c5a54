// Options of the image renderer (ground texture, relief, procedural city, sensor model), apart
// from the renderer so that the run configuration (pipeline/config.h) can hold them without
// OpenCV. Plain structs with Visit/Validate; their Validate is compiled into vigil_core.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "vigil/core/enum_names.h"
#include "vigil/sim/height_grid.h"

namespace vigil {

/// The ground texture: pix4d when its file exists else procedural (auto), or one of them.
enum class TextureSource { kAuto, kPix4d, kUsgs, kProcedural };
constexpr std::array<EnumName<TextureSource>, 4> EnumNames(TextureSource) {
  return {{{TextureSource::kAuto, "auto"},
           {TextureSource::kPix4d, "pix4d"},
           {TextureSource::kUsgs, "usgs"},
           {TextureSource::kProcedural, "procedural"}}};
}

/// What the renderer draws: the textured ground, or the procedural city on it.
enum class RenderWorld { kGround, kCity };
constexpr std::array<EnumName<RenderWorld>, 2> EnumNames(RenderWorld) {
  return {{{RenderWorld::kGround, "ground"}, {RenderWorld::kCity, "city"}}};
}

struct GroundTextureOptions {
  TextureSource texture = TextureSource::kAuto;  ///< auto | pix4d | usgs | procedural
  std::string texture_dir = "../shared/data/textures";
  std::uint64_t procedural_seed = 1;
  double procedural_m_per_px = 0.25;  ///< texel size of the procedural texture, m
  int procedural_size_px = 1024;      ///< side of the (square) procedural tile, px

  template <class V>
  void Visit(V& v) {
    v("texture", texture, "auto (pix4d when present, else procedural) | pix4d | usgs | procedural");
    v("texture_dir", texture_dir, "folder with the orthophoto files of the shared data");
    v("procedural_seed", procedural_seed, "seed of the procedural texture");
    v("procedural_m_per_px", procedural_m_per_px, "texel size of the procedural texture, m");
    v("procedural_size_px", procedural_size_px, "side of the procedural tile, px (multiple of 16)");
  }
  void Validate(const std::string& where) const;
};

struct TerrainOptions {
  double relief_m = 0.0;        ///< ground heights within ±relief_m; 0 = the flat plane z_N = 0
  double wavelength_m = 300.0;  ///< lattice spacing of the coarsest relief octave, m
  int octaves = 3;              ///< relief octaves (each half the spacing, half the amplitude)
  std::uint64_t seed = 2;
  /// An elevation model's relief (sim.terrain.dem, loaded by map/terrain_grid.h), replacing the
  /// procedural one: the renderer casts its rays against the ground the landmark camera and the
  /// flight see. Not a configuration key.
  std::shared_ptr<const HeightGrid> grid;

  template <class V>
  void Visit(V& v) {
    v("relief_m", relief_m, "ground height amplitude (heights within ±relief_m), m; 0 = flat");
    v("wavelength_m", wavelength_m, "coarsest relief wavelength (lattice spacing), m");
    v("octaves", octaves, "number of relief octaves");
    v("seed", seed, "relief seed");
  }
  void Validate(const std::string& where) const;
};

/// A grid of square blocks: streets run north–south at y_N = k·block_m and east–west at
/// x_N = k·block_m, each with its own width; blocks are cut into lots of lot_m × lot_m, each lot
/// holding at most one box building set back from the lot edges and the streets.
struct CityOptions {
  double block_m = 100.0;      ///< street pitch (centre to centre), m; a multiple of lot_m
  double lot_m = 25.0;         ///< lot size, m
  double street_min_m = 10.0;  ///< street widths are uniform in [min, max], m
  double street_max_m = 20.0;
  double height_min_m = 5.0;  ///< building heights are uniform in [min, max], m
  double height_max_m = 40.0;
  double setback_max_m = 3.0;  ///< building walls are set back by [0.5, max] m from the lot edge
  double empty_lot_fraction = 0.15;  ///< share of lots without a building (yards, parks)
  std::uint64_t seed = 3;

  template <class V>
  void Visit(V& v) {
    v("block_m", block_m, "street pitch, m (a multiple of lot_m)");
    v("lot_m", lot_m, "lot size, m");
    v("street_min_m", street_min_m, "narrowest street, m");
    v("street_max_m", street_max_m, "widest street, m");
    v("height_min_m", height_min_m, "lowest building, m");
    v("height_max_m", height_max_m, "tallest building, m");
    v("setback_max_m", setback_max_m, "largest setback of a wall from its lot edge, m");
    v("empty_lot_fraction", empty_lot_fraction, "share of lots left without a building");
    v("seed", seed, "city seed");
  }
  void Validate(const std::string& where) const;
};

struct RenderOptions {
  GroundTextureOptions texture;
  RenderWorld world = RenderWorld::kGround;  ///< ground | city
  TerrainOptions terrain;
  CityOptions city;
  double sky_intensity = 235.0;  ///< grey level of rays that meet nothing
  double max_range_m = 20000.0;  ///< rays are cast this far, m
  /// Width of the anti-aliasing filter in pixel footprints: the surface patterns are box-filtered
  /// to footprint_scale × the patch one pixel covers. 1 (a one-pixel box) leaves texture detail
  /// near the pixel pitch aliased, which locks KLT tracks towards whole-pixel shifts (a drift of
  /// ~0.005 px per frame at 3.3 px/frame over the Pix4D texture); 2 suppresses it.
  double footprint_scale = 1.0;
  double sensor_noise_sigma = 0.0;  ///< Gaussian pixel noise, grey levels
  double exposure_gain_min = 1.0;   ///< the gain swings between min and max ...
  double exposure_gain_max = 1.0;
  double exposure_period_s = 20.0;  ///< ... as g(t) = min + (max - min)(1 - cos(2π t / period)) / 2
  bool motion_blur = false;
  double exposure_time_s = 0.005;  ///< exposure centred on the frame time, s
  int motion_blur_samples = 5;     ///< sub-renders averaged over the exposure
  std::uint64_t seed = 1;          ///< pixel noise seed (each frame's stream derives from it and t)

  template <class V>
  void Visit(V& v) {
    v("texture", texture, "ground texture");
    v("world", world, "ground (textured ground, optional relief) | city (plus box buildings)");
    v("terrain", terrain, "ground relief");
    v("city", city, "procedural city of the city world");
    v("sky_intensity", sky_intensity, "grey level where a ray meets nothing");
    v("max_range_m", max_range_m, "longest ray cast, m");
    v("footprint_scale", footprint_scale,
      "anti-aliasing filter width in pixel footprints (1 = one-pixel box)");
    v("sensor_noise_sigma", sensor_noise_sigma, "Gaussian pixel noise σ, grey levels");
    v("exposure_gain_min", exposure_gain_min, "smallest exposure gain");
    v("exposure_gain_max", exposure_gain_max, "largest exposure gain");
    v("exposure_period_s", exposure_period_s, "period of the gain's swing, s");
    v("motion_blur", motion_blur, "average sub-renders along the motion during the exposure");
    v("exposure_time_s", exposure_time_s, "exposure time (centred on the frame time), s");
    v("motion_blur_samples", motion_blur_samples, "sub-renders per motion-blurred frame");
    v("seed", seed, "pixel noise seed");
  }
  void Validate(const std::string& where) const;
};

}  // namespace vigil
