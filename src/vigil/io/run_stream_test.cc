// The streaming run folder: the files RunStream + RunFolderWriter write are those of RunFilter +
// WriteRunFolder byte for byte, they read back, and the thinned read for reports is bounded.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "vigil/backend/backend.h"
#include "vigil/io/io_test_util.h"
#include "vigil/io/run_io.h"
#include "vigil/pipeline/run.h"
#include "vigil/pipeline/stream_run.h"
#include "vigil/sim/simulator.h"

namespace vigil {
namespace {

namespace fs = std::filesystem;
using io_test::Contains;
using io_test::FreshDir;

std::string Slurp(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

Config Flight() {
  Config c;
  c.sim.scenario = "straight_level";
  c.sim.trajectory.duration_s = 30.0;
  c.sim.gps.available_until_s = 10.0;
  c.integrity.mode =
      IntegrityMode::kMonitor;  // the gate's own reports are merged into updates.csv at the end
  c.run.seed = 106;
  return c;
}

TEST(RunFolderWriter, StreamedFolderIsTheBatchFolder) {
  const Config c = Flight();
  const std::string batch_dir = FreshDir("stream_batch");
  const std::string stream_dir = FreshDir("stream_streamed");
  RunRecord batch = RunScenario(c, 106);
  WriteRunFolder(batch, batch_dir);

  SimulationStream stream(c.sim, 106);
  RunFolderWriter writer(stream_dir);
  const StreamRunResult r = RunStream(stream, c, writer);
  RunFolderSummary summary;
  summary.label = summary.scenario = r.name;
  summary.seed = 106;
  summary.metrics = r.metrics;
  summary.integrity = r.integrity;
  summary.extra_updates = r.gate_updates;
  writer.Finish(summary);

  for (const char* name : {"trajectory.tum", "estimate.csv", "truth.csv", "updates.csv",
                           "errors.csv", "integrity.csv"}) {
    const std::string a = Slurp(fs::path(batch_dir) / name);
    EXPECT_FALSE(a.empty()) << name;
    EXPECT_TRUE(a == Slurp(fs::path(stream_dir) / name)) << name << " differs";
  }
  // metrics.json carries the run's description and still reads back.
  const RunRecord back = ReadRunFolder(stream_dir);
  EXPECT_EQ(back.estimate.size(), batch.estimate.size());
  EXPECT_EQ(back.updates.size(), batch.updates.size());
  EXPECT_EQ(back.metrics.camera_frames, batch.metrics.camera_frames);
  EXPECT_TRUE(Contains(Slurp(fs::path(stream_dir) / "metrics.json"), "\"status_final\": \"ok\""));
}

TEST(RunFolderWriter, InMemoryRunWithTheBackEndWritesWhatTheStreamWrites) {
  // Recorded datasets and image runs go through RunFilter: with the back end, their folder is
  // that of the streamed run, trajectory.tum the back end's and trajectory_live.tum the filter's.
  Config c = Flight();
  c.sim.gps.available_until_s = -1.0;
  c.sim.gps.outage.start_s = 10.0;
  c.sim.gps.outage.end_s = 22.0;
  c.Validate();
  const std::string batch_dir = FreshDir("stream_backend_batch");
  const std::string stream_dir = FreshDir("stream_backend_streamed");
  const Dataset data = Simulate(c.sim, 106);
  Backend batch_backend(c.backend);
  const RunRecord batch = RunFilter(data, c, {}, nullptr, &batch_backend);
  ASSERT_EQ(batch.metrics.backend, "pose_graph");
  EXPECT_FALSE(batch.written.empty());
  EXPECT_GT(batch.metrics.backend_keyframes, 2);
  WriteRunFolder(batch, batch_dir);

  SimulationStream stream(c.sim, 106);
  Backend stream_backend(c.backend);
  RunFolderWriter writer(stream_dir);
  const StreamRunResult r = RunStream(stream, c, writer, {}, nullptr, nullptr, &stream_backend);
  RunFolderSummary summary;
  summary.label = summary.scenario = r.name;
  summary.metrics = r.metrics;
  writer.Finish(summary);
  EXPECT_EQ(r.metrics.backend_ate_m, batch.metrics.backend_ate_m);
  for (const char* name : {"trajectory.tum", "trajectory_live.tum"}) {
    const std::string a = Slurp(fs::path(batch_dir) / name);
    EXPECT_FALSE(a.empty()) << name;
    EXPECT_TRUE(a == Slurp(fs::path(stream_dir) / name)) << name << " differs";
  }
  EXPECT_NE(Slurp(fs::path(batch_dir) / "trajectory.tum"),
            Slurp(fs::path(batch_dir) / "trajectory_live.tum"));
}

TEST(RunFolderWriter, TheBackEndWithImuFactorsIntegratesEveryLink) {
  // backend.imu_factors: the navigator's IMU stream reaches the back end, every link between
  // keyframes is preintegrated (none missing), and the written trajectory through a 12 s outage
  // is still better than the filter's.
  Config c = Flight();
  c.sim.gps.available_until_s = -1.0;
  c.sim.gps.outage.start_s = 10.0;
  c.sim.gps.outage.end_s = 22.0;
  c.backend.imu_factors = true;
  c.Validate();
  SimulationStream stream(c.sim, 108);
  Backend backend(c.backend);
  RunFolderWriter writer(FreshDir("stream_backend_imu"));
  const StreamRunResult r = RunStream(stream, c, writer, {}, nullptr, nullptr, &backend);
  ASSERT_EQ(r.metrics.backend, "pose_graph");
  EXPECT_GT(r.metrics.backend_keyframes, 2);
  EXPECT_EQ(r.metrics.backend_imu_links_missing, 0);
  EXPECT_EQ(backend.stats().imu_links, backend.stats().keyframes - backend.stats().chains);
  ASSERT_TRUE(std::isfinite(r.metrics.backend_ate_outage_m));
  EXPECT_LT(r.metrics.backend_ate_outage_m, r.metrics.filter_ate_outage_m)
      << "back end " << r.metrics.backend_ate_outage_m << " m, filter "
      << r.metrics.filter_ate_outage_m << " m";
}

TEST(RunFolderWriter, DecimatedReadIsBoundedAndKeepsTheEnds) {
  const Config c = Flight();
  const std::string dir = FreshDir("stream_decimated");
  const RunRecord rec = RunScenario(c, 107);
  WriteRunFolder(rec, dir);
  const RunRecord thin = ReadRunFolderDecimated(dir, 100);
  EXPECT_LE(thin.estimate.size(), 101u);
  EXPECT_GE(thin.estimate.size(), 50u);
  EXPECT_EQ(thin.estimate.front().t_ns, rec.estimate.front().t_ns);
  EXPECT_EQ(thin.estimate.back().t_ns, rec.estimate.back().t_ns);
  EXPECT_EQ(thin.errors.size(), thin.truth.size());
  EXPECT_LE(thin.updates.size(), 101u);
  EXPECT_EQ(thin.metrics.ate_m, rec.metrics.ate_m);
  EXPECT_FALSE(fs::exists(fs::path(dir) / ".decimated"));
}

}  // namespace
}  // namespace vigil
