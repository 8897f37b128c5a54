// vigil live: navigation on the companion computer in real time (issue 16). Reads the autopilot's
// MAVLink stream (UDP or serial), images from a camera (a watched folder or an OpenCV source),
// maps the camera's clock into the autopilot's (TIMESYNC, or a configured offset), runs the
// streaming Navigator and the integrity gate as `vigil run` does, and sends the estimate back at a
// configured rate (ODOMETRY; optionally GPS_INPUT and GLOBAL_POSITION_SENSOR) with the GPS
// verdict (STATUSTEXT on each change, NAMED_VALUE_INT VGL_GPS once a second). Ctrl-C (SIGINT,
// SIGTERM) or --duration stops it; the run folder of `vigil run` (without truth-based metrics)
// and live.json (link, clock, latency and loss figures) are written then.
//
// Threads: the reader (link bytes → frames → samples, TIMESYNC), the camera (images → KLT →
// frames) and the main one (the run loop, which sends the outputs as they are made).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fmt/format.h>
#include <fstream>
#include <functional>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "commands.h"
#include "common.h"
#include "vigil/backend/backend.h"
#include "vigil/core/error.h"
#include "vigil/imaging/live_camera.h"
#include "vigil/integrity/monitor.h"
#include "vigil/io/camera_yaml.h"
#include "vigil/io/config_yaml.h"
#include "vigil/io/run_extras_json.h"
#include "vigil/io/run_io.h"
#include "vigil/link/byte_link.h"
#include "vigil/link/clock_sync.h"
#include "vigil/link/latency.h"
#include "vigil/link/live_stream.h"
#include "vigil/link/mavlink_input.h"
#include "vigil/link/mavlink_output.h"
#include "vigil/mavlink/codec.h"
#include "vigil/mavlink/messages.h"
#include "vigil/pipeline/integrity_gate.h"
#include "vigil/pipeline/stream_run.h"
#include "vigil/runtime/async_smoother.h"

namespace vigil::cli {
namespace {

std::atomic<bool> g_stop{false};
extern "C" void OnStopSignal(int) { g_stop.store(true); }

TimeNs SteadyNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

GeodeticPoint ParseOrigin(const std::string& text) {
  GeodeticPoint p;
  char c1 = 0, c2 = 0;
  std::istringstream in(text);
  if (!(in >> p.lat_deg >> c1 >> p.lon_deg >> c2 >> p.h_m) || c1 != ',' || c2 != ',' ||
      !(in >> std::ws).eof()) {
    throw InputError("--origin: '" + text + "' is not LAT,LON,HEIGHT (deg, deg, m ellipsoidal)");
  }
  if (const std::string why = ValidateGeodeticPoint(p); !why.empty()) {
    throw InputError("--origin: " + why);
  }
  return p;
}

/// Sends messages over the link: one sequence, one lock (the reader and the main thread send).
class Sender {
 public:
  Sender(ByteLink& link, std::uint8_t sysid, std::uint8_t compid) : link_(link) {
    header_.sysid = sysid;
    header_.compid = compid;
  }
  void Send(const mavlink::Message& m) {
    std::lock_guard<std::mutex> lock(mutex_);
    const std::vector<std::uint8_t> frame = mavlink::Encode(m, header_);
    ++header_.seq;
    if (link_.Write(frame)) {
      ++sent_[mavlink::IdOf(m)];
    } else {
      ++no_peer_;
    }
  }
  std::map<std::uint32_t, std::uint64_t> sent() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return sent_;
  }
  std::uint64_t no_peer() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return no_peer_;
  }

 private:
  ByteLink& link_;
  mutable std::mutex mutex_;
  mavlink::Header header_;
  std::map<std::uint32_t, std::uint64_t> sent_;
  std::uint64_t no_peer_ = 0;
};

/// The clock mapping, shared by the reader (which learns it) and the camera (which uses it).
class SharedClock {
 public:
  explicit SharedClock(std::optional<TimeNs> fixed) : clock_(fixed) {}
  template <class F>
  auto With(F&& f) {
    std::lock_guard<std::mutex> lock(mutex_);
    return f(clock_);
  }

 private:
  std::mutex mutex_;
  ClockSync clock_;
};

