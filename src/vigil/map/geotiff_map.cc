#include "vigil/map/geotiff_map.h"

#include <array>
#include <cmath>
#include <cpl_error.h>
#include <cstdint>
#include <filesystem>
#include <gdal.h>
#include <gdal_priv.h>
#include <limits>
#include <list>
#include <mutex>
#include <numbers>
#include <ogr_spatialref.h>
#include <sstream>
#include <unordered_map>
#include <vector>

#include "vigil/core/error.h"
#include "vigil/core/validate.h"

namespace vigil {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A patch block's affine N → CRS map may be off by this fraction of a raster pixel at a control
// point; beyond it the block is split.
constexpr double kAffineTolerancePx = 0.01;
// Blocks this small (texels per side) or this deep in the split are transformed sample by sample.
constexpr int kMinAffineBlock = 4;
constexpr int kMaxSplitDepth = 12;
// Most sub-samples per texel side when a patch texel is larger than a raster pixel.
constexpr int kMaxSubSamples = 4;
// Outline points per raster edge for BoundsInFrame.
constexpr int kOutlinePointsPerEdge = 33;

void RegisterGdalOnce() {
  static std::once_flag once;
  std::call_once(once, [] { GDALAllRegister(); });
}

// GDAL's last error message, or `fallback` when it has none.
std::string GdalMessage(const std::string& fallback) {
  const char* msg = CPLGetLastErrorMsg();
  return (msg != nullptr && msg[0] != '\0') ? std::string(msg) : fallback;
}

struct TransformDeleter {
  void operator()(OGRCoordinateTransformation* ct) const {
    OGRCoordinateTransformation::DestroyCT(ct);
  }
};
using TransformPtr = std::unique_ptr<OGRCoordinateTransformation, TransformDeleter>;

// In-place transform of n points; the ones PROJ cannot transform become NaN.
void TransformInPlace(OGRCoordinateTransformation& ct, std::span<double> x, std::span<double> y) {
  VIGIL_CHECK(x.size() == y.size(), "coordinate arrays of different sizes");
  if (x.empty()) return;
  VIGIL_CHECK(x.size() <= static_cast<std::size_t>(std::numeric_limits<int>::max()),
              "too many points for one transform");
  const int n = static_cast<int>(x.size());
  std::vector<int> ok(x.size(), 0);
  const CPLErrorHandlerPusher quiet(CPLQuietErrorHandler);
  ct.Transform(n, x.data(), y.data(), nullptr, ok.data());
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!ok[i] || !std::isfinite(x[i]) || !std::isfinite(y[i])) x[i] = y[i] = kNaN;
  }
}

}  // namespace

void GeoRasterOptions::Validate(const std::string& where) const {
  RequireInRange(tile_px, 1, 8192, where, "tile_px");
  RequireInRange(max_cached_tiles, 1, 1e6, where, "max_cached_tiles");
}

// ---- GeoRaster ----------------------------------------------------------------------------------

struct GeoRaster::Impl {
  struct Tile {
    std::int64_t key = 0;
    int col0 = 0, row0 = 0, cols = 0, rows = 0;
    std::vector<float> values;  // row-major, cols × rows
  };

  std::string path;
  GDALDatasetUniquePtr dataset;
  OGRSpatialReference crs;
  TransformPtr to_wgs84, from_wgs84;
  std::array<double, 6> gt{};  // GDAL geotransform: x = gt0 + col·gt1, y = gt3 + row·gt5
  double inv_gt1 = 1.0, inv_gt5 = 1.0;
  int width = 0, height = 0;

  // Band layout: grey (band 1) or RGB (bands 1–3), optional alpha band, optional per-dataset mask.
  std::vector<int> bands_read;  // GDAL band numbers read per tile: colour bands, then alpha
  int colour_bands = 1;         // 1 or 3
  bool has_alpha = false;
  bool use_mask = false;
  std::vector<double> nodata;    // per colour band
  std::vector<bool> has_nodata;  // per colour band

