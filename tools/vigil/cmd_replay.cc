// vigil replay: plays a flight as an autopilot would stream it (issue 16), so that `vigil live`
// can be tested end to end on one machine. The sensors go over MAVLink to the given endpoint at
// real time (or --speed times it): HIGHRES_IMU (IMU, and the magnetometer, pressure altitude and
// differential pressure in the same message when they share the IMU's instant), GPS_RAW_INT each
// fix its receiver latency after its time of validity, ATTITUDE (the truth) at 10 Hz and
// SYSTEM_TIME once a second; TIMESYNC requests are answered with the autopilot's clock. The
// camera is wired to the companion, not to the autopilot: its images are written, each when its
// time comes, into --camera-out, named by their capture time in the companion's clock (the
// steady clock both programs share on one machine), with the camera's sensor.yaml beside them.
//
// What comes back is recorded as an autopilot's log would: ODOMETRY as odometry.tum, the
// integrity messages as statustext.csv and verdict.csv, and replay.json with the counts, the
// sends that fell behind their time, and the attack's detection delays when the flight has a
// simulated attack. truth.csv is the truth that was played (for `vigil eval`).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fmt/format.h>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <thread>

#include "commands.h"
#include "common.h"
#include "vigil/core/error.h"
#include "vigil/io/camera_yaml.h"
#include "vigil/io/euroc.h"
#include "vigil/io/trajectory_io.h"
#include "vigil/link/byte_link.h"
#include "vigil/link/mavlink_input.h"
#include "vigil/link/mavlink_output.h"
#include "vigil/mavlink/codec.h"
#include "vigil/mavlink/messages.h"
#include "vigil/render/flight.h"
#include "vigil/render/image_folder.h"
#include "vigil/render/renderer.h"
#include "vigil/sensors/stream.h"
#include "vigil/sim/simulator.h"

