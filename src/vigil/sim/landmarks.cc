#include "vigil/sim/landmarks.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <memory>

#include "vigil/core/error.h"
#include "vigil/core/random.h"
#include "vigil/core/units.h"
#include "vigil/core/validate.h"

namespace vigil {
namespace {

constexpr double kCellM = 50.0;  // landmark grid cell; a cell's landmarks derive from its index
constexpr int kMaxPerCell = 1 << 12;

std::uint64_t Mix(std::uint64_t x) {
  // splitmix64 finaliser: decorrelates neighbouring cell indices into independent seeds.
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

/// A landmark in the image: its id and true pixel.
struct Seen {
  std::uint64_t id = 0;
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();
};

/// The features a frame reports: every visible tracked one (at most `cap`), then new ones into
/// the cells of an 8 × 6 image grid with the fewest features, in a seeded pseudo-random order
/// inside a cell. Written to `out` as the tracked ones in id order, then the new ones in the order
/// chosen; `tracked` holds the previous frame's ids in increasing order.
void SelectTracks(const std::vector<Seen>& visible, const std::vector<std::uint64_t>& tracked,
                  int cap, int width, int height, std::uint64_t seed, std::vector<Seen>& out) {
  constexpr int kCols = 8;
  constexpr int kRows = 6;
  auto cell = [&](const Eigen::Vector2d& uv) {
    const int c = std::clamp(static_cast<int>((uv.x() + 0.5) * kCols / width), 0, kCols - 1);
    const int r = std::clamp(static_cast<int>((uv.y() + 0.5) * kRows / height), 0, kRows - 1);
    return r * kCols + c;
  };
  out.clear();
  std::array<int, kCols * kRows> count{};
  std::array<std::vector<std::pair<std::uint64_t, Seen>>, kCols * kRows> fresh;
  for (const Seen& s : visible) {
    if (std::binary_search(tracked.begin(), tracked.end(), s.id)) {
      out.push_back(s);
      ++count[cell(s.uv)];
    } else {
      fresh[cell(s.uv)].emplace_back(Mix(seed ^ Mix(s.id)), s);
    }
  }
  std::sort(out.begin(), out.end(), [](const Seen& a, const Seen& b) { return a.id < b.id; });
  if (static_cast<int>(out.size()) >= cap) {
    out.resize(cap);
    return;
  }
  std::array<std::size_t, kCols * kRows> next{};
  for (auto& f : fresh) {
    std::sort(f.begin(), f.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  }
  while (static_cast<int>(out.size()) < cap) {
    int best = -1;
    for (int b = 0; b < kCols * kRows; ++b) {
      if (next[b] < fresh[b].size() && (best < 0 || count[b] < count[best])) best = b;
    }
    if (best < 0) break;
    out.push_back(fresh[best][next[best]++].second);
    ++count[best];
  }
}

// Cell (i, j) → 42-bit key (21 bits each, ±1M cells of 50 m: ±52 000 km); a landmark id is the
// key shifted by 12 bits plus its index in the cell, so ids are unique and decode to their cell.
constexpr std::int64_t kCellOffset = 1LL << 20;
std::uint64_t CellKey(std::int64_t i, std::int64_t j) {
  VIGIL_CHECK(std::abs(i) < kCellOffset && std::abs(j) < kCellOffset,
              "landmark cell outside ±52 000 km");
  return (static_cast<std::uint64_t>(i + kCellOffset) << 21) |
         static_cast<std::uint64_t>(j + kCellOffset);
}

struct Landmark {
  std::uint64_t id;
  Eigen::Vector3d p_NF;
};

class LandmarkField {
 public:
  LandmarkField(const CameraSimOptions& o, std::uint64_t seed,
                std::shared_ptr<const HeightGrid> ground)
      : o_(o), seed_(seed), ground_(std::move(ground)) {}

  const std::vector<Landmark>& Cell(std::int64_t i, std::int64_t j) {
    const std::uint64_t key = CellKey(i, j);
    auto it = cells_.find(key);
    if (it != cells_.end()) {
      it->second.used = epoch_;
      return it->second.landmarks;
    }
    Rng rng(Mix(seed_ ^ Mix(key)));
    // Count: Poisson by inversion around the mean density × area (capped for safety).
    const double mean = o_.landmark_density_per_m2 * kCellM * kCellM;
    int n = 0;
    double p = std::exp(-mean), cdf = p;
    const double u = rng.Uniform(0.0, 1.0);
    while (u > cdf && n < kMaxPerCell - 1) {
      ++n;
      p *= mean / n;
      cdf += p;
    }
    std::vector<Landmark> v;
    v.reserve(n);
    for (int k = 0; k < n; ++k) {
      const double x = (static_cast<double>(i) + rng.Uniform(0.0, 1.0)) * kCellM;
      const double y = (static_cast<double>(j) + rng.Uniform(0.0, 1.0)) * kCellM;
      const double h = ground_ ? ground_->Height(x, y) : TerrainHeight(o_, seed_, x, y);
      v.push_back({(key << 12) + static_cast<std::uint64_t>(k), {x, y, -h}});
    }
    return cells_.emplace(key, Entry{std::move(v), epoch_}).first->second.landmarks;
  }

  /// Starts a new epoch (one camera frame) and drops the cells unused for `keep` epochs: a
  /// cell's landmarks depend only on the seed and its index, so dropping changes nothing.
  void NextEpoch(std::uint64_t keep) {
    ++epoch_;
    if (epoch_ % keep != 0) return;
    for (auto it = cells_.begin(); it != cells_.end();) {
      it = epoch_ - it->second.used > keep ? cells_.erase(it) : std::next(it);
    }
  }
  std::size_t size() const { return cells_.size(); }

 private:
  struct Entry {
    std::vector<Landmark> landmarks;
    std::uint64_t used = 0;  ///< last epoch that looked at the cell
  };
  const CameraSimOptions& o_;
  std::uint64_t seed_;
  std::shared_ptr<const HeightGrid> ground_;
  std::uint64_t epoch_ = 0;
  std::map<std::uint64_t, Entry> cells_;
};

}  // namespace

void CameraSimOptions::Validate(const std::string& where) const {
  RequirePositive(rate_hz, where, "rate_hz");
  camera.Validate(where + ".camera");
  RequireNonNegative(pixel_sigma_px, where, "pixel_sigma_px");
  RequireInRange(landmark_density_per_m2, 1e-6, 1.0, where, "landmark_density_per_m2");
  RequireInRange(terrain_relief_m, 0.0, 1000.0, where, "terrain_relief_m");
  RequirePositive(terrain_wavelength_m, where, "terrain_wavelength_m");
  RequireInRange(max_tracks, 1, 100000, where, "max_tracks");
}

double TerrainHeight(const CameraSimOptions& o, std::uint64_t seed, double x, double y) {
  if (o.terrain_relief_m <= 0.0) return 0.0;
  // Sum of a few plane waves with seeded directions and phases: smooth, bounded by the relief.
  Rng rng(Mix(seed ^ 0x7e11a1ULL));
  double h = 0.0, norm = 0.0;
  for (int k = 0; k < 4; ++k) {
    const double scale = std::pow(0.5, k);
    const double dir = rng.Uniform(0.0, 2.0 * kPi);
    const double phase = rng.Uniform(0.0, 2.0 * kPi);
    const double kw = 2.0 * kPi / (o.terrain_wavelength_m * scale);
    h += scale * std::sin(kw * (std::cos(dir) * x + std::sin(dir) * y) + phase);
    norm += scale;
  }
  return o.terrain_relief_m * h / norm;
}

Eigen::Vector3d SimulatedLandmark(const CameraSimOptions& options, std::uint64_t seed,
                                  std::uint64_t id, std::shared_ptr<const HeightGrid> ground) {
  const std::uint64_t key = id >> 12;
  const std::int64_t i = static_cast<std::int64_t>(key >> 21) - kCellOffset;
  const std::int64_t j = static_cast<std::int64_t>(key & ((1ULL << 21) - 1)) - kCellOffset;
  LandmarkField field(options, seed, std::move(ground));
  for (const Landmark& l : field.Cell(i, j)) {
    if (l.id == id) return l.p_NF;
  }
  throw InputError("no simulated landmark with id " + std::to_string(id));
}

struct CameraFrameSimulator::Impl {
  Impl(const CameraSimOptions& o, std::uint64_t s, const Eigen::Vector3d& g_N,
       std::shared_ptr<const HeightGrid> ground_grid)
      : options(o),
        ground(std::move(ground_grid)),
        seed(s),
        down_sign(g_N.z() < 0.0 ? -1.0 : 1.0),
        camera(o.camera),
        field(options, s, ground),
        noise(Mix(s ^ 0x9a1e5ULL)) {}
  CameraSimOptions options;
  std::shared_ptr<const HeightGrid> ground;
  std::uint64_t seed;
  double down_sign;  ///< +1 when +z_N points down (along g_N), -1 when it points up
  Camera camera;
  LandmarkField field;
  Rng noise;
  std::vector<std::uint64_t> tracked;   ///< the ids of the last frame's features, increasing
  std::vector<Seen> visible, selected;  ///< a frame's scratch, kept for its capacity
};

CameraFrameSimulator::CameraFrameSimulator(const CameraSimOptions& options, std::uint64_t seed,
                                           const Eigen::Vector3d& g_N,
                                           std::shared_ptr<const HeightGrid> ground) {
  options.Validate("sim.camera_sim");
  if (ground && (g_N.x() != 0.0 || g_N.y() != 0.0 || g_N.z() <= 0.0)) {
    throw InputError("sim.g_N: a ground from an elevation model needs NED gravity [0, 0, g > 0]");
  }
  impl_ = std::make_unique<Impl>(options, seed, g_N, std::move(ground));
}
CameraFrameSimulator::~CameraFrameSimulator() = default;
CameraFrameSimulator::CameraFrameSimulator(CameraFrameSimulator&&) noexcept = default;
CameraFrameSimulator& CameraFrameSimulator::operator=(CameraFrameSimulator&&) noexcept = default;
std::size_t CameraFrameSimulator::cells_held() const { return impl_->field.size(); }

CameraFrame CameraFrameSimulator::Frame(const TruthSample& t) {
  const CameraSimOptions& options = impl_->options;
  const Camera& camera = impl_->camera;
  LandmarkField& field = impl_->field;
  const std::uint64_t seed = impl_->seed;
  const double sigma = options.pixel_sigma_px;
  const double down_sign = impl_->down_sign;
  const CameraOptions& co = options.camera;
  const Eigen::Vector2d corners[4] = {{-0.5, -0.5},
                                      {co.width - 0.5, -0.5},
                                      {-0.5, co.height - 0.5},
                                      {co.width - 0.5, co.height - 0.5}};
  // Cells not seen for 64 frames (3 s at 20 Hz) are dropped.
  field.NextEpoch(64);
  const Eigen::Matrix3d R_BN = t.q_BN.toRotationMatrix();
  const Eigen::Matrix3d R_CN = camera.R_CB() * R_BN;
  const Eigen::Vector3d r_N = CameraCentre(camera, R_BN, t.p_NB);

  // Ground footprint: the image corners' rays on the level ground under the camera (z_N = 0, or
  // the elevation model's height at the nadir), padded for the relief; rays that miss the ground
  // (camera looking above the horizon) bound it by 10× the height. Over an elevation model the
  // footprint is taken again on the lowest ground of the first one, so that valleys beside the
  // nadir are covered. Height and "down" are along gravity (g_N along ±z_N,
  // SimOptions::Validate).
  auto footprint = [&](double ground_height) {
    const double height = std::max(1.0, -down_sign * r_N.z() - ground_height);
    Eigen::AlignedBox2d box(r_N.head<2>());
    for (const Eigen::Vector2d& c : corners) {
      const Eigen::Vector3d ray_N = R_CN.transpose() * camera.Unproject(c);
      const double ray_down = down_sign * ray_N.z();
      double s = ray_down > 1e-6 ? height / ray_down : 10.0 * height;
      s = std::min(s, 10.0 * height / std::max(1e-6, ray_N.head<2>().norm()));
      box.extend(Eigen::Vector2d(r_N.head<2>() + s * ray_N.head<2>()));
    }
    return box;
  };
  const HeightGrid* ground = impl_->ground.get();
  Eigen::AlignedBox2d box = footprint(ground ? ground->Height(r_N.x(), r_N.y()) : 0.0);
  if (ground) box = footprint(ground->MinHeightOver(box));
  const double pad = ground ? ground->spacing_m() + 5.0 : 2.0 * options.terrain_relief_m + 5.0;
  const double x_lo = box.min().x(), x_hi = box.max().x();
  const double y_lo = box.min().y(), y_hi = box.max().y();
  const auto i0 = static_cast<std::int64_t>(std::floor((x_lo - pad) / kCellM));
  const auto i1 = static_cast<std::int64_t>(std::floor((x_hi + pad) / kCellM));
  const auto j0 = static_cast<std::int64_t>(std::floor((y_lo - pad) / kCellM));
  const auto j1 = static_cast<std::int64_t>(std::floor((y_hi + pad) / kCellM));

  std::vector<Seen>& visible = impl_->visible;
  visible.clear();
  for (std::int64_t i = i0; i <= i1; ++i) {
    for (std::int64_t j = j0; j <= j1; ++j) {
      for (const Landmark& l : field.Cell(i, j)) {
        const Eigen::Vector3d p_C = CameraFramePoint(camera, R_BN, t.p_NB, l.p_NF);
        const auto uv = camera.Project(p_C);
        if (uv && camera.InImage(*uv)) visible.push_back({l.id, *uv});
      }
    }
  }
  // Existing tracks first; new ones, up to the cap, where the image has the fewest tracks, as
  // a detector with a spatial grid does (ids follow the ground cells, so taking new tracks in
  // id order would start them all at one edge of the footprint: at the trailing edge when
  // flying north, where they die within seconds).
  std::vector<Seen>& selected = impl_->selected;
  SelectTracks(visible, impl_->tracked, options.max_tracks, co.width, co.height, seed, selected);

  CameraFrame frame;
  frame.t_ns = t.t_ns;
  frame.features.reserve(selected.size());
  for (const Seen& s : selected) {
    FeatureObservation f;
    f.id = s.id;
    f.uv = s.uv + sigma * impl_->noise.NormalVector<2>();
    f.xn = camera.Unproject(f.uv).head<2>();
    frame.features.push_back(f);
  }
  std::sort(frame.features.begin(), frame.features.end(),
            [](const FeatureObservation& a, const FeatureObservation& b) { return a.id < b.id; });
  impl_->tracked.clear();
  for (const FeatureObservation& f : frame.features) impl_->tracked.push_back(f.id);
  return frame;
}

std::vector<CameraFrame> SimulateCameraFrames(const std::vector<TruthSample>& truth,
                                              int every_n_samples, const CameraSimOptions& options,
                                              std::uint64_t seed, const Eigen::Vector3d& g_N,
                                              std::shared_ptr<const HeightGrid> ground) {
  VIGIL_CHECK(every_n_samples > 0, "SimulateCameraFrames: every_n_samples must be positive");
  CameraFrameSimulator simulator(options, seed, g_N, std::move(ground));
  std::vector<CameraFrame> frames;
  for (std::size_t k = 0; k < truth.size(); k += static_cast<std::size_t>(every_n_samples)) {
    frames.push_back(simulator.Frame(truth[k]));
  }
  return frames;
}

}  // namespace vigil