  // LRU tile cache: front = most recently used.
  int tile_px = 256;
  std::size_t max_tiles = 64;
  std::int64_t tiles_x = 1;
  std::list<Tile> lru;
  std::unordered_map<std::int64_t, std::list<Tile>::iterator> index;
  const Tile* last = nullptr;  // the front tile, to skip the lookup on repeated hits
  std::size_t loaded = 0;
  std::size_t bytes = 0;

  Tile Read(int tile_col, int tile_row) const;
  const Tile& Fetch(int tile_col, int tile_row);
  float Value(int col, int row) {
    const Tile& t = Fetch(col / tile_px, row / tile_px);
    return t.values[static_cast<std::size_t>(row - t.row0) * static_cast<std::size_t>(t.cols) +
                    static_cast<std::size_t>(col - t.col0)];
  }
};

GeoRaster::Impl::Tile GeoRaster::Impl::Read(int tile_col, int tile_row) const {
  Tile tile;
  tile.key = tile_row * tiles_x + tile_col;
  tile.col0 = tile_col * tile_px;
  tile.row0 = tile_row * tile_px;
  tile.cols = std::min(tile_px, width - tile.col0);
  tile.rows = std::min(tile_px, height - tile.row0);
  const std::size_t n = static_cast<std::size_t>(tile.cols) * static_cast<std::size_t>(tile.rows);
  const int band_count = static_cast<int>(bands_read.size());
  // Read as float64 so that any no-data value compares exactly, store as float32.
  std::vector<double> buffer(n * bands_read.size());
  std::vector<int> band_map = bands_read;
  const CPLErrorHandlerPusher quiet(CPLQuietErrorHandler);
  CPLErrorReset();
  auto fail = [&]() {
    std::ostringstream os;
    os << path << ": cannot read pixels [" << tile.col0 << ", " << tile.col0 + tile.cols << ") × ["
       << tile.row0 << ", " << tile.row0 + tile.rows << "): " << GdalMessage("GDAL read error");
    throw InputError(os.str());
  };
  if (dataset->RasterIO(GF_Read, tile.col0, tile.row0, tile.cols, tile.rows, buffer.data(),
                        tile.cols, tile.rows, GDT_Float64, band_count, band_map.data(), 0, 0, 0,
                        nullptr) != CE_None) {
    fail();
  }
  std::vector<unsigned char> mask;
  if (use_mask) {
    mask.resize(n);
    if (dataset->GetRasterBand(1)->GetMaskBand()->RasterIO(
            GF_Read, tile.col0, tile.row0, tile.cols, tile.rows, mask.data(), tile.cols, tile.rows,
            GDT_Byte, 0, 0, nullptr) != CE_None) {
      fail();
    }
  }
  // GDAL keeps every block it decoded in its process-wide cache (up to GDAL_CACHEMAX, 5 % of
  // RAM by default): flying over a large map would grow memory with the area flown, beside this
  // raster's bounded tiles. Dropping this dataset's blocks once its tile is copied keeps the
  // bound ours (bench/map_bench: 104 MB of GDAL cache after a survey of a 100 km² map without).
  dataset->FlushCache(false);
  tile.values.resize(n);
  auto band = [&](int b, std::size_t i) { return buffer[static_cast<std::size_t>(b) * n + i]; };
  auto is_nodata = [&](int b, double v) {
    const std::size_t bi = static_cast<std::size_t>(b);
    return std::isnan(v) || (has_nodata[bi] && v == nodata[bi]);
  };
  for (std::size_t i = 0; i < n; ++i) {
    double value = kNaN;
    bool valid = !(use_mask && mask[i] == 0) && !(has_alpha && band(colour_bands, i) == 0.0);
    for (int b = 0; valid && b < colour_bands; ++b) valid = !is_nodata(b, band(b, i));
    if (valid) {
      value = colour_bands == 1 ? band(0, i)
                                : 0.299 * band(0, i) + 0.587 * band(1, i) + 0.114 * band(2, i);
    }
    tile.values[i] = static_cast<float>(value);
  }
  return tile;
}

