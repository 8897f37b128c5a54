// Synthetic GeoTIFFs for the map module's tests, written with GDAL's GTiff driver.
#pragma once

#include <gtest/gtest.h>

#include <array>
#include <cstdlib>
#include <functional>
#include <gdal_priv.h>
#include <ogr_spatialref.h>
#include <optional>
#include <string>
#include <vector>

#include "vigil/render/render_test_util.h"

namespace vigil::geotiff_test {

using GeoTransform = std::array<double, 6>;

/// What a synthetic raster holds; value(band, col, row) fills every band (1-based).
struct Synthetic {
  int width = 64;
  int height = 48;
  int bands = 1;
  GDALDataType type = GDT_Float32;
  std::optional<GeoTransform> gt;
  std::string srs;  ///< "EPSG:32632", WKT, or "" for none
  std::optional<double> nodata;
  bool last_band_is_alpha = false;
  std::function<double(int band, int col, int row)> value = [](int, int, int) { return 0.0; };
};

inline std::string Write(const std::string& path, const Synthetic& s) {
  GDALAllRegister();
  GDALDriver* driver = GetGDALDriverManager()->GetDriverByName("GTiff");
  EXPECT_NE(driver, nullptr);
  GDALDatasetUniquePtr ds(
      driver->Create(path.c_str(), s.width, s.height, s.bands, s.type, nullptr));
  EXPECT_TRUE(ds);
  if (s.gt) {
    GeoTransform gt = *s.gt;
    EXPECT_EQ(ds->SetGeoTransform(gt.data()), CE_None);
  }
  if (!s.srs.empty()) {
    OGRSpatialReference srs;
    EXPECT_EQ(srs.SetFromUserInput(s.srs.c_str()), OGRERR_NONE) << s.srs;
    EXPECT_EQ(ds->SetSpatialRef(&srs), CE_None);
  }
  std::vector<double> row(static_cast<std::size_t>(s.width));
  for (int b = 1; b <= s.bands; ++b) {
    GDALRasterBand* band = ds->GetRasterBand(b);
    if (s.nodata && !(s.last_band_is_alpha && b == s.bands)) band->SetNoDataValue(*s.nodata);
    if (s.last_band_is_alpha && b == s.bands) band->SetColorInterpretation(GCI_AlphaBand);
    for (int r = 0; r < s.height; ++r) {
      for (int c = 0; c < s.width; ++c) row[static_cast<std::size_t>(c)] = s.value(b, c, r);
      EXPECT_EQ(band->RasterIO(GF_Write, 0, r, s.width, 1, row.data(), s.width, 1, GDT_Float64, 0,
                               0, nullptr),
                CE_None);
    }
  }
  return path;
}

/// A north-up geotransform with square pixels of `px` m, top-left corner (e0, n0).
inline GeoTransform NorthUp(double e0, double n0, double px) { return {e0, px, 0.0, n0, 0.0, -px}; }

/// The shared terrain folder: $VIGIL_SHARED_DATA/terrain when the variable is set, else the
/// build's shared data folder (../shared/data next to the source tree).
inline std::string TerrainFile(const std::string& name) {
  const char* env = std::getenv("VIGIL_SHARED_DATA");
  if (env != nullptr && env[0] != '\0') return std::string(env) + "/terrain/" + name;
  return render_test::SharedData("terrain/" + name);
}

}  // namespace vigil::geotiff_test
