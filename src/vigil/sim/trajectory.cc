// Coordinated-flight trajectories: straight (level or descending) and the level zig-zag.
//
// Each flight path gives p_N, v_N and a_N analytically (the zig-zag's position is a quadrature of
// its analytic heading). Attitude follows from v_N and a_N through math.md (8.1) plus the
// angle-of-attack pitch; the body rate is the central difference
// ω_B = Log(R_NB(t - h/2)ᵀ R_NB(t + h/2)) / h of that analytic attitude (math.md §8.2), whose
// truncation error h²/24·|ω̈| is below 1e-10 rad/s for h = 1e-4 s.
#include "vigil/sim/trajectory.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>
#include <utility>

#include "vigil/core/error.h"
#include "vigil/core/so3.h"
#include "vigil/core/units.h"

namespace vigil {
namespace {

constexpr double kRateStep_s = 1e-4;  // h of the central difference for ω_B

Eigen::Matrix3d PitchY(double alpha_rad) {
  const double c = std::cos(alpha_rad), s = std::sin(alpha_rad);
  Eigen::Matrix3d R;
  R << c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c;
  return R;
}

/// A flight path (p, v, a in N) flown in coordinated flight at a constant angle of attack, with
/// zero sideslip relative to air moving at the constant wind_N.
class CoordinatedFlight : public Trajectory {
 public:
  CoordinatedFlight(double alpha_rad, const Eigen::Vector3d& g_N, const Eigen::Vector3d& wind_N,
                    double duration_s)
      : alpha_rad_(alpha_rad), g_N_(g_N), wind_N_(wind_N), duration_s_(duration_s) {}

  double duration_s() const override { return duration_s_; }

  KinematicState At(double t_s) const override {
    KinematicState x;
    Path(t_s, &x.p_N, &x.v_N, &x.a_N);
    x.R_NB = CoordinatedFlightAttitude(x.v_N - wind_N_, x.a_N, g_N_, alpha_rad_);
    x.w_B =
        Log(AttitudeAt(t_s - 0.5 * kRateStep_s).transpose() * AttitudeAt(t_s + 0.5 * kRateStep_s)) /
        kRateStep_s;
    return x;
  }

 protected:
  /// Position (may be null), velocity and acceleration of the path at t (any real t: the
  /// path extends smoothly beyond [0, T] for the central difference).
  virtual void Path(double t_s, Eigen::Vector3d* p_N, Eigen::Vector3d* v_N,
                    Eigen::Vector3d* a_N) const = 0;

 private:
  Eigen::Matrix3d AttitudeAt(double t_s) const {
    Eigen::Vector3d v_N, a_N;
    Path(t_s, nullptr, &v_N, &a_N);
    return CoordinatedFlightAttitude(v_N - wind_N_, a_N, g_N_, alpha_rad_);
  }

  double alpha_rad_;
  Eigen::Vector3d g_N_;
  Eigen::Vector3d wind_N_;
  double duration_s_;
};

class StraightFlight final : public CoordinatedFlight {
 public:
  StraightFlight(const Eigen::Vector3d& p0_N, const Eigen::Vector3d& v_N, double alpha_rad,
                 const Eigen::Vector3d& g_N, const Eigen::Vector3d& wind_N, double duration_s)
      : CoordinatedFlight(alpha_rad, g_N, wind_N, duration_s), p0_N_(p0_N), v_N_(v_N) {}

 protected:
  void Path(double t_s, Eigen::Vector3d* p_N, Eigen::Vector3d* v_N,
            Eigen::Vector3d* a_N) const override {
    if (p_N != nullptr) *p_N = p0_N_ + v_N_ * t_s;
    *v_N = v_N_;
    a_N->setZero();
  }

