#include "vigil/render/world.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "vigil/core/error.h"
#include "vigil/core/validate.h"

namespace vigil {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kMaxMarchSteps = 256;
// Vertical distance at which the relief march stops (1 mm: below 0.003 px at 150 m, f = 400 px).
constexpr double kGroundTolerance_m = 1e-3;
constexpr int kMaxLotSteps = 8192;
constexpr long kMaxGridSteps = 1L << 20;     // cells a ray crosses at most (10 000 km at 10 m)
constexpr double kMinFootprintSide_m = 3.0;  // narrower lots stay empty

// Floor division for negative lattice indices.
std::int64_t FloorDiv(std::int64_t a, std::int64_t b) {
  const std::int64_t q = a / b;
  return (a % b != 0 && ((a < 0) != (b < 0))) ? q - 1 : q;
}

std::int64_t FloorMod(std::int64_t a, std::int64_t b) { return a - b * FloorDiv(a, b); }

// ∫_{-∞}^{x} of the pulse train "1 on [start, start + width) of every period", up to a constant.
double PulseIntegral(double x, double period, double start, double width) {
  const double k = std::floor(x / period);
  return k * width + std::clamp(x - k * period - start, 0.0, width);
}

// Share of [x - w/2, x + w/2] covered by the pulse train: the pattern box-filtered to w.
double PulseCoverage(double x, double w, double period, double start, double width) {
  if (w < 1e-6) {
    const double r = x - period * std::floor(x / period);
    return (r >= start && r < start + width) ? 1.0 : 0.0;
  }
  return (PulseIntegral(x + 0.5 * w, period, start, width) -
          PulseIntegral(x - 0.5 * w, period, start, width)) /
         w;
}

// Share of [x - w/2, x + w/2] inside the band [lo, hi].
double BandCoverage(double x, double w, double lo, double hi) {
  if (w < 1e-6) return (x >= lo && x <= hi) ? 1.0 : 0.0;
  const double overlap = std::min(hi, x + 0.5 * w) - std::max(lo, x - 0.5 * w);
  return std::clamp(overlap / w, 0.0, 1.0);
}

// Slab entry/exit of c + t d for one axis against [lo, hi]; false when parallel and outside.
bool Slab(double c, double d, double lo, double hi, double& t_in, double& t_out) {
  if (d == 0.0) {
    if (c < lo || c > hi) return false;
    t_in = -kInf;
    t_out = kInf;
    return true;
  }
  const double a = (lo - c) / d;
  const double b = (hi - c) / d;
  t_in = std::min(a, b);
  t_out = std::max(a, b);
  return true;
}

// Ray against a building box [x0,x1]×[y0,y1]×[z_roof, ∞) (walls reach below any ground).
std::optional<RayHit> IntersectBuilding(const Building& b, const Eigen::Vector3d& c,
                                        const Eigen::Vector3d& d) {
  double tx0, tx1, ty0, ty1;
  if (!Slab(c.x(), d.x(), b.x0, b.x1, tx0, tx1)) return std::nullopt;
  if (!Slab(c.y(), d.y(), b.y0, b.y1, ty0, ty1)) return std::nullopt;
  double tz0, tz1;
  if (d.z() > 0.0) {
    tz0 = (b.z_roof - c.z()) / d.z();
    tz1 = kInf;
  } else if (d.z() < 0.0) {
    tz0 = -kInf;
    tz1 = (b.z_roof - c.z()) / d.z();
  } else {
    if (c.z() < b.z_roof) return std::nullopt;
    tz0 = -kInf;
    tz1 = kInf;
  }
  const double t_in = std::max({tx0, ty0, tz0});
  const double t_out = std::min({tx1, ty1, tz1});
  if (!(t_in <= t_out) || !(t_in > 0.0)) return std::nullopt;  // miss, or camera inside
  RayHit hit;
  hit.t = t_in;
  hit.p_N = c + t_in * d;
  if (t_in == tz0) {
    hit.surface = Surface::kRoof;
    hit.n_N = -Eigen::Vector3d::UnitZ();
    hit.p_N.z() = b.z_roof;
  } else if (t_in == tx0) {
    hit.surface = Surface::kWall;
    hit.n_N = Eigen::Vector3d(d.x() > 0.0 ? -1.0 : 1.0, 0.0, 0.0);
  } else {
    hit.surface = Surface::kWall;
    hit.n_N = Eigen::Vector3d(0.0, d.y() > 0.0 ? -1.0 : 1.0, 0.0);
  }
  hit.building = b;
  return hit;
}

}  // namespace