/// Where the reader and the camera deliver samples: into the stream once the local frame is
/// anchored, before that into a buffer of the last pre_origin_s (oldest dropped, counted).
class Delivery {
 public:
  Delivery(LiveStream& stream, double pre_origin_s)
      : stream_(stream), keep_ns_(FromSeconds(pre_origin_s)) {}
  void Deliver(const StreamSample& s, TimeNs rx_ns) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (open_) {
      stream_.Push(s, rx_ns);
      return;
    }
    early_.push_back({s, rx_ns});
    while (!early_.empty() && early_.front().second < rx_ns - keep_ns_) {
      early_.pop_front();
      ++dropped_before_origin_;
    }
  }
  /// The frame is anchored: the buffered samples go into the stream, and all later ones.
  void Open() {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& [s, rx] : early_) stream_.Push(s, rx);
    early_.clear();
    open_ = true;
  }
  std::uint64_t dropped_before_origin() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return dropped_before_origin_;
  }

 private:
  LiveStream& stream_;
  TimeNs keep_ns_;
  mutable std::mutex mutex_;
  std::deque<std::pair<StreamSample, TimeNs>> early_;
  bool open_ = false;
  std::uint64_t dropped_before_origin_ = 0;
};

/// Forwards to the configured integrity gate and reports each verdict as it is made.
class VerdictGate : public GpsGatekeeper {
 public:
  using VerdictFn = std::function<void(const IntegrityRecord&)>;
  VerdictGate(std::unique_ptr<GpsGatekeeper> inner, VerdictFn on_verdict)
      : inner_(std::move(inner)),
        records_(dynamic_cast<IntegrityGate*>(inner_.get())),
        on_verdict_(std::move(on_verdict)) {}
  void OnImu(const ImuSample& imu) override { inner_->OnImu(imu); }
  void OnFrame(const CameraFrame& frame) override { inner_->OnFrame(frame); }
  void OnReinitialise(const Estimator& nav) override { inner_->OnReinitialise(nav); }
  void OnMapFix(const MapFix& fix, const UpdateReport& navigation) override {
    inner_->OnMapFix(fix, navigation);
  }
  void OnBaro(const BaroSample& baro) override { inner_->OnBaro(baro); }
  void OnAirspeed(const AirspeedSample& airspeed, double pressure_altitude_m,
                  bool sideslip) override {
    inner_->OnAirspeed(airspeed, pressure_altitude_m, sideslip);
  }
  void OnMag(const MagSample& mag_B, bool axes_changed) override {
    inner_->OnMag(mag_B, axes_changed);
  }
  bool ShouldFuse(const GpsFix& fix, Estimator& nav) override {
    const bool fuse = inner_->ShouldFuse(fix, nav);
    if (records_ && records_->records().size() > seen_) {
      seen_ = records_->records().size();
      on_verdict_(records_->records().back());
    }
    return fuse;
  }
  void Finish(RunRecord& record) override { inner_->Finish(record); }

 private:
  std::unique_ptr<GpsGatekeeper> inner_;
  IntegrityGate* records_;
  VerdictFn on_verdict_;
  std::size_t seen_ = 0;
};

struct OutputChoice {
  bool odometry = false, gps_input = false, global_position = false;
};

OutputChoice ParseOutputs(const std::vector<std::string>& names) {
  OutputChoice c;
  for (const std::string& n : names) {
    if (n == "odometry") {
      c.odometry = true;
    } else if (n == "gps_input") {
      c.gps_input = true;
    } else if (n == "global_position") {
      c.global_position = true;
    } else {
      throw InputError("--send-messages: '" + n +
                       "' is not one of odometry, gps_input, global_position");
    }
  }
  return c;
}

/// The run's sink: the run folder, and the outputs to the autopilot as they are made.
class LiveSink : public RunSink {
 public:
  LiveSink(const std::string& out, Sender& sender, const LiveStream& stream, OutputChoice choice,
           double rate_hz, const LocalFrame& frame,
           std::function<std::optional<double>()> geoid_separation_m)
      : writer_(out),
        sender_(sender),
        stream_(stream),
        choice_(choice),
        dt_ns_(rate_hz > 0.0 ? FromSeconds(1.0 / rate_hz) : 0),
        frame_(frame),
        geoid_separation_m_(std::move(geoid_separation_m)) {}

