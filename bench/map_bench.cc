// Cost of map matching (issue 13: per match ≤ 20 ms CPU; map memory bounded for a 100 km² map),
// one core.
//
// BM_Match*: MapMatcher::Match (default MapMatcherOptions) of one 640×480 nadir image rendered
// 150 m above a procedural world, with a prior 5 m off, on the identical map (TextureMap without
// degradation) and on the degraded one (MapDegradationOptions{}), with a position σ of 10 m (search
// ±30 m) and 100 m (±300 m), one OpenCV thread. Time per match in ms; counters: accepted, peak,
// search_half_m, template_px and the fix's error fix_err_m.
//
// BM_GeoTiffFlight: a synthetic 10 km × 10 km orthophoto at 1 m/px (10000×10000 px, one Byte band,
// 256×256 DEFLATE tiles, EPSG:21781 Swiss grid around (780 000, 185 000)) is written once with
// GDAL's GTiff driver to <temp dir>/vigil_map_bench_100km2.tif and reused by later runs (delete it
// to rebuild). A GeoTiffMap over it serves the 200 m × 200 m patches at 1 m/px that the matcher
// asks for, every 50 m along a straight east-west line across the map and along its diagonal.
// Counters: patch_ms (mean wall time per Patch), the peak tiles and bytes held by the
// orthophoto's tile cache against the raster's size (raster_MB, held_ratio), GDAL's own block
// cache after the flight (gdal_cache_MB), and the growth of the process's peak resident memory
// (VmHWM of /proc/self/status, reset before the map is opened) over opening the map and flying.
// The point: memory is bounded by GeoRasterOptions::max_cached_tiles (64 × 256² × 4 B = 16 MB),
// not by the map's size. BM_GeoTiffSurvey flies the whole map (lawnmower, 2601 patches): GDAL's
// global block cache (gdal_cache_MB) would keep every block it decoded, up to GDAL_CACHEMAX
// (default 5 % of RAM), had GeoRaster not flushed its dataset's blocks after each tile read.
//
// Run: ninja -C build bench/map_bench && build/bench/map_bench
// (~10 s; the first run also writes the GeoTIFF, 100 MB of pixels deflated to ~14 MB on disk, in
// about a second: the write_s counter, 0 when the file was already there).
#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <benchmark/benchmark.h>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <gdal_priv.h>
#include <malloc.h>
#include <memory>
#include <ogr_spatialref.h>
#include <opencv2/core/utility.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "vigil/estimator/map_update.h"
#include "vigil/map/geotiff_map.h"
#include "vigil/map/map_matcher.h"
#include "vigil/map/texture_map.h"
#include "vigil/render/renderer.h"

