// Map matching end to end (issue 13): simulated flights whose camera images are rendered over a
// procedural world and matched against a degraded map of it (map/rendered_map_fixes.h), fused
// by the navigator.
//   * Without GPS the filter stays consistent (the statistical test of tests/nees_test_util.h on
//     the time-averaged position and attitude NEES after GPS loss, evaluation seeds 101–106) and
//     its horizontal error stays at the map's level; wrong matches the filter accepted stay under
//     1 %.
//   * After a long denial the integrity monitor checks returning GPS against the map: a 50 m
//     spoofer is declared at once and the navigation error stays small, while genuine fixes are
//     re-admitted with no false alarm.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "nees_test_util.h"
#include "vigil/io/config_yaml.h"
#include "vigil/map/rendered_map_fixes.h"
#include "vigil/map/terrain_grid.h"
#include "vigil/pipeline/stream_run.h"
#include "vigil/runtime/parallel.h"
#include "vigil/sim/simulator.h"

namespace vigil {
namespace {

Config MapFlight(std::uint64_t seed) {
  Config c;
  c.sim.scenario = "straight_level";  // 120 s, 3 km; GPS until 30 s
  c.run.seed = seed;
  c.map.enabled = true;
  c.map.degraded = true;
  // The procedural world: the test does not depend on the shared data's orthophotos.
  c.images.render.texture.texture = TextureSource::kProcedural;
  return c;
}

struct MapRun {
  StreamRunResult result;
  MapFixStats map;
};

MapRun Fly(const Config& c) {
  SimulationStream stream(c.sim, c.run.seed);
  RenderedMapFixes fixes(c);
  RunSink sink;
  MapRun out;
  out.result = RunStream(stream, c, sink, {}, nullptr, &fixes);
  out.map = fixes.stats();
  return out;
}

TEST(MapMatching, StaysConsistentAndBoundedWithoutGps) {
  const std::vector<std::uint64_t> seeds = test::Seeds(101, 6);
  std::vector<MapRun> runs(seeds.size());
  ParallelForEach(2)(seeds.size(), [&](std::size_t i) { runs[i] = Fly(MapFlight(seeds[i])); });
  std::vector<double> nees_p, nees_a;
  std::int64_t fused = 0, wrong = 0;
  for (const MapRun& r : runs) {
    const Metrics& m = r.result.metrics;
    EXPECT_EQ(m.status_final, "ok");
    EXPECT_LT(m.e2d_rms_after_gps_loss_m, 5.0) << "seed " << r.result.name;
    EXPECT_GT(m.map_fixes_accepted, 40);  // of ~60 images over the flight
    EXPECT_TRUE(std::isfinite(m.map_nis_mean));
    nees_p.push_back(m.nees_pos_mean_after_gps_loss);
    nees_a.push_back(m.nees_att_mean_after_gps_loss);
    fused += r.map.fused;
    wrong += r.map.fused_wrong;
    RecordProperty("map_nis_mean", std::to_string(m.map_nis_mean));
  }
  const test::TimeAverageNeesTest p = test::TestTimeAverageNees(nees_p, 3.0);
  const test::TimeAverageNeesTest a = test::TestTimeAverageNees(nees_a, 3.0);
  EXPECT_TRUE(p.pass()) << "position NEES after GPS loss: " << p.Describe();
  EXPECT_TRUE(a.pass()) << "attitude NEES after GPS loss: " << a.Describe();
  ASSERT_GT(fused, 0);
  EXPECT_LE(static_cast<double>(wrong) / static_cast<double>(fused), 0.01)
      << wrong << " wrong of " << fused;
}

// GPS 0–30 s, denied 30–300 s, back at 300 s (genuine, or offset 50 m east by a spoofer).
Config AfterDenial(bool spoofed) {
  Config c = MapFlight(101);
  c.sim.trajectory.duration_s = 330.0;
  c.sim.gps.available_until_s = -1.0;
  c.sim.gps.outage.start_s = 30.0;
  c.sim.gps.outage.end_s = 300.0;
  if (spoofed) {
    c.sim.gps.attack.type = GpsAttackType::kJump;
    c.sim.gps.attack.start_s = 300.0;
    c.sim.gps.attack.magnitude_m = 50.0;
    c.sim.gps.attack.direction_deg = 90.0;
  }
  return c;
}

TEST(MapMatching, ChecksReturningGpsAgainstTheMapAfterALongDenial) {
  const MapRun spoofed = Fly(AfterDenial(true));
  const Metrics& s = spoofed.result.metrics;
  EXPECT_EQ(s.gps_attack_detected, 1);
  EXPECT_LE(s.gps_detect_delay_s, 1.0);
  EXPECT_LT(s.e2d_max_during_attack_m, 5.0);
  const MapRun genuine = Fly(AfterDenial(false));
  const Metrics& g = genuine.result.metrics;
  EXPECT_EQ(g.gps_false_alarms, 0);
  int fused_after = 0, after = 0;
  for (const IntegrityRecord& r : genuine.result.integrity) {
    if (r.t_ns < FromSeconds(300.0)) continue;
    ++after;
    fused_after += r.fuse ? 1 : 0;
  }
  ASSERT_GT(after, 100);
  EXPECT_GE(fused_after, after * 9 / 10) << fused_after << " of " << after << " fused";
  EXPECT_LT(g.e2d_final_m, 2.0);
}

// The contract's run over the Davos relief (config/map/davos_straight_level_long.yaml), cut to
// 100 s: the elevation model is under the flight, the images match, the error stays at the map's
// level. Skipped, with the reason, without the shared data.
TEST(MapMatching, TheDavosContractRunOverTheRelief) {
  const std::string dem = std::string(VIGIL_SHARED_DATA_DIR) + "/terrain/davos_dem_10m.tif";
  if (!std::filesystem::exists(dem)) {
    GTEST_SKIP() << "Davos elevation model not found at " << dem << " (see shared/data/README.md)";
  }
  Config c =
      LoadConfig({std::string(VIGIL_SOURCE_DIR) + "/config/map/davos_straight_level_long.yaml"},
                 {"sim.terrain.dem=" + dem, "sim.trajectory.duration_s=100", "run.seed=101"});
  EXPECT_EQ(c.sim.scenario, "straight_level_long");
  LoadTerrain(c);
  ASSERT_NE(c.sim.terrain.grid, nullptr);
  struct TruthSink : RunSink {
    std::vector<TruthSample> truth;
    void OnError(const TruthSample& t, const ErrorSample&) override { truth.push_back(t); }
  };
  SimulationStream stream(c.sim, c.run.seed);
  RenderedMapFixes fixes(c);
  TruthSink sink;
  const StreamRunResult r = RunStream(stream, c, sink, {}, nullptr, &fixes);
  EXPECT_EQ(r.metrics.status_final, "ok");
  EXPECT_LT(r.metrics.e2d_rms_after_gps_loss_m, 2.0);
  const MapFixStats m = fixes.stats();
  EXPECT_GT(m.fused, 25);  // 35 images after GPS loss
  EXPECT_LT(m.fused_error_rms_m, 1.0);
  // It flew over the relief: the lowest height above the terrain is the configured 150 m, the
  // highest well above it (the terrain falls away under the smoothed path).
  double lowest = 1e9, highest = -1e9;
  ASSERT_FALSE(sink.truth.empty());
  for (const TruthSample& t : sink.truth) {
    const double agl = -t.p_NB.z() - c.sim.terrain.grid->Height(t.p_NB.x(), t.p_NB.y());
    lowest = std::min(lowest, agl);
    highest = std::max(highest, agl);
  }
  EXPECT_GE(lowest, 150.0 - 1e-6);
  EXPECT_GT(highest, lowest + 20.0);
}

}  // namespace
}  // namespace vigil
