#include "vigil/pipeline/stream_run.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <functional>
#include <limits>
#include <memory>

#include "vigil/core/error.h"
#include "vigil/core/random.h"
#include "vigil/core/so3.h"
#include "vigil/core/units.h"
#include "vigil/estimator/msckf.h"
#include "vigil/eval/metrics.h"
#include "vigil/eval/metrics_stream.h"
#include "vigil/eval/outage_rms.h"
#include "vigil/navigator/navigator.h"
#include "vigil/pipeline/integrity_gate.h"

namespace vigil {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// Pulls samples from the stream with a look-ahead queue (for the start and the end of a run).
class Reader {
 public:
  explicit Reader(SampleStream& stream) : stream_(stream) {}
  bool Next(StreamSample& s) {
    if (!ahead_.empty()) {
      s = std::move(ahead_.front());
      ahead_.pop_front();
      return true;
    }
    return stream_.Next(s);
  }
  /// Reads on until a truth sample at or after t_ns (kept for Next); false at the end.
  bool PeekTruthFrom(TimeNs t_ns, TruthSample* truth) {
    for (const StreamSample& s : ahead_) {
      if (s.kind == SampleKind::kTruth && s.truth.t_ns >= t_ns) return *truth = s.truth, true;
    }
    StreamSample s;
    while (stream_.Next(s)) {
      ahead_.push_back(std::move(s));
      const StreamSample& b = ahead_.back();
      if (b.kind == SampleKind::kTruth && b.truth.t_ns >= t_ns) return *truth = b.truth, true;
    }
    return false;
  }
  std::size_t held() const { return ahead_.size(); }

 private:
  SampleStream& stream_;
  std::deque<StreamSample> ahead_;
};

void CheckImu(const StreamInfo& info, const ImuSample& s, std::size_t k,
              const std::optional<TimeNs>& previous) {
  if (!s.w_B.allFinite() || !s.a_B.allFinite()) {
    throw InputError("dataset '" + info.name + "': IMU sample " + std::to_string(k) +
                     " (t = " + std::to_string(s.t_ns) + " ns) is not finite");
  }
  if (previous && s.t_ns <= *previous) {
    throw InputError("dataset '" + info.name + "': IMU timestamps not increasing at sample " +
                     std::to_string(k) + " (t = " + std::to_string(s.t_ns) + " ns)");
  }
}

TruthSample Interpolated(const TruthSample& a, const TruthSample& c, TimeNs t_ns) {
  return t_ns == a.t_ns ? TruthSample(a) : InterpolateTruth({a, c}, t_ns);
}

/// The Navigator's outputs, thinned to run.estimate_rate_hz. The newest output is held back by
/// one: Flush re-emits the last IMU sample's output once everything buffered is fused, and that
/// one replaces it. The last output of the run is always recorded.
class Thinner : public NavigatorSink {
 public:
  using EstimateFn = std::function<void(const EstimateSample&, const std::optional<KeyframePose>&)>;
  using UpdateFn = std::function<void(const UpdateReport&)>;
  using OutputFn = std::function<void(const NavOutput&)>;
  Thinner(TimeNs out_dt_ns, EstimateFn on_estimate, UpdateFn on_update, OutputFn on_output)
      : out_dt_ns_(out_dt_ns),
        on_estimate_(std::move(on_estimate)),
        on_update_(std::move(on_update)),
        on_output_(std::move(on_output)) {}

