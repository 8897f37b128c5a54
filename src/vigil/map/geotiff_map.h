// GeoTIFF maps (issue 13): orthophotos and elevation models in their own projected CRS, read with
// GDAL (any raster GDAL opens, not only GeoTIFF) and transformed with PROJ through GDAL's
// OGRCoordinateTransformation, laid in the local NED navigation frame N of a geodetic origin.
//
// GeoRaster is one raster: its values (band 1, or the grey luminance of RGB/RGBA) are read lazily
// in square tiles into a bounded LRU cache, so that a raster of any size costs at most
// max_cached_tiles tiles of memory (GDAL's own block cache is flushed after each tile), and
// sampled bilinearly in the raster's CRS.
//
// GeoTiffMap is a MapSource over an orthophoto and an optional elevation model. A patch maps its
// texel centres N → WGS-84 (LocalFrame::ToGeodetic) → the raster CRS through an affine map fitted
// per block of the patch to 3×3 exactly transformed control points; a block whose fit is off by
// more than 1/100 of a raster pixel at a control point is split (down to 4×4 texels, then every
// sample is transformed exactly), so that the affine shortcut never costs accuracy: over a block
// of a few hundred metres the mapping's curvature is sub-centimetre.
//
// Heights: the elevation model's vertical datum is taken as the WGS-84 ellipsoid. That is an
// approximation for most national models (Swiss LN02 heights are about 50 m below ellipsoidal
// heights at Davos); put the origin's height in the model's datum to keep heights consistent.
// GroundHeight is exact in N: the z_N of the ground point (the model's height at its latitude and
// longitude) through LocalFrame, so it includes the Earth's curvature (the tangent plane rises
// d²/2R above the ellipsoid: 8 cm at 1 km, 0.7 m at 3 km from the origin) and differs from
// (model value − origin height) by that much.
//
// Neither class is thread-safe: const sampling fills the mutable tile cache and uses GDAL datasets
// and PROJ transformations, which must not be shared between threads. Use one instance per thread.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cstddef>
#include <memory>
#include <opencv2/core.hpp>
#include <span>
#include <string>

#include "vigil/geodesy/geodetic.h"
#include "vigil/map/map_source.h"
#include "vigil/sensors/types.h"

namespace vigil {

/// How a GeoRaster reads its file.
struct GeoRasterOptions {
  int tile_px = 256;          ///< side of the square tiles read at a time, px
  int max_cached_tiles = 64;  ///< tiles kept (LRU); memory ≤ max_cached_tiles · tile_px² · 4 B

  template <class V>
  void Visit(V& v) {
    v("tile_px", tile_px, "side of the square tiles read from the raster at a time, px");
    v("max_cached_tiles", max_cached_tiles, "tiles kept in memory (least recently used dropped)");
  }
  /// Throws InputError "<where>.<field>: ..." for tile_px outside [1, 8192] or max_cached_tiles
  /// outside [1, 1e6].
  void Validate(const std::string& where) const;
};

/// An axis-aligned rectangle in a raster's CRS, in the CRS's axis units (metres for a projected
/// CRS; degrees of longitude (x) and latitude (y) for a geographic one).
struct CrsBounds {
  double min_x = 0.0, min_y = 0.0, max_x = 0.0, max_y = 0.0;
};

/// One georeferenced raster in its own CRS (axes in traditional GIS order: x = easting or
/// longitude, y = northing or latitude). Values: band 1 of a one-band raster (an elevation model,
/// read as float32); the grey luminance 0.299 R + 0.587 G + 0.114 B of a 3-band (RGB) or 4-band
/// (RGBA, band 4 is alpha) raster; a 2-band raster whose band 2 is alpha is grey + alpha. NaN
/// where a band has its no-data value, where alpha (or the raster's per-dataset mask) is 0, and
/// where the file holds NaN. Not thread-safe.
class GeoRaster {
 public:
  /// Opens `path` with GDAL and checks its georeferencing. Throws InputError naming the file and
  /// the problem when it cannot be opened, has no geotransform (no georeferencing), a rotated or
  /// sheared geotransform (not supported), no CRS, a CRS that cannot be transformed to WGS-84, or
  /// a band layout other than the ones above; and for invalid options (where = "raster").
  explicit GeoRaster(const std::string& path, const GeoRasterOptions& options = {});
  ~GeoRaster();
  GeoRaster(GeoRaster&& other) noexcept;
  GeoRaster& operator=(GeoRaster&& other) noexcept;
  GeoRaster(const GeoRaster&) = delete;
  GeoRaster& operator=(const GeoRaster&) = delete;

  /// Bilinear value at (x_crs, y_crs). Pixel (col, row) covers [col, col + 1) × [row, row + 1) of
  /// the geotransform's pixel coordinates (GDAL's convention), its value at the centre (col + ½,
  /// row + ½); within half a pixel of the raster's edge the edge pixels extend outwards. NaN
  /// outside [0, width) × [0, height) and when a neighbour with non-zero weight is NaN (at a pixel
  /// centre only that pixel is read). Throws InputError naming the file when GDAL cannot read the
  /// pixels (a corrupt file).
  double Sample(double x_crs, double y_crs) const;
  /// The value of pixel (col, row); NaN outside the raster or where it has no data.
  double Pixel(int col, int row) const;

  /// The CRS coordinates of pixel coordinates (col, row) (pixel centres at half-integers).
  Eigen::Vector2d PixelToCrs(double col, double row) const;
  /// The pixel coordinates of a CRS point (inverse of PixelToCrs).
  Eigen::Vector2d CrsToPixel(double x_crs, double y_crs) const;