World::World(RenderWorld kind, const TerrainOptions& terrain, const CityOptions& city)
    : relief_m_(terrain.grid ? 0.0 : terrain.relief_m),
      grid_(terrain.grid),
      relief_(terrain.seed, terrain.wavelength_m, terrain.octaves, 0.5),
      city_enabled_(kind == RenderWorld::kCity),
      city_(city) {
  relief_slope_bound_ = grid_ ? grid_->slope_bound() : relief_m_ * relief_.LipschitzBound();
  // Over a model the march starts at its highest ground (heights may be negative too).
  top_m_ = grid_ ? grid_->max_height() : relief_m_;
}

double World::GroundHeight(double x_N, double y_N) const {
  if (grid_) return grid_->Height(x_N, y_N);
  return relief_m_ == 0.0 ? 0.0 : relief_m_ * relief_(x_N, y_N);
}

double World::StreetWidth(int axis, std::int64_t k) const {
  const double u = HashUnit(HashLattice(city_.seed, axis, k, 7));
  return city_.street_min_m + u * (city_.street_max_m - city_.street_min_m);
}

bool World::OnStreet(double x_N, double y_N) const {
  if (!city_enabled_) return false;
  const double kx = std::round(x_N / city_.block_m);
  const double ky = std::round(y_N / city_.block_m);
  return std::abs(x_N - kx * city_.block_m) < 0.5 * StreetWidth(0, static_cast<std::int64_t>(kx)) ||
         std::abs(y_N - ky * city_.block_m) < 0.5 * StreetWidth(1, static_cast<std::int64_t>(ky));
}

std::optional<Building> World::LotBuilding(std::int64_t i, std::int64_t j) const {
  if (!city_enabled_) return std::nullopt;
  const std::uint64_t h = HashLattice(city_.seed, i, j, 1);
  if (HashUnit(h) < city_.empty_lot_fraction) return std::nullopt;
  const auto lots = static_cast<std::int64_t>(std::llround(city_.block_m / city_.lot_m));
  const double L = city_.lot_m;
  auto setback = [&](int which) {
    return 0.5 +
           HashUnit(Mix64(h + static_cast<std::uint64_t>(which))) * (city_.setback_max_m - 0.5);
  };
  Building b;
  b.x0 = static_cast<double>(i) * L + setback(1);
  b.x1 = static_cast<double>(i + 1) * L - setback(2);
  b.y0 = static_cast<double>(j) * L + setback(3);
  b.y1 = static_cast<double>(j + 1) * L - setback(4);
  // Lots on a block edge give way to half of the street.
  if (FloorMod(i, lots) == 0) b.x0 += 0.5 * StreetWidth(0, FloorDiv(i, lots));
  if (FloorMod(i + 1, lots) == 0) b.x1 -= 0.5 * StreetWidth(0, FloorDiv(i + 1, lots));
  if (FloorMod(j, lots) == 0) b.y0 += 0.5 * StreetWidth(1, FloorDiv(j, lots));
  if (FloorMod(j + 1, lots) == 0) b.y1 -= 0.5 * StreetWidth(1, FloorDiv(j + 1, lots));
  if (b.x1 - b.x0 < kMinFootprintSide_m || b.y1 - b.y0 < kMinFootprintSide_m) return std::nullopt;
  b.height_m =
      city_.height_min_m + HashUnit(Mix64(h + 5)) * (city_.height_max_m - city_.height_min_m);
  b.z_roof = -(GroundHeight(0.5 * (b.x0 + b.x1), 0.5 * (b.y0 + b.y1)) + b.height_m);
  b.tone = static_cast<float>(0.75 + 0.4 * HashUnit(Mix64(h + 6)));
  b.roof_texture_offset =
      Eigen::Vector2d(5000.0 * HashUnit(Mix64(h + 7)), 5000.0 * HashUnit(Mix64(h + 8)));
  return b;
}

