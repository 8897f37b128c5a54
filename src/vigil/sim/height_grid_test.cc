// HeightGrid (bilinear heights, the mirrored extension, extremes, slope bound, smoothing, bad
// input) and what the simulator builds on it: flights lifted over it (constant and following,
// with velocity, acceleration and body rate consistent with the path), landmarks on it.
#include "vigil/sim/height_grid.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "vigil/core/error.h"
#include "vigil/core/error_test_util.h"
#include "vigil/core/random.h"
#include "vigil/core/so3.h"
#include "vigil/core/units.h"
#include "vigil/sim/landmarks.h"
#include "vigil/sim/simulator.h"

namespace vigil {
namespace {

/// A rough grid of seeded heights: rows × cols at 10 m, corner (north, west) = (200, -300).
HeightGrid RoughGrid(int rows = 41, int cols = 61, double amplitude = 80.0) {
  std::vector<float> h(static_cast<std::size_t>(rows * cols));
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      h[static_cast<std::size_t>(r * cols + c)] = static_cast<float>(
          amplitude * (std::sin(0.31 * r) * std::cos(0.17 * c) + 0.3 * std::sin(1.7 * r + c)));
    }
  }
  return HeightGrid(rows, cols, 10.0, 200.0, -300.0, std::move(h), "test");
}

using test::MessageOf;

TEST(HeightGrid, IsBilinearBetweenNodes) {
  const HeightGrid g = RoughGrid();
  // Node (r, c) at x = 200 - 10 r, y = -300 + 10 c.
  EXPECT_DOUBLE_EQ(g.Height(200.0 - 10.0 * 7, -300.0 + 10.0 * 12), g.Node(7, 12));
  const double mid = 0.25 * (g.Node(7, 12) + g.Node(8, 12) + g.Node(7, 13) + g.Node(8, 13));
  EXPECT_NEAR(g.Height(200.0 - 75.0, -300.0 + 125.0), mid, 1e-9);
  const double along = 0.7 * g.Node(7, 12) + 0.3 * g.Node(8, 12);  // 3 m south of node (7, 12)
  EXPECT_NEAR(g.Height(200.0 - 73.0, -300.0 + 120.0), along, 1e-9);
  EXPECT_TRUE(std::isnan(g.Height(std::nan(""), 0.0)));
}

TEST(HeightGrid, ContinuesAsItsMirrorImageBeyondTheEdges) {
  const HeightGrid g = RoughGrid();
  const double north = 200.0, south = 200.0 - 10.0 * 40, west = -300.0, east = -300.0 + 600.0;
  for (double d : {0.5, 3.0, 17.0, 123.0}) {
    EXPECT_NEAR(g.Height(north + d, 0.0), g.Height(north - d, 0.0), 1e-9) << d;
    EXPECT_NEAR(g.Height(south - d, 10.0), g.Height(south + d, 10.0), 1e-9) << d;
    EXPECT_NEAR(g.Height(-50.0, west - d), g.Height(-50.0, west + d), 1e-9) << d;
    EXPECT_NEAR(g.Height(-50.0, east + d), g.Height(-50.0, east - d), 1e-9) << d;
  }
  // Periodic with twice the extent, and continuous across the edge.
  EXPECT_NEAR(g.Height(-31.0, 17.0), g.Height(-31.0 + 800.0, 17.0 - 1200.0), 1e-9);
  EXPECT_NEAR(g.Height(north + 1e-7, 5.0), g.Height(north - 1e-7, 5.0), 1e-6);
  EXPECT_EQ(g.Node(-3, 2), g.Node(3, 2));
  EXPECT_EQ(g.Node(40 + 5, 2), g.Node(40 - 5, 2));
}

