// GeoRaster and GeoTiffMap on synthetic GeoTIFFs written here with GDAL's GTiff driver (UTM zone
// 32N and the Swiss grid; ramps, checkerboards, no-data, RGBA), on bad input, and on the real
// Davos elevation model and orthophoto of the shared data (skipped visibly when absent).
#include "vigil/map/geotiff_map.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <gdal_priv.h>
#include <limits>
#include <numbers>
#include <ogr_spatialref.h>
#include <optional>

#include "vigil/core/random.h"
#include "vigil/map/geotiff_test_util.h"
#include "vigil/render/render_test_util.h"

namespace vigil {
namespace {

using render_test::Contains;
using render_test::Exists;
using render_test::FreshDir;
using render_test::MessageOf;
using render_test::SharedData;

using geotiff_test::GeoTransform;
using geotiff_test::NorthUp;
using geotiff_test::Synthetic;
using geotiff_test::Write;

// UTM zone 32N: the central meridian (9° E) at easting 500 000 m; northing 5 200 000 m ≈ 46.9° N.
constexpr double kUtmE0 = 500000.0;
constexpr double kUtmN0 = 5200000.0;

/// The patch texel (r, c) computed the long way: every sub-sample's N point transformed exactly
/// (no affine fit), the bilinear samples averaged, as MapSource::Patch defines it.
double ExactTexel(const GeoTiffMap& map, const Eigen::Vector2d& centre, int rows, int cols,
                  double m, int r, int c, double z_N) {
  const int k =
      std::clamp(static_cast<int>(std::ceil(m / map.orthophoto().pixel_size_m() - 1e-9)), 1, 4);
  double sum = 0.0;
  for (int i = 0; i < k; ++i) {
    for (int j = 0; j < k; ++j) {
      const double x = centre.x() + (0.5 * (rows - 1) - r) * m - ((i + 0.5) / k - 0.5) * m;
      const double y = centre.y() + (c - 0.5 * (cols - 1)) * m + ((j + 0.5) / k - 0.5) * m;
      const GeodeticPoint g = map.frame().ToGeodetic({x, y, z_N});
      std::array<double, 1> X = {g.lon_deg}, Y = {g.lat_deg};
      map.orthophoto().FromLonLat(X, Y);
      sum += map.orthophoto().Sample(X[0], Y[0]);
    }
  }
  return sum / (k * k);
}

int CountNaN(const cv::Mat& patch) {
  int n = 0;
  for (int r = 0; r < patch.rows; ++r) {
    for (int c = 0; c < patch.cols; ++c) n += std::isnan(patch.at<float>(r, c)) ? 1 : 0;
  }
  return n;
}

// ---- GeoRaster ----------------------------------------------------------------------------------

TEST(GeoRaster, ReadsGeoreferencingAndInterpolatesBilinearly) {
  const std::string dir = FreshDir("geotiff_bilinear");
  Synthetic s;
  s.gt = NorthUp(kUtmE0, kUtmN0, 2.0);
  s.srs = "EPSG:32632";
  // Bilinear in (col, row): the bilinear interpolant reproduces it exactly between centres.
  auto f = [](double c, double r) { return 10.0 + 2.0 * c + 3.0 * r + 0.1 * c * r; };
  s.value = [&](int, int c, int r) { return f(c, r); };
  const GeoRaster raster(Write(dir + "/ramp.tif", s));
  EXPECT_EQ(raster.width(), 64);
  EXPECT_EQ(raster.height(), 48);
  EXPECT_EQ(raster.band_count(), 1);
  EXPECT_DOUBLE_EQ(raster.pixel_size_m(), 2.0);
  EXPECT_DOUBLE_EQ(raster.pixel_size_x_m(), 2.0);
  EXPECT_DOUBLE_EQ(raster.pixel_size_y_m(), 2.0);
  EXPECT_TRUE(Contains(raster.crs_name(), "UTM zone 32N")) << raster.crs_name();
  EXPECT_TRUE(Contains(raster.crs_wkt(), "32632")) << raster.crs_wkt();
  EXPECT_DOUBLE_EQ(raster.bounds().min_x, kUtmE0);
  EXPECT_DOUBLE_EQ(raster.bounds().max_x, kUtmE0 + 128.0);
  EXPECT_DOUBLE_EQ(raster.bounds().min_y, kUtmN0 - 96.0);
  EXPECT_DOUBLE_EQ(raster.bounds().max_y, kUtmN0);

  // Pixel centres (GDAL: pixel (c, r) covers [c, c + 1) × [r, r + 1), centre at + ½).
  for (const auto& [c, r] : {std::pair{0, 0}, {5, 7}, {63, 47}, {30, 20}}) {
    const Eigen::Vector2d p = raster.PixelToCrs(c + 0.5, r + 0.5);
    EXPECT_NEAR(raster.Sample(p.x(), p.y()), f(c, r), 1e-4) << c << ", " << r;
    EXPECT_NEAR(raster.Pixel(c, r), f(c, r), 1e-4);
  }
  // Between centres.
  Rng rng(3);
  for (int i = 0; i < 200; ++i) {
    const double c = rng.Uniform(0.5, 63.5), r = rng.Uniform(0.5, 47.5);
    const Eigen::Vector2d p = raster.PixelToCrs(c, r);
    EXPECT_NEAR(raster.Sample(p.x(), p.y()), f(c - 0.5, r - 0.5), 1e-3);
    EXPECT_TRUE(raster.CrsToPixel(p.x(), p.y()).isApprox(Eigen::Vector2d(c, r), 1e-9));
  }
  // The outer half pixel repeats the edge pixel; outside the raster is NaN.
  const Eigen::Vector2d corner = raster.PixelToCrs(0.2, 0.3);
  EXPECT_NEAR(raster.Sample(corner.x(), corner.y()), f(0, 0), 1e-4);
  EXPECT_TRUE(std::isnan(raster.Sample(kUtmE0 - 0.01, kUtmN0 - 10.0)));
  EXPECT_TRUE(std::isnan(raster.Sample(kUtmE0 + 128.0, kUtmN0 - 10.0)));
  EXPECT_TRUE(std::isnan(raster.Sample(kUtmE0 + 10.0, kUtmN0 + 0.01)));
  EXPECT_TRUE(std::isnan(raster.Sample(std::nan(""), kUtmN0 - 10.0)));
  EXPECT_TRUE(std::isnan(raster.Pixel(64, 0)));
  EXPECT_TRUE(std::isnan(raster.Pixel(-1, 0)));
}

TEST(GeoRaster, TransformsToAndFromWgs84) {
  const std::string dir = FreshDir("geotiff_wgs84");
  Synthetic s;
  s.gt = NorthUp(599000.0, 201000.0, 10.0);
  s.srs = "EPSG:21781";
  s.width = s.height = 200;
  const GeoRaster raster(Write(dir + "/bern.tif", s));
  // The origin of the Swiss grid (600 000, 200 000), the old observatory of Bern, is at
  // 46.95108° N 7.43864° E in WGS-84 (swisstopo's approximate formulas, ~1 m; 46°57'08.66" N
  // 7°26'22.50" E are its CH1903 coordinates, on the Bessel ellipsoid, ~150 m away).
  std::array<double, 1> x = {600000.0}, y = {200000.0};
  raster.ToLonLat(x, y);
  EXPECT_NEAR(x[0], 7.438637, 2e-5);
  EXPECT_NEAR(y[0], 46.951081, 2e-5);
  raster.FromLonLat(x, y);
  EXPECT_NEAR(x[0], 600000.0, 0.01);
  EXPECT_NEAR(y[0], 200000.0, 0.01);
  const GeodeticPoint centre = GeoTiffMap::CentreOf(raster, 550.0);  // (600 000, 200 000)
  EXPECT_NEAR(centre.lat_deg, 46.951081, 2e-5);
  EXPECT_NEAR(centre.lon_deg, 7.438637, 2e-5);
  EXPECT_EQ(centre.h_m, 550.0);
}

TEST(GeoRaster, NoDataAndNaNCellsAreNaN) {
  const std::string dir = FreshDir("geotiff_nodata");
  Synthetic s;
  s.gt = NorthUp(kUtmE0, kUtmN0, 1.0);
  s.srs = "EPSG:32632";
  s.width = s.height = 16;
  s.nodata = -9999.0;
  s.value = [](int, int c, int r) {
    if (c == 5 && r == 5) return -9999.0;
    if (c == 10 && r == 3) return std::numeric_limits<double>::quiet_NaN();
    return 100.0 + c;
  };
  const GeoRaster raster(Write(dir + "/nodata.tif", s));
  auto at = [&](double c, double r) {
    const Eigen::Vector2d p = raster.PixelToCrs(c, r);
    return raster.Sample(p.x(), p.y());
  };
  EXPECT_TRUE(std::isnan(raster.Pixel(5, 5)));
  EXPECT_TRUE(std::isnan(at(5.5, 5.5)));
  EXPECT_TRUE(std::isnan(at(5.2, 5.9)));  // the no-data pixel is a weighted neighbour
  EXPECT_TRUE(std::isnan(at(6.3, 6.3)));
  EXPECT_TRUE(std::isnan(at(10.5, 3.5)));  // NaN in the file
  EXPECT_TRUE(std::isnan(at(9.9, 3.1)));
  EXPECT_NEAR(at(7.5, 5.5), 107.0, 1e-4);  // a neighbour's centre reads only that pixel
  EXPECT_NEAR(at(7.0, 7.0), 106.5, 1e-4);
  EXPECT_NEAR(at(2.0, 12.0), 101.5, 1e-4);
}

TEST(GeoRaster, RgbIsLuminanceAndAlphaZeroIsNaN) {
  const std::string dir = FreshDir("geotiff_rgba");
  Synthetic s;
  s.gt = NorthUp(kUtmE0, kUtmN0, 0.5);
  s.srs = "EPSG:32632";
  s.width = 20;
  s.height = 10;
  s.bands = 4;
  s.type = GDT_Byte;
  s.last_band_is_alpha = true;
  const std::array<double, 3> rgb = {200.0, 100.0, 50.0};
  s.value = [&](int b, int c, int) {
    if (b == 4) return c < 8 ? 0.0 : 255.0;  // no data on the west side
    return rgb[static_cast<std::size_t>(b - 1)] + c;
  };
  const GeoRaster rgba(Write(dir + "/rgba.tif", s));
  EXPECT_EQ(rgba.band_count(), 4);
  auto grey = [&](int c) { return 0.299 * (200 + c) + 0.587 * (100 + c) + 0.114 * (50 + c); };
  EXPECT_NEAR(rgba.Pixel(12, 4), grey(12), 1e-4);
  EXPECT_TRUE(std::isnan(rgba.Pixel(3, 4)));
  EXPECT_TRUE(std::isnan(rgba.Pixel(7, 4)));
  const Eigen::Vector2d p = rgba.PixelToCrs(7.8, 4.5);  // weighs pixel 7 (alpha 0)
  EXPECT_TRUE(std::isnan(rgba.Sample(p.x(), p.y())));
  const Eigen::Vector2d q = rgba.PixelToCrs(12.0, 4.5);
  EXPECT_NEAR(rgba.Sample(q.x(), q.y()), 0.5 * (grey(11) + grey(12)), 1e-4);

  // The same without the alpha band: RGB, every pixel valid.
  s.bands = 3;
  s.last_band_is_alpha = false;
  const GeoRaster rgb_raster(Write(dir + "/rgb.tif", s));
  EXPECT_NEAR(rgb_raster.Pixel(3, 4), grey(3), 1e-4);
}

TEST(GeoRaster, TinyLruCacheBoundsMemoryAndStaysCorrect) {
  const std::string dir = FreshDir("geotiff_lru");
  Synthetic s;
  s.gt = NorthUp(kUtmE0, kUtmN0, 1.0);
  s.srs = "EPSG:32632";
  s.width = 300;
  s.height = 200;
  s.value = [](int, int c, int r) { return c + 1000.0 * r; };
  GeoRasterOptions options;
  options.tile_px = 16;
  options.max_cached_tiles = 2;
  const GeoRaster raster(Write(dir + "/big.tif", s), options);
  EXPECT_EQ(raster.tiles_held(), 0u);
  std::size_t worst_held = 0, worst_bytes = 0, errors = 0;
  auto check = [&](double c, double r) {
    const Eigen::Vector2d p = raster.PixelToCrs(c, r);
    const double expected = std::max(c - 0.5, 0.0) + 1000.0 * std::max(r - 0.5, 0.0);
    if (std::abs(raster.Sample(p.x(), p.y()) - expected) > 1e-3) ++errors;
    worst_held = std::max(worst_held, raster.tiles_held());
    worst_bytes = std::max(worst_bytes, raster.bytes_held());
  };
  for (int r = 0; r < 200; ++r) {
    for (int c = 0; c < 300; ++c) check(c + 0.5, r + 0.5);  // every pixel centre
  }
  Rng rng(5);
  for (int i = 0; i < 2000; ++i) check(rng.Uniform(0.5, 299.5), rng.Uniform(0.5, 199.5));
  EXPECT_EQ(errors, 0u);
  EXPECT_LE(worst_held, 2u);
  EXPECT_LE(worst_bytes, 2u * 16u * 16u * sizeof(float));
  EXPECT_GT(raster.tiles_loaded(), 19u * 13u);  // every tile at least once, random ones again
}

TEST(GeoRaster, DefaultCacheReadsEachTileOnce) {
  const std::string dir = FreshDir("geotiff_cache");
  Synthetic s;
  s.gt = NorthUp(kUtmE0, kUtmN0, 1.0);
  s.srs = "EPSG:32632";
  s.width = 600;
  s.height = 300;
  const GeoRaster raster(Write(dir + "/wide.tif", s));
  for (int pass = 0; pass < 2; ++pass) {
    for (int r = 0; r < 300; r += 7) {
      for (int c = 0; c < 600; c += 7) raster.Pixel(c, r);
    }
  }
  EXPECT_EQ(raster.tiles_loaded(), 3u * 2u);  // 256-px tiles
  EXPECT_EQ(raster.tiles_held(), 6u);
  EXPECT_EQ(raster.bytes_held(), 600u * 300u * sizeof(float));
}

// ---- bad input ----------------------------------------------------------------------------------

TEST(GeoRaster, RefusesRastersWithoutUsableGeoreferencing) {
  const std::string dir = FreshDir("geotiff_bad");
  Synthetic s;
  s.srs = "EPSG:32632";
  const std::string no_gt = Write(dir + "/no_geotransform.tif", s);
  std::string e = MessageOf([&] { GeoRaster r(no_gt); });
  EXPECT_TRUE(Contains(e, no_gt)) << e;
  EXPECT_TRUE(Contains(e, "georeferencing")) << e;

  s.gt = GeoTransform{kUtmE0, 1.0, 0.2, kUtmN0, 0.1, -1.0};
  const std::string rotated = Write(dir + "/rotated.tif", s);
  e = MessageOf([&] { GeoRaster r(rotated); });
  EXPECT_TRUE(Contains(e, rotated)) << e;
  EXPECT_TRUE(Contains(e, "rotated")) << e;
  EXPECT_TRUE(Contains(e, "not supported")) << e;

  s.gt = NorthUp(kUtmE0, kUtmN0, 1.0);
  s.srs = "";
  const std::string no_crs = Write(dir + "/no_crs.tif", s);
  e = MessageOf([&] { GeoRaster r(no_crs); });
  EXPECT_TRUE(Contains(e, no_crs)) << e;
  EXPECT_TRUE(Contains(e, "no coordinate reference system")) << e;

  s.srs = "LOCAL_CS[\"arbitrary\"]";
  const std::string local = Write(dir + "/local_cs.tif", s);
  e = MessageOf([&] { GeoRaster r(local); });
  EXPECT_TRUE(Contains(e, local)) << e;
  EXPECT_TRUE(Contains(e, "cannot be transformed to WGS-84")) << e;

  s.srs = "EPSG:32632";
  s.bands = 5;
  const std::string five = Write(dir + "/five_bands.tif", s);
  e = MessageOf([&] { GeoRaster r(five); });
  EXPECT_TRUE(Contains(e, five + ": 5 bands")) << e;
}

TEST(GeoRaster, RefusesMissingAndUnreadableFilesAndBadOptions) {
  const std::string dir = FreshDir("geotiff_missing");
  const std::string missing = dir + "/no_such_map.tif";
  std::string e = MessageOf([&] { GeoRaster r(missing); });
  EXPECT_EQ(e, missing + ": raster file not found");

  const std::string text = dir + "/not_a_raster.tif";
  render_test::WriteFile(text, "this is not a GeoTIFF\n");
  e = MessageOf([&] { GeoRaster r(text); });
  EXPECT_TRUE(Contains(e, text + ": GDAL cannot open it as a raster")) << e;

  GeoRasterOptions bad;
  bad.tile_px = 0;
  e = MessageOf([&] { GeoRaster r(missing, bad); });
  EXPECT_TRUE(Contains(e, "raster.tile_px")) << e;
  bad = {};
  bad.max_cached_tiles = 0;
  e = MessageOf([&] { GeoRaster r(missing, bad); });
  EXPECT_TRUE(Contains(e, "raster.max_cached_tiles")) << e;
}

// ---- GeoTiffMap ---------------------------------------------------------------------------------

// A checkerboard of 100 m squares (10 px of 10 m) on UTM zone 32N, its top-left corner 2 km west
// and 2 km north of (kUtmE0, kUtmN0): on the central meridian, where grid north is true north.
Synthetic Checkerboard() {
  Synthetic s;
  s.gt = NorthUp(kUtmE0 - 2000.0, kUtmN0 + 2000.0, 10.0);
  s.srs = "EPSG:32632";
  s.width = s.height = 400;
  s.type = GDT_Byte;
  s.value = [](int, int c, int r) { return ((c / 10 + r / 10) % 2 == 0) ? 255.0 : 0.0; };
  return s;
}

TEST(GeoTiffMap, PatchRowsRunSouthAndColumnsEast) {
  const std::string dir = FreshDir("geotiff_checker");
  const std::string path = Write(dir + "/checker.tif", Checkerboard());
  // Origin at the grid point (kUtmE0, kUtmN0), a corner of four squares.
  const GeoRaster probe(path);
  std::array<double, 1> lon = {kUtmE0}, lat = {kUtmN0};
  probe.ToLonLat(lon, lat);
  const GeoTiffMap map(path, "", {lat[0], lon[0], 0.0}, 0.0, 1.0);
  EXPECT_EQ(map.description(), "geotiff: " + path);
  EXPECT_DOUBLE_EQ(map.m_per_px(), 10.0);

  const Eigen::Vector2d centre(130.0, -70.0);
  const int rows = 80, cols = 96;
  const double m = 2.5;
  const cv::Mat patch = map.Patch(centre, rows, cols, m);
  ASSERT_EQ(patch.type(), CV_32F);
  ASSERT_EQ(patch.rows, rows);
  ASSERT_EQ(patch.cols, cols);
  // Grid scale on the central meridian is 0.9996: E ≈ kUtmE0 + 0.9996·y_N, N ≈ kUtmN0 +
  // 0.9996·x_N to a few cm here. Texels farther than 6 m from a square's edge are pure colour.
  int checked = 0;
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const double x = centre.x() + (0.5 * (rows - 1) - r) * m;
      const double y = centre.y() + (c - 0.5 * (cols - 1)) * m;
      const double e = 2000.0 + 0.9996 * y;  // m east of the raster's west edge
      const double s = 2000.0 - 0.9996 * x;  // m south of its north edge
      const double de = std::abs(e - 100.0 * std::round(e / 100.0));
      const double ds = std::abs(s - 100.0 * std::round(s / 100.0));
      if (de < 6.0 || ds < 6.0) continue;
      const int parity =
          (static_cast<int>(std::floor(e / 100.0)) + static_cast<int>(std::floor(s / 100.0))) % 2;
      EXPECT_NEAR(patch.at<float>(r, c), parity == 0 ? 255.0 : 0.0, 1e-3) << r << ", " << c;
      ++checked;
    }
  }
  EXPECT_GT(checked, rows * cols / 2);
}