std::optional<double> World::IntersectGrid(const Eigen::Vector3d& c, const Eigen::Vector3d& d,
                                           double t_max) const {
  // Exact: the ray walks the grid's cells (a 2-D DDA over the mirrored nodes); in a cell the
  // ground is the bilinear patch h = h00 + h_a·a + h_b·b + h_ab·a·b (a, b the fractions along
  // the rows and columns), so f(t) = z(t) + h(t) is quadratic in t and its first root in the
  // cell is the hit. Cells the ray passes above their highest node are skipped.
  const HeightGrid& g = *grid_;
  const double s = g.spacing_m();
  double t = 0.0;
  if (-c.z() > top_m_) {  // above the highest ground: start where the ray comes down to it
    if (!(d.z() > 0.0)) return std::nullopt;
    t = (-top_m_ - c.z()) / d.z();
  } else if (c.z() + g.Height(c.x(), c.y()) >= 0.0) {
    return std::nullopt;  // at or under the ground
  }
  // Cell coordinates: u along the rows (south), v along the columns (east).
  const double du = -d.x() / s, dv = d.y() / s;
  const double u_at = (g.north_m() - c.x()) / s, v_at = (c.y() - g.west_m()) / s;
  double u = u_at + du * t, v = v_at + dv * t;
  auto r = static_cast<long>(std::floor(u));
  auto col = static_cast<long>(std::floor(v));
  const int step_r = du > 0.0 ? 1 : -1, step_c = dv > 0.0 ? 1 : -1;
  const double dt_r = du != 0.0 ? 1.0 / std::abs(du) : kInf;
  const double dt_c = dv != 0.0 ? 1.0 / std::abs(dv) : kInf;
  double t_r = du != 0.0 ? (static_cast<double>(du > 0.0 ? r + 1 : r) - u_at) / du : kInf;
  double t_c = dv != 0.0 ? (static_cast<double>(dv > 0.0 ? col + 1 : col) - v_at) / dv : kInf;
  for (long steps = 0; steps < kMaxGridSteps && t <= t_max; ++steps) {
    const double t_out = std::min({t_r, t_c, t_max});
    const double h00 = g.Node(r, col), h10 = g.Node(r + 1, col);
    const double h01 = g.Node(r, col + 1), h11 = g.Node(r + 1, col + 1);
    const double cell_top = std::max({h00, h10, h01, h11});
    const double z_low = std::max(c.z() + d.z() * t, c.z() + d.z() * t_out);  // lower end (NED)
    if (-z_low <= cell_top) {
      const double ha = h10 - h00, hb = h01 - h00, hab = h00 - h10 - h01 + h11;
      const double a0 = u_at - static_cast<double>(r), b0 = v_at - static_cast<double>(col);
      // f(t) = A t² + B t + C with a = a0 + du·t, b = b0 + dv·t.
      const double A = hab * du * dv;
      const double B = d.z() + ha * du + hb * dv + hab * (a0 * dv + b0 * du);
      const double C = c.z() + h00 + ha * a0 + hb * b0 + hab * a0 * b0;
      auto f = [&](double x) { return (A * x + B) * x + C; };
      double root = kInf;
      if (f(t) >= 0.0) {
        root = t;  // the cell edge is already at the ground (round-off at the edge)
      } else if (std::abs(A) < 1e-12 * (std::abs(B) + 1e-300)) {
        if (B != 0.0) root = -C / B;
      } else {
        const double disc = B * B - 4.0 * A * C;
        if (disc >= 0.0) {
          const double q = -0.5 * (B + std::copysign(std::sqrt(disc), B));
          const double x1 = q / A, x2 = q != 0.0 ? C / q : kInf;
          const double lo = std::min(x1, x2), hi = std::max(x1, x2);
          root = lo >= t ? lo : hi;
        }
      }
      if (root >= t && root <= t_out) return root;
    }
    if (t_out >= t_max) break;
    if (-c.z() - d.z() * t_out > top_m_ && d.z() <= 0.0) break;  // climbing above all ground
    t = t_out;
    if (t_r < t_c) {
      r += step_r;
      t_r += dt_r;
    } else {
      col += step_c;
      t_c += dt_c;
    }
  }
  return std::nullopt;
}