TEST(HeightGrid, ExtremesOverABoxAndTheSlopeBoundHoldEverywhere) {
  const HeightGrid g = RoughGrid();
  Rng rng(7);
  for (int k = 0; k < 50; ++k) {
    const Eigen::Vector2d lo(rng.Uniform(-900.0, 900.0), rng.Uniform(-900.0, 900.0));
    const Eigen::Vector2d hi = lo + Eigen::Vector2d(rng.Uniform(1.0, 80.0), rng.Uniform(1.0, 80.0));
    const Eigen::AlignedBox2d box(lo, hi);
    const double mn = g.MinHeightOver(box), mx = g.MaxHeightOver(box);
    double seen_lo = 1e9, seen_hi = -1e9;
    for (int i = 0; i <= 40; ++i) {
      for (int j = 0; j <= 40; ++j) {
        const double h =
            g.Height(lo.x() + (hi.x() - lo.x()) * i / 40.0, lo.y() + (hi.y() - lo.y()) * j / 40.0);
        seen_lo = std::min(seen_lo, h);
        seen_hi = std::max(seen_hi, h);
      }
    }
    EXPECT_LE(mn, seen_lo + 1e-9);
    EXPECT_GE(mx, seen_hi - 1e-9);
    // ... and not loose by more than the relief of one cell around the box.
    EXPECT_GT(mn, seen_lo - 2.0 * 10.0 * g.slope_bound());
  }
  EXPECT_EQ(
      g.MinHeightOver(Eigen::AlignedBox2d(Eigen::Vector2d(-1e5, -1e5), Eigen::Vector2d(1e5, 1e5))),
      g.min_height());
  double steepest = 0.0;
  for (int k = 0; k < 2000; ++k) {
    const double x = rng.Uniform(-900.0, 900.0), y = rng.Uniform(-900.0, 900.0), e = 1e-4;
    const double gx = (g.Height(x + e, y) - g.Height(x - e, y)) / (2 * e);
    const double gy = (g.Height(x, y + e) - g.Height(x, y - e)) / (2 * e);
    steepest = std::max(steepest, std::hypot(gx, gy));
  }
  EXPECT_LE(steepest, g.slope_bound() * (1.0 + 1e-6));
  for (int k = 0; k < 200; ++k) {  // the gradient is the patch's (inside a cell, not at an edge)
    const double x = 10.0 * std::floor(rng.Uniform(-90.0, 90.0)) + rng.Uniform(1.0, 9.0);
    const double y = 10.0 * std::floor(rng.Uniform(-90.0, 90.0)) + rng.Uniform(1.0, 9.0);
    const double e = 1e-5;
    const Eigen::Vector2d numeric((g.Height(x + e, y) - g.Height(x - e, y)) / (2 * e),
                                  (g.Height(x, y + e) - g.Height(x, y - e)) / (2 * e));
    EXPECT_LT((g.Gradient(x, y) - numeric).norm(), 1e-6) << x << " " << y;
  }
  EXPECT_GT(steepest, 0.5 * g.slope_bound());
}

TEST(HeightGrid, SmoothingKeepsAConstantAndFlattensTheRelief) {
  const HeightGrid flat(5, 7, 10.0, 0.0, 0.0, std::vector<float>(35, 12.5f), "flat");
  const HeightGrid flat_s = flat.Smoothed(30.0);
  for (int r = 0; r < 5; ++r) {
    for (int c = 0; c < 7; ++c) EXPECT_NEAR(flat_s.Node(r, c), 12.5, 1e-5);
  }
  const HeightGrid g = RoughGrid();
  const HeightGrid s = g.Smoothed(60.0);
  EXPECT_LT(s.slope_bound(), 0.3 * g.slope_bound());
  EXPECT_LT(s.max_height() - s.min_height(), g.max_height() - g.min_height());
  EXPECT_EQ(g.Smoothed(0.0).Node(3, 4), g.Node(3, 4));
}

TEST(HeightGrid, RefusesBadInputNamingIt) {
  EXPECT_NE(MessageOf([] {
              HeightGrid(1, 5, 10.0, 0, 0, std::vector<float>(5), "dem");
            }).find("dem: a height grid needs at least 2×2"),
            std::string::npos);
  EXPECT_NE(
      MessageOf([] { HeightGrid(2, 2, 0.0, 0, 0, std::vector<float>(4), "dem"); }).find("spacing"),
      std::string::npos);
  EXPECT_NE(MessageOf([] {
              HeightGrid(2, 3, 1.0, 0, 0, std::vector<float>(4), "dem");
            }).find("4 heights for a 2×3 grid"),
            std::string::npos);
  std::vector<float> h(12, 1.0f);
  h[7] = std::nanf("");
  EXPECT_NE(MessageOf([&] {
              HeightGrid(3, 4, 1.0, 0, 0, h, "dem");
            }).find("1 height is not finite (no data), the first at row 1, column 3"),
            std::string::npos);
}

// ---- flights and landmarks over the grid ----------------------------------------------------

SimOptions OverTerrain(const std::string& scenario, TerrainAltitude altitude) {
  SimOptions o;
  o.scenario = scenario;
  o.trajectory.duration_s = 60.0;
  o.terrain.dem = "test grid";
  o.terrain.altitude = altitude;
  o.terrain.follow_smoothing_m = 40.0;
  o.terrain.grid = std::make_shared<const HeightGrid>(RoughGrid(41, 61, 40.0));
  return o;
}

/// The least height of the flight above the terrain at its nadir, over [0, T].
double LowestAboveTerrain(const Trajectory& t, const HeightGrid& g) {
  double lowest = 1e9;
  for (double s = 0.0; s <= t.duration_s(); s += 0.05) {
    const Eigen::Vector3d p = t.At(s).p_N;
    lowest = std::min(lowest, -p.z() - g.Height(p.x(), p.y()));
  }
  return lowest;
}

TEST(TerrainFlight, ConstantAltitudeClearsTheTerrainByTheConfiguredHeight) {
  const SimOptions o = OverTerrain("straight_level", TerrainAltitude::kConstant);
  const auto t = MakeTrajectory(o);
  const double lowest = LowestAboveTerrain(*t, *o.terrain.grid);
  EXPECT_GE(lowest, o.trajectory.altitude_agl_m - 1e-6);
  EXPECT_LT(lowest, o.trajectory.altitude_agl_m + 40.0);      // within the relief of a cell
  EXPECT_DOUBLE_EQ(t->At(0.0).p_N.z(), t->At(50.0).p_N.z());  // level
  EXPECT_EQ(t->At(10.0).v_N, Eigen::Vector3d(25.0, 0.0, 0.0));
}