TEST(GeoTiffMap, CoarsePatchAveragesTheTexelFootprint) {
  const std::string dir = FreshDir("geotiff_coarse");
  Synthetic s = Checkerboard();
  s.value = [](int, int c, int r) { return ((c + r) % 2 == 0) ? 255.0 : 0.0; };  // 10 m cells
  const std::string path = Write(dir + "/fine_checker.tif", s);
  const GeoRaster probe(path);
  const GeoTiffMap map(path, "", GeoTiffMap::CentreOf(probe), 0.0, 1.0);
  // 40 m texels: 4×4 samples 10 m apart average two colours equally (a point sample would alias).
  const cv::Mat coarse = map.Patch({0.0, 0.0}, 40, 40, 40.0);
  cv::Scalar mean, sd;
  cv::meanStdDev(coarse, mean, sd);
  EXPECT_NEAR(mean[0], 127.5, 5.0);
  EXPECT_LT(sd[0], 15.0);
  EXPECT_EQ(CountNaN(coarse), 0);
}

TEST(GeoTiffMap, AffinePatchMatchesTheExactTransformOnTheSwissGrid) {
  const std::string dir = FreshDir("geotiff_swiss");
  Synthetic s;
  // 5 km × 4 km near Davos, 180 km east of Bern: grid north is 1.7° off true north there.
  s.gt = NorthUp(780000.0, 192000.0, 5.0);
  s.srs = "EPSG:21781";
  s.width = 1000;
  s.height = 800;
  // A ramp east (2 per pixel) and south (1 per pixel) plus a smooth ripple.
  s.value = [](int, int c, int r) {
    return 2.0 * c + r + 2.0 * std::sin(0.05 * c) * std::cos(0.07 * r);
  };
  const std::string path = Write(dir + "/swiss.tif", s);
  const GeoRaster probe(path);
  const GeodeticPoint origin = GeoTiffMap::CentreOf(probe, 1500.0);
  const GeoTiffMap map(path, "", origin, 0.0, 2.0);

  // The patch centre at the origin shows the raster's centre.
  const cv::Mat one = map.Patch({0.0, 0.0}, 1, 1, 1.0);
  EXPECT_NEAR(one.at<float>(0, 0), probe.Sample(782500.0, 190000.0), 1e-3);

  // Orientation: east along columns (+2/px·m/5), south along rows (+1/px), up to the 1.7°
  // meridian convergence and the ripple.
  const cv::Mat ramp = map.Patch({0.0, 0.0}, 101, 101, 5.0);
  const double east = (ramp.at<float>(50, 100) - ramp.at<float>(50, 0)) / 100.0;
  const double south = (ramp.at<float>(100, 50) - ramp.at<float>(0, 50)) / 100.0;
  EXPECT_NEAR(east, 2.0, 0.1);
  EXPECT_NEAR(south, 1.0, 0.1);

  // Against the exact per-sample transform: small, offset, coarse and kilometre-sized patches
  // (the latter split into affine blocks).
  struct Case {
    Eigen::Vector2d centre;
    int rows, cols;
    double m;
  };
  for (const Case& k : {Case{{0.0, 0.0}, 7, 5, 1.0}, Case{{-650.0, 820.0}, 60, 70, 2.0},
                        Case{{300.0, -400.0}, 30, 30, 17.0}, Case{{0.0, 0.0}, 80, 100, 50.0}}) {
    const cv::Mat patch = map.Patch(k.centre, k.rows, k.cols, k.m);
    double worst = 0.0;
    int nan_mismatch = 0;
    for (int r = 0; r < k.rows; ++r) {
      for (int c = 0; c < k.cols; ++c) {
        const double exact = ExactTexel(map, k.centre, k.rows, k.cols, k.m, r, c, 0.0);
        const double got = patch.at<float>(r, c);
        if (std::isnan(exact) != std::isnan(got)) {
          ++nan_mismatch;
        } else if (!std::isnan(exact)) {
          worst = std::max(worst, std::abs(got - exact));
        }
      }
    }
    // Positions within 1/100 px: values within 0.01 px × (the ramp's 2.2/px + the ripple's
    // 0.14/px).
    EXPECT_LT(worst, 0.05) << k.m;
    // At the map's edge a sample a hair inside or outside may flip.
    EXPECT_LE(nan_mismatch, k.rows + k.cols) << k.m;
  }
  // The 4 km patch covers the map's edge: NaN outside.
  const cv::Mat big = map.Patch({0.0, 0.0}, 100, 100, 50.0);
  EXPECT_GT(CountNaN(big), 0);
  EXPECT_LT(CountNaN(big), 100 * 100);
}