std::optional<double> World::IntersectGround(const Eigen::Vector3d& c, const Eigen::Vector3d& d,
                                             double t_max) const {
  if (grid_) return IntersectGrid(c, d, t_max);
  if (flat()) {
    if (d.z() == 0.0) return std::nullopt;
    const double t = -c.z() / d.z();
    if (!(t > 0.0) || t > t_max) return std::nullopt;
    return t;
  }
  // Conservative march (the relief's slope is at most relief_slope_bound_): below the ray point
  // by f = z + h >= 0 is underground; f grows at most at rate d_z + L·|d_xy| per unit t, so the
  // step -f / rate never crosses the surface. Converges geometrically for steep rays.
  const double d_xy = std::hypot(d.x(), d.y());
  const double rate = d.z() + relief_slope_bound_ * d_xy;
  if (!(rate > 0.0)) return std::nullopt;
  double t = 0.0;
  if (c.z() < -top_m_) {  // above the highest ground: start where the ray reaches that level
    if (!(d.z() > 0.0)) return std::nullopt;
    t = (-top_m_ - c.z()) / d.z();
  }
  for (int it = 0; it < kMaxMarchSteps && t <= t_max; ++it) {
    const Eigen::Vector3d p = c + t * d;
    const double f = p.z() + GroundHeight(p.x(), p.y());
    if (f >= 0.0) return it == 0 && t == 0.0 ? std::nullopt : std::optional<double>(t);
    if (-f < kGroundTolerance_m) return t;
    t += -f / rate;
  }
  return std::nullopt;
}

std::optional<RayHit> World::Intersect(const Eigen::Vector3d& c, const Eigen::Vector3d& d,
                                       double t_max) const {
  const std::optional<double> t_ground = IntersectGround(c, d, t_max);
  const double t_end = t_ground ? *t_ground : t_max;
  if (city_enabled_) {
    // Only the part of the ray below the highest roof can meet a building.
    const double z_top = -(city_.height_max_m + top_m_);
    double t_start = 0.0;
    bool reachable = true;
    if (c.z() < z_top) {
      if (d.z() > 0.0) {
        t_start = (z_top - c.z()) / d.z();
      } else {
        reachable = false;
      }
    }
    if (reachable && t_start < t_end) {
      // 2-D DDA over the lot grid (each building lies inside its lot, so the first lot along the
      // ray whose building the ray meets holds the nearest hit).
      const double L = city_.lot_m;
      const Eigen::Vector3d p0 = c + t_start * d;
      auto i = static_cast<std::int64_t>(std::floor(p0.x() / L));
      auto j = static_cast<std::int64_t>(std::floor(p0.y() / L));
      const int step_i = d.x() > 0.0 ? 1 : -1;
      const int step_j = d.y() > 0.0 ? 1 : -1;
      const double dt_i = d.x() != 0.0 ? L / std::abs(d.x()) : kInf;
      const double dt_j = d.y() != 0.0 ? L / std::abs(d.y()) : kInf;
      auto next_boundary = [&](double c_axis, double d_axis, std::int64_t cell) {
        if (d_axis == 0.0) return kInf;
        const double edge = static_cast<double>(d_axis > 0.0 ? cell + 1 : cell) * L;
        return (edge - c_axis) / d_axis;
      };
      double t_i = next_boundary(c.x(), d.x(), i);
      double t_j = next_boundary(c.y(), d.y(), j);
      double t_cell = t_start;
      for (int s = 0; s < kMaxLotSteps && t_cell < t_end; ++s) {
        if (const std::optional<Building> b = LotBuilding(i, j)) {
          if (std::optional<RayHit> hit = IntersectBuilding(*b, c, d)) {
            if (hit->t < t_end) return hit;
          }
        }
        if (t_i < t_j) {
          t_cell = t_i;
          t_i += dt_i;
          i += step_i;
        } else {
          t_cell = t_j;
          t_j += dt_j;
          j += step_j;
        }
      }
    }
  }
  if (!t_ground) return std::nullopt;
  RayHit hit;
  hit.t = *t_ground;
  hit.p_N = c + hit.t * d;
  // The normal of the relief is taken as up: it only sizes the texture footprint, and the relief's
  // slopes (a few degrees for ±10 m over 300 m) change that by a few per cent.
  if (flat()) hit.p_N.z() = 0.0;
  if (grid_) {
    // The elevation model's slopes are steep (tens of degrees): the patch's own normal.
    const Eigen::Vector2d grad = grid_->Gradient(hit.p_N.x(), hit.p_N.y());
    hit.n_N = Eigen::Vector3d(-grad.x(), -grad.y(), -1.0).normalized();
  }
  hit.surface = OnStreet(hit.p_N.x(), hit.p_N.y()) ? Surface::kStreet : Surface::kGround;
  return hit;
}