const GeoRaster::Impl::Tile& GeoRaster::Impl::Fetch(int tile_col, int tile_row) {
  const std::int64_t key = tile_row * tiles_x + tile_col;
  if (last != nullptr && last->key == key) return *last;
  const auto found = index.find(key);
  if (found != index.end()) {
    lru.splice(lru.begin(), lru, found->second);
  } else {
    Tile tile = Read(tile_col, tile_row);  // may throw: the cache is untouched then
    if (lru.size() >= max_tiles) {
      bytes -= lru.back().values.size() * sizeof(float);
      index.erase(lru.back().key);
      lru.pop_back();
    }
    bytes += tile.values.size() * sizeof(float);
    lru.push_front(std::move(tile));
    index[key] = lru.begin();
    ++loaded;
  }
  last = &lru.front();
  return *last;
}

GeoRaster::GeoRaster(const std::string& path, const GeoRasterOptions& options)
    : impl_(std::make_unique<Impl>()), path_(path) {
  options.Validate("raster");
  RegisterGdalOnce();
  Impl& im = *impl_;
  im.path = path;
  im.tile_px = options.tile_px;
  im.max_tiles = static_cast<std::size_t>(options.max_cached_tiles);

  const CPLErrorHandlerPusher quiet(CPLQuietErrorHandler);
  CPLErrorReset();
  im.dataset.reset(
      GDALDataset::Open(path.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY | GDAL_OF_VERBOSE_ERROR));
  if (!im.dataset) {
    if (!std::filesystem::exists(path)) throw InputError(path + ": raster file not found");
    throw InputError(path + ": GDAL cannot open it as a raster: " + GdalMessage("unknown format"));
  }
  GDALDataset& ds = *im.dataset;
  im.width = width_ = ds.GetRasterXSize();
  im.height = height_ = ds.GetRasterYSize();
  band_count_ = ds.GetRasterCount();
  if (width_ <= 0 || height_ <= 0 || band_count_ <= 0) {
    throw InputError(path + ": the raster is empty (no pixels or no bands)");
  }

  // Georeferencing: a north-up (or south-up) geotransform without rotation.
  const bool has_gt = ds.GetGeoTransform(im.gt.data()) == CE_None;
  const std::array<double, 6> identity = {0.0, 1.0, 0.0, 0.0, 0.0, 1.0};
  if (!has_gt || im.gt == identity) {
    throw InputError(path + ": no georeferencing (the raster has no geotransform)");
  }
  if (im.gt[2] != 0.0 || im.gt[4] != 0.0) {
    std::ostringstream os;
    os << path << ": rotated or sheared geotransform (terms " << im.gt[2] << ", " << im.gt[4]
       << ") is not supported; warp it north-up first (gdalwarp)";
    throw InputError(os.str());
  }
  if (!(std::isfinite(im.gt[0]) && std::isfinite(im.gt[3]) && std::isfinite(im.gt[1]) &&
        std::isfinite(im.gt[5]) && im.gt[1] != 0.0 && im.gt[5] != 0.0)) {
    throw InputError(path + ": invalid geotransform (zero or non-finite pixel size)");
  }
  im.inv_gt1 = 1.0 / im.gt[1];
  im.inv_gt5 = 1.0 / im.gt[5];
  const double x_a = im.gt[0], x_b = im.gt[0] + width_ * im.gt[1];
  const double y_a = im.gt[3], y_b = im.gt[3] + height_ * im.gt[5];
  bounds_ = {std::min(x_a, x_b), std::min(y_a, y_b), std::max(x_a, x_b), std::max(y_a, y_b)};

  // CRS and its transformations to and from WGS-84 (longitude, latitude order).
  const OGRSpatialReference* crs = ds.GetSpatialRef();
  if (crs == nullptr || crs->IsEmpty()) {
    throw InputError(path + ": no coordinate reference system (CRS) in the file");
  }
  im.crs = *crs;
  im.crs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  crs_name_ = im.crs.GetName() != nullptr ? im.crs.GetName() : "unnamed CRS";
  char* wkt = nullptr;
  if (im.crs.exportToWkt(&wkt) == OGRERR_NONE && wkt != nullptr) crs_wkt_ = wkt;
  CPLFree(wkt);
  OGRSpatialReference wgs84;
  wgs84.SetWellKnownGeogCS("WGS84");
  wgs84.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  CPLErrorReset();
  im.to_wgs84.reset(OGRCreateCoordinateTransformation(&im.crs, &wgs84));
  im.from_wgs84.reset(OGRCreateCoordinateTransformation(&wgs84, &im.crs));
  if (!im.to_wgs84 || !im.from_wgs84) {
    throw InputError(path + ": its CRS \"" + crs_name_ +
                     "\" cannot be transformed to WGS-84: " + GdalMessage("no transformation"));
  }
  std::array<double, 1> cx = {0.5 * (bounds_.min_x + bounds_.max_x)};
  std::array<double, 1> cy = {0.5 * (bounds_.min_y + bounds_.max_y)};
  ToLonLat(cx, cy);
  if (!std::isfinite(cx[0]) || !std::isfinite(cy[0])) {
    throw InputError(path + ": the raster's centre cannot be transformed from its CRS \"" +
                     crs_name_ + "\" to WGS-84");
  }

  // Pixel sizes in metres.
  if (im.crs.IsGeographic()) {
    const double rad_per_unit = im.crs.GetAngularUnits(nullptr);
    const double a = im.crs.GetSemiMajor(nullptr);
    pixel_size_y_m_ = std::abs(im.gt[5]) * rad_per_unit * a;
    pixel_size_x_m_ =
        std::abs(im.gt[1]) * rad_per_unit * a * std::cos(cy[0] * std::numbers::pi / 180.0);
  } else {
    const double m_per_unit = im.crs.GetLinearUnits(nullptr);
    pixel_size_x_m_ = std::abs(im.gt[1]) * m_per_unit;
    pixel_size_y_m_ = std::abs(im.gt[5]) * m_per_unit;
  }

  // Band layout.
  auto interp = [&](int b) { return ds.GetRasterBand(b)->GetColorInterpretation(); };
  if (interp(1) == GCI_PaletteIndex) {
    throw InputError(path +
                     ": palette (colour-table) rasters are not supported; expand them "
                     "first (gdal_translate -expand rgba)");
  }
  switch (band_count_) {
    case 1:
      im.colour_bands = 1;
      break;
    case 2:
      if (interp(2) != GCI_AlphaBand) {
        throw InputError(path +
                         ": 2 bands whose second is not alpha; expected 1 (grey or "
                         "elevation), 2 (grey + alpha), 3 (RGB) or 4 (RGBA) bands");
      }
      im.colour_bands = 1;
      im.has_alpha = true;
      break;
    case 3:
      im.colour_bands = 3;
      break;
    case 4:
      im.colour_bands = 3;
      im.has_alpha = true;
      break;
    default:
      throw InputError(path + ": " + std::to_string(band_count_) +
                       " bands; expected 1 (grey or elevation), 2 (grey + alpha), 3 (RGB) or 4 "
                       "(RGBA) bands");
  }
  for (int b = 1; b <= im.colour_bands; ++b) {
    im.bands_read.push_back(b);
    int has = 0;
    const double nd = ds.GetRasterBand(b)->GetNoDataValue(&has);
    im.nodata.push_back(nd);
    im.has_nodata.push_back(has != 0);
  }
  if (im.has_alpha) im.bands_read.push_back(band_count_);
  // A per-dataset mask that is not the alpha band (an internal or .msk mask).
  im.use_mask = ds.GetRasterBand(1)->GetMaskFlags() == GMF_PER_DATASET;
  im.tiles_x = (width_ + im.tile_px - 1) / im.tile_px;
}

