// Recorded GPS through the simulator and the integrity monitor (sim.gps.file, issue 17 item 4):
// a simulated flight's fixes written with the geodetic writer replay exactly; a recorded file with
// a labelled spoofing interval is detected by the default monitor while its genuine part raises
// no alarm; bad files name the key, the file and the line. In vigil_io_tests: it writes and reads
// the file with the io module.
#include <gtest/gtest.h>

#include <cmath>
#include <iomanip>
#include <sstream>
#include <string>
#include <vector>

#include "vigil/io/geodetic_gps_csv.h"
#include "vigil/io/io_test_util.h"
#include "vigil/pipeline/config.h"
#include "vigil/pipeline/integrity_gate.h"
#include "vigil/pipeline/run.h"
#include "vigil/sim/simulator.h"

namespace vigil {
namespace {

using io_test::Contains;
using io_test::FreshDir;
using io_test::MessageOf;
using io_test::WriteFile;

constexpr TimeNs kSecond = kNsPerSecond;

/// A short flight without camera (the file tests need only IMU and GPS), GPS throughout.
SimOptions ShortFlight(double duration_s) {
  SimOptions o;
  o.scenario = "straight_level";
  o.trajectory.duration_s = duration_s;
  o.gps.available_until_s = -1.0;
  o.camera_sim.enabled = false;
  return o;
}

/// The fixes of `data` geodetically around the simulator's origin, as a receiver would log them.
std::vector<GeodeticFix> Geodetic(const Dataset& data) {
  const LocalFrame frame(*data.geo_origin);
  std::vector<GeodeticFix> out;
  for (const GpsFix& f : data.gps) out.push_back(frame.ToGeodetic(f));
  return out;
}

/// Replays `path` through the simulator with `options` and `seed`.
Dataset Replay(SimOptions options, std::uint64_t seed, const std::string& path) {
  options.gps.file = path;
  const GeodeticGpsLog log = ReadSimGpsFile(options.gps);
  return Simulate(options, seed, {}, &log);
}

TEST(SimGpsFile, SimulatedFixesWrittenAndReplayedAreTheSameFixes) {
  SimOptions o = ShortFlight(40.0);
  o.gps.report_velocity = true;
  o.gps.sigma_horizontal_m = 0.7;  // not the defaults: the file's sigmas must be the ones used
  o.gps.sigma_vertical_m = 1.3;
  o.gps.sigma_velocity_mps = 0.15;
  const Dataset sim = Simulate(o, 101);
  ASSERT_EQ(sim.gps.size(), 201u);  // 5 Hz over [0, 40] s
  const std::string path = FreshDir("sim_gps_round_trip") + "/gps.csv";
  WriteGeodeticGpsCsv(path, Geodetic(sim));

  // Replayed with other configured sigmas: the file's own accuracy wins.
  SimOptions replay_options = o;
  replay_options.gps.sigma_horizontal_m = 5.0;
  replay_options.gps.sigma_vertical_m = 9.0;
  replay_options.gps.sigma_velocity_mps = 2.0;
  replay_options.gps.rate_hz = 1.0;            // the file is the GPS: no effect
  replay_options.gps.report_velocity = false;  // idem: the file has velocity
  const Dataset replay = Replay(replay_options, 101, path);
  EXPECT_TRUE(replay.warnings.empty());
  ASSERT_EQ(replay.gps.size(), sim.gps.size());
  ASSERT_EQ(replay.gps_attacked.size(), sim.gps.size());
  const LocalFrame frame(o.origin);
  for (std::size_t i = 0; i < sim.gps.size(); ++i) {
    const GpsFix& a = sim.gps[i];
    const GpsFix& b = replay.gps[i];
    EXPECT_EQ(b.t_ns, a.t_ns);
    // Shortest round-trip numbers in the file: only the geodetic conversion's round-off is left.
    EXPECT_LT((b.p_N - a.p_N).norm(), 1e-6) << "fix " << i;
    // The file states σ_h, σ_v in the NED axes at the fix; N's axes differ from those by the
    // angle at the Earth's centre (0.009 deg per km), so the replayed R_p is the file's accuracy
    // rotated into N, and differs from the simulator's diag in N by that rotation only.
    const Eigen::Matrix3d R_NL = frame.R_NL(frame.ToGeodetic(b.p_N));
    const Eigen::Matrix3d R_file =
        R_NL * Eigen::Vector3d(0.49, 0.49, 1.69).asDiagonal() * R_NL.transpose();
    EXPECT_LT((b.R_p - R_file).norm(), 1e-7) << "fix " << i;  // second order in that angle
    EXPECT_LT((b.R_p - a.R_p).norm(), 1e-3) << "fix " << i;   // 1 km from the origin at most
    ASSERT_TRUE(b.v_N.has_value());
    EXPECT_LT((*b.v_N - *a.v_N).norm(), 1e-9) << "fix " << i;
    EXPECT_LT((b.R_v - a.R_v).norm(), 1e-9) << "fix " << i;
    EXPECT_FALSE(replay.gps_attacked[i]);
  }
  // The other sensors do not depend on where the GPS comes from.
  ASSERT_EQ(replay.imu.size(), sim.imu.size());
  for (std::size_t k = 0; k < sim.imu.size(); ++k) {
    ASSERT_EQ(replay.imu[k].a_B, sim.imu[k].a_B);
    ASSERT_EQ(replay.imu[k].w_B, sim.imu[k].w_B);
  }
}

TEST(SimGpsFile, FileWithoutSigmasTakesTheConfiguredOnes) {
  const SimOptions o = ShortFlight(10.0);
  const Dataset sim = Simulate(o, 101);
  std::string text = "#timestamp [ns],latitude [deg],longitude [deg],altitude [m]\n";
  const std::vector<GeodeticFix> fixes = Geodetic(sim);
  for (const GeodeticFix& f : fixes) {
    std::ostringstream row;
    row << std::setprecision(17) << f.t_ns << "," << f.position.lat_deg << "," << f.position.lon_deg
        << "," << f.position.h_m << "\n";
    text += row.str();
  }
  SimOptions replay_options = o;
  replay_options.gps.sigma_horizontal_m = 2.5;
  replay_options.gps.sigma_vertical_m = 4.5;
  const Dataset replay =
      Replay(replay_options, 101, WriteFile(FreshDir("sim_gps_no_sigma") + "/gps.csv", text));
  ASSERT_EQ(replay.gps.size(), sim.gps.size());
  // Near the origin the fix's NED axes are N's: R_p = diag(σ_h², σ_h², σ_v²).
  const Eigen::Vector3d expected(2.5 * 2.5, 2.5 * 2.5, 4.5 * 4.5);
  EXPECT_LT((replay.gps.back().R_p.diagonal() - expected).norm(), 1e-3);
  EXPECT_FALSE(replay.gps.back().v_N.has_value());
}

TEST(SimGpsFile, StreamKeepsOffTickFixesInTimeOrderWithTheirOwnTimes) {
  SimOptions o = ShortFlight(5.0);
  o.camera_sim.enabled = true;  // frames on every 10th tick: the fixes must sit between them
  const Dataset sim = Simulate(o, 102);
  std::vector<GeodeticFix> fixes = Geodetic(sim);
  for (GeodeticFix& f : fixes) f.t_ns += 1'234'567;  // between two IMU ticks (5 ms apart)
  fixes.pop_back();                                  // the last one would be after the flight
  o.gps.file = FreshDir("sim_gps_off_tick") + "/gps.csv";
  WriteGeodeticGpsCsv(o.gps.file, fixes);
  const GeodeticGpsLog log = ReadSimGpsFile(o.gps);
  SimulationStream stream(o, 102, {}, &log);
  StreamSample s;
  TimeNs last = -1;
  int order_rank_last = -1;
  std::size_t gps = 0;
  while (stream.Next(s)) {
    const int rank = static_cast<int>(s.kind);  // the tie order truth, IMU, GPS, frame
    ASSERT_TRUE(s.t_ns() > last || (s.t_ns() == last && rank > order_rank_last))
        << "sample at " << s.t_ns() << " ns out of order";
    last = s.t_ns();
    order_rank_last = rank;
    if (s.kind == SampleKind::kGps) {
      ASSERT_LT(gps, fixes.size());
      EXPECT_EQ(s.gps.t_ns, fixes[gps].t_ns);
      ++gps;
    }
  }
  EXPECT_EQ(gps, fixes.size());
}

TEST(SimGpsFile, LabelsComeFromTheColumnOrFromTheConfigWhichWins) {
  const SimOptions o = ShortFlight(20.0);
  const Dataset sim = Simulate(o, 103);
  std::vector<bool> column(sim.gps.size(), false);
  for (std::size_t i = 0; i < sim.gps.size(); ++i) column[i] = sim.gps[i].t_ns >= 5 * kSecond;
  const std::string path = FreshDir("sim_gps_labels") + "/gps.csv";
  WriteGeodeticGpsCsv(path, Geodetic(sim), column);

  const Dataset from_column = Replay(o, 103, path);
  EXPECT_EQ(from_column.gps_attacked, column);

  SimOptions relabelled = o;
  relabelled.gps.file_attacks = "2:1, 10:2.5";
  const Dataset from_config = Replay(relabelled, 103, path);
  ASSERT_EQ(from_config.gps.size(), sim.gps.size());
  for (std::size_t i = 0; i < sim.gps.size(); ++i) {
    const TimeNs t = sim.gps[i].t_ns;
    const bool expected =
        (t >= 2 * kSecond && t < 3 * kSecond) || (t >= 10 * kSecond && t < 12'500'000'000);
    EXPECT_EQ(from_config.gps_attacked[i], expected) << "fix at " << ToSeconds(t) << " s";
  }
  ASSERT_EQ(from_config.warnings.size(), 1u);
  EXPECT_TRUE(Contains(from_config.warnings[0], "sim.gps.file_attacks")) << from_config.warnings[0];
}

TEST(SimGpsFile, ASimulatedAttackActsOnTheRecordedFixes) {
  const SimOptions o = ShortFlight(20.0);
  const Dataset sim = Simulate(o, 104);
  const std::string path = FreshDir("sim_gps_attack_on_file") + "/gps.csv";
  WriteGeodeticGpsCsv(path, Geodetic(sim));
  SimOptions attacked = o;
  attacked.gps.attack.type = GpsAttackType::kJump;
  attacked.gps.attack.start_s = 10.0;
  attacked.gps.attack.magnitude_m = 50.0;
  attacked.gps.attack.direction_deg = 90.0;  // east
  attacked.gps.file_attacks = "2:1";         // the file's own label stays
  const Dataset replay = Replay(attacked, 104, path);
  ASSERT_EQ(replay.gps.size(), sim.gps.size());
  for (std::size_t i = 0; i < sim.gps.size(); ++i) {
    const double t = ToSeconds(sim.gps[i].t_ns);
    const Eigen::Vector3d offset =
        t >= 10.0 ? Eigen::Vector3d(0.0, 50.0, 0.0) : Eigen::Vector3d::Zero();
    EXPECT_LT((replay.gps[i].p_N - sim.gps[i].p_N - offset).norm(), 1e-6) << "t = " << t;
    EXPECT_EQ(replay.gps_attacked[i], t >= 10.0 || (t >= 2.0 && t < 3.0)) << "t = " << t;
  }
}

/// The must-show case of issue 17: a recorded GPS file (a simulated flight's fixes, seed >= 101)
/// in which 60 s of fixes were spoofed and labelled, run through the default configuration (the
/// integrity monitor on the simulated camera), GPS over the whole flight. The attack must be
/// detected within the delays of `vigil bench integrity` (jumps >= 20 m within 1 s, ramps
/// >= 1 m/s within 20 s) and no alarm raised on the genuine fixes before or after it.
RunRecord RunRecordedAttack(const std::string& name, std::uint64_t seed, bool ramp) {
  Config c;
  c.sim.scenario = "straight_level";
  c.sim.trajectory.duration_s = 150.0;
  c.sim.gps.available_until_s = -1.0;
  const Dataset genuine = Simulate(c.sim, seed);
  std::vector<GeodeticFix> fixes = Geodetic(genuine);
  std::vector<bool> attacked(fixes.size(), false);
  const LocalFrame frame(*genuine.geo_origin);
  const Eigen::Vector3d east(0.0, 1.0, 0.0);
  for (std::size_t i = 0; i < fixes.size(); ++i) {
    const double t = ToSeconds(genuine.gps[i].t_ns);
    if (t < 60.0 || t >= 120.0) continue;
    GpsFix spoofed = genuine.gps[i];
    spoofed.p_N += (ramp ? 2.0 * (t - 60.0) : 50.0) * east;
    fixes[i] = frame.ToGeodetic(spoofed);
    attacked[i] = true;
  }
  c.sim.gps.file = FreshDir(name) + "/gps.csv";
  WriteGeodeticGpsCsv(c.sim.gps.file, fixes, attacked);

  const GeodeticGpsLog log = ReadSimGpsFile(c.sim.gps);
  const Dataset replay = Simulate(c.sim, seed, {}, &log);
  EXPECT_EQ(replay.gps_attacked, attacked);
  RunRecord r = RunFilter(replay, c);
  EXPECT_EQ(ResolveIntegrityMode(c.integrity, c.estimator, replay), IntegrityMode::kMonitor);
  return r;
}

TEST(SimGpsFile, RecordedGpsWithALabelled50mJumpIsDetectedWithin1sAndNoFalseAlarm) {
  const RunRecord r = RunRecordedAttack("sim_gps_jump", 105, false);
  EXPECT_EQ(r.metrics.gps_attack_detected, 1);
  EXPECT_LE(r.metrics.gps_detect_delay_s, 1.0);
  EXPECT_EQ(r.metrics.gps_false_alarms, 0);
}

TEST(SimGpsFile, RecordedGpsWithALabelled2mpsRampIsDetectedWithin20sAndNoFalseAlarm) {
  const RunRecord r = RunRecordedAttack("sim_gps_ramp", 106, true);
  EXPECT_EQ(r.metrics.gps_attack_detected, 1);
  EXPECT_LE(r.metrics.gps_detect_delay_s, 20.0);
  EXPECT_EQ(r.metrics.gps_false_alarms, 0);
}

TEST(SimGpsFile, AMissingFileNamesTheKeyAndThePath) {
  GpsSimOptions gps;
  gps.file = "/nonexistent/gps.csv";
  const std::string msg = MessageOf([&] { ReadSimGpsFile(gps); });
  EXPECT_TRUE(Contains(msg, "sim.gps.file: /nonexistent/gps.csv: cannot open file")) << msg;
}

TEST(SimGpsFile, ABadRowNamesTheKeyTheFileAndTheLine) {
  const std::string path = WriteFile(FreshDir("sim_gps_bad_row") + "/gps.csv",
                                     "#timestamp [ns],latitude [deg],longitude [deg],altitude [m]\n"
                                     "0,47.397742,8.545594,638\n"
                                     "200000000,47.39775,north,638\n");
  GpsSimOptions gps;
  gps.file = path;
  const std::string msg = MessageOf([&] { ReadSimGpsFile(gps); });
  EXPECT_TRUE(Contains(msg, "sim.gps.file: " + path + ":3: column 3")) << msg;  // file:line
}

TEST(SimGpsFile, AFileOutsideTheFlightIsAnErrorAndPartlyOutsideAWarning) {
  SimOptions o = ShortFlight(10.0);
  const std::string header = "#timestamp [ns],latitude [deg],longitude [deg],altitude [m]\n";
  o.gps.file = WriteFile(FreshDir("sim_gps_no_overlap") + "/gps.csv",
                         header +
                             "20000000000,47.397742,8.545594,638\n"
                             "21000000000,47.39775,8.545594,638\n");
  GeodeticGpsLog log = ReadSimGpsFile(o.gps);
  std::string msg = MessageOf([&] { Simulate(o, 101, {}, &log); });
  EXPECT_TRUE(Contains(msg, "sim.gps.file: " + o.gps.file + ": no fix inside the flight")) << msg;
  EXPECT_TRUE(Contains(msg, "20 to 21 s")) << msg;

  // first_fix moves the file's start to t = 0: the same file then overlaps.
  o.gps.file_time = GpsFileTime::kFirstFix;
  const Dataset shifted = Simulate(o, 101, {}, &log);
  ASSERT_EQ(shifted.gps.size(), 2u);
  EXPECT_EQ(shifted.gps[1].t_ns, kSecond);
  EXPECT_TRUE(shifted.warnings.empty());

  o.gps.file_time = GpsFileTime::kFlight;
  o.gps.file = WriteFile(FreshDir("sim_gps_partial") + "/gps.csv",
                         header +
                             "9000000000,47.397742,8.545594,638\n"
                             "11000000000,47.39775,8.545594,638\n");
  log = ReadSimGpsFile(o.gps);
  const Dataset partial = Simulate(o, 101, {}, &log);
  ASSERT_EQ(partial.gps.size(), 1u);
  ASSERT_EQ(partial.warnings.size(), 1u);
  EXPECT_TRUE(
      Contains(partial.warnings[0], "dropped 1 fixes outside the flight (0 before, 1 after)"))
      << partial.warnings[0];
}

TEST(SimGpsFile, ConfigMistakesNameTheirKey) {
  SimOptions o = ShortFlight(10.0);
  o.gps.file = "/some/gps.csv";
  std::string msg = MessageOf([&] { Simulate(o, 101); });  // set, but nothing loaded it
  EXPECT_TRUE(Contains(msg, "sim.gps.file: set to '/some/gps.csv'")) << msg;

  o.gps.file_attacks = "60:";
  msg = MessageOf([&] { o.Validate("sim"); });
  EXPECT_TRUE(Contains(msg, "sim.gps.file_attacks: item '60:'")) << msg;
  o.gps.file_attacks = "60:0";
  msg = MessageOf([&] { o.Validate("sim"); });
  EXPECT_TRUE(Contains(msg, "length that is not positive")) << msg;
  o.gps.file_attacks = "";

  o.gps.sigma_horizontal_m = 0.0;
  msg = MessageOf([&] { ReadSimGpsFile(o.gps); });
  EXPECT_TRUE(Contains(msg, "sim.gps.sigma_horizontal_m: must be > 0 with sim.gps.file")) << msg;

  SimOptions labels_only = ShortFlight(10.0);
  labels_only.gps.file_attacks = "1:1";
  msg = MessageOf([&] { Simulate(labels_only, 101); });
  EXPECT_TRUE(Contains(msg, "sim.gps.file_attacks")) << msg;
}

}  // namespace
}  // namespace vigil