  /// WGS-84 longitudes x and latitudes y (deg) → this raster's CRS, in place, in one PROJ call.
  /// Points PROJ cannot transform become NaN. x and y have the same size.
  void FromLonLat(std::span<double> x, std::span<double> y) const;
  /// This raster's CRS → WGS-84 longitudes x and latitudes y (deg), in place (NaN where PROJ
  /// fails).
  void ToLonLat(std::span<double> x, std::span<double> y) const;

  const std::string& path() const { return path_; }
  int width() const { return width_; }
  int height() const { return height_; }
  int band_count() const { return band_count_; }
  /// Pixel sizes from the geotransform, m (for a geographic CRS converted at the raster's centre
  /// latitude with the ellipsoid's semi-major axis).
  double pixel_size_x_m() const { return pixel_size_x_m_; }
  double pixel_size_y_m() const { return pixel_size_y_m_; }
  /// The smaller of the two pixel sizes, m: the raster's native resolution.
  double pixel_size_m() const { return std::min(pixel_size_x_m_, pixel_size_y_m_); }
  /// The smaller pixel size in the CRS's own units (|geotransform[1]|, |geotransform[5]|).
  double pixel_size_crs() const;
  /// The CRS as WKT (WKT1, GDAL's default) and its name ("CH1903 / LV03").
  const std::string& crs_wkt() const { return crs_wkt_; }
  const std::string& crs_name() const { return crs_name_; }
  /// The raster's extent in its CRS (the outer edges of the edge pixels).
  const CrsBounds& bounds() const { return bounds_; }

  /// Tiles read from the file so far (cache misses), tiles in the cache now, and their bytes.
  std::size_t tiles_loaded() const;
  std::size_t tiles_held() const;
  std::size_t bytes_held() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string path_;
  int width_ = 0, height_ = 0, band_count_ = 0;
  double pixel_size_x_m_ = 0.0, pixel_size_y_m_ = 0.0;
  std::string crs_wkt_, crs_name_;
  CrsBounds bounds_;
};

/// The N-frame box (x_N north, y_N east, m) that contains a raster's footprint at the height of
/// the frame's origin: its outline (33 points per edge) transformed to N. N's axes are not the
/// CRS's (meridian convergence), so the box's corners may lie outside the data.
Eigen::AlignedBox2d BoundsInFrame(const GeoRaster& raster, const LocalFrame& frame);

/// A MapSource over a GeoTIFF orthophoto and an optional elevation model, both GeoRasters (each
/// in its own CRS), in the local NED frame N at a geodetic origin. See the file comment for the
/// transformation and the height conventions. Not thread-safe.
class GeoTiffMap : public MapSource {
 public:
  /// Opens the orthophoto and, when `dem_path` is not empty, the elevation model. Without a model
  /// the ground is the plane z_N = -ground_height_m inside the orthophoto. ground_height_sigma_m
  /// is the σ of GroundHeight (the model's error, or the constant's). Throws InputError for
  /// unreadable rasters (GeoRaster), an invalid origin (LocalFrame), a non-finite
  /// ground_height_m or a negative or non-finite σ.
  GeoTiffMap(const std::string& orthophoto_path, const std::string& dem_path,
             const GeodeticPoint& origin, double ground_height_m, double ground_height_sigma_m,
             const GeoRasterOptions& raster_options = {});
  ~GeoTiffMap() override;

  /// MapSource::Patch: texel (r, c) is the orthophoto averaged over a k×k grid of bilinear samples
  /// across the texel's footprint (k = ceil(m_per_px / orthophoto pixel), at most 4); NaN when
  /// any of them is NaN. Points are placed on the ground at the height of the patch centre
  /// (GroundHeight there), so a relief Δh within the patch shifts texels by Δh·d/R at distance d
  /// from the origin (1.6 cm per 100 m of relief at 1 km).
  cv::Mat Patch(const Eigen::Vector2d& centre_N, int rows, int cols,
                double m_per_px) const override;
  /// From the elevation model (NaN outside it or on its no-data cells), else the constant inside
  /// the orthophoto (NaN outside it). Exact in N (see the file comment).
  double GroundHeight(double x_N, double y_N) const override;
  double ground_height_sigma_m() const override { return ground_height_sigma_m_; }
  bool has_relief() const override { return dem_ != nullptr; }
  /// The orthophoto's native pixel size, m.
  double m_per_px() const override { return orthophoto_.pixel_size_m(); }
  /// "geotiff: <orthophoto path>" or "geotiff: <orthophoto path> + dem <dem path>".
  std::string description() const override;

  const GeoRaster& orthophoto() const { return orthophoto_; }
  /// The elevation model, or null without one.
  const GeoRaster* dem() const { return dem_.get(); }
  const LocalFrame& frame() const { return frame_; }
  /// BoundsInFrame of the orthophoto: where a flight leaves the map.
  const Eigen::AlignedBox2d& bounds_N() const { return bounds_N_; }

  /// The centre of a raster's extent in WGS-84 at height h_m: an origin for N.
  static GeodeticPoint CentreOf(const GeoRaster& raster, double h_m = 0.0);

 private:
  struct Block;
  void FillBlock(cv::Mat& out, const Block& block, int depth) const;
  void FillExact(cv::Mat& out, const Block& block) const;

  GeoRaster orthophoto_;
  std::unique_ptr<GeoRaster> dem_;
  LocalFrame frame_;
  double ground_height_m_ = 0.0;
  double ground_height_sigma_m_ = 0.0;
  Eigen::AlignedBox2d bounds_N_;
};

}  // namespace vigil