 private:
  Eigen::Vector3d p0_N_;
  Eigen::Vector3d v_N_;
};

// ---- Zig-zag -------------------------------------------------------------------------------
//
// Geometry (arc length s, ground speed V, heading ψ from north towards east):
//   * straight legs at heading ±ψ0 of length s_l, joined by corners of arc length s_c;
//   * in a corner (u = (s - s_start)/s_c in [0, 1]) the heading rate is a raised cosine,
//       dψ/ds = ∓(Δψ/s_c)(1 - cos 2πu),   ψ(u) = ±[ψ0 - Δψ(u - sin(2πu)/(2π))],   Δψ = 2ψ0,
//     so curvature, lateral acceleration V²·dψ/ds, bank and body rate are continuous and zero
//     at the corner ends; the peak bank atan(V²κ_max/g), κ_max = 2Δψ/s_c, is made exactly
//     max_bank_deg by s_c = 2Δψ V²/(g tan(max_bank));
//   * ψ0 and s_l are solved so that the smoothed path, not the sharp triangle, peaks at ±A in
//     the middle of each corner and advances L north per leg (peak to peak):
//       s_l cos ψ0 + 2 N_h(ψ0) = L,   s_l sin ψ0 + 2 E_h(ψ0) = 2A,
//     with (N_h, E_h) the displacement of half a corner (heading ψ0 → 0);
//   * the flight starts in the middle of a leg, at east offset 0, heading +ψ0 (towards east).
// One period (two legs) is: ½ leg (+ψ0), corner down, leg (−ψ0), corner up, ½ leg (+ψ0); it
// advances 2L north and returns to offset 0. The corner position is integrated with composite
// 5-point Gauss–Legendre (32 panels per corner), far below 1e-9 m of error.

/// Heading of the "down" corner (+ψ0 → −ψ0) at u in [0, 1].
double CornerHeading(double psi0, double u) {
  return psi0 - 2.0 * psi0 * (u - std::sin(2.0 * kPi * u) / (2.0 * kPi));
}

/// (north, east) displacement along the down corner of arc length s_c from u = 0 to u.
Eigen::Vector2d CornerDisplacement(double psi0, double s_c, double u) {
  static constexpr std::array<double, 5> kNode = {-0.9061798459386640, -0.5384693101056831, 0.0,
                                                  0.5384693101056831, 0.9061798459386640};
  static constexpr std::array<double, 5> kWeight = {0.2369268850561891, 0.4786286704993665,
                                                    0.5688888888888889, 0.4786286704993665,
                                                    0.2369268850561891};
  const int panels = std::max(1, static_cast<int>(std::ceil(std::abs(u) * 32.0)));
  const double du = u / panels;
  Eigen::Vector2d d = Eigen::Vector2d::Zero();
  for (int k = 0; k < panels; ++k) {
    const double mid = (k + 0.5) * du;
    for (int i = 0; i < 5; ++i) {
      const double psi = CornerHeading(psi0, mid + 0.5 * du * kNode[i]);
      d += (0.5 * du * kWeight[i]) * Eigen::Vector2d(std::cos(psi), std::sin(psi));
    }
  }
  return s_c * d;
}

struct ZigzagShape {
  double psi0 = 0.0;                                      // leg heading, rad
  double s_corner = 0.0;                                  // arc length of a corner, m
  double s_leg = 0.0;                                     // arc length of a straight leg, m
  double north_leg = 0.0;                                 // L, m
  Eigen::Vector2d half_corner = Eigen::Vector2d::Zero();  // (N_h, E_h), m
};

ZigzagShape SolveZigzag(const TrajectoryOptions& o, double g) {
  const double V = o.speed_mps, A = o.zigzag_amplitude_m, L = o.zigzag_leg_north_m;
  const double tan_bank = std::tan(o.max_bank_deg * kPi / 180.0);
  auto corner_length = [&](double psi0) { return 2.0 * (2.0 * psi0) * V * V / (g * tan_bank); };
  auto half = [&](double psi0) { return CornerDisplacement(psi0, corner_length(psi0), 0.5); };
  auto residual = [&](double psi0) {
    const Eigen::Vector2d h = half(psi0);
    return (L - 2.0 * h.x()) * std::sin(psi0) - (2.0 * A - 2.0 * h.y()) * std::cos(psi0);
  };
  // residual < 0 at the sharp triangle's heading (a smoothed corner falls short of ±A);
  // scan upwards for the first sign change, then bisect.
  const double start = std::atan2(2.0 * A, L);
  double lo = start, hi = start;
  bool bracketed = false;
  for (int i = 0; start + 1e-3 * i < 0.5 * kPi - 1e-3; ++i) {
    hi = start + 1e-3 * i;
    if (residual(hi) >= 0.0) {
      bracketed = true;
      break;
    }
    lo = hi;
  }
  ZigzagShape shape;
  shape.north_leg = L;
  if (bracketed) {
    for (int i = 0; i < 200 && hi - lo > 1e-15; ++i) {
      const double mid = 0.5 * (lo + hi);
      (residual(mid) < 0.0 ? lo : hi) = mid;
    }
    shape.psi0 = 0.5 * (lo + hi);
    shape.s_corner = corner_length(shape.psi0);
    shape.half_corner = half(shape.psi0);
    shape.s_leg = (L - 2.0 * shape.half_corner.x()) / std::cos(shape.psi0);
  }
  if (!bracketed || shape.s_leg < 0.0 || 2.0 * A - 2.0 * shape.half_corner.y() < 0.0) {
    std::ostringstream os;
    os << "trajectory: zig-zag corners flown at speed_mps = " << V
       << " with max_bank_deg = " << o.max_bank_deg
       << " do not fit legs of zigzag_leg_north_m = " << L << " and zigzag_amplitude_m = " << A
       << " (raise the bank limit or the leg length, or lower the speed)";
    throw InputError(os.str());
  }
  return shape;
}

class ZigzagFlight final : public CoordinatedFlight {
 public:
  ZigzagFlight(const ZigzagShape& shape, double speed_mps, const Eigen::Vector3d& p0_N,
               double alpha_rad, const Eigen::Vector3d& g_N, const Eigen::Vector3d& wind_N,
               double duration_s)
      : CoordinatedFlight(alpha_rad, g_N, wind_N, duration_s),
        shape_(shape),
        V_(speed_mps),
        p0_N_(p0_N) {
    const double c = std::cos(shape.psi0), s = std::sin(shape.psi0);
    const double l = shape.s_leg, sc = shape.s_corner;
    const Eigen::Vector2d corner(2.0 * shape.half_corner.x(), 0.0);
    start_s_ = {0.0, 0.5 * l, 0.5 * l + sc, 1.5 * l + sc, 1.5 * l + 2.0 * sc};
    start_ne_[0] = Eigen::Vector2d::Zero();
    start_ne_[1] = start_ne_[0] + 0.5 * l * Eigen::Vector2d(c, s);
    start_ne_[2] = start_ne_[1] + corner;
    start_ne_[3] = start_ne_[2] + l * Eigen::Vector2d(c, -s);
    start_ne_[4] = start_ne_[3] + corner;
    period_s_ = 2.0 * l + 2.0 * sc;
  }

