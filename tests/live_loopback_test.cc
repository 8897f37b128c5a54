// `vigil replay` → `vigil live` over 127.0.0.1 (issue 16): the autopilot link end to end on one
// machine, camera included. Short flights played faster than real time keep the tests short; the
// real-time figures (latency, loss, drift against the batch run on 3 km flights) are the benchmark
// bench/live_loopback.sh.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>
#include <unistd.h>

#include "tool_runner.h"
#include "vigil/io/run_io.h"
#include "vigil/link/byte_link.h"

namespace vigil {
namespace {

using testing_tool::Contains;
using testing_tool::TempDir;
using testing_tool::Vigil;

nlohmann::json ReadJson(const std::filesystem::path& p) {
  std::ifstream in(p);
  EXPECT_TRUE(in.good()) << p;
  nlohmann::json j;
  if (in) in >> j;
  return j;
}

/// A UDP port of this process's own (parallel ctest runs must not share one), below Linux's
/// ephemeral range (32768-60999) so that no sender's own port can hold it.
int Port(int k) { return 20000 + static_cast<int>((::getpid() * 7 + k) % 12000); }

/// Runs `replay_args` in the background and `live_args` in the foreground, the latter once
/// `wait_for` exists (the aircraft config the replay writes before it starts playing).
void Loopback(const std::string& replay_args, const std::string& live_args,
              const std::string& wait_for, testing_tool::Result* replay,
              testing_tool::Result* live) {
  std::thread r([&] { *replay = Vigil("replay " + replay_args); });
  for (int k = 0; k < 300 && !wait_for.empty() && !std::filesystem::exists(wait_for); ++k) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  *live = Vigil("live " + live_args);
  r.join();
}

/// Simulates `flight` (with rendered images) into dir/data and runs it in batch into dir/batch.
void SimulateAndRun(const std::filesystem::path& dir, const std::string& flight) {
  const std::string data = (dir / "data").string();
  ASSERT_EQ(Vigil("simulate " + flight + " --out " + data).exit_code, 0);
  const auto batch = Vigil("run --dataset " + data + " --out " + (dir / "batch").string());
  ASSERT_EQ(batch.exit_code, 0) << batch.output;
}

/// Plays dir/data at 2x into a live run, camera included (images through dir/cam, the aircraft
/// config the replay states), with the replay's records in dir/replay and live's in dir/live.
void PlayIntoLive(const std::filesystem::path& dir, int port_number) {
  const std::string data = (dir / "data").string();
  const std::string cam = (dir / "cam").string();
  std::filesystem::create_directories(cam);
  const std::string port = std::to_string(port_number);
  const std::string air = (dir / "aircraft.yaml").string();
  testing_tool::Result replay, live;
  Loopback("--dataset " + data + " --mavlink udp:127.0.0.1:" + port + " --camera-out " + cam +
               " --out " + (dir / "replay").string() + " --aircraft-config " + air +
               " --speed 2 --lead 2",
           "--mavlink udp:127.0.0.1:" + port + " --camera " + cam + " --camera-calib " + data +
               "/mav0/cam0/sensor.yaml --gravity 9.81 --config " + air + " --out " +
               (dir / "live").string() + " --duration 90 --stop-when-quiet 2",
           air, &replay, &live);
  ASSERT_EQ(replay.exit_code, 0) << replay.output;
  ASSERT_EQ(live.exit_code, 0) << live.output;
}

/// RMS of the horizontal distance between two trajectories at the times of `a` inside `b`.
double RmsHorizontalDifference(const std::vector<EstimateSample>& a,
                               const std::vector<EstimateSample>& b, std::size_t* n) {
  double sum = 0.0;
  *n = 0;
  std::size_t j = 0;
  for (const EstimateSample& x : a) {
    while (j + 1 < b.size() && b[j + 1].t_ns <= x.t_ns) ++j;
    if (j + 1 >= b.size() || b[j].t_ns > x.t_ns) continue;
    const double u =
        static_cast<double>(x.t_ns - b[j].t_ns) / static_cast<double>(b[j + 1].t_ns - b[j].t_ns);
    const Eigen::Vector3d p = (1.0 - u) * b[j].p_NB + u * b[j + 1].p_NB;
    sum += (x.p_NB - p).head<2>().squaredNorm();
    ++*n;
  }
  return *n ? std::sqrt(sum / static_cast<double>(*n)) : NAN;
}

TEST(LiveLoopback, CameraFlightAtTwiceRealTimeMatchesTheBatchRun) {
  const auto dir = TempDir("vigil_loopback_", "camera");
  // 24 s: GPS for the first 12 s, then camera and air data alone.
  const std::string flight =
      "--scenario straight_level --seed 105 --set sim.trajectory.duration_s=24 "
      "--set sim.gps.available_until_s=12 --set images.source=render";
  SimulateAndRun(dir, flight);
  if (HasFatalFailure()) return;

  PlayIntoLive(dir, Port(1));
  if (HasFatalFailure()) return;

  const nlohmann::json lj = ReadJson(dir / "live" / "live.json");
  const nlohmann::json rj = ReadJson(dir / "replay" / "replay.json");
  // Nothing lost on the way: every IMU message and image the replay sent was used.
  EXPECT_EQ(lj["input"]["imu"].get<int>(), 24 * 200 + 1);
  EXPECT_EQ(lj["parser"]["bad_crc"].get<int>(), 0);
  EXPECT_EQ(lj["stream"]["dropped_queue_full"].get<int>(), 0);
  EXPECT_EQ(lj["camera"]["tracked"].get<int>(), rj["frames_written"].get<int>());
  EXPECT_EQ(lj["camera"]["before_clock"].get<int>(), 0) << "TIMESYNC answered before the images";
  EXPECT_EQ(lj["clock"]["source"].get<std::string>(), "timesync");
  // No --origin: N is anchored at the HOME_POSITION the replay sent, the data's own origin, so
  // the estimates below compare with the batch run's without an offset.
  EXPECT_TRUE(lj["input"]["origin_from_home"].get<bool>());
  EXPECT_NEAR(lj["clock"]["rate"].get<double>(), 2.0, 1e-3) << "the autopilot's clock runs 2x";
  // ODOMETRY at the configured 50 Hz from the start of the solution to the end.
  const int odometry = rj["received"]["ODOMETRY"].get<int>();
  EXPECT_GT(odometry, 40 * 20);
  EXPECT_LE(odometry, 50 * 24 + 1);

  // The estimates the autopilot decoded follow the batch run of the same data: the filter is
  // the same, the inputs differ by float32 rounding and by the clock mapping of the images
  // (a few µs), to which the visual-inertial solution is sensitive at the decimetre level.
  const std::vector<EstimateSample> batch_est =
      ReadEstimateFile((dir / "batch" / "estimate.csv").string());
  const std::vector<EstimateSample> odo =
      ReadEstimateFile((dir / "replay" / "odometry.tum").string());
  std::size_t n = 0;
  const double rms = RmsHorizontalDifference(odo, batch_est, &n);
  EXPECT_GT(n, 500u);
  EXPECT_LT(rms, 1.0) << "ODOMETRY vs the batch estimate, m";
  // And the truth: the final error of the live output is that of a working filter.
  const auto eval =
      Vigil("eval --groundtruth " + (dir / "replay" / "truth.csv").string() + " --estimate " +
            (dir / "replay" / "odometry.tum").string() + " --out " + (dir / "eval").string());
  ASSERT_EQ(eval.exit_code, 0) << eval.output;
  const nlohmann::json ej = ReadJson(dir / "eval" / "metrics.json");
  const nlohmann::json bj = ReadJson(dir / "batch" / "metrics.json");
  EXPECT_LT(ej["e2d_final_m"].get<double>(), bj["e2d_final_m"].get<double>() + 1.0);
}

TEST(LiveLoopback, SpoofingAlarmReachesTheAutopilot) {
  const auto dir = TempDir("vigil_loopback_", "spoof");
  // A 50 m jump 24 s into a 34 s flight with GPS throughout, played at 2x. The monitor that
  // catches it is the camera's (without a camera integrity.mode auto is none): rendered images.
  // It may declare only once proven (integrity.health_*: a 10 s window of agreeing fixes after
  // the start), which a flight's first 15 s do not always give: the attack comes later.
  const std::string flight =
      "--scenario straight_level --seed 106 --set sim.trajectory.duration_s=34 "
      "--set sim.gps.available_until_s=-1 --set sim.gps.attack.type=jump "
      "--set sim.gps.attack.start_s=24 --set sim.gps.attack.magnitude_m=50 "
      "--set images.source=render";
  SimulateAndRun(dir, flight);
  if (HasFatalFailure()) return;
  const nlohmann::json bj = ReadJson(dir / "batch" / "metrics.json");
  ASSERT_GT(bj["gps_attack_detected"].get<double>(), 0.5) << "the batch run detects it";

  PlayIntoLive(dir, Port(2));
  if (HasFatalFailure()) return;
  const nlohmann::json rj = ReadJson(dir / "replay" / "replay.json");
  ASSERT_FALSE(rj["detection_delay_s"].is_null()) << "no rejected verdict reached the replay";
  // The verdict of the same fix as the batch run's detection (the same filter and monitor; the
  // inputs differ by float32 and degE7 rounding), within one fix interval.
  EXPECT_NEAR(rj["detection_delay_s"].get<double>(), bj["gps_detect_delay_s"].get<double>(), 0.21);
  // The alarm arrives a delay window (0.3 s) and the link later, at most a second or so.
  EXPECT_LT(rj["alarm_arrival_delay_s"].get<double>(), rj["detection_delay_s"].get<double>() + 1.0);
  std::ifstream st(dir / "replay" / "statustext.csv");
  const std::string text((std::istreambuf_iterator<char>(st)), std::istreambuf_iterator<char>());
  EXPECT_TRUE(Contains(text, "vigil GPS rejected")) << text;
}

TEST(LiveLoopback, BrokenFramesAreCountedAndSkipped) {
  const auto dir = TempDir("vigil_loopback_", "broken");
  const std::string flight =
      "--scenario straight_level --seed 107 --set sim.trajectory.duration_s=12 "
      "--set sim.gps.available_until_s=-1";
  const std::string port = std::to_string(Port(3));
  // Garbage from a second sender while the flight plays: a cut frame, a bad checksum, noise.
  std::thread noise([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(2500));
    const Endpoint e = ParseEndpoint("udp:127.0.0.1:" + port, "test");
    std::unique_ptr<ByteLink> link = OpenConnecting(e);
    const std::vector<std::uint8_t> bad_crc = {0xFD, 9, 0, 0, 0, 1, 1, 0, 0,    0,   1,
                                               2,    3, 4, 5, 6, 7, 8, 9, 0xAB, 0xCD};
    const std::vector<std::uint8_t> cut = {0xFD, 28, 0, 0, 0, 1, 1, 30, 0, 0, 1, 2, 3};
    const std::vector<std::uint8_t> junk = {0x00, 0x11, 0x22, 0xFE, 0x03, 0x99};
    for (int k = 0; k < 20; ++k) {
      link->Write(bad_crc);
      link->Write(cut);
      link->Write(junk);
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  });
  testing_tool::Result replay, live;
  Loopback(flight + " --mavlink udp:127.0.0.1:" + port + " --speed 4 --lead 2",
           "--mavlink udp:127.0.0.1:" + port + " --gravity 9.81 --out " + (dir / "live").string() +
               " --duration 90 --stop-when-quiet 2",
           "", &replay, &live);
  noise.join();
  ASSERT_EQ(live.exit_code, 0) << live.output;
  const nlohmann::json lj = ReadJson(dir / "live" / "live.json");
  EXPECT_GT(lj["parser"]["bad_crc"].get<int>() + lj["parser"]["bytes_skipped"].get<int>(), 20);
  EXPECT_EQ(lj["input"]["imu"].get<int>(), 12 * 200 + 1) << "every good frame still arrived";
  EXPECT_EQ(lj["input"]["other_system"].get<int>(), 0);
}

TEST(LiveLoopback, RefusesBadArgumentsNamingThem) {
  const auto dir = TempDir("vigil_loopback_", "args");
  const std::string out = " --out " + (dir / "o").string();
  auto r = Vigil("live --mavlink tcp:127.0.0.1:5760" + out);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(Contains(r.output, "--mavlink")) << r.output;
  r = Vigil("live --mavlink udp:127.0.0.1:14550 --origin 91,8,400" + out);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(Contains(r.output, "--origin")) << r.output;
  r = Vigil("live --mavlink udp:127.0.0.1:14550 --camera " + (dir / "nope.mp4").string() + out);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(Contains(r.output, "--camera-calib")) << r.output;
  // A camera folder without its sensor.yaml: waited for, then refused at the end of --duration.
  std::filesystem::create_directories(dir / "cam_empty");
  r = Vigil("live --mavlink udp:127.0.0.1:14550 --duration 1 --camera " +
            (dir / "cam_empty").string() + out);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(Contains(r.output, "no calibration")) << r.output;
  r = Vigil("live --mavlink udp:127.0.0.1:14550 --send-messages odometry --send-messages fly" +
            out);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(Contains(r.output, "fly")) << r.output;
  // Nobody sends: a run of one second ends with no fix to anchor the frame, a failure.
  r = Vigil("live --mavlink udp:127.0.0.1:" + std::to_string(Port(4)) + " --duration 1" + out);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(Contains(r.output, "GPS fix")) << r.output;
  r = Vigil(
      "replay --scenario straight_level --set images.source=none --mavlink "
      "udp:127.0.0.1:9 --camera-out " +
      (dir / "cam").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(Contains(r.output, "images.source none")) << r.output;
}

}  // namespace
}  // namespace vigil