  void OnEstimate(const EstimateSample& e) override { writer_.OnEstimate(e); }
  void OnUpdate(const UpdateReport& r) override {
    writer_.OnUpdate(r);
    if (r.kind == MeasurementKind::kGpsPosition && r.accepted) ++gps_fused_;
  }
  /// With a back end the outputs go out from OnLiveOutput: its position never jumps.
  void UseLiveOutput() { use_live_ = true; }
  void OnOutput(const NavOutput& out) override {
    last_status_ = out.status;
    if (status_out_) status_out_->store(out.status);
    // A restart (IMU gap, re-initialisation): the estimate jumps; the counter says so.
    if (out.status == NavStatus::kInitialising && had_solution_) {
      ++restarts_;
      had_solution_ = false;
    }
    if (out.status != NavStatus::kInitialising) had_solution_ = true;
    if (!use_live_) Send(out, restarts_);
  }
  void OnLiveOutput(const NavOutput& out, const LiveOutput& live) override {
    // The back end's live output: the filter's pose, moved to a jump of it at a bounded rate;
    // its corrections count as resets as the restarts do.
    NavOutput moved = out;
    moved.estimate.p_NB = live.p_NB;
    Send(moved, static_cast<std::uint8_t>(restarts_ + live.reset_counter));
  }

  void Finish(const RunFolderSummary& summary) { writer_.Finish(summary); }
  const LatencyHistogram& latency() const { return latency_; }
  std::uint64_t outputs_sent() const { return outputs_sent_; }
  std::uint64_t gps_fused() const { return gps_fused_; }
  NavStatus status() const { return last_status_.load(); }
  std::uint8_t reset_counter() const { return reset_counter_; }
  const std::optional<NavOutput>& last_output() const { return last_output_; }

 private:
  void Send(const NavOutput& out, std::uint8_t reset_counter) {
    reset_counter_ = reset_counter;
    const TimeNs t = out.estimate.t_ns;
    if (t <= last_sent_t_ns_) return;  // Flush's re-emission: already sent
    if (next_ns_ >= 0 && t < next_ns_) return;
    next_ns_ = (next_ns_ < 0 ? t : next_ns_) + std::max<TimeNs>(dt_ns_, 1);
    if (next_ns_ <= t) next_ns_ = t + std::max<TimeNs>(dt_ns_, 1);  // after a gap: no burst
    last_sent_t_ns_ = t;
    const ImuSample& imu = stream_.last_imu();
    const Eigen::Vector3d w_B =
        imu.t_ns == t ? Eigen::Vector3d(imu.w_B - out.estimate.beta_w) : Eigen::Vector3d::Zero();
    if (choice_.odometry) sender_.Send(MakeOdometry(out, w_B, reset_counter_, t));
    if (choice_.gps_input) {
      sender_.Send(MakeGpsInput(out, frame_, t, geoid_separation_m_()));
    }
    if (choice_.global_position) {
      const TimeNs busy_ns = SteadyNowNs() - stream_.last_imu_rx_ns();
      sender_.Send(MakeGlobalPositionSensor(
          out, frame_, t, static_cast<std::uint32_t>(std::max<TimeNs>(busy_ns, 0) / 1000)));
    }
    if (imu.t_ns == t) latency_.Add(SteadyNowNs() - stream_.last_imu_rx_ns());
    ++outputs_sent_;
    last_output_ = out;
  }

  RunFolderWriter writer_;
  Sender& sender_;
  const LiveStream& stream_;
  OutputChoice choice_;
  TimeNs dt_ns_;
  const LocalFrame& frame_;
  // The decoder's, read under its lock (the reader thread updates it).
  std::function<std::optional<double>()> geoid_separation_m_;
  TimeNs next_ns_ = -1, last_sent_t_ns_ = -1;
  std::uint8_t reset_counter_ = 0;  ///< the last one sent
  std::uint8_t restarts_ = 0;       ///< the navigator's restarts (modulo 256)
  bool use_live_ = false;
  bool had_solution_ = false;
  std::atomic<NavStatus> last_status_{NavStatus::kInitialising};  // read by the status thread
  LatencyHistogram latency_;
  std::uint64_t outputs_sent_ = 0, gps_fused_ = 0;
  std::optional<NavOutput> last_output_;
  std::atomic<NavStatus>* status_out_ = nullptr;

 public:
  /// Where the status is published for other threads (the heartbeat).
  void PublishStatus(std::atomic<NavStatus>* s) { status_out_ = s; }
};