TEST(GeoTiffMap, GeographicRasterInDegrees) {
  const std::string dir = FreshDir("geotiff_geographic");
  Synthetic s;
  s.gt = GeoTransform{9.0, 1e-4, 0.0, 47.0, 0.0, -1e-4};  // 0.0001° pixels, NW corner 47° N 9° E
  s.srs = "EPSG:4326";
  s.width = 200;
  s.height = 100;
  s.value = [](int, int c, int r) { return c + 1000.0 * r; };
  const std::string path = Write(dir + "/lonlat.tif", s);
  const GeoRaster raster(path);
  // 1e-4 deg of latitude on the semi-major axis, and of longitude at the centre (46.995° N).
  const double m_per_deg = 6378137.0 * std::numbers::pi / 180.0;
  EXPECT_NEAR(raster.pixel_size_y_m(), 1e-4 * m_per_deg, 1e-9);
  EXPECT_NEAR(raster.pixel_size_x_m(), 1e-4 * m_per_deg * std::cos(46.995 * std::numbers::pi / 180),
              1e-9);
  const GeoTiffMap map(path, "", GeoTiffMap::CentreOf(raster), 0.0, 1.0);
  EXPECT_NEAR(map.m_per_px(), raster.pixel_size_x_m(), 1e-12);
  const GeodeticPoint o = map.frame().origin();
  EXPECT_NEAR(o.lon_deg, 9.01, 1e-9);
  EXPECT_NEAR(o.lat_deg, 46.995, 1e-9);
  // The centre texel shows the raster's centre; a texel a pixel east is one column on, a pixel
  // south is one row on.
  const cv::Mat patch = map.Patch({0.0, 0.0}, 3, 3, 1.0);
  EXPECT_NEAR(patch.at<float>(1, 1), raster.Sample(9.01, 46.995), 1e-3);
  const cv::Mat east = map.Patch({0.0, raster.pixel_size_x_m()}, 1, 1, 1.0);
  const cv::Mat south = map.Patch({-raster.pixel_size_y_m(), 0.0}, 1, 1, 1.0);
  EXPECT_NEAR(east.at<float>(0, 0) - patch.at<float>(1, 1), 1.0, 0.01);
  EXPECT_NEAR(south.at<float>(0, 0) - patch.at<float>(1, 1), 1000.0, 10.0);
}