 protected:
  void Path(double t_s, Eigen::Vector3d* p_N, Eigen::Vector3d* v_N,
            Eigen::Vector3d* a_N) const override {
    const double s = V_ * t_s;
    const double periods = std::floor(s / period_s_);
    const double s_local = s - periods * period_s_;
    int seg = 0;
    while (seg < 4 && s_local >= start_s_[seg + 1]) ++seg;
    const double ds = s_local - start_s_[seg];
    const double psi0 = shape_.psi0, sc = shape_.s_corner;

    double psi = 0.0, dpsi_ds = 0.0;
    Eigen::Vector2d ne = start_ne_[seg];
    if (seg == 1 || seg == 3) {  // corner: down (+ψ0 → −ψ0) or up (mirror image)
      const double sign = seg == 1 ? 1.0 : -1.0;
      const double u = ds / sc;
      psi = sign * CornerHeading(psi0, u);
      dpsi_ds = -sign * (2.0 * psi0 / sc) * (1.0 - std::cos(2.0 * kPi * u));
      if (p_N != nullptr) {
        const Eigen::Vector2d d = CornerDisplacement(psi0, sc, u);
        ne += Eigen::Vector2d(d.x(), sign * d.y());
      }
    } else {  // straight leg
      psi = seg == 2 ? -psi0 : psi0;
      ne += ds * Eigen::Vector2d(std::cos(psi), std::sin(psi));
    }
    const double c = std::cos(psi), sn = std::sin(psi);
    if (p_N != nullptr) {
      *p_N = p0_N_ + Eigen::Vector3d(periods * 2.0 * shape_.north_leg + ne.x(), ne.y(), 0.0);
    }
    *v_N = V_ * Eigen::Vector3d(c, sn, 0.0);
    *a_N = V_ * V_ * dpsi_ds * Eigen::Vector3d(-sn, c, 0.0);
  }