float World::Shade(const RayHit& hit, const GroundTexture& texture, double footprint_m) const {
  const Eigen::Vector3d& p = hit.p_N;
  switch (hit.surface) {
    case Surface::kGround:
      return texture.Sample(p.x(), p.y(), footprint_m);
    case Surface::kStreet: {
      const float asphalt = 55.0f + 0.3f * texture.Sample(p.x(), p.y(), footprint_m);
      // Dashed centre line (0.3 m wide, 3 m dashes every 9 m) on streets away from crossings.
      const double kx = std::round(p.x() / city_.block_m);
      const double ky = std::round(p.y() / city_.block_m);
      const double dx = p.x() - kx * city_.block_m;  // across the east–west street
      const double dy = p.y() - ky * city_.block_m;  // across the north–south street
      const bool on_x = std::abs(dx) < 0.5 * StreetWidth(0, static_cast<std::int64_t>(kx));
      const bool on_y = std::abs(dy) < 0.5 * StreetWidth(1, static_cast<std::int64_t>(ky));
      double paint = 0.0;
      if (on_x && !on_y) {
        paint = BandCoverage(dx, footprint_m, -0.15, 0.15) *
                PulseCoverage(p.y(), footprint_m, 9.0, 0.0, 3.0);
      } else if (on_y && !on_x) {
        paint = BandCoverage(dy, footprint_m, -0.15, 0.15) *
                PulseCoverage(p.x(), footprint_m, 9.0, 0.0, 3.0);
      }
      return asphalt + static_cast<float>(paint) * (230.0f - asphalt);
    }
    case Surface::kRoof: {
      const Building& b = *hit.building;
      const float base = texture.Sample(p.x() + b.roof_texture_offset.x(),
                                        p.y() + b.roof_texture_offset.y(), footprint_m);
      const float roof = b.tone * (0.45f * base + 70.0f);
      // A bright parapet 0.5 m wide along the roof edge.
      const double edge = std::min({p.x() - b.x0, b.x1 - p.x(), p.y() - b.y0, b.y1 - p.y()});
      const auto rim = static_cast<float>(BandCoverage(edge, footprint_m, -1.0, 0.5));
      return roof + rim * (std::min(235.0f, 215.0f * b.tone) - roof);
    }
    case Surface::kWall: {
      const Building& b = *hit.building;
      // Facade shade by facing (sun from the south-west) and a grid of windows, 3.2 m floors.
      float facing = 0.6f;
      if (hit.n_N.x() < -0.5) {
        facing = 0.9f;  // south face
      } else if (hit.n_N.x() > 0.5) {
        facing = 0.5f;  // north face
      } else if (hit.n_N.y() < -0.5) {
        facing = 0.75f;  // west face
      }
      const double along = std::abs(hit.n_N.x()) > 0.5 ? p.y() : p.x();
      const double depth = p.z() - b.z_roof;  // m below the roof
      const double window = PulseCoverage(along, footprint_m, 2.8, 0.7, 1.4) *
                            PulseCoverage(depth, footprint_m, 3.2, 0.9, 1.6);
      const float wall = std::min(240.0f, 170.0f * b.tone * facing);
      return wall + static_cast<float>(window) * (35.0f - wall);
    }
  }
  return 0.0f;
}

}  // namespace vigil