  void OnEstimate(const NavOutput& out) override {
    on_output_(out);
    if (keep_latest_) latest_ = out;
    const TimeNs t = out.estimate.t_ns;
    const std::optional<KeyframePose>& keyframe = out.keyframe;
    if (held_ && held_->t_ns == t) {  // the final output after Flush
      *held_ = out.estimate;
      held_keyframe_ = keyframe;
      return;
    }
    if (held_ && held_due_) on_estimate_(*held_, held_keyframe_);
    held_ = out.estimate;
    held_keyframe_ = keyframe;
    held_due_ = next_out_ns_ < 0 || t >= next_out_ns_;
    if (held_due_) {
      if (next_out_ns_ < 0) next_out_ns_ = t;
      next_out_ns_ = out_dt_ns_ > 0 ? next_out_ns_ + out_dt_ns_ : t + 1;
    }
  }
  void OnUpdate(const UpdateReport& report) override { on_update_(report); }
  void OnRefusal(const Refusal& r) override {
    if (r.sensor == SensorKind::kImu) {
      ++imu_refused_;
      return;
    }
    // Frames pushed before the filter has started are not a refusal of the frame's content.
    if (r.sensor == SensorKind::kCamera && r.cause == RefusalCause::kNotInitialised) return;
    UpdateReport rep;
    rep.t_ns = r.t_ns;
    switch (r.sensor) {
      case SensorKind::kGps:
        rep.kind = MeasurementKind::kGpsPosition;
        rep.dof = 3;
        break;
      case SensorKind::kBaro:
        rep.kind = MeasurementKind::kBaro;
        rep.dof = 1;
        break;
      case SensorKind::kAirspeed:
        rep.kind = MeasurementKind::kAirspeed;
        rep.dof = 1;
        break;
      case SensorKind::kMag:
        rep.kind = MeasurementKind::kMag;
        rep.dof = 3;
        break;
      case SensorKind::kMap:
        rep.kind = MeasurementKind::kMapPosition;
        rep.dof = 2;
        break;
      default:
        rep.kind = MeasurementKind::kCamera;
        rep.dof = 0;
        break;
    }
    rep.nis = kNaN;
    rep.accepted = false;
    rep.reason = r.reason;
    on_update_(rep);
  }
  /// Records the held output (the run's last).
  void Finish() {
    if (held_) on_estimate_(*held_, held_keyframe_);
    held_.reset();
  }
  int imu_refused() const { return imu_refused_; }
  /// Keep the navigator's newest output (a map-fix source needs it as its prior).
  void KeepLatest() { keep_latest_ = true; }
  /// The navigator's newest output (null before it has started, or unless KeepLatest).
  const NavOutput* latest() const { return latest_ ? &*latest_ : nullptr; }

 private:
  bool keep_latest_ = false;
  std::optional<NavOutput> latest_;
  TimeNs out_dt_ns_;
  EstimateFn on_estimate_;
  UpdateFn on_update_;
  OutputFn on_output_;
  std::optional<EstimateSample> held_;
  std::optional<KeyframePose> held_keyframe_;
  bool held_due_ = false;
  TimeNs next_out_ns_ = -1;
  int imu_refused_ = 0;
};

void FillVisualMetrics(const VisualStats* vs, Metrics& m) {
  m.camera_frames = vs ? vs->frames : 0;
  m.frame_ms_mean = m.frame_ms_p99 = m.triangulation_ms_per_frame = m.update_ms_per_frame = kNaN;
  if (!vs || vs->frames == 0) return;
  m.frame_ms_mean = vs->frame_ms.Mean();
  m.frame_ms_p99 = vs->frame_ms.Quantile(0.99);
  m.triangulation_ms_per_frame = vs->triangulation_ms_total / vs->frames;
  m.update_ms_per_frame = vs->update_ms_total / vs->frames;
  m.visual_features_used = vs->features_used;
  m.visual_features_rejected_triangulation = vs->features_rejected_triangulation;
  m.visual_features_rejected_gate = vs->features_rejected_gate;
  m.visual_slam_initialized = vs->slam_initialized;
  m.visual_slam_updates = vs->slam_updates;
  m.visual_slam_rejected_gate = vs->slam_rejected_gate;
  m.visual_slam_rejected_init = vs->slam_rejected_init;
  m.visual_ground_rows = vs->ground_rows;
  m.visual_ground_rows_rejected = vs->ground_rows_rejected;
  m.visual_ground_rows_rough = vs->ground_rows_rough;
}

}  // namespace