namespace vigil::cli {
namespace {

namespace fs = std::filesystem;

TimeNs SteadyNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

std::uint64_t Us(TimeNs t) { return t > 0 ? static_cast<std::uint64_t>(t / 1000) : 0; }

constexpr std::uint16_t kImuBits = mav_enum::kHighresAcc | mav_enum::kHighresGyro;
constexpr std::uint16_t kMagBits = mav_enum::kHighresMag;
constexpr std::uint16_t kDiffPressureBit = mav_enum::kHighresDiffPressure;
constexpr std::uint16_t kPressureAltBit = mav_enum::kHighresPressureAlt;

/// What the replay heard back from vigil live.
struct Heard {
  std::vector<PoseSample> odometry;
  std::uint64_t odometry_count = 0;
  std::vector<std::string> statustext_rows;      // t_s,severity,text
  std::vector<std::pair<TimeNs, int>> verdicts;  // VGL_GPS: (decision time, value)
  std::vector<TimeNs> verdict_arrival;           // autopilot time of arrival
  std::map<std::uint32_t, std::uint64_t> received;
  std::uint64_t timesync_answered = 0;
  std::optional<TimeNs> first_critical_arrival;
  std::uint8_t last_reset_counter = 0;
  std::uint64_t resets_seen = 0;
};

/// One camera image to play: from a file, or rendered at its time.
struct PlayFrame {
  TimeNs t_ns;
  std::string path;  // empty: render
};

}  // namespace

void RegisterReplay(CLI::App& app) {
  struct Args {
    ConfigArgs config;
    std::string scenario;
    std::string dataset;
    std::optional<std::uint64_t> seed;
    std::string mavlink;
    std::string camera_out;
    std::string out;
    std::string aircraft_config;
    std::string camera_clock = "companion";
    double speed = 1.0;
    double linger_s = 2.0;
    double lead_s = 1.0;
    int sysid = 1;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "replay", "play a flight as an autopilot's MAVLink stream (and its camera into a folder)");
  auto* scen = cmd->add_option("--scenario", args->scenario, "simulate this scenario and play it");
  auto* data = cmd->add_option("--dataset", args->dataset, "dataset folder to play")
                   ->check(CLI::ExistingDirectory);
  scen->excludes(data);
  cmd->add_option("--seed", args->seed, "simulator seed (default: run.seed)");
  cmd->add_option("--mavlink", args->mavlink, "udp:HOST:PORT (vigil live's) or serial:DEVICE")
      ->required();
  cmd->add_option("--camera-out", args->camera_out,
                  "folder to write the camera images into as their time comes");
  cmd->add_option("--out", args->out,
                  "folder for truth.csv, odometry.tum, statustext.csv, verdict.csv, replay.json");
  cmd->add_option("--aircraft-config", args->aircraft_config,
                  "write what the flight states about its sensors as a vigil config for live "
                  "(declination, sensor σ, IMU noise), before playing");
  cmd->add_option("--camera-clock", args->camera_clock,
                  "clock the image file names are stamped in: companion (the steady clock, as a "
                  "camera on the companion computer) or autopilot (the flight's time, exact)")
      ->check(CLI::IsMember({"companion", "autopilot"}));
  cmd->add_option("--speed", args->speed, "times real time")->check(CLI::Range(0.01, 1000.0));
  cmd->add_option("--linger", args->linger_s, "listen this long after the end, s")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--lead", args->lead_s, "wait this long before the first message, s")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--sysid", args->sysid, "the autopilot's system id")->check(CLI::Range(1, 255));
  AddConfigOptions(*cmd, args->config);
  cmd->callback([args] {
    if (args->scenario.empty() && args->dataset.empty()) {
      throw CLI::RequiredError("--scenario or --dataset");
    }
    const Config config = LoadScenarioConfig(args->config, args->scenario, args->seed);

    // ---- the flight --------------------------------------------------------------------------
    Dataset data;
    std::vector<PlayFrame> frames;
    std::optional<CameraOptions> camera;
    double camera_rate_hz = 0.0;
    std::optional<GroundRenderer> renderer;
    if (!args->dataset.empty()) {
      data = ReadAslDataset(args->dataset, config.dataset);
      const fs::path cam_dir = fs::path(args->dataset) / "mav0" / "cam0";
      if (!args->camera_out.empty() && fs::is_regular_file(cam_dir / "data.csv")) {
        const ImageFolder folder(cam_dir.string());
        camera = folder.camera();
        for (const ImageFrame& f : folder.frames()) frames.push_back({f.t_ns, f.path});
        if (frames.size() > 1) {
          camera_rate_hz =
              (frames.size() - 1) / ToSeconds(frames.back().t_ns - frames.front().t_ns);
        }
      }
    } else {
      SimOptions sim = config.sim;
      // A camera folder asked for: its images are rendered unless images.source says otherwise.
      const bool render = config.images.source == ImageSource::kRender ||
                          (config.images.source == ImageSource::kAuto && !args->camera_out.empty());
      sim.camera_sim.enabled = false;  // landmark observations do not go over MAVLink
      const std::optional<GeodeticGpsLog> recorded_gps = LoadScenarioGps(config);
      data = Simulate(sim, config.run.seed, LoadScenarioPoses(config),
                      recorded_gps ? &*recorded_gps : nullptr);
      if (render && !args->camera_out.empty()) {
        camera = sim.camera_sim.camera;
        camera_rate_hz = sim.camera_sim.rate_hz;
        renderer.emplace(config.images.render, Camera(*camera));
        for (const std::size_t i : CameraSampleIndices(data.truth, camera_rate_hz)) {
          frames.push_back({data.truth[i].t_ns, ""});
        }
      }
    }
    if (!args->camera_out.empty() && frames.empty()) {
      throw InputError(
          "--camera-out: the flight has no camera images (a dataset without "
          "mav0/cam0, or a scenario with images.source none)");
    }
    if (!data.geo_origin) {
      throw InputError(
          "the flight has no geodetic origin: GPS_RAW_INT needs latitude and "
          "longitude (a simulated flight has sim.origin)");
    }
    const LocalFrame frame(*data.geo_origin);
    if (data.imu.size() < 2) throw InputError("the flight has fewer than two IMU samples");

    if (!args->out.empty()) {
      fs::create_directories(args->out);
      if (!data.truth.empty())
        WriteEurocGroundTruth((fs::path(args->out) / "truth.csv").string(), data.truth);
    }
    if (!args->camera_out.empty()) {
      fs::create_directories(args->camera_out);
      WriteEurocCameraYaml((fs::path(args->camera_out) / "sensor.yaml").string(), *camera,
                           camera_rate_hz);
    }

    if (!args->aircraft_config.empty()) {
      // What a user of vigil live configures for the aircraft (datasheets, a world magnetic
      // model), stated by the flight: so that the live run knows what `vigil run` reads from
      // the dataset's files.
      // Written under another name and renamed: a live run started on its appearance reads
      // it whole.
      const std::string tmp = args->aircraft_config + ".tmp";
      std::ofstream f(tmp);
      f << "# The sensors of the flight played by vigil replay, as a vigil config for vigil "
           "live.\n";
      f << fmt::format("# gravity of the flight's world: {:.6f} m/s² (vigil live --gravity)\n",
                       data.g_N.norm());
      f << "estimator:\n";
      if (data.imu_noise) {
        f << fmt::format(
            "  imu_noise:\n    accel_noise_density: {:.17g}\n    gyro_noise_density: {:.17g}\n"
            "    accel_random_walk: {:.17g}\n    gyro_random_walk: {:.17g}\n",
            data.imu_noise->accel_noise_density, data.imu_noise->gyro_noise_density,
            data.imu_noise->accel_random_walk, data.imu_noise->gyro_random_walk);
      }
      if (data.mag_declination_deg || data.mag_sigma_relative) {
        f << "  mag:\n";
        if (data.mag_declination_deg) {
          f << fmt::format("    declination_deg: {:.17g}\n", *data.mag_declination_deg);
        }
        if (data.mag_sigma_relative) {
          f << fmt::format("    sigma_relative: {:.17g}\n", *data.mag_sigma_relative);
        }
      }
      if (data.baro_sigma_m)
        f << fmt::format("  baro:\n    sigma_m: {:.17g}\n", *data.baro_sigma_m);
      if (data.airspeed_sigma_mps) {
        f << fmt::format("  airspeed:\n    sigma_mps: {:.17g}\n", *data.airspeed_sigma_mps);
      }
      f.close();
      if (!f) throw InputError(tmp + ": cannot write");
      fs::rename(tmp, args->aircraft_config);
    }

    // ---- the link ----------------------------------------------------------------------------
    const Endpoint endpoint = ParseEndpoint(args->mavlink, "--mavlink");
    std::unique_ptr<ByteLink> link = OpenConnecting(endpoint);
    mavlink::Header header;
    header.sysid = static_cast<std::uint8_t>(args->sysid);
    header.compid = 1;  // MAV_COMP_ID_AUTOPILOT1
    std::map<std::uint32_t, std::uint64_t> sent;
    auto send = [&](const mavlink::Message& m) {
      link->Write(mavlink::Encode(m, header));
      ++header.seq;
      ++sent[mavlink::IdOf(m)];
    };

    const TimeNs t_first = data.imu.front().t_ns;
    const TimeNs wall0 = SteadyNowNs() + FromSeconds(args->lead_s);
    const double speed = args->speed;
    // The autopilot's clock is the flight's time, running `speed` times the companion's.
    auto wall_of = [&](TimeNs t) {
      return wall0 + static_cast<TimeNs>(static_cast<double>(t - t_first) / speed);
    };
    auto autopilot_now = [&] {
      return t_first + static_cast<TimeNs>(static_cast<double>(SteadyNowNs() - wall0) * speed);
    };

    Heard heard;
    mavlink::Parser parser;
    std::vector<std::uint8_t> bytes;
    auto listen = [&](int timeout_ms) {
      bytes.clear();
      if (link->Read(bytes, timeout_ms) == 0) return;
      const TimeNs now_ap = autopilot_now();
      parser.Feed(bytes, [&](const mavlink::RawFrame& f) {
        std::optional<mavlink::Message> m = mavlink::Decode(f);
        if (!m) return;
        ++heard.received[mavlink::IdOf(*m)];
        if (const auto* ts = std::get_if<mavlink::Timesync>(&*m)) {
          if (ts->tc1 == 0) {
            mavlink::Timesync answer;
            answer.tc1 = autopilot_now();
            answer.ts1 = ts->ts1;
            send(answer);
            ++heard.timesync_answered;
          }
        } else if (const auto* o = std::get_if<mavlink::Odometry>(&*m)) {
          ++heard.odometry_count;
          PoseSample p;
          p.t_ns = static_cast<TimeNs>(o->time_usec) * 1000;
          p.p_NB = Eigen::Vector3d(o->x, o->y, o->z);
          // ODOMETRY's q rotates body to local: q_NB; a pose sample holds q_BN.
          p.q_BN = Eigen::Quaterniond(o->q[0], o->q[1], o->q[2], o->q[3]).conjugate().normalized();
          heard.odometry.push_back(p);
          if (o->reset_counter != heard.last_reset_counter) ++heard.resets_seen;
          heard.last_reset_counter = o->reset_counter;
        } else if (const auto* s = std::get_if<mavlink::Statustext>(&*m)) {
          const std::string text(s->text.data(), strnlen(s->text.data(), s->text.size()));
          std::string clean = text;
          std::replace(clean.begin(), clean.end(), ',', ';');
          heard.statustext_rows.push_back(
              fmt::format("{:.6f},{},{}", ToSeconds(now_ap), s->severity, clean));
          if (s->severity <= mav_enum::kSeverityCritical && !heard.first_critical_arrival) {
            heard.first_critical_arrival = now_ap;
          }
        } else if (const auto* v = std::get_if<mavlink::NamedValueInt>(&*m)) {
          heard.verdicts.emplace_back(static_cast<TimeNs>(v->time_boot_ms) * 1'000'000, v->value);
          heard.verdict_arrival.push_back(now_ap);
        }
      });
    };
    // Waits until the companion time `wall` while listening.
    auto wait_until = [&](TimeNs wall) {
      for (;;) {
        const TimeNs now = SteadyNowNs();
        if (now >= wall) return;
        listen(static_cast<int>(std::min<TimeNs>((wall - now) / 1'000'000, 5)));
      }
    };

    // ---- the events in time order --------------------------------------------------------------
    DatasetStream stream(data);
    StreamSample s;
    std::deque<std::pair<TimeNs, GpsFix>> fixes;  // (send time, fix)
    const TimeNs latency_ns = FromSeconds(data.gps_latency_s);
    std::optional<mavlink::HighresImu> pending;  // the IMU message of the current instant
    std::size_t next_frame = 0;
    TimeNs next_attitude = t_first, next_system_time = t_first;
    std::uint64_t late_sends = 0, frames_written = 0;
    TimeNs max_behind_ns = 0;
    std::optional<TimeNs> first_attack_ns;

    auto send_at = [&](TimeNs t) {  // waits for t's turn; counts a send that is behind
      const TimeNs due = wall_of(t);
      wait_until(due);
      const TimeNs behind = SteadyNowNs() - due;
      max_behind_ns = std::max(max_behind_ns, behind);
      if (behind > 5'000'000) ++late_sends;
    };
    auto flush_imu = [&] {
      if (!pending) return;
      send(*pending);
      pending.reset();
    };
    // The images are made ahead of their time by a thread of their own (rendering one takes
    // longer than the IMU period, and the pacing of the messages must not wait for it), as
    // hidden files; at its time an image is renamed into view, named by its capture time in the
    // companion's clock.
    auto hidden_path = [&](std::size_t i) {
      return fs::path(args->camera_out) / fmt::format(".{}.png", i);
    };
    std::mutex ready_mutex;
    std::condition_variable ready_cv;
    std::size_t ready = 0;     // images [0, ready) are written
    std::size_t consumed = 0;  // images [0, consumed) are shown
    bool stop_maker = false;
    std::exception_ptr maker_error;
    constexpr std::size_t kAhead = 40;  // 2 s of a 20 Hz camera
    std::thread maker;
    if (!frames.empty()) {
      maker = std::thread([&] {
        try {
          for (std::size_t i = 0; i < frames.size(); ++i) {
            {
              std::unique_lock<std::mutex> lock(ready_mutex);
              ready_cv.wait(lock, [&] { return stop_maker || i < consumed + kAhead; });
              if (stop_maker) return;
            }
            const PlayFrame& f = frames[i];
            const fs::path tmp = hidden_path(i);
            if (f.path.empty()) {
              std::vector<BodyPose> poses;
              for (const TimeNs dt : renderer->ExposureOffsets()) {
                poses.push_back(InterpolatePose(data.truth, f.t_ns + dt));
              }
              if (!cv::imwrite(tmp.string(), renderer->RenderSensor(f.t_ns, poses))) {
                throw InputError(tmp.string() + ": cannot write");
              }
            } else {
              fs::copy_file(f.path, tmp, fs::copy_options::overwrite_existing);
            }
            {
              std::lock_guard<std::mutex> lock(ready_mutex);
              ready = i + 1;
            }
            ready_cv.notify_all();
          }
        } catch (...) {
          std::lock_guard<std::mutex> lock(ready_mutex);
          maker_error = std::current_exception();
          ready_cv.notify_all();
        }
      });
    }
    std::uint64_t frames_late = 0;  // not made by their time: shown when made
    auto play_frames_until = [&](TimeNs t) {
      while (next_frame < frames.size() && frames[next_frame].t_ns <= t) {
        const std::size_t i = next_frame++;
        send_at(frames[i].t_ns);
        flush_imu();
        {
          std::unique_lock<std::mutex> lock(ready_mutex);
          if (ready <= i) ++frames_late;
          ready_cv.wait(lock, [&] { return ready > i || maker_error; });
          if (maker_error) std::rethrow_exception(maker_error);
        }
        const TimeNs stamp =
            args->camera_clock == "autopilot" ? frames[i].t_ns : wall_of(frames[i].t_ns);
        fs::rename(hidden_path(i), fs::path(args->camera_out) / fmt::format("{}.png", stamp));
        ++frames_written;
        {
          std::lock_guard<std::mutex> lock(ready_mutex);
          consumed = i + 1;
        }
        ready_cv.notify_all();
      }
    };
    auto stop_images = [&] {
      {
        std::lock_guard<std::mutex> lock(ready_mutex);
        stop_maker = true;
      }
      ready_cv.notify_all();
      if (maker.joinable()) maker.join();
    };
    bool home_sent = false;
    auto release_fixes_until = [&](TimeNs t) {
      while (!fixes.empty() && fixes.front().first <= t) {
        const auto [t_send, fix] = fixes.front();
        fixes.pop_front();
        send_at(t_send);
        flush_imu();
        if (!home_sent) {
          // Home is set where the data's frame has its origin, as an autopilot sets it at the
          // first GPS lock: the receiver's local frame is then the data's.
          const GeodeticPoint& o = frame.origin();
          mavlink::HomePosition h;
          h.latitude = static_cast<std::int32_t>(std::llround(o.lat_deg * 1e7));
          h.longitude = static_cast<std::int32_t>(std::llround(o.lon_deg * 1e7));
          h.altitude = static_cast<std::int32_t>(std::llround(o.h_m * 1e3));  // no geoid here
          h.q = {std::nanf(""), std::nanf(""), std::nanf(""), std::nanf("")};
          h.time_usec = Us(fix.t_ns);
          send(h);
          home_sent = true;
        }
        const GeodeticFix g = frame.ToGeodetic(fix);
        mavlink::GpsRawInt m;
        m.time_usec = Us(fix.t_ns);
        m.fix_type = 3;
        m.lat = static_cast<std::int32_t>(std::llround(g.position.lat_deg * 1e7));
        m.lon = static_cast<std::int32_t>(std::llround(g.position.lon_deg * 1e7));
        m.alt_ellipsoid = static_cast<std::int32_t>(std::llround(g.position.h_m * 1e3));
        m.alt = m.alt_ellipsoid;  // the simulated world has no geoid
        m.h_acc = static_cast<std::uint32_t>(
            std::llround(1e3 * std::sqrt(0.5 * (g.R_p_NED(0, 0) + g.R_p_NED(1, 1)))));
        m.v_acc = static_cast<std::uint32_t>(std::llround(1e3 * std::sqrt(g.R_p_NED(2, 2))));
        m.eph = m.epv = UINT16_MAX;
        m.vel = UINT16_MAX;
        m.cog = UINT16_MAX;
        if (g.v_NED) {
          // Ground speed and course over ground, as a receiver states them (no vertical).
          const double vn = g.v_NED->x(), ve = g.v_NED->y();
          double course_deg = std::atan2(ve, vn) * 180.0 / M_PI;
          if (course_deg < 0.0) course_deg += 360.0;
          m.vel =
              static_cast<std::uint16_t>(std::min(65534.0, std::round(100.0 * std::hypot(vn, ve))));
          m.cog = static_cast<std::uint16_t>(std::llround(100.0 * course_deg) % 36000);
          m.vel_acc = static_cast<std::uint32_t>(
              std::llround(1e3 * std::sqrt(0.5 * (g.R_v_NED(0, 0) + g.R_v_NED(1, 1)))));
        }
        m.satellites_visible = 12;
        send(m);
      }
    };

    try {
      while (stream.Next(s)) {
        const TimeNs t = s.t_ns();
        play_frames_until(t);
        release_fixes_until(t);
        switch (s.kind) {
          case SampleKind::kTruth:
            if (t >= next_attitude) {
              send_at(t);
              flush_imu();
              const Eigen::Vector3d rpy = RollPitchYaw(s.truth.q_BN);
              mavlink::Attitude a;
              a.time_boot_ms = static_cast<std::uint32_t>(t / 1'000'000);
              a.roll = static_cast<float>(rpy(0));
              a.pitch = static_cast<float>(rpy(1));
              a.yaw = static_cast<float>(rpy(2));
              send(a);
              next_attitude = t + 100'000'000;
            }
            break;
          case SampleKind::kImu: {
            flush_imu();
            send_at(t);
            if (t >= next_system_time) {
              mavlink::SystemTime st;
              st.time_boot_ms = static_cast<std::uint32_t>(t / 1'000'000);
              send(st);
              next_system_time = t + 1'000'000'000;
            }
            mavlink::HighresImu m;
            m.time_usec = Us(t);
            m.xacc = static_cast<float>(s.imu.a_B.x());
            m.yacc = static_cast<float>(s.imu.a_B.y());
            m.zacc = static_cast<float>(s.imu.a_B.z());
            m.xgyro = static_cast<float>(s.imu.w_B.x());
            m.ygyro = static_cast<float>(s.imu.w_B.y());
            m.zgyro = static_cast<float>(s.imu.w_B.z());
            m.fields_updated = kImuBits;
            pending = m;
            break;
          }
          case SampleKind::kGps: {
            if (s.gps_attacked && !first_attack_ns) first_attack_ns = t;  // the evaluation label
            fixes.emplace_back(t + latency_ns, s.gps);
            release_fixes_until(t);
            break;
          }
          case SampleKind::kBaro:
          case SampleKind::kAirspeed:
          case SampleKind::kMag: {
            // Into the IMU message of the same instant, else a message of its own.
            if (!pending || Us(t) != pending->time_usec) {
              flush_imu();
              send_at(t);
              pending = mavlink::HighresImu{};
              pending->time_usec = Us(t);
            }
            if (s.kind == SampleKind::kBaro) {
              pending->pressure_alt = static_cast<float>(s.baro.pressure_altitude_m);
              pending->abs_pressure =
                  static_cast<float>(StaticPressureHpa(s.baro.pressure_altitude_m));
              pending->fields_updated |= kPressureAltBit;
            } else if (s.kind == SampleKind::kAirspeed) {
              pending->diff_pressure =
                  static_cast<float>(DifferentialPressureHpa(s.airspeed.indicated_mps));
              pending->fields_updated |= kDiffPressureBit;
            } else {
              pending->xmag = static_cast<float>(s.mag.m_B.x());
              pending->ymag = static_cast<float>(s.mag.m_B.y());
              pending->zmag = static_cast<float>(s.mag.m_B.z());
              pending->fields_updated |= kMagBits;
            }
            break;
          }
          case SampleKind::kFrame:
            break;  // landmark observations are the simulator's, not a camera's
        }
      }
      flush_imu();
      play_frames_until(std::numeric_limits<TimeNs>::max());
      release_fixes_until(std::numeric_limits<TimeNs>::max());
    } catch (...) {
      stop_images();
      throw;
    }
    stop_images();
    const TimeNs t_end = data.imu.back().t_ns;
    wait_until(SteadyNowNs() + FromSeconds(args->linger_s));

    // ---- what was heard ------------------------------------------------------------------------
    nlohmann::json j;
    nlohmann::json js = nlohmann::json::object(), jr = nlohmann::json::object();
    for (const auto& [id, n] : sent) {
      const mavlink::MessageInfo* info = mavlink::FindMessage(id);
      js[info ? info->name : std::to_string(id)] = n;
    }
    for (const auto& [id, n] : heard.received) {
      const mavlink::MessageInfo* info = mavlink::FindMessage(id);
      jr[info ? info->name : std::to_string(id)] = n;
    }
    j["sent"] = js;
    j["received"] = jr;
    j["speed"] = speed;
    j["flight_s"] = ToSeconds(t_end - t_first);
    j["late_sends"] = late_sends;  // more than 5 ms behind their time
    j["max_behind_ms"] = 1e-6 * static_cast<double>(max_behind_ns);
    j["link_send_dropped"] = link->dropped();
    j["frames_written"] = frames_written;
    j["frames_late"] = frames_late;
    j["timesync_answered"] = heard.timesync_answered;
    j["odometry_resets_seen"] = heard.resets_seen;
    const mavlink::ParserStats ps = parser.stats();
    j["parser"] = {{"frames", ps.frames}, {"bad_crc", ps.bad_crc}, {"bad_length", ps.bad_length}};
    j["origin"] = {{"lat_deg", data.geo_origin->lat_deg},
                   {"lon_deg", data.geo_origin->lon_deg},
                   {"h_m", data.geo_origin->h_m}};
    if (first_attack_ns) {
      // Detection: the first "rejected" verdict (a declaration) for a fix of the attack.
      std::optional<std::size_t> k;
      for (std::size_t i = 0; i < heard.verdicts.size(); ++i) {
        if (heard.verdicts[i].second == 2 && heard.verdicts[i].first >= *first_attack_ns) {
          k = i;
          break;
        }
      }
      j["attack_start_s"] = ToSeconds(*first_attack_ns - t_first);
      j["detection_delay_s"] =
          k ? nlohmann::json(ToSeconds(heard.verdicts[*k].first - *first_attack_ns)) : nullptr;
      j["alarm_arrival_delay_s"] =
          k ? nlohmann::json(ToSeconds(heard.verdict_arrival[*k] - *first_attack_ns)) : nullptr;
    }
    std::printf(
        "replay: %.1f s of flight at %.2gx; sent %llu IMU, %llu GPS, %llu images; "
        "%llu sends late; heard %llu ODOMETRY, %zu STATUSTEXT\n",
        ToSeconds(t_end - t_first), speed,
        static_cast<unsigned long long>(sent[mavlink::HighresImu::kId]),
        static_cast<unsigned long long>(sent[mavlink::GpsRawInt::kId]),
        static_cast<unsigned long long>(frames_written),
        static_cast<unsigned long long>(late_sends),
        static_cast<unsigned long long>(heard.odometry_count), heard.statustext_rows.size());
    if (!args->out.empty()) {
      const fs::path out(args->out);
      WriteTum((out / "odometry.tum").string(), heard.odometry);
      std::ofstream st(out / "statustext.csv");
      st << "t_s,severity,text\n";
      for (const std::string& row : heard.statustext_rows) st << row << "\n";
      std::ofstream vd(out / "verdict.csv");
      vd << "t_decision_s,t_arrival_s,value\n";
      for (std::size_t i = 0; i < heard.verdicts.size(); ++i) {
        vd << fmt::format("{:.6f},{:.6f},{}\n", ToSeconds(heard.verdicts[i].first),
                          ToSeconds(heard.verdict_arrival[i]), heard.verdicts[i].second);
      }
      std::ofstream rj(out / "replay.json");
      rj << j.dump(2) << "\n";
      if (!st || !vd || !rj) throw InputError(args->out + ": cannot write");
    }
  });
}

}  // namespace vigil::cli