GeoRaster::~GeoRaster() = default;
GeoRaster::GeoRaster(GeoRaster&& other) noexcept = default;
GeoRaster& GeoRaster::operator=(GeoRaster&& other) noexcept = default;

double GeoRaster::Pixel(int col, int row) const {
  if (col < 0 || row < 0 || col >= width_ || row >= height_) return kNaN;
  return impl_->Value(col, row);
}

double GeoRaster::Sample(double x_crs, double y_crs) const {
  Impl& im = *impl_;
  const double u = (x_crs - im.gt[0]) * im.inv_gt1;  // pixel coordinates, centres at +½
  const double v = (y_crs - im.gt[3]) * im.inv_gt5;
  if (!(u >= 0.0 && u < width_ && v >= 0.0 && v < height_)) return kNaN;  // also NaN inputs
  const double s = u - 0.5, t = v - 0.5;
  const double s0 = std::floor(s), t0 = std::floor(t);
  const double fx = s - s0, fy = t - t0;
  const int c0 = std::max(static_cast<int>(s0), 0);
  const int r0 = std::max(static_cast<int>(t0), 0);
  const int c1 = std::min(static_cast<int>(s0) + 1, width_ - 1);
  const int r1 = std::min(static_cast<int>(t0) + 1, height_ - 1);
  // Neighbours of zero weight (or the same pixel, at the clamped edge) are not read.
  const bool two_cols = fx > 0.0 && c1 != c0;
  const bool two_rows = fy > 0.0 && r1 != r0;
  auto row_value = [&](int r) {
    const double a = im.Value(c0, r);
    return two_cols ? a + fx * (static_cast<double>(im.Value(c1, r)) - a) : a;
  };
  const double top = row_value(r0);
  if (!two_rows) return top;
  const double bottom = row_value(r1);
  return top + fy * (bottom - top);  // NaN propagates
}

