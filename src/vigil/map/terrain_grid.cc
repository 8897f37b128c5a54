#include "vigil/map/terrain_grid.h"

#include <cmath>
#include <filesystem>
#include <sstream>
#include <utility>
#include <vector>

#include "vigil/core/error.h"
#include "vigil/map/geotiff_map.h"

namespace vigil {
namespace {

constexpr int kMaxSide_px = 4096;

}  // namespace

HeightGrid LoadTerrainGrid(const std::string& path, double start_north_m, double start_east_m) {
  const GeoRaster raster(path);
  const std::string name = "'" + path + "'";
  if (raster.band_count() != 1) {
    throw InputError(name + ": an elevation model has one band, this raster has " +
                     std::to_string(raster.band_count()));
  }
  const double sx = raster.pixel_size_x_m(), sy = raster.pixel_size_y_m();
  if (std::abs(raster.pixel_size_crs() - raster.pixel_size_m()) > 1e-6 * raster.pixel_size_m()) {
    throw InputError(name + ": the simulated relief needs a projected CRS in metres; " +
                     raster.crs_name() + " is not (reproject it, e.g. gdalwarp -t_srs)");
  }
  if (std::abs(sx - sy) > 1e-6 * std::max(sx, sy)) {
    std::ostringstream os;
    os << name << ": the simulated relief needs square pixels, these are " << sx << " × " << sy
       << " m (resample it, e.g. gdalwarp -tr)";
    throw InputError(os.str());
  }
  const int W = raster.width(), H = raster.height();
  if (W > kMaxSide_px || H > kMaxSide_px) {
    throw InputError(name + ": " + std::to_string(W) + "×" + std::to_string(H) +
                     " px is more than the simulated world holds in memory (" +
                     std::to_string(kMaxSide_px) + " px a side); crop or resample it");
  }
  // Node (r, c) is pixel centre (c + ½, r + ½), laid north-up: rows run south, columns east,
  // whichever way the file stores them.
  const Eigen::Vector2d p00 = raster.PixelToCrs(0.5, 0.5);
  const Eigen::Vector2d p11 = raster.PixelToCrs(W - 0.5, H - 0.5);
  const bool flip_rows = p11.y() > p00.y();  // row 0 is the south edge
  const bool flip_cols = p11.x() < p00.x();  // column 0 is the east edge
  std::vector<float> h(static_cast<std::size_t>(W) * static_cast<std::size_t>(H));
  for (int r = 0; r < H; ++r) {
    for (int c = 0; c < W; ++c) {
      h[static_cast<std::size_t>(r) * W + c] =
          static_cast<float>(raster.Pixel(flip_cols ? W - 1 - c : c, flip_rows ? H - 1 - r : r));
    }
  }
  const double north_edge = std::max(p00.y(), p11.y());  // northing of node row 0
  const double west_edge = std::min(p00.x(), p11.x());   // easting of node column 0
  const CrsBounds& b = raster.bounds();
  const double start_n = 0.5 * (b.min_y + b.max_y) + start_north_m;
  const double start_e = 0.5 * (b.min_x + b.max_x) + start_east_m;
  const double half_n = 0.5 * (H - 1) * sy, half_e = 0.5 * (W - 1) * sx;
  if (std::abs(start_north_m) > half_n || std::abs(start_east_m) > half_e) {
    std::ostringstream os;
    os << "sim.terrain.start_north_m / start_east_m: the start (" << start_north_m << ", "
       << start_east_m << ") m from the centre of " << name << " lies outside it (±" << half_n
       << " m north, ±" << half_e << " m east)";
    throw InputError(os.str());
  }
  HeightGrid raw(H, W, sx, north_edge - start_n, west_edge - start_e, std::move(h),
                 "sim.terrain.dem " + name);
  // Heights relative to the ground at the start.
  const double h0 = raw.Height(0.0, 0.0);
  std::vector<float> rel(static_cast<std::size_t>(W) * static_cast<std::size_t>(H));
  for (int r = 0; r < H; ++r) {
    for (int c = 0; c < W; ++c)
      rel[static_cast<std::size_t>(r) * W + c] = static_cast<float>(raw.Node(r, c) - h0);
  }
  return HeightGrid(H, W, sx, raw.north_m(), raw.west_m(), std::move(rel),
                    "sim.terrain.dem " + name);
}

void LoadTerrain(Config& config, const std::string& root) {
  SimTerrainOptions& t = config.sim.terrain;
  if (t.dem.empty()) return;
  if (const std::filesystem::path dem(t.dem);
      !root.empty() && dem.is_relative() && !std::filesystem::exists(dem)) {
    const std::filesystem::path beside_root = std::filesystem::path(root) / dem;
    if (std::filesystem::exists(beside_root)) t.dem = beside_root.lexically_normal().string();
  }
  if (config.images.render.terrain.relief_m > 0.0) {
    throw InputError(
        "images.render.terrain.relief_m: the ground is the elevation model sim.terrain.dem; set "
        "the procedural relief to 0 or remove the model");
  }
  std::shared_ptr<const HeightGrid> grid;
  try {
    grid =
        std::make_shared<const HeightGrid>(LoadTerrainGrid(t.dem, t.start_north_m, t.start_east_m));
  } catch (const InputError& e) {
    const std::string what = e.what();
    if (what.rfind("sim.terrain.", 0) == 0) throw;  // already names its key
    throw InputError("sim.terrain.dem: " + what);
  }
  t.grid = grid;
  config.images.render.terrain.grid = std::move(grid);
}

}  // namespace vigil