 private:
  ZigzagShape shape_;
  double V_;
  Eigen::Vector3d p0_N_;
  std::array<double, 5> start_s_{};
  std::array<Eigen::Vector2d, 5> start_ne_;
  double period_s_ = 0.0;
};

// ---- Flights over an elevation model -------------------------------------------------------

/// A trajectory moved by a constant offset: the same velocity, acceleration and attitude.
class ShiftedTrajectory final : public Trajectory {
 public:
  ShiftedTrajectory(std::unique_ptr<Trajectory> base, const Eigen::Vector3d& offset_N)
      : base_(std::move(base)), offset_N_(offset_N) {}
  double duration_s() const override { return base_->duration_s(); }
  KinematicState At(double t_s) const override {
    KinematicState x = base_->At(t_s);
    x.p_N += offset_N_;
    return x;
  }

 private:
  std::unique_ptr<Trajectory> base_;
  Eigen::Vector3d offset_N_;
};

/// The uniform cubic B-spline surface whose control points are a height grid's nodes: C², with
/// its value, gradient and Hessian in N (x north, y east).
class SplineSurface {
 public:
  explicit SplineSurface(HeightGrid grid) : grid_(std::move(grid)) {}

  /// h, ∇h = (∂h/∂x, ∂h/∂y), and the Hessian at (x_N, y_N).
  void Eval(double x_N, double y_N, double* h, Eigen::Vector2d* g, Eigen::Matrix2d* H) const {
    const double s = grid_.spacing_m();
    const double u = (grid_.north_m() - x_N) / s;  // along rows (south)
    const double v = (y_N - grid_.west_m()) / s;   // along columns (east)
    const double fu = std::floor(u), fv = std::floor(v);
    double bu[4], du[4], ddu[4], bv[4], dv[4], ddv[4];
    Basis(u - fu, bu, du, ddu);
    Basis(v - fv, bv, dv, ddv);
    double f = 0.0, fu1 = 0.0, fv1 = 0.0, fuu = 0.0, fuv = 0.0, fvv = 0.0;
    for (int a = 0; a < 4; ++a) {
      for (int b = 0; b < 4; ++b) {
        const double c = grid_.Node(static_cast<long>(fu) - 1 + a, static_cast<long>(fv) - 1 + b);
        f += bu[a] * bv[b] * c;
        fu1 += du[a] * bv[b] * c;
        fv1 += bu[a] * dv[b] * c;
        fuu += ddu[a] * bv[b] * c;
        fuv += du[a] * dv[b] * c;
        fvv += bu[a] * ddv[b] * c;
      }
    }
    // x = north - u·s, y = west + v·s: ∂/∂x = -∂/∂u / s, ∂/∂y = ∂/∂v / s.
    *h = f;
    *g = Eigen::Vector2d(-fu1 / s, fv1 / s);
    *H << fuu / (s * s), -fuv / (s * s), -fuv / (s * s), fvv / (s * s);
  }