namespace vigil {
namespace {

// ---- Matcher cost per match -----------------------------------------------------------------

struct Scene {
  Scene()
      : texture(std::make_shared<GroundTexture>(ProceduralTexture(1024, 0.25, 11), 0.25,
                                                "procedural: seed 11")),
        renderer(RenderOptions{}, Camera(CameraOptions{}), texture) {
    BodyPose pose;  // identity attitude: the nadir camera looks straight down
    pose.p_NB = Eigen::Vector3d(0.0, 0.0, -150.0);
    image = renderer.RenderSensor(0, {pose});
  }
  std::shared_ptr<const GroundTexture> texture;
  GroundRenderer renderer;
  cv::Mat image;
};

const Scene& TheScene() {
  static const Scene scene;
  return scene;
}

// Registered first, so that the figures do not depend on what ran before: the ±300 m searches
// allocate a few MB per match, which glibc maps fresh (and page-faults, ~25 ms) every time unless
// earlier large frees have raised its mmap and trim thresholds (as the GeoTIFF flights do: run
// after them, or with GLIBC_TUNABLES=glibc.malloc.mmap_threshold=33554432, they take about half).
void RunMatch(benchmark::State& state, bool degraded, double sigma_p) {
  cv::setNumThreads(1);  // one core (cv::matchTemplate would use a thread pool)
  const Scene& s = TheScene();
  const MapDegradationOptions degradation;
  auto map = std::make_shared<TextureMap>(s.texture, &s.renderer.world(),
                                          degraded ? &degradation : nullptr);
  const MapMatcher matcher(MapMatcherOptions{}, Camera(CameraOptions{}), map);
  EstimateSample prior;
  prior.p_NB = Eigen::Vector3d(3.0, -4.0, -150.0);  // 5 m off the truth (0, 0, -150)
  prior.P_p = Eigen::Matrix3d::Identity() * sigma_p * sigma_p;
  prior.P_theta = Eigen::Matrix3d::Identity() * 0.005 * 0.005;  // 0.75 m on the ground
  MapMatch m;
  for (auto _ : state) {
    m = matcher.Match(s.image, 0, prior);
    benchmark::DoNotOptimize(m.peak);
  }
  state.counters["accepted"] = m.accepted() ? 1.0 : 0.0;
  state.counters["peak"] = m.peak;
  state.counters["search_half_m"] = m.search_half_m;
  state.counters["template_px"] = m.template_px;
  if (m.accepted()) {  // against the ground point the true pose sees along the fix's ray
    NominalState truth;
    truth.p_NB = Eigen::Vector3d(0.0, 0.0, -150.0);
    if (const auto seen = PredictMapFix(truth, m.fix)) {
      state.counters["fix_err_m"] = (m.fix.ground_N.head<2>() - seen->g_xy).norm();
    }
  }
  state.SetLabel(m.accepted() ? map->description()
                              : std::string("refused: ") + ToString(m.refusal));
}

void BM_MatchIdentical10m(benchmark::State& state) { RunMatch(state, false, 10.0); }
void BM_MatchIdentical100m(benchmark::State& state) { RunMatch(state, false, 100.0); }
void BM_MatchDegraded10m(benchmark::State& state) { RunMatch(state, true, 10.0); }
void BM_MatchDegraded100m(benchmark::State& state) { RunMatch(state, true, 100.0); }
BENCHMARK(BM_MatchIdentical10m)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_MatchIdentical100m)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_MatchDegraded10m)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_MatchDegraded100m)->Unit(benchmark::kMillisecond);

// ---- The 100 km² orthophoto -----------------------------------------------------------------

constexpr int kRasterPx = 10000;  // 10 km at 1 m/px
constexpr int kBlockPx = 256;
constexpr double kPixelM = 1.0;
constexpr double kWestE = 775000.0;   // Swiss grid (CH1903 / LV03) easting of the west edge, m
constexpr double kNorthN = 190000.0;  // northing of the north edge: centre (780 000, 185 000)