TEST(GeoTiffMap, GroundHeightFromTheElevationModelIsExactInN) {
  const std::string dir = FreshDir("geotiff_dem");
  Synthetic dem;
  dem.gt = NorthUp(kUtmE0 - 3000.0, kUtmN0 + 3000.0, 20.0);
  dem.srs = "EPSG:32632";
  dem.width = dem.height = 300;
  dem.nodata = -32768.0;
  // A plane rising 5 % east and 2 % north, with a no-data hole.
  dem.value = [](int, int c, int r) {
    if (c >= 200 && c < 210 && r >= 100 && r < 110) return -32768.0;
    return 1000.0 + 0.05 * (20.0 * c) - 0.02 * (20.0 * r);
  };
  const std::string dem_path = Write(dir + "/dem.tif", dem);
  const std::string ortho_path = Write(dir + "/ortho.tif", Checkerboard());
  const GeoRaster probe(dem_path);
  std::array<double, 1> lon = {kUtmE0}, lat = {kUtmN0};
  probe.ToLonLat(lon, lat);
  const double h_origin = probe.Sample(kUtmE0, kUtmN0);
  const GeoTiffMap map(ortho_path, dem_path, {lat[0], lon[0], h_origin}, 0.0, 3.0);
  EXPECT_EQ(map.description(), "geotiff: " + ortho_path + " + dem " + dem_path);
  EXPECT_EQ(map.ground_height_sigma_m(), 3.0);
  ASSERT_NE(map.dem(), nullptr);

  EXPECT_NEAR(map.GroundHeight(0.0, 0.0), 0.0, 1e-6);
  // 500 m north, 1 km east: the plane's rise (0.9996 grid scale) less the tangent plane's height
  // above the ellipsoid there, d²/2R ≈ 0.1 m.
  const double x = 500.0, y = 1000.0;
  const double rise = 0.9996 * (0.05 * y + 0.02 * x);
  const double h = map.GroundHeight(x, y);
  EXPECT_NEAR(h, rise - (x * x + y * y) / (2.0 * 6.371e6), 0.02);
  // Exact in N: the point (x, y, -h) is on the model (its ellipsoidal height is the model's).
  const GeodeticPoint g = map.frame().ToGeodetic({x, y, -h});
  std::array<double, 1> X = {g.lon_deg}, Y = {g.lat_deg};
  probe.FromLonLat(X, Y);
  EXPECT_NEAR(probe.Sample(X[0], Y[0]), g.h_m, 1e-3);

  // The hole and the outside are NaN.
  const Eigen::Vector2d p = probe.PixelToCrs(205.0, 105.0);
  EXPECT_TRUE(std::isnan(map.GroundHeight(p.y() - kUtmN0, p.x() - kUtmE0)));
  EXPECT_TRUE(std::isnan(map.GroundHeight(4000.0, 0.0)));
  EXPECT_TRUE(std::isnan(map.GroundHeight(std::nan(""), 0.0)));
}