 private:
  /// The four cubic B-spline weights at fraction t of a span, and their first and second
  /// derivatives in t.
  static void Basis(double t, double* b, double* d, double* dd) {
    const double t2 = t * t, t3 = t2 * t, m = 1.0 - t;
    b[0] = m * m * m / 6.0;
    b[1] = (3.0 * t3 - 6.0 * t2 + 4.0) / 6.0;
    b[2] = (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) / 6.0;
    b[3] = t3 / 6.0;
    d[0] = -m * m / 2.0;
    d[1] = (3.0 * t2 - 4.0 * t) / 2.0;
    d[2] = (-3.0 * t2 + 2.0 * t + 1.0) / 2.0;
    d[3] = t2 / 2.0;
    dd[0] = m;
    dd[1] = 3.0 * t - 2.0;
    dd[2] = -3.0 * t + 1.0;
    dd[3] = t;
  }

  HeightGrid grid_;
};

/// A parametric flight lifted onto a smooth terrain surface S: p_z = p_z,base - S(x, y) - lift,
/// with v_z and a_z from the chain rule (v_z -= ∇S·v_xy, a_z -= v_xyᵀ H v_xy + ∇S·a_xy), flown in
/// coordinated flight along the new path.
class TerrainFollowingFlight final : public CoordinatedFlight {
 public:
  TerrainFollowingFlight(std::unique_ptr<Trajectory> base, SplineSurface surface, double lift_m,
                         double alpha_rad, const Eigen::Vector3d& g_N,
                         const Eigen::Vector3d& wind_N)
      : CoordinatedFlight(alpha_rad, g_N, wind_N, base->duration_s()),
        base_(std::move(base)),
        surface_(std::move(surface)),
        lift_m_(lift_m) {}

 protected:
  void Path(double t_s, Eigen::Vector3d* p_N, Eigen::Vector3d* v_N,
            Eigen::Vector3d* a_N) const override {
    const KinematicState b = base_->At(t_s);
    double h;
    Eigen::Vector2d g;
    Eigen::Matrix2d H;
    surface_.Eval(b.p_N.x(), b.p_N.y(), &h, &g, &H);
    const Eigen::Vector2d v_xy = b.v_N.head<2>(), a_xy = b.a_N.head<2>();
    if (p_N != nullptr) *p_N = b.p_N - (h + lift_m_) * Eigen::Vector3d::UnitZ();
    *v_N = b.v_N - g.dot(v_xy) * Eigen::Vector3d::UnitZ();
    *a_N = b.a_N - (v_xy.dot(H * v_xy) + g.dot(a_xy)) * Eigen::Vector3d::UnitZ();
  }

