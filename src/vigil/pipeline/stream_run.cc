#include "vigil/pipeline/stream_run.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <limits>
#include <memory>

#include "vigil/core/error.h"
#include "vigil/core/random.h"
#include "vigil/core/so3.h"
#include "vigil/core/units.h"
#include "vigil/estimator/estimator.h"
#include "vigil/estimator/msckf.h"
#include "vigil/estimator/paper_update.h"
#include "vigil/eval/metrics.h"
#include "vigil/eval/metrics_stream.h"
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

}  // namespace

StreamRunResult RunStream(SampleStream& stream, const Config& config_in, RunSink& sink,
                          const ProgressFn& progress) {
  config_in.Validate();
  const StreamInfo& info = stream.info();
  if (!info.g_N.allFinite() || info.g_N.norm() < 1.0 || info.g_N.norm() > 20.0) {
    throw InputError("dataset '" + info.name + "': gravity g_N must have a magnitude of 1-20 m/s²");
  }
  if (!info.has_truth) {
    throw InputError("dataset '" + info.name + "': no ground truth to initialise the filter from");
  }
  // The configured integrity gate, made from the stream's header (it holds no samples).
  Config config = config_in;
  const Dataset header = HeaderDataset(info);
  const std::unique_ptr<GpsGatekeeper> gate = MakeIntegrityGate(header, &config);
  const auto wall_start = std::chrono::steady_clock::now();

  StreamRunResult out;
  out.name = info.name;
  out.g_N = info.g_N;
  EstimatorOptions eo = config.estimator;
  eo.g_N = info.g_N;
  ErrorStream errors(info.g_N);
  std::optional<MetricsAccumulator> metrics;
  std::optional<TimeNs> t_data_start, t_last_imu;
  std::optional<TruthSample> truth_first, truth_last;
  std::size_t imu_count = 0;
  // GPS fixes and labels for the integrity figures (one per fix), and the horizontal error from
  // the first attacked fix on (e2d_max_during_attack_m: the attack's end is known at the end).
  std::vector<GpsFix> fixes;
  std::vector<bool> attacked;
  std::optional<TimeNs> first_attacked;
  std::vector<std::pair<TimeNs, double>> e2d_in_attack;

  Reader reader(stream);
  StreamSample s;
  std::deque<StreamSample> early;  // samples before the metrics exist (before the first IMU)
  auto evaluate = [&](const std::vector<ErrorStream::Paired>& paired) {
    for (const ErrorStream::Paired& p : paired) {
      metrics->OnError(p.error);
      sink.OnError(p.truth, p.error);
      if (first_attacked && p.error.t_ns >= *first_attacked) {
        e2d_in_attack.emplace_back(p.error.t_ns, p.error.e2d_m);
      }
    }
  };
  auto on_truth = [&](const TruthSample& t) {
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

  // ---- the start: the first IMU sample covered by the truth (math.md §8.1) -----------------
  std::optional<ImuSample> imu0;
  std::optional<TimeNs> previous_imu;
  while (!imu0 && reader.Next(s)) {
    if (s.kind == SampleKind::kImu) {
      CheckImu(info, s.imu, imu_count, previous_imu);
      previous_imu = s.imu.t_ns;
      ++imu_count;
      if (!t_data_start) t_data_start = s.imu.t_ns;
      if (truth_first && s.imu.t_ns >= truth_first->t_ns) imu0 = s.imu;
      continue;
    }
    early.push_back(s);
    if (s.kind == SampleKind::kTruth && !truth_first) truth_first = s.truth;
  }
  if (!imu0) {
    throw InputError("dataset '" + info.name +
                     (imu_count < 2 ? "': needs at least two IMU samples, has " +
                                          std::to_string(imu_count)
                                    : "': ground truth and IMU do not overlap in time"));
  }
  const TimeNs t0_ns = imu0->t_ns;
  metrics.emplace(info.g_N, *t_data_start, t0_ns);
  truth_first.reset();
  TruthSample before{}, after{};
  for (const StreamSample& e : early) {
    if (e.kind == SampleKind::kTruth) on_truth(e.truth);
    if (e.kind == SampleKind::kGps) on_fix_seen(e);
  }
  before = *truth_last;
  if (before.t_ns != t0_ns && !reader.PeekTruthFrom(t0_ns, &after)) {
    throw InputError("dataset '" + info.name + "': ground truth and IMU do not overlap in time");
  }
  const TruthSample truth0 = before.t_ns == t0_ns ? before : Interpolated(before, after, t0_ns);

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
    Rng rng(config.run.seed ^ 0x9e3779b97f4a7c15ULL);  // RunFilter's stream
    const InitialSigmas& sg = eo.initial;
    x0.p_NB += sg.p_m * rng.NormalVector<3>();
    x0.q_BN = (ExpQ(sg.theta_deg * kDegToRad * rng.NormalVector<3>()) * x0.q_BN).normalized();
    x0.v_B += sg.v_mps * rng.NormalVector<3>();
  }
  const ImuNoise noise = (eo.imu_noise_from_dataset && info.imu_noise) ? *info.imu_noise
                                                                       : eo.imu_noise;
  Estimator est(eo, noise, x0);

  std::optional<MsckfUpdater> msckf;
  std::optional<PaperUpdater> paper;
  const bool use_camera = eo.visual.mode != "none" && info.has_frames;
  if (use_camera) {
    if (!info.camera) {
      throw InputError("dataset '" + info.name + "': camera frames without a calibration");
    }
    const Camera camera(*info.camera);
    if (eo.visual.mode == "msckf") msckf.emplace(eo.visual, camera, info.pixel_sigma_px);
    if (eo.visual.mode == "paper") paper.emplace(eo.visual, camera, info.pixel_sigma_px);
  }
  const bool fuse_gps = eo.gps.enabled;

  TimeNs t_stop_ns = std::numeric_limits<TimeNs>::max();
  if (config.run.duration_s > 0.0) t_stop_ns = t0_ns + FromSeconds(config.run.duration_s);
  if (config.run.end_at_last_frame && info.last_frame_t_ns) {
    t_stop_ns = std::min(t_stop_ns, *info.last_frame_t_ns);
  }
  const TimeNs out_dt_ns = config.run.estimate_rate_hz > 0.0
                               ? FromSeconds(1.0 / config.run.estimate_rate_hz)
                               : TimeNs{0};
  TimeNs next_out_ns = t0_ns;
  bool snapshot_due = false, snapshot_done = false;
  auto emit_snapshot = [&]() {
    const EstimateSample e = est.Snapshot();
    if (!out.diverged_at_s && (!e.p_NB.allFinite() || !e.P_p.allFinite())) {
      out.status_final = "diverged";
      out.diverged_at_s = ToSeconds(e.t_ns - t0_ns);
    }
    sink.OnEstimate(e);
    metrics->OnEstimateTime(e.t_ns);
    ++out.estimates;
    evaluate(errors.AddEstimate(e));
    snapshot_done = true;
  };
  auto on_gps = [&](const StreamSample& g) {
    on_fix_seen(g);
    if (!fuse_gps || g.gps.t_ns < t0_ns) return;
    bool fuse = true;
    if (gate) {
      est.PropagateTo(g.gps.t_ns);
      fuse = gate->ShouldFuse(g.gps, est);
    }
    if (!fuse) return;
    for (const UpdateReport& r : est.UpdateGps(g.gps)) {
      metrics->OnUpdate(r);
      sink.OnUpdate(r);
    }
  };
  auto on_frame = [&](const CameraFrame& f) {
    if (!use_camera || f.t_ns < t0_ns) return;
    est.PropagateTo(f.t_ns);
    if (gate) gate->OnFrame(f);
    std::vector<UpdateReport> reports;
    if (msckf) reports = msckf->ProcessFrame(est, f);
    if (paper) reports = paper->ProcessFrame(est, f);
    for (const UpdateReport& r : reports) {
      metrics->OnUpdate(r);
      sink.OnUpdate(r);
    }
  };
  auto on_imu = [&](const ImuSample& imu) {
    if (gate) gate->OnImu(imu);
    est.Propagate(imu);
    t_last_imu = imu.t_ns;
    snapshot_done = false;
    snapshot_due = imu.t_ns >= next_out_ns;
    if (snapshot_due) {
      next_out_ns += out_dt_ns;
      if (out_dt_ns == 0) next_out_ns = imu.t_ns + 1;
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
                                                metrics->held());
    if (s.kind != SampleKind::kImu) {
      if (s.t_ns() <= *t_last_imu) {  // the same time as the last IMU sample: now
        if (s.kind == SampleKind::kTruth) on_truth(s.truth);
        if (s.kind == SampleKind::kGps) on_gps(s);
        if (s.kind == SampleKind::kFrame) on_frame(s.frame);
        continue;
      }
      if (snapshot_due && !snapshot_done) emit_snapshot();
      waiting.push_back(std::move(s));
      continue;
    }
    CheckImu(info, s.imu, imu_count, t_last_imu);
    ++imu_count;
    if (snapshot_due && !snapshot_done) emit_snapshot();
    if (s.imu.t_ns > t_stop_ns) {
      waiting.push_back(std::move(s));
      stopped = true;
      break;
    }
    for (const StreamSample& w : waiting) {
      if (w.kind == SampleKind::kTruth) on_truth(w.truth);
      if (w.kind == SampleKind::kGps) on_gps(w);
      if (w.kind == SampleKind::kFrame) on_frame(w.frame);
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
  if (!snapshot_done) emit_snapshot();  // the last sample of a run is always written
  if (progress) progress(1.0);
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();

  // ---- the truth after the last IMU sample ---------------------------------------------------
  // A run stopped before the end of the data is measured on the truth up to its last sample
  // (interpolated there); one that ran to the end of the data on all of the truth.
  const TimeNs t_end_ns = *t_last_imu;
  bool clipped = false;
  auto after_end = [&](const StreamSample& w) {
    if (w.kind == SampleKind::kGps) on_fix_seen(w);
    if (w.kind != SampleKind::kTruth || clipped) return;
    if (!stopped || w.truth.t_ns < t_end_ns || t_end_ns <= truth_first->t_ns) {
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

  const VisualStats* vs = msckf ? &msckf->stats() : paper ? &paper->stats() : nullptr;
  Metrics& m = out.metrics;
  m.camera_frames = vs ? vs->frames : 0;
  m.frame_ms_mean = m.frame_ms_p99 = m.triangulation_ms_per_frame = m.update_ms_per_frame = kNaN;
  if (vs && vs->frames > 0) {
    std::vector<double> ms = vs->frame_ms;
    double sum = 0.0;
    for (double v : ms) sum += v;
    m.frame_ms_mean = sum / static_cast<double>(ms.size());
    const std::size_t k = std::min(ms.size() - 1, static_cast<std::size_t>(0.99 * ms.size()));
    std::nth_element(ms.begin(), ms.begin() + static_cast<std::ptrdiff_t>(k), ms.end());
    m.frame_ms_p99 = ms[k];
    m.triangulation_ms_per_frame = vs->triangulation_ms_total / vs->frames;
    m.update_ms_per_frame = vs->update_ms_total / vs->frames;
    m.visual_features_used = vs->features_used;
    m.visual_features_rejected_triangulation = vs->features_rejected_triangulation;
    m.visual_features_rejected_gate = vs->features_rejected_gate;
    m.visual_slam_initialized = vs->slam_initialized;
    m.visual_slam_updates = vs->slam_updates;
    m.visual_slam_rejected_gate = vs->slam_rejected_gate;
    m.visual_slam_rejected_init = vs->slam_rejected_init;
  }
  m.wall_s = wall_s;
  m.realtime_factor = wall_s > 0.0 ? m.flight_s / wall_s : 0.0;
  return out;
}

}  // namespace vigil