Eigen::Vector2d GeoRaster::PixelToCrs(double col, double row) const {
  const auto& gt = impl_->gt;
  return {gt[0] + col * gt[1], gt[3] + row * gt[5]};
}

Eigen::Vector2d GeoRaster::CrsToPixel(double x_crs, double y_crs) const {
  const Impl& im = *impl_;
  return {(x_crs - im.gt[0]) * im.inv_gt1, (y_crs - im.gt[3]) * im.inv_gt5};
}

void GeoRaster::FromLonLat(std::span<double> x, std::span<double> y) const {
  TransformInPlace(*impl_->from_wgs84, x, y);
}

void GeoRaster::ToLonLat(std::span<double> x, std::span<double> y) const {
  TransformInPlace(*impl_->to_wgs84, x, y);
}

double GeoRaster::pixel_size_crs() const {
  return std::min(std::abs(impl_->gt[1]), std::abs(impl_->gt[5]));
}

std::size_t GeoRaster::tiles_loaded() const { return impl_->loaded; }
std::size_t GeoRaster::tiles_held() const { return impl_->lru.size(); }
std::size_t GeoRaster::bytes_held() const { return impl_->bytes; }

Eigen::AlignedBox2d BoundsInFrame(const GeoRaster& raster, const LocalFrame& frame) {
  const CrsBounds& b = raster.bounds();
  std::vector<double> x, y;
  const int n = kOutlinePointsPerEdge;
  for (int i = 0; i < n; ++i) {
    const double f = static_cast<double>(i) / (n - 1);
    const double xe = b.min_x + f * (b.max_x - b.min_x);
    const double ye = b.min_y + f * (b.max_y - b.min_y);
    x.insert(x.end(), {xe, xe, b.min_x, b.max_x});
    y.insert(y.end(), {b.min_y, b.max_y, ye, ye});
  }
  raster.ToLonLat(x, y);
  Eigen::AlignedBox2d box;  // empty
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (std::isnan(x[i])) continue;
    const Eigen::Vector3d p_N = frame.ToNed({y[i], x[i], frame.origin().h_m});
    box.extend(p_N.head<2>());
  }
  return box;
}

// ---- GeoTiffMap ---------------------------------------------------------------------------------