 private:
  std::unique_ptr<Trajectory> base_;
  SplineSurface surface_;
  double lift_m_;
};

/// The greatest of f(t) over the flight, sampled so that the nadir moves at most a quarter of
/// the grid spacing between samples, each sample taking the greatest node within a spacing.
template <class F>
double MaxAlongPath(const Trajectory& base, const HeightGrid& grid, F f) {
  const double T = base.duration_s();
  double speed = 1.0;
  for (int k = 0; k <= 64; ++k) {
    speed = std::max(speed, base.At(T * k / 64.0).v_N.head<2>().norm());
  }
  const int n = std::max(2, static_cast<int>(std::ceil(T * speed / (0.25 * grid.spacing_m()))));
  double best = -std::numeric_limits<double>::infinity();
  for (int k = 0; k <= n; ++k) best = std::max(best, f(T * k / n));
  return best;
}
}  // namespace

Eigen::Matrix3d CoordinatedFlightAttitude(const Eigen::Vector3d& v_N, const Eigen::Vector3d& a_N,
                                          const Eigen::Vector3d& g_N, double alpha_rad) {
  // math.md (8.1), with v_N the air-relative velocity (a constant wind leaves a_N as it is)
  const Eigen::Vector3d x_b = v_N.normalized();
  const Eigen::Vector3d f_N = a_N - g_N;
  const Eigen::Vector3d f_normal = f_N - f_N.dot(x_b) * x_b;
  VIGIL_CHECK(v_N.norm() > 0.0 && f_normal.norm() > 0.0,
              "coordinated flight needs a velocity and a specific force across it");
  const Eigen::Vector3d z_b = -f_normal.normalized();
  const Eigen::Vector3d y_b = z_b.cross(x_b);
  Eigen::Matrix3d R_NW;
  R_NW << x_b, y_b, z_b;
  return R_NW * PitchY(alpha_rad);
}

std::unique_ptr<Trajectory> MakeStraightTrajectory(const Eigen::Vector3d& p0_N,
                                                   const Eigen::Vector3d& v_N, double alpha_rad,
                                                   const Eigen::Vector3d& g_N,
                                                   const Eigen::Vector3d& wind_N,
                                                   double duration_s) {
  return std::make_unique<StraightFlight>(p0_N, v_N, alpha_rad, g_N, wind_N, duration_s);
}

std::unique_ptr<Trajectory> MakeZigzagTrajectory(const TrajectoryOptions& options,
                                                 const Eigen::Vector3d& p0_N,
                                                 const Eigen::Vector3d& g_N,
                                                 const Eigen::Vector3d& wind_N, double duration_s) {
  const ZigzagShape shape = SolveZigzag(options, g_N.norm());
  return std::make_unique<ZigzagFlight>(shape, options.speed_mps, p0_N,
                                        options.alpha_deg * kPi / 180.0, g_N, wind_N, duration_s);
}

}  // namespace vigil

namespace vigil {

std::unique_ptr<Trajectory> LiftOverTerrain(std::unique_ptr<Trajectory> base,
                                            const SimTerrainOptions& terrain, bool parametric,
                                            double alpha_rad, const Eigen::Vector3d& g_N,
                                            const Eigen::Vector3d& wind_N) {
  VIGIL_CHECK(terrain.grid != nullptr, "LiftOverTerrain needs the terrain grid");
  const HeightGrid& grid = *terrain.grid;
  const Trajectory& b = *base;
  // The highest ground within a node spacing of the nadir (a bilinear surface peaks at nodes).
  auto ground_near = [&](double t_s) {
    const Eigen::Vector2d xy = b.At(t_s).p_N.head<2>();
    const Eigen::Vector2d pad = Eigen::Vector2d::Constant(grid.spacing_m());
    return grid.MaxHeightOver(Eigen::AlignedBox2d(xy - pad, xy + pad));
  };
  if (terrain.altitude == TerrainAltitude::kConstant) {
    const double raise = MaxAlongPath(b, grid, ground_near);
    return std::make_unique<ShiftedTrajectory>(std::move(base), -raise * Eigen::Vector3d::UnitZ());
  }
  if (!parametric) {
    throw InputError(
        "sim.terrain.altitude: follow recomputes coordinated flight and applies to the parametric "
        "scenarios only; a from_file trajectory takes constant");
  }
  SplineSurface surface(grid.Smoothed(terrain.follow_smoothing_m));
  // Lift so that the flight's lowest height above the (unsmoothed) terrain is the configured one.
  auto excess = [&](double t_s) {
    const Eigen::Vector2d xy = b.At(t_s).p_N.head<2>();
    double h;
    Eigen::Vector2d g;
    Eigen::Matrix2d H;
    surface.Eval(xy.x(), xy.y(), &h, &g, &H);
    return ground_near(t_s) - h;
  };
  const double lift = MaxAlongPath(b, grid, excess);
  return std::make_unique<TerrainFollowingFlight>(std::move(base), std::move(surface), lift,
                                                  alpha_rad, g_N, wind_N);
}

}  // namespace vigil