std::string BackendOffReason(const StreamInfo& info, const Config& config, bool has_map_fixes) {
  const BackendOptions& b = config.backend;
  if (b.mode == BackendMode::kOff) return "off: backend.mode off";
  if (config.estimator.visual.mode != VisualMode::kMsckf || !info.has_frames) {
    return "off: the keyframes are the MSCKF's (camera frames and estimator.visual.mode msckf)";
  }
  if (b.keyframe_every >= config.estimator.max_clones) {
    return "off: backend.keyframe_every is not below estimator.max_clones";
  }
  const bool gps = info.has_gps && config.estimator.gps.enabled;
  if (b.mode == BackendMode::kAuto && !gps && !has_map_fixes) return "off: no GPS or map fixes";
  return "";
}

StreamRunResult RunStream(SampleStream& stream, const Config& config_in, RunSink& sink,
                          const ProgressFn& progress, GpsGatekeeper* gatekeeper,
                          MapFixSource* map_source, TrajectorySmoother* smoother) {
  config_in.Validate();
  const StreamInfo& info = stream.info();
  if (!info.g_N.allFinite() || info.g_N.norm() < 1.0 || info.g_N.norm() > 20.0) {
    throw InputError("dataset '" + info.name + "': gravity g_N must have a magnitude of 1-20 m/s²");
  }
  const bool from_truth = config_in.run.init_source == RunInitSource::kTruth;
  if (from_truth && !info.has_truth) {
    throw InputError("dataset '" + info.name +
                     "': run.init_source truth, but the dataset has no ground truth");
  }
  // The configured integrity gate, made from the stream's header (it holds no samples).
  Config config = config_in;
  const Dataset header = HeaderDataset(info);  // the gate keeps a reference to it
  std::unique_ptr<GpsGatekeeper> own_gate;
  if (!gatekeeper) {
    own_gate = MakeIntegrityGate(header, &config);
    gatekeeper = own_gate.get();
  }
  GpsGatekeeper* const gate = gatekeeper;
  const auto wall_start = std::chrono::steady_clock::now();

  StreamRunResult out;
  out.name = info.name;
  out.g_N = info.g_N;
  EstimatorOptions eo = config.estimator;
  eo.g_N = info.g_N;  // the world frame is the data's
  if (std::isnan(eo.mag.declination_deg) && info.mag_declination_deg) {
    eo.mag.declination_deg = *info.mag_declination_deg;  // the place's, stated by the data
  }
  if (eo.mag.sigma_from_dataset && info.mag_sigma_relative && *info.mag_sigma_relative > 0.0) {
    eo.mag.sigma_relative = *info.mag_sigma_relative;  // as imu_noise_from_dataset
  }
  if (eo.baro.sigma_from_dataset && info.baro_sigma_m && *info.baro_sigma_m > 0.0) {
    eo.baro.sigma_m = *info.baro_sigma_m;
  }
  if (eo.airspeed.sigma_from_dataset && info.airspeed_sigma_mps && *info.airspeed_sigma_mps > 0.0) {
    eo.airspeed.sigma_mps = *info.airspeed_sigma_mps;
  }
  if (eo.airspeed.sideslip == SideslipMode::kAuto) {
    // On only where the data say their vehicle flies at zero sideslip: on the one real
    // fixed-wing log, which says nothing, the constraint costs (docs/estimator.md "Sideslip").
    eo.airspeed.sideslip =
        info.zero_sideslip.value_or(false) ? SideslipMode::kOn : SideslipMode::kOff;
  }
  const ImuNoise noise =
      (eo.imu_noise_from_dataset && info.imu_noise) ? *info.imu_noise : eo.imu_noise;
  const bool use_camera = eo.visual.mode != VisualMode::kNone && info.has_frames;
  if (use_camera && !info.camera) {
    throw InputError("dataset '" + info.name + "': camera frames without a calibration");
  }
  const bool fuse_gps = eo.gps.enabled;
  const TimeNs gps_latency_ns = FromSeconds(info.gps_latency_s);

  ErrorStream errors(info.g_N);
  std::optional<MetricsAccumulator> metrics;
  std::optional<OutageEvaluator> outage_eval;
  std::optional<GpsOutageMask> outage_mask;
  std::optional<TimeNs> t_data_start, t_last_imu;
  std::optional<TruthSample> truth_first, truth_last;
  std::size_t imu_count = 0;
  // GPS fixes and labels for the integrity figures (one per fix), and the horizontal error from
  // the first attacked fix on (e2d_max_during_attack_m: the attack's end is known at the end).
  std::vector<GpsFix> fixes;
  std::vector<bool> attacked;
  std::optional<TimeNs> first_attacked;
  std::vector<std::pair<TimeNs, double>> e2d_in_attack;
  // The back end (issue 14): on when given and the run allows it; the written trajectory is then
  // its, and its errors are found against the truth at the estimates' times, kept until the
  // back end writes them (bounded by its window).
  const std::string backend_off =
      smoother ? BackendOffReason(info, config, map_source != nullptr) : "off: not given";
  TrajectorySmoother* const backend = backend_off.empty() ? smoother : nullptr;
  std::optional<OutageRms> filter_rms, backend_rms;
  std::deque<std::pair<TimeNs, Eigen::Vector3d>> truth_at_estimates;
  std::deque<PoseSample> written_unscored;
  std::vector<PoseSample> written;
  auto score_written = [&]() {
    while (!written_unscored.empty() && !truth_at_estimates.empty()) {
      const PoseSample& w = written_unscored.front();
      const auto& [t, p_true] = truth_at_estimates.front();
      if (t < w.t_ns) {
        truth_at_estimates.pop_front();
      } else {
        if (t == w.t_ns) backend_rms->AddSample(t, (w.p_NB - p_true).squaredNorm());
        written_unscored.pop_front();
      }
    }
  };
  auto drain_backend = [&]() {
    written.clear();
    backend->TakeWritten(&written);
    for (const PoseSample& w : written) {
      sink.OnWritten(w);
      written_unscored.push_back(w);
    }
    score_written();
  };

  auto evaluate = [&](const std::vector<ErrorStream::Paired>& paired) {
    for (const ErrorStream::Paired& p : paired) {
      metrics->OnError(p.error);
      sink.OnError(p.truth, p.error);
      filter_rms->AddSample(p.error.t_ns, p.error.err_p_N.squaredNorm());
      if (backend) truth_at_estimates.emplace_back(p.error.t_ns, p.truth.p_NB);
      if (first_attacked && p.error.t_ns >= *first_attacked) {
        e2d_in_attack.emplace_back(p.error.t_ns, p.error.e2d_m);
      }
    }
  };
  auto on_truth = [&](const TruthSample& t) {
    if (map_source) map_source->OnTruth(t);
    if (!truth_first) truth_first = t;
    truth_last = t;
    metrics->OnTruth(t);
    evaluate(errors.AddTruth(t));
  };
  auto on_fix_seen = [&](const StreamSample& g) {
    metrics->OnGpsFix(g.gps.t_ns);
    GpsFix t_only;
    t_only.t_ns = g.gps.t_ns;
    fixes.push_back(t_only);
    attacked.push_back(g.gps_attacked);
    if (g.gps_attacked && !first_attacked) first_attacked = g.gps.t_ns;
  };
  const TimeNs out_dt_ns = config.run.estimate_rate_hz > 0.0
                               ? FromSeconds(1.0 / config.run.estimate_rate_hz)
                               : TimeNs{0};
  Thinner thinner(
      out_dt_ns,
      [&](const EstimateSample& e, const std::optional<KeyframePose>& keyframe) {
        sink.OnEstimate(e);
        if (backend) {
          backend->AddEstimate(e, keyframe);
        } else {
          sink.OnWritten({e.t_ns, e.p_NB, e.q_BN});
        }
        metrics->OnEstimateTime(e.t_ns);
        outage_eval->AddEstimate(e.t_ns, e.p_NB);
        ++out.estimates;
        evaluate(errors.AddEstimate(e));
      },
      [&](const UpdateReport& r) {
        metrics->OnUpdate(r);
        sink.OnUpdate(r);
        if (map_source && r.kind == MeasurementKind::kMapPosition) map_source->OnUpdate(r);
      },
      [&](const NavOutput& o) {
        sink.OnOutput(o);
        if (backend) sink.OnLiveOutput(o, backend->Live(o));
      });
  if (map_source) thinner.KeepLatest();
  Navigator nav(config.navigator, eo, noise,
                use_camera ? info.camera : std::optional<CameraOptions>{}, info.pixel_sigma_px,
                &thinner, gate);

  if (info.has_gps && fuse_gps) nav.ExpectGps();
  if (backend) nav.SetKeyframeSink(backend, config.backend.keyframe_every);
  nav.SetMagAxesStated(info.mag_axes_stated);

  // ---- the start: the first IMU sample (covered by the truth when starting from it) ---------
  Reader reader(stream);
  StreamSample s;
  std::deque<StreamSample> early;  // samples before the metrics exist (before the first IMU)
  std::optional<ImuSample> imu0;
  while (!imu0 && reader.Next(s)) {
    if (s.kind == SampleKind::kImu) {
      CheckImu(info, s.imu, imu_count, t_last_imu);
      t_last_imu = s.imu.t_ns;
      ++imu_count;
      if (!t_data_start) t_data_start = s.imu.t_ns;
      if (!from_truth || (truth_first && s.imu.t_ns >= truth_first->t_ns)) imu0 = s.imu;
      continue;
    }
    early.push_back(s);
    if (s.kind == SampleKind::kTruth && !truth_first) truth_first = s.truth;
  }
  if (!imu0) {
    throw InputError("dataset '" + info.name +
                     (imu_count < 2
                          ? "': needs at least two IMU samples, has " + std::to_string(imu_count)
                          : "': ground truth and IMU do not overlap in time"));
  }
  const TimeNs t0_ns = imu0->t_ns;
  metrics.emplace(info.g_N, *t_data_start, t0_ns);
  outage_mask.emplace(ParseGpsOutages(config.run.gps_outages, "run.gps_outages"), *t_data_start);
  outage_eval.emplace(*outage_mask, info.g_N);
  filter_rms.emplace(config.backend.outage_min_s, t0_ns);
  backend_rms.emplace(config.backend.outage_min_s, t0_ns);
  truth_first.reset();
  for (const StreamSample& e : early) {
    if (e.kind == SampleKind::kTruth) on_truth(e.truth);
    if (e.kind == SampleKind::kGps) on_fix_seen(e);
  }
  early.clear();
  if (from_truth) {
    // math.md §8.1: known initial position and attitude; zero bias estimates unless configured.
    const TruthSample before = *truth_last;
    TruthSample after{};
    if (before.t_ns != t0_ns && !reader.PeekTruthFrom(t0_ns, &after)) {
      throw InputError("dataset '" + info.name + "': ground truth and IMU do not overlap in time");
    }
    const TruthSample truth0 = Interpolated(before, after, t0_ns);
    NominalState x0;
    x0.t_ns = t0_ns;
    x0.p_NB = truth0.p_NB;
    x0.q_BN = truth0.q_BN;
    x0.v_B = truth0.q_BN.toRotationMatrix() * truth0.v_N;
    if (config.run.init_biases_from_truth) {
      x0.beta_a = truth0.beta_a;
      x0.beta_w = truth0.beta_w;
    }
    if (config.run.perturb_initial_state) {
      // A stream of its own, so that the sensors' noise does not change with this option.
      Rng rng(config.run.seed ^ 0x9e3779b97f4a7c15ULL);
      const InitialSigmas& sg = eo.initial;
      // Each error as P0 states it: the attitude as the filter's left perturbation of R_BN, the
      // velocity in the frame of its error (estimator.velocity_error). A world-frame error is
      // drawn on v_N and carried into v_B by the perturbed attitude: perturbing v_B under a
      // turned attitude would add an unstated δθ × v to v_N (1.7 m/s for 4° at 25 m/s).
      x0.p_NB += sg.p_m * rng.NormalVector<3>();
      x0.q_BN = (ExpQ(sg.theta_deg * kDegToRad * rng.NormalVector<3>()) * x0.q_BN).normalized();
      const Eigen::Vector3d dv = sg.v_mps * rng.NormalVector<3>();
      if (eo.velocity_error_frame() == VelocityErrorFrame::kWorld) {
        x0.v_B = x0.q_BN.toRotationMatrix() * (truth0.v_N + dv);
      } else {
        x0.v_B += dv;
      }
    }
    nav.SetInitialState(x0);
  }

  TimeNs t_stop_ns = std::numeric_limits<TimeNs>::max();
  if (config.run.duration_s > 0.0) t_stop_ns = t0_ns + FromSeconds(config.run.duration_s);
  if (config.run.end_at_last_frame && info.last_frame_t_ns) {
    t_stop_ns = std::min(t_stop_ns, *info.last_frame_t_ns);
  }

  // Arrival order: a fix reaches the navigator gps_latency_s after its time of validity, a frame
  // at its own time; both before the IMU sample of the same instant. A fix inside an outage asked
  // for (run.gps_outages) reaches neither the gate nor the filter: it is the reference the outage
  // metrics are measured against.
  std::deque<GpsFix> in_flight;  // fixes on their way (the receiver's latency)
  auto release_fixes = [&]() {   // the fixes that have arrived by the last IMU sample
    while (!in_flight.empty() && in_flight.front().t_ns + gps_latency_ns <= *t_last_imu) {
      nav.Push(in_flight.front());
      in_flight.pop_front();
    }
  };
  auto on_gps = [&](const StreamSample& g) {
    on_fix_seen(g);
    if (!fuse_gps || g.gps.t_ns < t0_ns) return;
    if (const int o = outage_mask->OutageAt(g.gps.t_ns); o >= 0) {
      outage_eval->AddMaskedFix(o, g.gps);
      return;
    }
    in_flight.push_back(g.gps);
    filter_rms->AddFix(g.gps.t_ns);
    backend_rms->AddFix(g.gps.t_ns);
    release_fixes();  // arrived already (a fix at the time of the last IMU sample, no latency)
  };
  auto on_frame = [&](const CameraFrame& f) {
    if (use_camera && f.t_ns >= t0_ns) nav.Push(f);
  };
  // Air data and magnetometer reach the navigator at their own time, like frames.
  auto on_air = [&](const StreamSample& a) {
    if (a.t_ns() < t0_ns) return;
    if (a.kind == SampleKind::kBaro) nav.Push(a.baro);
    if (a.kind == SampleKind::kAirspeed) nav.Push(a.airspeed);
    if (a.kind == SampleKind::kMag) nav.Push(a.mag);
  };
  auto on_imu = [&](const ImuSample& imu) {
    t_last_imu = imu.t_ns;
    release_fixes();
    // Map fixes of images up to this instant, matched with the output at the previous sample:
    // like frames, before the IMU sample of their instant (after it, a zero delay window would
    // find them too late).
    if (map_source) {
      for (const MapFix& f : map_source->Poll(imu.t_ns, thinner.latest())) nav.Push(f);
    }
    nav.Push(imu);
    if (backend) {
      backend->Step();
      drain_backend();
    }
  };

  // ---- the loop: samples later than the last IMU sample wait for the next one --------------
  std::deque<StreamSample> waiting;
  on_imu(*imu0);
  const double span_s = std::isfinite(info.duration_s) ? info.duration_s : 0.0;
  const TimeNs progress_every_ns = FromSeconds(std::max(span_s / 200.0, 1.0));
  TimeNs next_progress_ns = t0_ns + progress_every_ns;
  bool stopped = false;
  while (reader.Next(s)) {
    out.peak_held = std::max(out.peak_held, waiting.size() + reader.held() + errors.held() +
                                                metrics->held() + in_flight.size());
    if (s.kind != SampleKind::kImu) {
      if (s.t_ns() <= *t_last_imu) {  // the same time as the last IMU sample: now
        if (s.kind == SampleKind::kTruth) on_truth(s.truth);
        if (s.kind == SampleKind::kGps) on_gps(s);
        if (s.kind == SampleKind::kFrame) on_frame(s.frame);
        on_air(s);
        continue;
      }
      waiting.push_back(std::move(s));
      continue;
    }
    CheckImu(info, s.imu, imu_count, t_last_imu);
    ++imu_count;
    if (s.imu.t_ns > t_stop_ns) {
      waiting.push_back(std::move(s));
      stopped = true;
      break;
    }
    for (const StreamSample& w : waiting) {
      if (w.kind == SampleKind::kTruth) on_truth(w.truth);
      if (w.kind == SampleKind::kGps) on_gps(w);
      if (w.kind == SampleKind::kFrame) on_frame(w.frame);
      on_air(w);
    }
    waiting.clear();
    on_imu(s.imu);
    if (progress && span_s > 0.0 && s.imu.t_ns >= next_progress_ns) {
      next_progress_ns += progress_every_ns;
      progress(std::min(1.0, ToSeconds(s.imu.t_ns - t0_ns) / span_s));
    }
  }
  if (imu_count < 2) {
    throw InputError("dataset '" + info.name + "': needs at least two IMU samples, has " +
                     std::to_string(imu_count));
  }
  nav.Flush();
  thinner.Finish();  // the last sample of a run is always written
  if (backend) {
    backend->Finish();
    drain_backend();
  }
  if (progress) progress(1.0);
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();

  // ---- the truth after the last IMU sample ---------------------------------------------------
  // A run stopped before the end of the data is measured on the truth up to its last sample
  // (interpolated there); one that ran to the end of the data on all of the truth.
  const TimeNs t_end_ns = *t_last_imu;
  bool clipped = false;
  auto after_end = [&](const StreamSample& w) {
    if (w.kind == SampleKind::kGps) {
      on_fix_seen(w);
      if (const int o = outage_mask->OutageAt(w.gps.t_ns); o >= 0) {
        outage_eval->AddMaskedFix(o, w.gps);
      }
    }
    if (w.kind != SampleKind::kTruth || clipped) return;
    if (!stopped || !truth_first || w.truth.t_ns < t_end_ns || t_end_ns <= truth_first->t_ns) {
      on_truth(w.truth);
    } else {
      // The truth at the last IMU sample, unless a sample sits exactly there.
      if (truth_last->t_ns < t_end_ns) on_truth(Interpolated(*truth_last, w.truth, t_end_ns));
      clipped = true;
    }
  };
  for (const StreamSample& w : waiting) after_end(w);
  while (!clipped && reader.Next(s)) after_end(s);
  evaluate(errors.Finish());
  if (backend) score_written();
  filter_rms->Finish(t_end_ns);
  backend_rms->Finish(t_end_ns);

  out.metrics = metrics->Finish(t_end_ns, fuse_gps);
  if (gate) {
    // The gate's records, and the reports of the fixes it fused (re-admission) or refused.
    RunRecord scratch;
    gate->Finish(scratch);
    out.integrity = std::move(scratch.integrity);
    out.gate_updates = std::move(scratch.updates);
    for (const UpdateReport& r : out.gate_updates) metrics->OnUpdate(r);
    if (!out.gate_updates.empty()) {
      const Metrics with_gate = metrics->Finish(t_end_ns, fuse_gps);
      out.metrics.gps_fixes_accepted = with_gate.gps_fixes_accepted;
      out.metrics.gps_fixes_rejected = with_gate.gps_fixes_rejected;
      out.metrics.nis_gps_mean = with_gate.nis_gps_mean;
    }
    ComputeIntegrityMetrics(out.integrity, fixes, attacked, {}, out.metrics);
    out.metrics.monitor_degraded_s = scratch.metrics.monitor_degraded_s;
    out.metrics.integrity_restores = scratch.metrics.integrity_restores;
    // e2d_max_during_attack_m over the attack window of ComputeIntegrityMetrics: first to last
    // attacked fix plus one mean fix interval.
    if (first_attacked) {
      TimeNs end = *first_attacked;
      for (std::size_t i = 0; i < fixes.size(); ++i) {
        if (attacked[i]) end = std::max(end, fixes[i].t_ns);
      }
      if (fixes.size() > 1) {
        end += (fixes.back().t_ns - fixes.front().t_ns) / static_cast<TimeNs>(fixes.size() - 1);
      }
      double e2d = kNaN;
      for (const auto& [t, v] : e2d_in_attack) {
        if (t >= *first_attacked && t <= end) e2d = std::isnan(e2d) ? v : std::max(e2d, v);
      }
      out.metrics.e2d_max_during_attack_m = e2d;
    }
  }
  out.outage = outage_eval->Result();

  Metrics& m = out.metrics;
  FillVisualMetrics(nav.visual_stats(), m);
  m.init_source = ToString(nav.init_source());
  m.eval_alignment = "none";
  m.status_final = nav.status() == NavStatus::kDiverged       ? "diverged"
                   : nav.status() == NavStatus::kInitialising ? "initialising"
                                                              : "ok";
  m.diverged_at_s = nav.diverged_at_ns() >= 0 ? ToSeconds(nav.diverged_at_ns() - t0_ns) : kNaN;
  m.diverged_cause = nav.diverged_cause();
  m.nav_reinits = static_cast<int>(nav.stats().gps_reinits);
  m.gps_fixes_late = static_cast<int>(nav.stats().late_fused);
  m.imu_refused = thinner.imu_refused();
  if (info.has_mag) {
    out.mag_axes = nav.stats().mag_axes;
    if (nav.stats().mag_axes_decided_ns >= 0) {
      out.mag_axes_decided_s = ToSeconds(nav.stats().mag_axes_decided_ns - t0_ns);
    }
  }
  if (const Estimator* est = nav.estimator(); est && nav.status() != NavStatus::kDiverged) {
    Estimator copy = *est;  // AuxCovariance composes the pending transition
    for (const AuxBlock& b : copy.aux()) {
      AuxEstimate a;
      a.name = std::string(ToString(b.kind));
      const Eigen::MatrixXd P = copy.AuxCovariance(b.kind);
      for (int i = 0; i < b.value.size(); ++i) {
        a.value.push_back(b.value(i));
        a.sigma.push_back(std::sqrt(std::max(P(i, i), 0.0)));
      }
      out.aux_final.push_back(std::move(a));
    }
  }
  m.filter_ate_m = filter_rms->rms();
  m.filter_ate_outage_m = filter_rms->outage_rms();
  m.backend = backend ? "pose_graph" : backend_off;
  if (backend) {
    const SmootherStats bs = backend->stats();
    m.backend_ate_m = backend_rms->rms();
    m.backend_ate_outage_m = backend_rms->outage_rms();
    m.live_step_max_m = bs.live_step_max_m;
    m.filter_step_max_m = bs.filter_step_max_m;
    m.backend_resets = static_cast<int>(bs.resets);
    m.backend_keyframes = static_cast<int>(bs.keyframes);
    m.backend_fixes = static_cast<int>(bs.fixes);
    m.backend_window_max = bs.window_max;
    m.backend_imu_links_missing = static_cast<int>(bs.imu_links_missing);
    m.backend_solve_ms_mean = bs.solve_ms_mean;
    m.backend_solve_ms_p99 = bs.solve_ms_p99;
    if (bs.keyframes > 0) m.backend_ms_per_keyframe = bs.ms_total / bs.keyframes;
  }
  m.wall_s = wall_s;
  m.realtime_factor = wall_s > 0.0 ? m.flight_s / wall_s : 0.0;
  return out;
}

}  // namespace vigil