nlohmann::json CountsById(const std::map<std::uint32_t, std::uint64_t>& counts) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [id, n] : counts) {
    const mavlink::MessageInfo* info = mavlink::FindMessage(id);
    j[info ? info->name : std::to_string(id)] = n;
  }
  return j;
}

}  // namespace

void RegisterLive(CLI::App& app) {
  struct Args {
    ConfigArgs config;
    std::string mavlink;
    std::string send;
    std::string camera;
    std::string camera_calib;
    std::string camera_clock = "companion";
    std::string origin;
    bool ignore_home = false;
    std::optional<double> clock_offset_s;
    std::optional<double> gravity_mps2;
    std::string out;
    double duration_s = 0.0;
    double quiet_s = 0.0;
    double rate_hz = 50.0;
    std::vector<std::string> messages{"odometry"};
    int sysid = 1;
    int compid = mav_enum::kCompVisualInertialOdometry;
    double status_every_s = 1.0;
    double pre_origin_s = 10.0;
    std::size_t queue = 20000;
    bool output_after_fusion = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "live", "navigate in real time on an autopilot's MAVLink stream and a camera");
  cmd->add_option("--mavlink", args->mavlink, "udp:HOST:PORT to listen on, or serial:DEVICE[:BAUD]")
      ->required();
  cmd->add_option("--send", args->send,
                  "udp:HOST:PORT to send the outputs to (default: the sender of the stream)");
  cmd->add_option("--camera", args->camera,
                  "image folder to watch (files <t_ns>.png), a video device or a video file");
  cmd->add_option("--camera-calib", args->camera_calib,
                  "camera calibration (EuRoC sensor.yaml; default: <camera folder>/sensor.yaml)");
  cmd->add_option("--camera-clock", args->camera_clock,
                  "clock of the image time stamps: companion (mapped by TIMESYNC) or autopilot")
      ->check(CLI::IsMember({"companion", "autopilot"}));
  cmd->add_option("--clock-offset-s", args->clock_offset_s,
                  "autopilot time - companion time, s (instead of TIMESYNC)");
  cmd->add_flag("--ignore-home", args->ignore_home,
                "do not take the origin from the autopilot's HOME_POSITION");
  cmd->add_option("--origin", args->origin,
                  "origin of the local NED frame LAT,LON,HEIGHT (default: the autopilot's "
                  "HOME_POSITION when it comes before the first GPS fix, else that fix)");
  cmd->add_option("--gravity", args->gravity_mps2,
                  "gravity, m/s² (default: WGS-84 normal gravity at the origin; a simulated "
                  "world states its own)")
      ->check(CLI::Range(1.0, 20.0));
  cmd->add_option("--out", args->out, "output folder (written when stopped)")->required();
  cmd->add_option("--duration", args->duration_s, "stop after this many seconds (0: at Ctrl-C)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--stop-when-quiet", args->quiet_s,
                  "stop when the autopilot has sent nothing for this long, s (0: never; for "
                  "replays and tests: in flight a quiet link is an outage to navigate through)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--rate", args->rate_hz, "output rate to the autopilot, Hz")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--send-messages", args->messages,
                  "outputs: odometry, gps_input, global_position (repeatable)");
  cmd->add_option("--sysid", args->sysid, "our MAVLink system id")->check(CLI::Range(1, 255));
  cmd->add_option("--compid", args->compid, "our MAVLink component id (197: VIO)")
      ->check(CLI::Range(1, 255));
  cmd->add_option("--queue", args->queue, "samples the run may fall behind by before dropping")
      ->check(CLI::Range(std::size_t{100}, std::size_t{10000000}));
  cmd->add_flag("--output-after-fusion", args->output_after_fusion,
                "send each output after the fusion of its IMU sample (default: before, "
                "navigator.output_first, for the lowest latency)");
  AddConfigOptions(*cmd, args->config);
  cmd->callback([args] {
    Config config = LoadScenarioConfig(args->config, "", std::nullopt);
    // The autopilot gets the output of each IMU sample before the camera update of its push.
    if (!args->output_after_fusion) config.navigator.output_first = true;
    const OutputChoice choice = ParseOutputs(args->messages);
    const Endpoint endpoint = ParseEndpoint(args->mavlink, "--mavlink");
    std::optional<Endpoint> send_to;
    if (!args->send.empty()) send_to = ParseEndpoint(args->send, "--send");
    MavlinkInputOptions input;
    if (!args->origin.empty()) input.origin = ParseOrigin(args->origin);
    input.use_home_position = !args->ignore_home;

    // The camera: its calibration, its source and the front end.
    std::optional<CameraOptions> calibration;
    std::unique_ptr<LiveImageSource> images;
    std::unique_ptr<LiveTracker> tracker;
    if (!args->camera.empty()) {
      std::string calib = args->camera_calib;
      if (calib.empty()) {
        if (!std::filesystem::is_directory(args->camera)) {
          throw InputError("--camera " + args->camera +
                           ": not a folder, so no sensor.yaml beside it (give --camera-calib)");
        }
        // A camera folder gets its sensor.yaml from whoever writes the images (vigil replay
        // writes it when it starts): wait for it, as for the autopilot's first message.
        calib = (std::filesystem::path(args->camera) / "sensor.yaml").string();
        g_stop.store(false);
        std::signal(SIGINT, OnStopSignal);
        std::signal(SIGTERM, OnStopSignal);
        const auto wait0 = std::chrono::steady_clock::now();
        for (int k = 0; !std::filesystem::is_regular_file(calib) && !g_stop.load(); ++k) {
          if (k % 50 == 0) std::fprintf(stderr, "vigil live: waiting for %s\n", calib.c_str());
          if (args->duration_s > 0.0 &&
              std::chrono::duration<double>(std::chrono::steady_clock::now() - wait0).count() >
                  args->duration_s) {
            break;
          }
          std::this_thread::sleep_for(std::chrono::milliseconds(100));
        }
      }
      if (!std::filesystem::is_regular_file(calib)) {
        throw InputError("--camera " + args->camera + ": no calibration " + calib +
                         " (give --camera-calib)");
      }
      calibration = ReadEurocCameraYaml(calib);
      images = OpenLiveImageSource(args->camera);
      tracker = std::make_unique<LiveTracker>(config.images, *calibration);
    }

    std::unique_ptr<ByteLink> link = OpenListening(endpoint, send_to);
    Sender sender(*link, static_cast<std::uint8_t>(args->sysid),
                  static_cast<std::uint8_t>(args->compid));
    SharedClock clock(args->clock_offset_s
                          ? std::optional<TimeNs>(FromSeconds(*args->clock_offset_s))
                          : std::nullopt);
    MavlinkSensorDecoder decoder(input);
    std::mutex decoder_mutex;  // the reader decodes; the main thread reads frame() and stats
    mavlink::Parser parser;

    StreamInfo info;
    info.name = "live";
    info.has_gps = true;
    info.has_baro = info.has_airspeed = info.has_mag = true;
    // An autopilot publishes its magnetometer rotated into the body frame, calibrated.
    info.mag_axes_stated = true;
    info.has_frames = calibration.has_value();
    info.camera = calibration;
    info.pixel_sigma_px = config.images.pixel_sigma_px;
    std::optional<LiveStream> stream_holder;
    // The stream's header waits for the origin (g_N there); the stream itself exists already.
    stream_holder.emplace(info, args->queue, &g_stop);
    LiveStream& stream = *stream_holder;
    Delivery delivery(stream, args->pre_origin_s);

    g_stop.store(false);
    std::signal(SIGINT, OnStopSignal);
    std::signal(SIGTERM, OnStopSignal);
    const TimeNs wall0 = SteadyNowNs();
    const TimeNs stop_at =
        args->duration_s > 0.0 ? wall0 + FromSeconds(args->duration_s) : TimeNs{-1};
    std::exception_ptr thread_error;
    std::mutex error_mutex;
    auto fail = [&](std::exception_ptr e) {
      std::lock_guard<std::mutex> lock(error_mutex);
      if (!thread_error) thread_error = e;
      g_stop.store(true);
    };

    std::atomic<std::uint64_t> frames_before_clock{0};
    std::atomic<NavStatus> nav_status{NavStatus::kInitialising};  // for the heartbeat
    std::thread reader([&] {
      try {
        std::vector<std::uint8_t> bytes;
        std::vector<StreamSample> samples;
        TimeNs next_sync = wall0;
        TimeNs last_rx = -1;
        const TimeNs quiet_ns = FromSeconds(args->quiet_s);
        while (!g_stop.load()) {
          const TimeNs now0 = SteadyNowNs();
          if ((stop_at >= 0 && now0 >= stop_at) ||
              (quiet_ns > 0 && last_rx >= 0 && now0 - last_rx > quiet_ns)) {
            g_stop.store(true);
            break;
          }
          if (now0 >= next_sync) {  // a TIMESYNC request and our heartbeat, once a second
            mavlink::Timesync req;
            req.tc1 = 0;
            req.ts1 = now0;
            sender.Send(req);
            sender.Send(MakeCompanionHeartbeat(nav_status.load()));
            next_sync = now0 + 1'000'000'000;
          }
          bytes.clear();
          if (link->Read(bytes, 20) == 0) continue;
          const TimeNs now = SteadyNowNs();
          last_rx = now;
          parser.Feed(bytes, [&](const mavlink::RawFrame& f) {
            std::optional<mavlink::Message> m = mavlink::Decode(f);
            if (!m) return;
            if (const auto* ts = std::get_if<mavlink::Timesync>(&*m)) {
              if (ts->tc1 == 0) {  // a request of the autopilot's: answer with our time
                mavlink::Timesync answer;
                answer.tc1 = now;
                answer.ts1 = ts->ts1;
                sender.Send(answer);
              } else {
                clock.With([&](ClockSync& c) { c.OnAnswer(ts->ts1, ts->tc1, now); });
              }
              return;
            }
            samples.clear();
            {
              std::lock_guard<std::mutex> lock(decoder_mutex);
              clock.With([&](ClockSync& c) {
                decoder.Decode(mavlink::Received{f.header, *m}, now, c, samples);
                return 0;
              });
            }
            for (const StreamSample& s : samples) {
              if (tracker && s.kind == SampleKind::kImu) tracker->AddImu(s.imu);
              delivery.Deliver(s, now);
            }
          });
        }
      } catch (...) {
        fail(std::current_exception());
      }
    });
    std::thread camera;
    if (images) {
      camera = std::thread([&] {
        try {
          while (!g_stop.load() && !images->ended()) {
            std::optional<TimedImage> img = images->Next(50);
            if (!img) continue;
            std::optional<TimeNs> t;
            if (args->camera_clock == "autopilot") {
              t = img->t_ns;
            } else {
              t = clock.With([&](ClockSync& c) {
                return c.known() ? std::optional<TimeNs>(c.ToAutopilot(img->t_ns)) : std::nullopt;
              });
            }
            if (!t) {
              ++frames_before_clock;  // no mapping yet: the image's time is unknown
              continue;
            }
            StreamSample s;
            s.kind = SampleKind::kFrame;
            s.frame = tracker->Track(*t, img->grey, img->what);
            delivery.Deliver(s, SteadyNowNs());
          }
        } catch (...) {
          fail(std::current_exception());
        }
      });
    }
    auto join = [&] {
      g_stop.store(true);
      if (reader.joinable()) reader.join();
      if (camera.joinable()) camera.join();
      std::signal(SIGINT, SIG_DFL);
      std::signal(SIGTERM, SIG_DFL);
      if (thread_error) std::rethrow_exception(thread_error);
    };

    // Wait for the origin of N (--origin, the autopilot's HOME_POSITION, or the first fix).
    std::optional<LocalFrame> frame;
    std::fprintf(stderr, "vigil live: listening on %s%s\n", endpoint.text.c_str(),
                 images ? (", camera " + args->camera).c_str() : "");
    TimeNs next_note = wall0 + 5'000'000'000;
    while (!g_stop.load()) {
      {
        std::lock_guard<std::mutex> lock(decoder_mutex);
        if (decoder.frame()) frame = decoder.frame();
      }
      if (frame) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      if (SteadyNowNs() >= next_note) {
        std::fprintf(stderr,
                     "vigil live: waiting for HOME_POSITION or a 3-D GPS fix to anchor the local "
                     "frame\n");
        next_note += 5'000'000'000;
      }
    }
    if (!frame) {
      join();
      throw std::runtime_error(
          "stopped before HOME_POSITION or a GPS fix anchored the local frame (give --origin to "
          "start without one); nothing was navigated");
    }
    const double g = args->gravity_mps2.value_or(NormalGravityMagnitude(frame->origin()));
    // The header is final now: the gravity of the place.
    info.g_N = Eigen::Vector3d(0.0, 0.0, g);
    stream.SetInfo(info);
    delivery.Open();

    // The run.
    std::optional<LiveSink> sink_holder;
    sink_holder.emplace(args->out, sender, stream, choice, args->rate_hz, *frame, [&] {
      std::lock_guard<std::mutex> lock(decoder_mutex);
      return decoder.geoid_separation_m();
    });
    LiveSink& sink = *sink_holder;
    sink.PublishStatus(&nav_status);
    // The global back end, as in vigil run (backend.mode): ODOMETRY then carries its live output.
    // On a thread of its own by default (backend.thread auto): no output waits for a solve.
    std::unique_ptr<TrajectorySmoother> backend;
    if (BackendOffReason(stream.info(), config, false).empty()) {
      backend = MakeBackend(config.backend, /*auto_thread=*/true);
      sink.UseLiveOutput();
    }
    std::optional<IntegrityState> verdict;
    TimeNs next_named = 0;
    const Dataset header = HeaderDataset(stream.info());
    VerdictGate gate(MakeIntegrityGate(header, &config), [&](const IntegrityRecord& r) {
      const bool changed = !verdict || *verdict != r.state;
      if (changed) {
        const std::uint8_t severity = r.state == IntegrityState::kTrusted ? mav_enum::kSeverityInfo
                                      : r.state == IntegrityState::kSuspect
                                          ? mav_enum::kSeverityWarning
                                          : mav_enum::kSeverityCritical;
        sender.Send(
            MakeStatustext(severity, fmt::format("vigil GPS {}: {}", ToString(r.state), r.reason)));
        verdict = r.state;
      }
      if (changed || r.t_ns >= next_named) {
        sender.Send(MakeNamedValueInt("VGL_GPS", static_cast<std::int32_t>(r.state), r.t_ns));
        next_named = r.t_ns + 1'000'000'000;
      }
    });

    // Status once a second on the terminal.
    std::atomic<bool> run_done{false};
    std::thread status([&] {
      std::map<std::uint32_t, std::uint64_t> before;
      std::uint64_t frames_before = 0;
      TimeNs last = SteadyNowNs();
      while (!run_done.load()) {
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
        const TimeNs now = SteadyNowNs();
        if (now - last < FromSeconds(args->status_every_s)) continue;
        MavlinkInputStats st;
        {
          std::lock_guard<std::mutex> lock(decoder_mutex);
          st = decoder.stats();
        }
        const double dt = ToSeconds(now - last);
        auto rate = [&](std::uint32_t id) {
          return static_cast<double>(st.messages[id] - before[id]) / dt;
        };
        const std::uint64_t frames = tracker ? tracker->frames() : 0;
        std::fprintf(stderr,
                     "vigil live: %s | GPS %s | imu %.0f Hz gps %.1f Hz cam %.1f Hz | clock %s | "
                     "queue %zu dropped %llu | latency p50 %.2f ms p99 %.2f ms\n",
                     ToString(sink.status()), verdict ? ToString(*verdict) : "untested",
                     rate(105) + rate(26), rate(24),
                     static_cast<double>(frames - frames_before) / dt,
                     clock.With([](ClockSync& c) { return ToString(c.source()); }),
                     stream.stats().peak_queued,
                     static_cast<unsigned long long>(stream.stats().dropped_full),
                     sink.latency().QuantileMs(0.5), sink.latency().QuantileMs(0.99));
        before = st.messages;
        frames_before = frames;
        last = now;
      }
    });

    StreamRunResult result;
    try {
      result = RunStream(stream, config, sink, {}, &gate, nullptr, backend.get());
    } catch (...) {
      run_done.store(true);
      status.join();
      join();
      throw;
    }
    run_done.store(true);
    status.join();
    join();

    RunFolderSummary summary;
    summary.label = "live";
    summary.scenario = "live";
    summary.g_N = result.g_N;
    summary.metrics = result.metrics;
    RunRecord extras;
    extras.outage = result.outage;
    extras.aux_final = result.aux_final;
    extras.mag_axes = result.mag_axes;
    extras.mag_axes_decided_s = result.mag_axes_decided_s;
    AddRunExtrasToJson(extras, summary.run_info);
    summary.integrity = result.integrity;
    summary.extra_updates = result.gate_updates;
    summary.resolved_config_yaml = DumpConfig(config);
    sink.Finish(summary);

    // live.json: what the link, the clock and the camera did.
    nlohmann::json j;
    const mavlink::ParserStats ps = parser.stats();
    j["parser"] = {{"frames", ps.frames},
                   {"bad_crc", ps.bad_crc},
                   {"bad_length", ps.bad_length},
                   {"unknown_id", ps.unknown_id},
                   {"bytes_skipped", ps.bytes_skipped},
                   {"v1_frames", ps.v1_frames}};
    const MavlinkInputStats st = decoder.stats();
    j["received"] = CountsById(st.messages);
    j["input"] = {{"imu", st.imu},
                  {"gps", st.gps},
                  {"baro", st.baro},
                  {"airspeed", st.airspeed},
                  {"mag", st.mag},
                  {"imu_not_increasing", st.imu_not_increasing},
                  {"imu_invalid", st.imu_invalid},
                  {"gps_no_fix", st.gps_no_fix},
                  {"gps_invalid", st.gps_invalid},
                  {"gps_msl_height", st.gps_msl_height},
                  {"gps_velocity", st.gps_velocity},
                  {"origin_from_home", st.origin_from_home},
                  {"home_ignored", st.home_ignored},
                  {"air_invalid", st.air_invalid},
                  {"other_system", st.other_system},
                  {"last_problem", st.last_problem}};
    const LiveStreamStats ls = stream.stats();
    j["stream"] = {{"pushed", ls.pushed},
                   {"dropped_queue_full", ls.dropped_full},
                   {"left_at_stop", ls.left_at_stop},
                   {"peak_queued", ls.peak_queued},
                   {"dropped_before_origin", delivery.dropped_before_origin()}};
    j["sent"] = CountsById(sender.sent());
    j["send_without_peer"] = sender.no_peer();
    j["link_send_dropped"] = link->dropped();
    clock.With([&](ClockSync& c) {
      j["clock"] = {{"source", ToString(c.source())},
                    {"answers", c.answers()},
                    {"rate", c.rate()},
                    {"best_rtt_us", c.best_rtt_ns() / 1000.0}};
      return 0;
    });
    if (images) {
      const LiveImageStats& is = images->stats();
      j["camera"] = {{"images", is.images},
                     {"tracked", tracker->frames()},
                     {"imu_behind", tracker->imu_behind()},
                     {"before_clock", frames_before_clock.load()},
                     {"unreadable", is.unreadable},
                     {"misnamed", is.misnamed},
                     {"out_of_order", is.out_of_order},
                     {"frontend_ms_mean", tracker->frontend_ms_mean()},
                     {"frontend_ms_max", tracker->frontend_ms_max()},
                     {"last_problem", is.last_problem}};
    }
    const LatencyHistogram& lat = sink.latency();
    j["latency_ms"] = {{"outputs", lat.count()},
                       {"p50", lat.QuantileMs(0.5)},
                       {"p99", lat.QuantileMs(0.99)},
                       {"max", lat.MaxMs()}};
    j["outputs_sent"] = sink.outputs_sent();
    j["reset_counter"] = sink.reset_counter();
    j["origin"] = {{"lat_deg", frame->origin().lat_deg},
                   {"lon_deg", frame->origin().lon_deg},
                   {"h_m", frame->origin().h_m}};
    j["wall_s"] = ToSeconds(SteadyNowNs() - wall0);
    {
      const std::string path = (std::filesystem::path(args->out) / "live.json").string();
      std::ofstream f(path);
      f << j.dump(2) << "\n";
      if (!f) throw InputError(path + ": cannot write");
    }
    std::printf(
        "live: %llu IMU, %llu GPS, %llu frames; %llu outputs sent; latency p50 %.2f ms, "
        "p99 %.2f ms; lost: %llu queue, %llu bad frames\n%s",
        static_cast<unsigned long long>(st.imu), static_cast<unsigned long long>(st.gps),
        static_cast<unsigned long long>(tracker ? tracker->frames() : 0),
        static_cast<unsigned long long>(sink.outputs_sent()), lat.QuantileMs(0.5),
        lat.QuantileMs(0.99), static_cast<unsigned long long>(ls.dropped_full),
        static_cast<unsigned long long>(ps.bad_crc + ps.bad_length),
        MetricsTable(result.metrics).c_str());
  });
}

}  // namespace vigil::cli