TEST(TerrainFlight, FollowingFlightIsSmoothAndItsDerivativesAreConsistent) {
  for (const char* scenario : {"straight_level", "zigzag_level", "straight_descending"}) {
    SCOPED_TRACE(scenario);
    const SimOptions o = OverTerrain(scenario, TerrainAltitude::kFollow);
    const auto t = MakeTrajectory(o);
    const auto flat = [&] {
      SimOptions f = o;
      f.terrain = SimTerrainOptions{};
      return MakeTrajectory(f);
    }();
    // It follows the terrain: the height over z_N = 0 varies with it.
    double z_lo = 1e9, z_hi = -1e9;
    for (double s = 0.0; s <= 60.0; s += 1.0) {
      z_lo = std::min(z_lo, t->At(s).p_N.z() - flat->At(s).p_N.z());
      z_hi = std::max(z_hi, t->At(s).p_N.z() - flat->At(s).p_N.z());
    }
    EXPECT_GT(z_hi - z_lo, 5.0);
    EXPECT_GE(
        LowestAboveTerrain(*t, *o.terrain.grid) -
            (std::string(scenario) == "straight_descending"
                 ? o.trajectory.descent_start_agl_m - 25.0 * 0.05 / std::hypot(1.0, 0.05) * 60.0
                 : o.trajectory.altitude_agl_m),
        -1e-6);
    // v and a are the derivatives of p and v; ω_B of R_NB; attitude is coordinated flight,
    // crabbed into the mean wind.
    const Eigen::Vector3d wind = MeanWind(o.wind, o.g_N);
    const double h = 1e-4;
    for (double s = 1.0; s < 59.0; s += 3.7) {
      const KinematicState x = t->At(s), xm = t->At(s - h), xp = t->At(s + h);
      EXPECT_LT((x.v_N - (xp.p_N - xm.p_N) / (2 * h)).norm(), 1e-5) << s;
      EXPECT_LT((x.a_N - (xp.v_N - xm.v_N) / (2 * h)).norm(), 1e-4) << s;
      const Eigen::Vector3d w = Log(xm.R_NB.transpose() * xp.R_NB) / (2 * h);
      EXPECT_LT((x.w_B - w).norm(), 1e-6) << s;
      EXPECT_GT(x.R_NB.col(0).dot((x.v_N - wind).normalized()), std::cos(3.0 * kPi / 180.0));
      EXPECT_NEAR(x.R_NB.col(1).dot(x.v_N - wind), 0.0, 1e-9);
    }
  }
}

TEST(TerrainFlight, RefusesWhatItCannotFly) {
  SimOptions o = OverTerrain("straight_level", TerrainAltitude::kConstant);
  o.terrain.grid = nullptr;
  EXPECT_NE(MessageOf([&] { MakeTrajectory(o); }).find("sim.terrain.dem: the elevation model"),
            std::string::npos);
  o = OverTerrain("straight_level", TerrainAltitude::kConstant);
  o.camera_sim.terrain_relief_m = 10.0;
  EXPECT_NE(MessageOf([&] { MakeTrajectory(o); }).find("sim.camera_sim.terrain_relief_m"),
            std::string::npos);
  o = OverTerrain("straight_level", TerrainAltitude::kConstant);
  o.terrain.follow_smoothing_m = 0.0;
  EXPECT_NE(MessageOf([&] { MakeTrajectory(o); }).find("sim.terrain.follow_smoothing_m"),
            std::string::npos);
}

TEST(TerrainFlight, LandmarksLieOnTheTerrainAndAreSeen) {
  const SimOptions o = OverTerrain("straight_level", TerrainAltitude::kFollow);
  const Dataset data = Simulate(o, 3);
  ASSERT_FALSE(data.frames.empty());
  for (std::size_t k = 0; k < data.frames.size(); k += 50) {
    EXPECT_GT(data.frames[k].features.size(), 20u) << k;
  }
  // The landmarks seen lie on the grid (a camera of its own, so that its seed is known).
  CameraFrameSimulator cam(o.camera_sim, 11, o.g_N, o.terrain.grid);
  TruthSample truth;
  truth.p_NB = Eigen::Vector3d(0.0, 0.0, -300.0);
  truth.q_BN = Eigen::Quaterniond::Identity();
  const CameraFrame frame = cam.Frame(truth);
  ASSERT_GT(frame.features.size(), 10u);
  for (const FeatureObservation& f : frame.features) {
    const Eigen::Vector3d p = SimulatedLandmark(o.camera_sim, 11, f.id, o.terrain.grid);
    EXPECT_NEAR(p.z(), -o.terrain.grid->Height(p.x(), p.y()), 1e-9);
  }
}

}  // namespace
}  // namespace vigil