std::uint64_t Mix(std::uint64_t x) {  // splitmix64 finaliser
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// The texture: one hashed grey level per 4×4 px cell.
unsigned char Texel(int col, int row) {
  const auto cell =
      (static_cast<std::uint64_t>(row / 4) << 32) | static_cast<std::uint64_t>(col / 4);
  return static_cast<unsigned char>(Mix(cell) >> 56);
}

bool UsableRaster(const std::string& path) {
  if (!std::filesystem::exists(path)) return false;
  GDALDatasetUniquePtr ds(GDALDataset::Open(path.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY));
  return ds && ds->GetRasterXSize() == kRasterPx && ds->GetRasterYSize() == kRasterPx &&
         ds->GetRasterCount() == 1;
}

// Writes the orthophoto block by block (WriteBlock goes to the file, not to GDAL's block cache, so
// the writer holds one block) to a temporary name, renamed when complete.
void WriteRaster(const std::string& path) {
  GDALDriver* driver = GetGDALDriverManager()->GetDriverByName("GTiff");
  if (driver == nullptr) throw std::runtime_error("GDAL has no GTiff driver");
  const std::string partial = path + ".partial";
  const std::string block = std::to_string(kBlockPx);
  char** creation = nullptr;
  creation = CSLSetNameValue(creation, "TILED", "YES");
  creation = CSLSetNameValue(creation, "BLOCKXSIZE", block.c_str());
  creation = CSLSetNameValue(creation, "BLOCKYSIZE", block.c_str());
  creation = CSLSetNameValue(creation, "COMPRESS", "DEFLATE");
  GDALDatasetUniquePtr ds(
      driver->Create(partial.c_str(), kRasterPx, kRasterPx, 1, GDT_Byte, creation));
  CSLDestroy(creation);
  if (!ds) throw std::runtime_error("GDAL cannot create " + partial);
  std::array<double, 6> gt = {kWestE, kPixelM, 0.0, kNorthN, 0.0, -kPixelM};
  OGRSpatialReference srs;
  if (ds->SetGeoTransform(gt.data()) != CE_None || srs.importFromEPSG(21781) != OGRERR_NONE ||
      ds->SetSpatialRef(&srs) != CE_None) {
    throw std::runtime_error("cannot georeference " + partial);
  }
  GDALRasterBand* band = ds->GetRasterBand(1);
  std::vector<unsigned char> buffer(static_cast<std::size_t>(kBlockPx) * kBlockPx);
  const int blocks = (kRasterPx + kBlockPx - 1) / kBlockPx;
  for (int by = 0; by < blocks; ++by) {
    for (int bx = 0; bx < blocks; ++bx) {
      // Edge blocks are written whole; GDAL ignores what lies outside the raster.
      for (int r = 0; r < kBlockPx; ++r) {
        for (int c = 0; c < kBlockPx; ++c) {
          buffer[static_cast<std::size_t>(r) * kBlockPx + static_cast<std::size_t>(c)] =
              Texel(bx * kBlockPx + c, by * kBlockPx + r);
        }
      }
      if (band->WriteBlock(bx, by, buffer.data()) != CE_None) {
        throw std::runtime_error("cannot write block of " + partial);
      }
    }
  }
  CPLErrorReset();
  ds.reset();  // closes the file: writes the last blocks and the tile index
  if (CPLGetLastErrorType() >= CE_Failure) throw std::runtime_error("cannot close " + partial);
  std::filesystem::rename(partial, path);
}

struct Raster {
  std::string path;
  double write_s = 0.0;  // 0 when the file was already there
};

// The orthophoto's path, written on first use (and when missing or not the expected raster).
const Raster& TheRaster() {
  static const Raster raster = [] {
    GDALAllRegister();
    Raster r;
    r.path = (std::filesystem::temp_directory_path() / "vigil_map_bench_100km2.tif").string();
    if (!UsableRaster(r.path)) {
      const auto t0 = std::chrono::steady_clock::now();
      WriteRaster(r.path);
      r.write_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    }
    return r;
  }();
  return raster;
}

// A field of /proc/self/status, kB (0 when absent).
double StatusKb(const std::string& field) {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(field + ":", 0) == 0) return std::stod(line.substr(field.size() + 1));
  }
  return 0.0;
}

// Returns freed heap to the system (so that an earlier benchmark's freed memory neither counts in
// the baseline nor hides growth by being reused) and resets the peak resident size to the current
// one (Linux ≥ 4.0); false when the reset is not allowed.
bool ResetPeakRss() {
  malloc_trim(0);
  std::ofstream out("/proc/self/clear_refs");
  out << "5";
  out.flush();
  return static_cast<bool>(out);
}

// The patch centres of a flight over the map's N box, a half patch in from its edges. The box is
// turned against the Swiss grid by the meridian convergence (~1.7° here), so that patches near
// its corners graze the raster's edge (nan_share counts the texels off the raster).
std::vector<Eigen::Vector2d> FlightCentres(const GeoTiffMap& map, bool survey, int patch_px) {
  const Eigen::Vector2d inset(0.5 * patch_px, 0.5 * patch_px);
  const Eigen::Vector2d lo = map.bounds_N().min() + inset, hi = map.bounds_N().max() - inset;
  std::vector<Eigen::Vector2d> centres;
  auto line = [&](const Eigen::Vector2d& a, const Eigen::Vector2d& b, double step_m) {
    const double length = (b - a).norm();
    const int n = static_cast<int>(std::floor(length / step_m));
    for (int i = 0; i <= n; ++i) centres.push_back(a + (b - a) * (i * step_m / length));
  };
  if (!survey) {
    const double x_mid = 0.5 * (lo.x() + hi.x());
    line({x_mid, lo.y()}, {x_mid, hi.y()}, 50.0);  // west → east, ~10 km
    line(lo, hi, 50.0);                            // south-west → north-east, ~14 km
  } else {
    // Lawnmower: east-west lines one patch apart, a patch every patch side: every pixel once.
    for (double x = lo.x(); x <= hi.x(); x += patch_px) line({x, lo.y()}, {x, hi.y()}, patch_px);
  }
  return centres;
}