// A rectangle of patch texels, rows [r0, r1) × columns [c0, c1), with the patch's geometry.
struct GeoTiffMap::Block {
  double centre_x = 0.0, centre_y = 0.0;  // patch centre in N, m
  int rows = 0, cols = 0;                 // patch size
  double m = 1.0;                         // m per texel
  double z_N = 0.0;                       // height of the points placed in N
  int k = 1;                              // sub-samples per texel side
  int r0 = 0, r1 = 0, c0 = 0, c1 = 0;

  double X(double r) const { return centre_x + (0.5 * (rows - 1) - r) * m; }
  double Y(double c) const { return centre_y + (c - 0.5 * (cols - 1)) * m; }
  // Sub-sample offset within a texel, m (north for rows, east for columns).
  double Offset(int i) const { return ((i + 0.5) / k - 0.5) * m; }
};

GeoTiffMap::GeoTiffMap(const std::string& orthophoto_path, const std::string& dem_path,
                       const GeodeticPoint& origin, double ground_height_m,
                       double ground_height_sigma_m, const GeoRasterOptions& raster_options)
    : orthophoto_(orthophoto_path, raster_options),
      dem_(dem_path.empty() ? nullptr : std::make_unique<GeoRaster>(dem_path, raster_options)),
      frame_(origin),
      ground_height_m_(ground_height_m),
      ground_height_sigma_m_(ground_height_sigma_m) {
  RequireFinite(ground_height_m, "map", "ground_height_m");
  RequireNonNegative(ground_height_sigma_m, "map", "ground_height_sigma_m");
  bounds_N_ = BoundsInFrame(orthophoto_, frame_);
}

GeoTiffMap::~GeoTiffMap() = default;

std::string GeoTiffMap::description() const {
  std::string d = "geotiff: " + orthophoto_.path();
  if (dem_) d += " + dem " + dem_->path();
  return d;
}

GeodeticPoint GeoTiffMap::CentreOf(const GeoRaster& raster, double h_m) {
  const CrsBounds& b = raster.bounds();
  std::array<double, 1> x = {0.5 * (b.min_x + b.max_x)};
  std::array<double, 1> y = {0.5 * (b.min_y + b.max_y)};
  raster.ToLonLat(x, y);
  if (std::isnan(x[0])) {
    throw InputError(raster.path() + ": the raster's centre cannot be transformed to WGS-84");
  }
  return {y[0], x[0], h_m};
}

double GeoTiffMap::GroundHeight(double x_N, double y_N) const {
  if (!std::isfinite(x_N) || !std::isfinite(y_N)) return kNaN;
  if (!dem_) {
    const GeodeticPoint g = frame_.ToGeodetic({x_N, y_N, -ground_height_m_});
    std::array<double, 1> x = {g.lon_deg}, y = {g.lat_deg};
    orthophoto_.FromLonLat(x, y);
    const CrsBounds& b = orthophoto_.bounds();
    const bool inside = x[0] >= b.min_x && x[0] < b.max_x && y[0] >= b.min_y && y[0] < b.max_y;
    return inside ? ground_height_m_ : kNaN;
  }
  // The ground point (x_N, y_N, z_N) has the model's height at its own latitude and longitude;
  // z_N enters its latitude and longitude only through the tilt d/R of N's down axis, so two
  // fixed-point steps from z_N = 0 converge to well below a millimetre.
  double z_N = 0.0;
  for (int step = 0; step < 2; ++step) {
    GeodeticPoint g = frame_.ToGeodetic({x_N, y_N, z_N});
    std::array<double, 1> x = {g.lon_deg}, y = {g.lat_deg};
    dem_->FromLonLat(x, y);
    const double h = dem_->Sample(x[0], y[0]);
    if (std::isnan(h)) return kNaN;
    g.h_m = h;
    z_N = frame_.ToNed(g).z();
  }
  return -z_N;
}

