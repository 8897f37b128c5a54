// The CLI contract: exit codes (0 success, 1 runtime failure, 2 usage/config/input error),
// one clear message naming the file/line/field for bad input, and the outputs of `vigil run`.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <sys/wait.h>

#include "tool_runner.h"

namespace vigil {
namespace {

namespace fs = std::filesystem;

using testing_tool::Contains;
using testing_tool::Result;
using testing_tool::Vigil;
using testing_tool::VigilIn;
using testing_tool::WriteFile;

fs::path TempDir(const std::string& name) { return testing_tool::TempDir("vigil_cli_test_", name); }

TEST(Cli, HelpExitsZeroEverywhere) {
  for (const char* sub : {"", "simulate", "run", "eval", "config", "report", "bench paper"}) {
    const Result r = Vigil(std::string(sub) + " --help");
    EXPECT_EQ(r.exit_code, 0) << sub << "\n" << r.output;
    EXPECT_TRUE(Contains(r.output, "Usage")) << sub;
  }
}

TEST(Cli, UsageErrorsExitTwo) {
  EXPECT_EQ(Vigil("").exit_code, 2);
  EXPECT_EQ(Vigil("frobnicate").exit_code, 2);
  EXPECT_EQ(Vigil("run --scenario straight_level").exit_code, 2);  // --out missing
  EXPECT_EQ(Vigil("run --out /tmp/x").exit_code, 2);  // neither --scenario nor --dataset
}

TEST(Cli, DumpDefaultsRoundTripsThroughConfig) {
  const fs::path dir = TempDir("dump");
  const Result dump = Vigil("config --dump-defaults");
  ASSERT_EQ(dump.exit_code, 0) << dump.output;
  EXPECT_TRUE(Contains(dump.output, "estimator:"));
  EXPECT_TRUE(Contains(dump.output, "gyro_noise_density"));
  const std::string file = WriteFile(dir / "defaults.yaml", dump.output);
  const Result again = Vigil("config --config " + file);
  ASSERT_EQ(again.exit_code, 0) << again.output;
  EXPECT_EQ(again.output, dump.output);
}

TEST(Cli, UnknownConfigKeyNamesKeyAndLine) {
  const fs::path dir = TempDir("unknown_key");
  const std::string file =
      WriteFile(dir / "bad.yaml", "estimator:\n  initial:\n    p_m: 0.2\n    q_m: 1\n");
  const Result r = Vigil("config --config " + file);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_TRUE(Contains(r.output, "q_m")) << r.output;
  EXPECT_TRUE(Contains(r.output, "bad.yaml:4")) << r.output;
}

TEST(Cli, MistypedAndNegativeValuesNameTheField) {
  const Result typed = Vigil("config --set estimator.initial.p_m=abc");
  EXPECT_EQ(typed.exit_code, 2);
  EXPECT_TRUE(Contains(typed.output, "estimator.initial.p_m")) << typed.output;
  const Result negative = Vigil("config --set sim.imu.noise.accel_noise_density=-1");
  EXPECT_EQ(negative.exit_code, 2);
  EXPECT_TRUE(Contains(negative.output, "accel_noise_density")) << negative.output;
  const Result scenario = Vigil("run --scenario nowhere --out /tmp/vigil_cli_nowhere");
  EXPECT_EQ(scenario.exit_code, 2);
  EXPECT_TRUE(Contains(scenario.output, "nowhere")) << scenario.output;
}

TEST(Cli, MissingFileAndFolderExitTwo) {
  const Result file = Vigil("config --config /nonexistent/vigil.yaml");
  EXPECT_EQ(file.exit_code, 2);
  EXPECT_TRUE(Contains(file.output, "/nonexistent/vigil.yaml")) << file.output;
  const Result folder = Vigil("run --dataset /nonexistent/flight --out /tmp/vigil_cli_x");
  EXPECT_EQ(folder.exit_code, 2);
  EXPECT_TRUE(Contains(folder.output, "/nonexistent/flight")) << folder.output;
  const Result traj = Vigil(
      "run --scenario from_file --set sim.trajectory.file=/nonexistent.tum "
      "--out /tmp/vigil_cli_x");
  EXPECT_EQ(traj.exit_code, 2);
  EXPECT_TRUE(Contains(traj.output, "/nonexistent.tum")) << traj.output;
}

TEST(Cli, MalformedDatasetNamesFileAndLine) {
  const fs::path dir = TempDir("bad_dataset");
  const Result sim = Vigil(
      "simulate --scenario straight_level --set sim.trajectory.duration_s=2 "
      "--out " +
      dir.string());
  ASSERT_EQ(sim.exit_code, 0) << sim.output;
  const fs::path imu = dir / "mav0" / "imu0" / "data.csv";
  ASSERT_TRUE(fs::exists(imu));
  // Truncate the 5th data row and check the message, then a NaN, then a duplicate timestamp.
  std::ifstream in(imu);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  in.close();
  auto write_with = [&](std::size_t i, const std::string& replacement) {
    std::ofstream out(imu);
    for (std::size_t k = 0; k < lines.size(); ++k) out << (k == i ? replacement : lines[k]) << "\n";
  };
  const std::size_t row = 5;  // header is line 1
  const std::string line_ref = "data.csv:" + std::to_string(row + 1);
  write_with(row, lines[row].substr(0, lines[row].rfind(',')));
  Result r = Vigil("run --dataset " + dir.string() + " --out " + (dir / "out").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(Contains(r.output, line_ref)) << r.output;
  write_with(row, lines[row].substr(0, lines[row].rfind(',')) + ",nan");
  r = Vigil("run --dataset " + dir.string() + " --out " + (dir / "out").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(Contains(r.output, line_ref)) << r.output;
  // A repeated time stamp with other values (an exact repeat of a row is dropped and reported).
  write_with(row, lines[row - 1].substr(0, lines[row - 1].find(',')) +
                      lines[row].substr(lines[row].find(',')));
  r = Vigil("run --dataset " + dir.string() + " --out " + (dir / "out").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(Contains(r.output, line_ref)) << r.output;
}

TEST(Cli, RunWritesTheContractedOutputsAndEvalAgrees) {
  const fs::path dir = TempDir("run");
  const Result r = Vigil(
      "run --scenario zigzag_level --seed 3 --set sim.trajectory.duration_s=40 "
      "--out " +
      (dir / "run").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* f :
       {"trajectory.tum", "metrics.json", "resolved_config.yaml", "estimate.csv", "report.html"}) {
    EXPECT_TRUE(fs::exists(dir / "run" / f)) << f;
  }
  EXPECT_TRUE(Contains(r.output, "report: "));
  std::ifstream mj(dir / "run" / "metrics.json");
  const nlohmann::json m = nlohmann::json::parse(mj);
  for (const char* key :
       {"drift_pct_final", "drift_pct_from_gps_loss", "e2d_final_m", "e2d_max_m", "ate_m",
        "nees_pos_mean", "nees_att_mean", "flight_s", "wall_s", "realtime_factor"}) {
    EXPECT_TRUE(m.contains(key)) << key;
  }
  EXPECT_NEAR(m["flight_s"].get<double>(), 40.0, 0.1);

  // The resolved config reproduces the run.
  const Result again =
      Vigil("run --scenario zigzag_level --config " +
            (dir / "run" / "resolved_config.yaml").string() + " --out " + (dir / "again").string());
  ASSERT_EQ(again.exit_code, 0) << again.output;
  std::ifstream mj2(dir / "again" / "metrics.json");
  const nlohmann::json m2 = nlohmann::json::parse(mj2);
  EXPECT_EQ(m2["e2d_final_m"], m["e2d_final_m"]);

  // eval from the written files gives the same accuracy figures.
  const Result ev = Vigil("eval --groundtruth " + (dir / "run" / "truth.csv").string() +
                          " --estimate " + (dir / "run" / "estimate.csv").string() +
                          " --gps-loss-s 30 --out " + (dir / "eval").string());
  ASSERT_EQ(ev.exit_code, 0) << ev.output;
  std::ifstream ej(dir / "eval" / "metrics.json");
  const nlohmann::json e = nlohmann::json::parse(ej);
  EXPECT_NEAR(e["e2d_final_m"].get<double>(), m["e2d_final_m"].get<double>(), 1e-6);
  EXPECT_NEAR(e["ate_m"].get<double>(), m["ate_m"].get<double>(), 1e-3);
}

TEST(Cli, AConfigFileAloneFliesItsScenario) {
  const fs::path dir = TempDir("run_config_only");
  const std::string yaml = (dir / "flight.yaml").string();
  std::ofstream(yaml) << "sim:\n  scenario: zigzag_level\n  trajectory:\n    duration_s: 20\n";
  const Result r = Vigil("run --config " + yaml + " --seed 3 --out " + (dir / "run").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(Contains(r.output, "zigzag_level (seed 3)")) << r.output;
  // Nothing to say what to fly: a usage error.
  const Result none = Vigil("run --seed 3 --out " + (dir / "none").string());
  EXPECT_EQ(none.exit_code, 2) << none.output;
  EXPECT_TRUE(Contains(none.output, "--scenario, --dataset or a --config")) << none.output;
}

TEST(Cli, SimulatedDatasetReplaysLikeTheScenario) {
  const fs::path dir = TempDir("replay");
  const std::string common = "--seed 7 --set sim.trajectory.duration_s=35";
  ASSERT_EQ(Vigil("simulate --scenario straight_descending " + common + " --out " +
                  (dir / "data").string())
                .exit_code,
            0);
  const Result from_disk =
      Vigil("run --dataset " + (dir / "data").string() + " " + common +
            " --set sim.scenario=straight_descending --out " + (dir / "disk").string());
  ASSERT_EQ(from_disk.exit_code, 0) << from_disk.output;
  const Result direct =
      Vigil("run --scenario straight_descending " + common + " --out " + (dir / "direct").string());
  ASSERT_EQ(direct.exit_code, 0) << direct.output;
  std::ifstream a(dir / "disk" / "metrics.json"), b(dir / "direct" / "metrics.json");
  const nlohmann::json ma = nlohmann::json::parse(a), mb = nlohmann::json::parse(b);
  // The dataset's GPS is geodetic (vigil simulate writes WGS-84 fixes): the conversion to N and
  // back perturbs each fix at the 1e-9 m level, and the baro's static pressure round trip each
  // altitude at 1e-12 m, which the filter carries to a few µm (seed 7: 2 µm without air data,
  // 14 µm with baro, airspeed and magnetometer, whose states are correlated with the pose).
  EXPECT_NEAR(ma["e2d_final_m"].get<double>(), mb["e2d_final_m"].get<double>(),
              5e-5 * (1.0 + mb["e2d_final_m"].get<double>()));
  for (const char* key :
       {"baro_updates_accepted", "airspeed_updates_accepted", "mag_updates_accepted"}) {
    EXPECT_EQ(ma[key].get<int>(), mb[key].get<int>()) << key;
    EXPECT_GT(ma[key].get<int>(), 0) << key;
  }
}

TEST(Cli, TheTextureFolderIsFoundFromAnyWorkingDirectory) {
  // The default texture folder is relative (the shared data beside the checkout): run from
  // elsewhere, vigil finds it beside the source tree instead of rendering another texture.
  const fs::path beside_source = fs::path(VIGIL_SOURCE_DIR) / "../shared/data/textures";
  if (!fs::is_regular_file(beside_source / "pix4d_orthophoto_0p35m.tif")) {
    GTEST_SKIP() << "no orthophoto at " << beside_source << " to be found";
  }
  const fs::path elsewhere = TempDir("texture_cwd");
  const Result r = VigilIn(elsewhere.string(),
                           "run --scenario straight_level --set sim.trajectory.duration_s=8 "
                           "--set images.source=render --out run");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_FALSE(Contains(r.output, "no orthophoto")) << r.output;
}

TEST(Cli, RenderingWithoutAnOrthophotoSaysSo) {
  const fs::path elsewhere = TempDir("texture_none");
  const Result r = VigilIn(elsewhere.string(),
                           "run --scenario straight_level --set sim.trajectory.duration_s=8 "
                           "--set images.source=render --set "
                           "images.render.texture.texture_dir=no_such_folder --out run");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(Contains(r.output,
                       "no orthophoto in images.render.texture.texture_dir "
                       "'no_such_folder'"))
      << r.output;
  EXPECT_TRUE(Contains(r.output, "procedural texture")) << r.output;
}

TEST(Cli, EurocRunUsesItsCameraImagesByDefault) {
  const fs::path data = fs::path(VIGIL_SHARED_DATA_DIR) / "euroc_v101_micro";
  if (!fs::is_directory(data)) GTEST_SKIP() << "no shared data at " << data;
  const fs::path dir = TempDir("euroc");
  const Result r = Vigil("run --dataset " + data.string() + " --out " + (dir / "run").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::ifstream mj(dir / "run" / "metrics.json");
  const nlohmann::json m = nlohmann::json::parse(mj);
  EXPECT_EQ(m["images_source"], "folder");
  EXPECT_EQ(m["camera_frames"].get<int>(), 95);
  // The run ends with the images (run.end_at_last_frame), not 140 s of IMU later.
  EXPECT_LT(m["flight_s"].get<double>(), 6.0);
  EXPECT_EQ(m["status_final"], "ok");
  EXPECT_TRUE(m.contains("init_source") && m.contains("eval_alignment") &&
              m.contains("diverged_at_s"));
  // Issue 11: no truth in the start, the estimate in its own gauge, and the vehicle at rest for
  // all 95 frames, held by the zero-velocity update (camera flow ≈ 0): final 3-D error after
  // the position + yaw alignment within the 0.2 m (measured 0.003 m; 0.77 m without
  // the ZUPT).
  EXPECT_EQ(m["init_source"], "static");
  EXPECT_EQ(m["eval_alignment"], "posyaw");
  EXPECT_GT(m["zupt_updates"].get<int>(), 0);
  EXPECT_LE(m["e3d_final_m"].get<double>(), 0.2);
}

TEST(Cli, ABrokenImuIsReportedDivergedAndTheRunExitsOne) {
  // Gyro noise 1000 times what the filter is told (0.1 deg/s -> 100 deg/s per sample). GPS all
  // flight: the re-initialisation after the first divergence is lost again, which is final.
  const fs::path dir = TempDir("diverged");
  const Result r = Vigil("run --scenario straight_level --seed 106 --out " + dir.string() +
                         " --set sim.trajectory.duration_s=60 --set sim.gps.available_until_s=-1"
                         " --set sim.imu.noise.gyro_noise_density=0.1234134149488435"
                         " --set estimator.imu_noise_from_dataset=false");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_TRUE(Contains(r.output, "navigation diverged at")) << r.output;
  std::ifstream mj(dir / "metrics.json");
  const nlohmann::json m = nlohmann::json::parse(mj);
  EXPECT_EQ(m["status_final"], "diverged");
  EXPECT_TRUE(m["diverged_at_s"].is_number());
  EXPECT_FALSE(m["diverged_cause"].get<std::string>().empty());
}

TEST(Cli, ABenchTableCountsAndNamesADivergedSeed) {
  // The broken IMU of the test above, through `vigil bench paper`: the navigator detects the
  // divergence while the drift stays a finite number, so the seed would otherwise sit unmarked
  // in the mean. The table and the JSON must count it, name it and refuse a plain worst.
  const fs::path dir = TempDir("bench_diverged");
  const Result r = Vigil(
      "bench paper --seeds 1 --seed-start 106 --scenarios straight_level"
      " --modes msckf --jobs 1 --out " +
      dir.string() +
      " --set sim.trajectory.duration_s=60 --set sim.gps.available_until_s=-1"
      " --set sim.imu.noise.gyro_noise_density=0.1234134149488435"
      " --set estimator.imu_noise_from_dataset=false");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::ifstream mj(dir / "paper.json");
  const nlohmann::json j = nlohmann::json::parse(mj);
  ASSERT_EQ(j.size(), 1u);
  EXPECT_EQ(j[0]["seeds_diverged"], 1);
  EXPECT_EQ(j[0]["diverged_seeds"], nlohmann::json::array({106}));
  EXPECT_TRUE(j[0]["drift_pct_worst"].is_null());
  EXPECT_TRUE(j[0]["drift_pct_worst_finite"].is_number());
  std::ifstream md(dir / "paper.md");
  const std::string table((std::istreambuf_iterator<char>(md)), std::istreambuf_iterator<char>());
  EXPECT_TRUE(Contains(table, "| 1 (106) |")) << table;
  EXPECT_TRUE(Contains(table, "diverged (finite worst")) << table;
}

}  // namespace
}  // namespace vigil
