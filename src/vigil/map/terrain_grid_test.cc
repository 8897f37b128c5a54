// LoadTerrainGrid / LoadTerrain on synthetic elevation models (orientation, the start, heights
// relative to it, every refusal) and on the real Davos model of the shared data (skipped
// visibly when absent), with a flight over it.
#include "vigil/map/terrain_grid.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "vigil/map/geotiff_test_util.h"
#include "vigil/render/render_test_util.h"
#include "vigil/sim/simulator.h"

namespace vigil {
namespace {

using geotiff_test::GeoTransform;
using geotiff_test::NorthUp;
using geotiff_test::Synthetic;
using geotiff_test::TerrainFile;
using geotiff_test::Write;
using render_test::Contains;
using render_test::Exists;
using render_test::FreshDir;
using render_test::MessageOf;

// The Swiss grid (LV03) near Davos.
constexpr double kE0 = 780000.0, kN0 = 190000.0;

/// A ramp model: height 1000 + 2·col - 3·row (m) at pixel (col, row), 5 m pixels, 40 × 30.
Synthetic Ramp() {
  Synthetic s;
  s.width = 40;
  s.height = 30;
  s.gt = NorthUp(kE0, kN0, 5.0);
  s.srs = "EPSG:21781";
  s.value = [](int, int c, int r) { return 1000.0 + 2.0 * c - 3.0 * r; };
  return s;
}

TEST(TerrainGrid, LaysTheModelNorthUpAroundTheStartWithHeightsRelativeToIt) {
  const std::string dir = FreshDir("terrain_grid_ramp");
  const std::string path = Write(dir + "/ramp.tif", Ramp());
  // Start 20 m north and 30 m east of the centre.
  const HeightGrid g = LoadTerrainGrid(path, 20.0, 30.0);
  EXPECT_EQ(g.rows(), 30);
  EXPECT_EQ(g.cols(), 40);
  EXPECT_DOUBLE_EQ(g.spacing_m(), 5.0);
  EXPECT_NEAR(g.Height(0.0, 0.0), 0.0, 1e-4);
  // Heights rise 2 m per 5 m east (0.4 m/m) and 3 m per 5 m south (0.6 m/m north ⇒ +0.6 north).
  EXPECT_NEAR(g.Height(0.0, 10.0), 4.0, 1e-4);
  EXPECT_NEAR(g.Height(10.0, 0.0), 6.0, 1e-4);
  // The north-west pixel centre: 2.5 m inside the corner; the centre at (100, 75) m from it.
  EXPECT_NEAR(g.north_m(), 75.0 - 2.5 - 20.0, 1e-9);
  EXPECT_NEAR(g.west_m(), -100.0 + 2.5 - 30.0, 1e-9);
  EXPECT_NEAR(g.Node(0, 0), 1000.0 - (1000.0 + 2.0 * (19.5 + 6.0) - 3.0 * (14.5 - 4.0)), 1e-3);

  // Stored south-up (positive row step) and east-to-west: the same ground.
  Synthetic flipped = Ramp();
  flipped.gt = GeoTransform{kE0 + 200.0, -5.0, 0.0, kN0 - 150.0, 0.0, 5.0};
  flipped.value = [](int, int c, int r) { return 1000.0 + 2.0 * (39 - c) - 3.0 * (29 - r); };
  const HeightGrid f = LoadTerrainGrid(Write(dir + "/flipped.tif", flipped), 20.0, 30.0);
  for (double x : {-40.0, 0.0, 33.0}) {
    for (double y : {-70.0, 0.0, 55.0}) EXPECT_NEAR(f.Height(x, y), g.Height(x, y), 1e-3);
  }
}

TEST(TerrainGrid, RefusesModelsItCannotLayOut) {
  const std::string dir = FreshDir("terrain_grid_bad");
  Synthetic s = Ramp();
  s.gt.reset();
  const std::string no_geo = Write(dir + "/no_geo.tif", s);
  EXPECT_TRUE(Contains(MessageOf([&] { LoadTerrainGrid(no_geo, 0, 0); }), "no_geo.tif"));

  s = Ramp();
  s.srs = "EPSG:4326";
  s.gt = GeoTransform{9.8, 1e-4, 0.0, 46.8, 0.0, -1e-4};
  const std::string geographic = Write(dir + "/geographic.tif", s);
  EXPECT_TRUE(Contains(MessageOf([&] { LoadTerrainGrid(geographic, 0, 0); }),
                       "needs a projected CRS in metres"));

  s = Ramp();
  s.gt = GeoTransform{kE0, 5.0, 0.0, kN0, 0.0, -4.0};
  const std::string oblong = Write(dir + "/oblong.tif", s);
  EXPECT_TRUE(Contains(MessageOf([&] { LoadTerrainGrid(oblong, 0, 0); }), "square pixels"));

  s = Ramp();
  s.bands = 3;
  const std::string rgb = Write(dir + "/rgb.tif", s);
  EXPECT_TRUE(Contains(MessageOf([&] { LoadTerrainGrid(rgb, 0, 0); }), "has 3"));

  s = Ramp();
  s.nodata = -9999.0;
  s.value = [](int, int c, int r) { return c == 7 && r == 3 ? -9999.0 : 1000.0; };
  const std::string holes = Write(dir + "/holes.tif", s);
  const std::string why = MessageOf([&] { LoadTerrainGrid(holes, 0, 0); });
  EXPECT_TRUE(Contains(why, "not finite (no data), the first at row 3, column 7")) << why;

  const std::string ramp = Write(dir + "/ramp.tif", Ramp());
  EXPECT_TRUE(Contains(MessageOf([&] { LoadTerrainGrid(ramp, 80.0, 0.0); }),
                       "sim.terrain.start_north_m / start_east_m"));

  Config c;
  c.sim.terrain.dem = dir + "/missing.tif";
  EXPECT_TRUE(Contains(MessageOf([&] { LoadTerrain(c); }), "sim.terrain.dem: "));
  c.sim.terrain.dem = ramp;
  c.images.render.terrain.relief_m = 5.0;
  EXPECT_TRUE(Contains(MessageOf([&] { LoadTerrain(c); }), "images.render.terrain.relief_m"));
  c.images.render.terrain.relief_m = 0.0;
  LoadTerrain(c);
  ASSERT_NE(c.sim.terrain.grid, nullptr);
  EXPECT_EQ(c.sim.terrain.grid, c.images.render.terrain.grid);
}

TEST(TerrainGrid, ARelativeModelIsAlsoLookedForUnderTheRoot) {
  const std::string dir = FreshDir("terrain_grid_root");
  Write(dir + "/ramp.tif", Ramp());
  Config c;
  c.sim.terrain.dem = "terrain_grid_root_not_here/../ramp.tif";
  EXPECT_TRUE(Contains(MessageOf([&] { LoadTerrain(c); }), "sim.terrain.dem: "));
  c.sim.terrain.dem = "ramp.tif";
  LoadTerrain(c, dir);
  ASSERT_NE(c.sim.terrain.grid, nullptr);
  EXPECT_EQ(c.sim.terrain.dem, dir + "/ramp.tif");
}

TEST(TerrainGrid, TheDavosModelUnderAFlight) {
  const std::string path = TerrainFile("davos_dem_10m.tif");
  if (!Exists(path)) {
    GTEST_SKIP() << "Davos elevation model not found at " << path << " (see shared/data/README.md)";
  }
  const HeightGrid g = LoadTerrainGrid(path, -2400.0, 0.0);
  EXPECT_EQ(g.rows(), 495);
  EXPECT_EQ(g.cols(), 559);
  EXPECT_DOUBLE_EQ(g.spacing_m(), 10.0);
  EXPECT_NEAR(g.Height(0.0, 0.0), 0.0, 1e-3);
  EXPECT_GT(g.max_height() - g.min_height(), 1000.0);  // "relief of more than 1 km"

  SimOptions o;
  o.scenario = "straight_level";
  o.trajectory.duration_s = 200.0;  // 5 km north: across the model and into its mirror image
  o.terrain.dem = path;
  o.terrain.grid = std::make_shared<const HeightGrid>(g);
  o.terrain.altitude = TerrainAltitude::kFollow;
  const Dataset data = Simulate(o, 101);
  double lowest = 1e9, highest = -1e9;
  for (const TruthSample& t : data.truth) {
    const double agl = -t.p_NB.z() - g.Height(t.p_NB.x(), t.p_NB.y());
    lowest = std::min(lowest, agl);
    highest = std::max(highest, agl);
  }
  EXPECT_GE(lowest, 150.0 - 1e-6);
  EXPECT_LT(lowest, 160.0);
  EXPECT_GT(highest, 200.0);  // following a smoothed terrain, not every ridge
  for (const CameraFrame& f : data.frames) ASSERT_FALSE(f.features.empty()) << f.t_ns;
}

}  // namespace
}  // namespace vigil