cv::Mat GeoTiffMap::Patch(const Eigen::Vector2d& centre_N, int rows, int cols,
                          double m_per_px) const {
  VIGIL_CHECK(rows > 0 && cols > 0, "GeoTiffMap::Patch needs a positive size");
  VIGIL_CHECK(std::isfinite(m_per_px) && m_per_px > 0.0,
              "GeoTiffMap::Patch needs a positive texel size");
  cv::Mat out(rows, cols, CV_32F);
  if (!centre_N.allFinite()) {
    out.setTo(std::numeric_limits<float>::quiet_NaN());
    return out;
  }
  Block block;
  block.centre_x = centre_N.x();
  block.centre_y = centre_N.y();
  block.rows = rows;
  block.cols = cols;
  block.m = m_per_px;
  const double h = GroundHeight(centre_N.x(), centre_N.y());
  block.z_N = -(std::isfinite(h) ? h : ground_height_m_);
  const double ratio = m_per_px / orthophoto_.pixel_size_m();
  block.k = std::clamp(static_cast<int>(std::ceil(ratio - 1e-9)), 1, kMaxSubSamples);
  block.r1 = rows;
  block.c1 = cols;
  FillBlock(out, block, 0);
  return out;
}

void GeoTiffMap::FillBlock(cv::Mat& out, const Block& block, int depth) const {
  const int n_rows = block.r1 - block.r0, n_cols = block.c1 - block.c0;
  if ((n_rows <= kMinAffineBlock && n_cols <= kMinAffineBlock) || depth >= kMaxSplitDepth) {
    FillExact(out, block);
    return;
  }
  // 3×3 control points over the block's footprint, transformed exactly.
  const double half = 0.5 * block.m;
  const double x_hi = block.X(block.r0) + half, x_lo = block.X(block.r1 - 1) - half;
  const double y_lo = block.Y(block.c0) - half, y_hi = block.Y(block.c1 - 1) + half;
  const double xm = 0.5 * (x_lo + x_hi), ym = 0.5 * (y_lo + y_hi);
  const double hx = 0.5 * (x_hi - x_lo), hy = 0.5 * (y_hi - y_lo);
  std::array<double, 9> dx{}, dy{}, X{}, Y{};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      const int p = 3 * i + j;
      dx[p] = (i - 1) * hx;
      dy[p] = (j - 1) * hy;
      const GeodeticPoint g = frame_.ToGeodetic({xm + dx[p], ym + dy[p], block.z_N});
      X[p] = g.lon_deg;
      Y[p] = g.lat_deg;
    }
  }
  orthophoto_.FromLonLat(X, Y);
  bool all_valid = true;
  for (int p = 0; p < 9; ++p) all_valid = all_valid && !std::isnan(X[p]);
  // Least squares affine fit X ≈ a0 + ax·dx + ay·dy: on the symmetric 3×3 grid the normal
  // equations are diagonal (Σdx = Σdy = Σdx·dy = 0, Σdx² = 6hx², Σdy² = 6hy²).
  double X0 = 0.0, Xx = 0.0, Xy = 0.0, Y0 = 0.0, Yx = 0.0, Yy = 0.0, residual = 0.0;
  if (all_valid) {
    for (int p = 0; p < 9; ++p) {
      X0 += X[p] / 9.0;
      Y0 += Y[p] / 9.0;
      Xx += dx[p] * X[p] / (6.0 * hx * hx);
      Yx += dx[p] * Y[p] / (6.0 * hx * hx);
      Xy += dy[p] * X[p] / (6.0 * hy * hy);
      Yy += dy[p] * Y[p] / (6.0 * hy * hy);
    }
    for (int p = 0; p < 9; ++p) {
      residual = std::max(residual, std::hypot(X0 + Xx * dx[p] + Xy * dy[p] - X[p],
                                               Y0 + Yx * dx[p] + Yy * dy[p] - Y[p]));
    }
  }
  if (!all_valid || residual > kAffineTolerancePx * orthophoto_.pixel_size_crs()) {
    // Split in halves along each side longer than one texel.
    const int rm = n_rows > 1 ? block.r0 + n_rows / 2 : block.r1;
    const int cm = n_cols > 1 ? block.c0 + n_cols / 2 : block.c1;
    for (const auto& [ra, rb] : {std::pair{block.r0, rm}, std::pair{rm, block.r1}}) {
      for (const auto& [ca, cb] : {std::pair{block.c0, cm}, std::pair{cm, block.c1}}) {
        if (ra >= rb || ca >= cb) continue;
        Block sub = block;
        sub.r0 = ra, sub.r1 = rb, sub.c0 = ca, sub.c1 = cb;
        FillBlock(out, sub, depth + 1);
      }
    }
    return;
  }
  // Far from the raster (by more than a pixel and the fit's residual): no data.
  const CrsBounds& b = orthophoto_.bounds();
  const double margin = orthophoto_.pixel_size_crs() + residual;
  const auto [x_min, x_max] = std::minmax_element(X.begin(), X.end());
  const auto [y_min, y_max] = std::minmax_element(Y.begin(), Y.end());
  if (*x_max < b.min_x - margin || *x_min > b.max_x + margin || *y_max < b.min_y - margin ||
      *y_min > b.max_y + margin) {
    for (int r = block.r0; r < block.r1; ++r) {
      float* row = out.ptr<float>(r);
      std::fill(row + block.c0, row + block.c1, std::numeric_limits<float>::quiet_NaN());
    }
    return;
  }
  // Sub-sample offsets in the CRS.
  const int k = block.k;
  std::array<double, kMaxSubSamples * kMaxSubSamples> off_X{}, off_Y{};
  for (int i = 0; i < k; ++i) {
    for (int j = 0; j < k; ++j) {
      const double ox = -block.Offset(i), oy = block.Offset(j);  // sub-rows run south
      off_X[static_cast<std::size_t>(k * i + j)] = Xx * ox + Xy * oy;
      off_Y[static_cast<std::size_t>(k * i + j)] = Yx * ox + Yy * oy;
    }
  }
  const double inv_k2 = 1.0 / (k * k);
  for (int r = block.r0; r < block.r1; ++r) {
    float* row = out.ptr<float>(r);
    const double ddx = block.X(r) - xm;
    for (int c = block.c0; c < block.c1; ++c) {
      const double ddy = block.Y(c) - ym;
      const double Xc = X0 + Xx * ddx + Xy * ddy;
      const double Yc = Y0 + Yx * ddx + Yy * ddy;
      double sum = 0.0;
      for (int s = 0; s < k * k; ++s) {
        sum += orthophoto_.Sample(Xc + off_X[static_cast<std::size_t>(s)],
                                  Yc + off_Y[static_cast<std::size_t>(s)]);
      }
      row[c] = static_cast<float>(sum * inv_k2);  // NaN when any sub-sample is NaN
    }
  }
}