TEST(GeoTiffMap, ConstantGroundHeightInsideTheOrthophotoAndItsBounds) {
  const std::string dir = FreshDir("geotiff_flat");
  const std::string path = Write(dir + "/checker.tif", Checkerboard());
  const GeoRaster probe(path);
  const GeoTiffMap map(path, "", GeoTiffMap::CentreOf(probe, 400.0), -12.5, 0.5);
  EXPECT_EQ(map.dem(), nullptr);
  EXPECT_EQ(map.GroundHeight(0.0, 0.0), -12.5);
  EXPECT_EQ(map.GroundHeight(1900.0, -1900.0), -12.5);
  EXPECT_TRUE(std::isnan(map.GroundHeight(2100.0, 0.0)));
  EXPECT_EQ(map.ground_height_sigma_m(), 0.5);
  // The 4 km × 4 km raster centred on the origin, at a 0.9996 grid scale.
  const Eigen::AlignedBox2d& box = map.bounds_N();
  EXPECT_NEAR(box.min().x(), -2000.8, 1.0);
  EXPECT_NEAR(box.max().x(), 2000.8, 1.0);
  EXPECT_NEAR(box.min().y(), -2000.8, 1.0);
  EXPECT_NEAR(box.max().y(), 2000.8, 1.0);
  EXPECT_TRUE(map.bounds_N().contains(Eigen::Vector2d(1999.0, -1999.0)));

  EXPECT_TRUE(Contains(MessageOf([&] {
                         GeoTiffMap bad(path, "", {46.9, 9.0, 0.0}, 0.0, -1.0);
                       }),
                       "map.ground_height_sigma_m"));
  EXPECT_TRUE(Contains(MessageOf([&] {
                         GeoTiffMap bad(path, "", {95.0, 9.0, 0.0}, 0.0, 1.0);
                       }),
                       "latitude"));
  const std::string missing_dem = dir + "/no_dem.tif";
  EXPECT_EQ(MessageOf([&] {
              GeoTiffMap bad(path, missing_dem, {46.9, 9.0, 0.0}, 0.0, 1.0);
            }),
            missing_dem + ": raster file not found");
}