// survey = false: the two lines of the file comment; true: the whole map, to show what grows with
// the area flown rather than with the map's size.
void RunFlight(benchmark::State& state, bool survey) {
  cv::setNumThreads(1);  // one core
  const Raster& raster = TheRaster();
  constexpr int kPatchPx = 200;  // the matcher's search patch at 1 m/px
  const bool reset = ResetPeakRss();
  const double hwm_before_kb = StatusKb("VmHWM");
  const double rss_before_kb = StatusKb("VmRSS");

  const GeodeticPoint origin = GeoTiffMap::CentreOf(GeoRaster(raster.path));
  const GeoTiffMap map(raster.path, "", origin, 0.0, 1.0);
  const std::vector<Eigen::Vector2d> centres = FlightCentres(map, survey, kPatchPx);
  std::size_t peak_tiles = 0, peak_bytes = 0;
  double patch_s = 0.0;
  std::int64_t patches = 0, nan_texels = 0;
  for (auto _ : state) {
    for (const Eigen::Vector2d& c : centres) {
      const auto t0 = std::chrono::steady_clock::now();
      cv::Mat patch = map.Patch(c, kPatchPx, kPatchPx, 1.0);
      patch_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      benchmark::DoNotOptimize(patch.data);
      ++patches;
      nan_texels += cv::countNonZero(patch != patch);
      peak_tiles = std::max(peak_tiles, map.orthophoto().tiles_held());
      peak_bytes = std::max(peak_bytes, map.orthophoto().bytes_held());
    }
  }
  const double raster_bytes = static_cast<double>(kRasterPx) * kRasterPx;  // one Byte band
  const double kb_to_mb = 1024.0 / 1e6;                                    // MB = 10^6 B throughout
  state.counters["patches"] = static_cast<double>(patches);
  state.counters["patch_ms"] = 1e3 * patch_s / static_cast<double>(patches);
  state.counters["nan_share"] =
      static_cast<double>(nan_texels) / (static_cast<double>(patches) * kPatchPx * kPatchPx);
  state.counters["tiles_loaded"] = static_cast<double>(map.orthophoto().tiles_loaded());
  state.counters["peak_tiles_held"] = static_cast<double>(peak_tiles);
  state.counters["peak_held_MB"] = static_cast<double>(peak_bytes) / 1e6;
  state.counters["raster_MB"] = raster_bytes / 1e6;
  state.counters["held_ratio"] = static_cast<double>(peak_bytes) / raster_bytes;
  // GDAL's global block cache keeps the file's (Byte) blocks it decoded, up to GDAL_CACHEMAX.
  state.counters["gdal_cache_MB"] = static_cast<double>(GDALGetCacheUsed64()) / 1e6;
  state.counters["gdal_cachemax_MB"] = static_cast<double>(GDALGetCacheMax64()) / 1e6;
  state.counters["rss_before_MB"] = rss_before_kb * kb_to_mb;
  state.counters["peak_rss_growth_MB"] = (StatusKb("VmHWM") - hwm_before_kb) * kb_to_mb;
  state.counters["write_s"] = raster.write_s;
  state.SetLabel(reset ? "VmHWM reset before the flight" : "VmHWM NOT reset (clear_refs refused)");
}

void BM_GeoTiffFlight(benchmark::State& state) { RunFlight(state, false); }
void BM_GeoTiffSurvey(benchmark::State& state) { RunFlight(state, true); }
BENCHMARK(BM_GeoTiffFlight)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_GeoTiffSurvey)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace
}  // namespace vigil

BENCHMARK_MAIN();