void GeoTiffMap::FillExact(cv::Mat& out, const Block& block) const {
  const int k = block.k;
  std::vector<double> X, Y;
  const std::size_t n = static_cast<std::size_t>(block.r1 - block.r0) *
                        static_cast<std::size_t>(block.c1 - block.c0) *
                        static_cast<std::size_t>(k * k);
  X.reserve(n);
  Y.reserve(n);
  for (int r = block.r0; r < block.r1; ++r) {
    for (int c = block.c0; c < block.c1; ++c) {
      for (int i = 0; i < k; ++i) {
        for (int j = 0; j < k; ++j) {
          const GeodeticPoint g = frame_.ToGeodetic(
              {block.X(r) - block.Offset(i), block.Y(c) + block.Offset(j), block.z_N});
          X.push_back(g.lon_deg);
          Y.push_back(g.lat_deg);
        }
      }
    }
  }
  orthophoto_.FromLonLat(X, Y);
  std::size_t p = 0;
  const double inv_k2 = 1.0 / (k * k);
  for (int r = block.r0; r < block.r1; ++r) {
    float* row = out.ptr<float>(r);
    for (int c = block.c0; c < block.c1; ++c) {
      double sum = 0.0;
      for (int s = 0; s < k * k; ++s, ++p) sum += orthophoto_.Sample(X[p], Y[p]);
      row[c] = static_cast<float>(sum * inv_k2);
    }
  }
}

}  // namespace vigil