// ---- the real Davos terrain
// ----------------------------------------------------------------------

using geotiff_test::TerrainFile;

TEST(GeoTiffMap, DavosElevationModelAndOrthophoto) {
  const std::string dem_path = TerrainFile("davos_dem_10m.tif");
  const std::string ortho_path = TerrainFile("davos_orthophoto_10m.tif");
  if (!Exists(dem_path) || !Exists(ortho_path)) {
    GTEST_SKIP() << "Davos terrain not found at " << dem_path << " (see shared/data/README.md)";
  }
  const GeoRaster dem(dem_path);
  EXPECT_EQ(dem.width(), 559);
  EXPECT_EQ(dem.height(), 495);
  EXPECT_DOUBLE_EQ(dem.pixel_size_m(), 10.0);
  EXPECT_TRUE(Contains(dem.crs_name(), "LV03")) << dem.crs_name();
  const CrsBounds& b = dem.bounds();
  const double h_centre = dem.Sample(0.5 * (b.min_x + b.max_x), 0.5 * (b.min_y + b.max_y));
  EXPECT_GT(h_centre, 1400.0);
  EXPECT_LT(h_centre, 3200.0);
  double h_min = std::numeric_limits<double>::infinity(), h_max = -h_min;
  for (int r = 0; r < dem.height(); ++r) {
    for (int c = 0; c < dem.width(); ++c) {
      h_min = std::min(h_min, dem.Pixel(c, r));
      h_max = std::max(h_max, dem.Pixel(c, r));
    }
  }

  const double h_origin = 1500.0;
  const GeodeticPoint origin = GeoTiffMap::CentreOf(dem, h_origin);
  // gdaltransform -s_srs EPSG:21781 -t_srs EPSG:4326 of the centre (782 298, 188 005). (gdalinfo
  // prints the corners in CH1903, the CRS's own datum, 140 m off.)
  EXPECT_NEAR(origin.lat_deg, 46.8182192, 1e-5);
  EXPECT_NEAR(origin.lon_deg, 9.8277821, 1e-5);
  const GeoTiffMap map(ortho_path, dem_path, origin, 0.0, 2.0);
  const double h0 = map.GroundHeight(0.0, 0.0);
  EXPECT_GE(h0, h_min - h_origin);
  EXPECT_LE(h0, h_max - h_origin);
  EXPECT_NEAR(h0, h_centre - h_origin, 1e-3);
  EXPECT_DOUBLE_EQ(map.m_per_px(), 10.0);
  // The 5.59 km × 4.95 km map around the origin, turned by the meridian convergence γ ≈ 1.7°:
  // the box is 5590 cos γ + 4950 sin γ by 4950 cos γ + 5590 sin γ.
  const double gamma = 1.7 * std::numbers::pi / 180.0;
  EXPECT_NEAR(map.bounds_N().sizes().y(), 5590.0 * std::cos(gamma) + 4950.0 * std::sin(gamma),
              20.0);
  EXPECT_NEAR(map.bounds_N().sizes().x(), 4950.0 * std::cos(gamma) + 5590.0 * std::sin(gamma),
              20.0);
  EXPECT_TRUE(map.bounds_N().contains(Eigen::Vector2d(0.0, 0.0)));

  const cv::Mat patch = map.Patch({0.0, 0.0}, 200, 200, 1.0);
  EXPECT_EQ(CountNaN(patch), 0);
  cv::Scalar mean, sd;
  cv::meanStdDev(patch, mean, sd);
  EXPECT_GT(sd[0], 1.0);
  EXPECT_GT(mean[0], 0.0);
  EXPECT_LT(mean[0], 255.0);
  const cv::Mat coarse = map.Patch({-800.0, 1200.0}, 64, 64, 25.0);
  EXPECT_EQ(CountNaN(coarse), 0);

  const cv::Mat outside = map.Patch({20000.0, -30000.0}, 50, 50, 1.0);
  EXPECT_EQ(CountNaN(outside), 50 * 50);
  EXPECT_TRUE(std::isnan(map.GroundHeight(20000.0, -30000.0)));
}

}  // namespace
}  // namespace vigil
