#include "vigil/pipeline/run.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "vigil/core/error.h"
#include "vigil/core/random.h"
#include "vigil/core/so3.h"
#include "vigil/core/units.h"
#include "vigil/estimator/estimator.h"
#include "vigil/estimator/msckf.h"
#include "vigil/estimator/paper_update.h"
#include "vigil/eval/align.h"
#include "vigil/eval/metrics.h"
#include "vigil/eval/outage_metrics.h"
#include "vigil/pipeline/integrity_gate.h"
#include "vigil/sim/simulator.h"

namespace vigil {
namespace {

void RequireRunnable(const Dataset& data, bool needs_truth) {
  if (data.imu.size() < 2) {
    throw InputError("dataset '" + data.name + "': needs at least two IMU samples, has " +
                     std::to_string(data.imu.size()));
  }
  for (std::size_t k = 0; k < data.imu.size(); ++k) {
    const ImuSample& s = data.imu[k];
    if (!s.w_B.allFinite() || !s.a_B.allFinite()) {
      throw InputError("dataset '" + data.name + "': IMU sample " + std::to_string(k) +
                       " (t = " + std::to_string(s.t_ns) + " ns) is not finite");
    }
    if (k > 0 && s.t_ns <= data.imu[k - 1].t_ns) {
      throw InputError("dataset '" + data.name + "': IMU timestamps not increasing at sample " +
                       std::to_string(k) + " (t = " + std::to_string(s.t_ns) + " ns)");
    }
  }
  if (!needs_truth) return;
  if (data.truth.empty()) {
    throw InputError("dataset '" + data.name +
                     "': run.init_source truth, but the dataset has no ground truth");
  }
  if (data.truth.back().t_ns < data.imu.front().t_ns ||
      data.truth.front().t_ns > data.imu.back().t_ns) {
    throw InputError("dataset '" + data.name + "': ground truth and IMU do not overlap in time");
  }
}

/// Outage metrics against the masked fixes, and the comparison with the dataset's onboard
/// solution over the samples outside the outage windows (GPS-aided).
void EvaluateOutagesAndOnboard(const Dataset& data, const GpsOutageMask& mask,
                               OutageEvaluator& outage_eval, RunRecord& rec) {
  OnboardComparator onboard(data.onboard, data.g_N);
  for (const EstimateSample& e : rec.estimate) {
    outage_eval.AddEstimate(e.t_ns, e.p_NB);
    if (mask.OutageAt(e.t_ns) < 0) onboard.AddEstimate(e.t_ns, e.p_NB);
  }
  if (!mask.empty()) rec.outage = outage_eval.Result();
  rec.onboard = onboard.Result();
  rec.geo_origin = data.geo_origin;
  rec.imu_repeats_dropped = static_cast<int>(data.imu_repeats_dropped.size());
}
// Collects the Navigator's outputs into a run record: the estimate at run.estimate_rate_hz,
// every update report, refusals of GPS fixes and frames as rejected reports.
class RecordSink : public NavigatorSink {
 public:
  RecordSink(RunRecord& rec, TimeNs out_dt_ns) : rec_(rec), out_dt_ns_(out_dt_ns) {}
  void OnEstimate(const NavOutput& out) override {
    const TimeNs t = out.estimate.t_ns;
    if (!rec_.estimate.empty() && rec_.estimate.back().t_ns == t) {
      rec_.estimate.back() = out.estimate;  // the final output after Flush
      return;
    }
    if (next_out_ns_ < 0 || t >= next_out_ns_ || force_next_) {
      rec_.estimate.push_back(out.estimate);
      if (next_out_ns_ < 0) next_out_ns_ = t;
      next_out_ns_ += out_dt_ns_;
      if (out_dt_ns_ == 0) next_out_ns_ = t + 1;
      force_next_ = false;
    }
  }
  void OnUpdate(const UpdateReport& report) override { rec_.updates.push_back(report); }
  void OnRefusal(const Refusal& r) override {
    if (r.sensor == SensorKind::kImu) {
      ++imu_refused_;
      return;
    }
    UpdateReport rep;
    rep.t_ns = r.t_ns;
    rep.kind = r.sensor == SensorKind::kGps ? MeasurementKind::kGpsPosition
                                             : MeasurementKind::kCamera;
    rep.nis = std::numeric_limits<double>::quiet_NaN();
    rep.dof = r.sensor == SensorKind::kGps ? 3 : 0;
    rep.accepted = false;
    rep.reason = r.reason;
    if (r.sensor == SensorKind::kCamera && r.reason == "navigator still initialising") return;
    rec_.updates.push_back(std::move(rep));
  }
  /// The next output is recorded whatever its time (the last IMU sample of the run).
  void ForceNext() { force_next_ = true; }
  int imu_refused() const { return imu_refused_; }

 private:
  RunRecord& rec_;
  TimeNs out_dt_ns_;
  TimeNs next_out_ns_ = -1;
  bool force_next_ = false;
  int imu_refused_ = 0;
};

}  // namespace

double GpsLossTime(const Dataset& data) {
  if (data.gps.empty() || data.imu.empty()) return 0.0;
  const TimeNs t0 = data.imu.front().t_ns;
  const TimeNs t_end = data.imu.back().t_ns;
  const TimeNs t_last = data.gps.back().t_ns;
  // Fixes that last to within two typical intervals of the end: GPS was never lost.
  const TimeNs interval =
      data.gps.size() > 1 ? (t_last - data.gps.front().t_ns) / static_cast<TimeNs>(data.gps.size() - 1)
                          : kNsPerSecond;
  if (t_end - t_last <= 2 * interval) return std::numeric_limits<double>::quiet_NaN();
  return ToSeconds(t_last - t0);
}

RunRecord RunFilter(const Dataset& data, const Config& config, const ProgressFn& progress,
                    GpsGatekeeper* gatekeeper) {
  if (!gatekeeper) {  // the configured integrity gate (config.integrity), unless one is given
    config.Validate();
    Config gated = config;
    const std::unique_ptr<GpsGatekeeper> gate = MakeIntegrityGate(data, &gated);
    return RunFilter(data, gated, progress, gate.get());
  }
  config.Validate();
  const bool from_truth = config.run.init_source == "truth";
  RequireRunnable(data, from_truth);
  if (!data.g_N.allFinite() || data.g_N.norm() < 1.0 || data.g_N.norm() > 20.0) {
    throw InputError("dataset '" + data.name + "': gravity g_N must have a magnitude of 1-20 m/s²");
  }
  const auto wall_start = std::chrono::steady_clock::now();

  EstimatorOptions eo = config.estimator;
  eo.g_N = data.g_N;  // the world frame is the data's
  const ImuNoise noise =
      (eo.imu_noise_from_dataset && data.imu_noise) ? *data.imu_noise : eo.imu_noise;
  const bool use_camera = eo.visual.mode != "none" && !data.frames.empty();
  if (use_camera && !data.camera) {
    throw InputError("dataset '" + data.name + "': camera frames without a calibration");
  }

  RunRecord rec;
  rec.scenario = data.name;
  rec.label = data.name;
  rec.g_N = data.g_N;
  rec.warnings = data.warnings;
  const TimeNs out_dt_ns = config.run.estimate_rate_hz > 0.0
                               ? FromSeconds(1.0 / config.run.estimate_rate_hz)
                               : TimeNs{0};
  const GpsOutageMask outage_mask(ParseGpsOutages(config.run.gps_outages, "run.gps_outages"),
                                  data.imu.front().t_ns);
  OutageEvaluator outage_eval(outage_mask, data.g_N);
  RecordSink sink(rec, out_dt_ns);
  Navigator nav(config.navigator, eo, noise,
                use_camera ? data.camera : std::optional<CameraOptions>{}, data.pixel_sigma_px,
                &sink, gatekeeper);

  // The first IMU sample of the run: the first one covered by the truth when starting from it.
  std::size_t k0 = 0;
  if (from_truth) {
    // math.md §8.1: known initial position and attitude; zero bias estimates unless configured.
    while (k0 < data.imu.size() && data.imu[k0].t_ns < data.truth.front().t_ns) ++k0;
    const TruthSample truth0 = InterpolateTruth(data.truth, data.imu[k0].t_ns);
    NominalState x0;
    x0.t_ns = data.imu[k0].t_ns;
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
      const InitialSigmas& s = eo.initial;
      x0.p_NB += s.p_m * rng.NormalVector<3>();
      x0.q_BN = (ExpQ(s.theta_deg * kDegToRad * rng.NormalVector<3>()) * x0.q_BN).normalized();
      x0.v_B += s.v_mps * rng.NormalVector<3>();
    }
    nav.SetInitialState(x0);
  }
  const TimeNs t_first_ns = data.imu[k0].t_ns;

  // The last IMU sample of the run: run.duration_s after the start and/or the last frame.
  std::size_t n = data.imu.size();
  TimeNs t_stop_ns = data.imu.back().t_ns;
  if (config.run.duration_s > 0.0) {
    t_stop_ns = std::min(t_stop_ns, t_first_ns + FromSeconds(config.run.duration_s));
  }
  if (config.run.end_at_last_frame && !data.frames.empty()) {
    t_stop_ns = std::min(t_stop_ns, data.frames.back().t_ns);
  }
  while (n > k0 + 1 && data.imu[n - 1].t_ns > t_stop_ns) --n;

  // Arrival order: a fix reaches the navigator gps_latency_s after its time of validity, a frame
  // at its own time; both before the IMU sample of the same instant.
  const bool fuse_gps = eo.gps.enabled;
  const TimeNs gps_latency_ns = FromSeconds(data.gps_latency_s);
  std::size_t g = 0, f = 0;
  while (g < data.gps.size() && data.gps[g].t_ns < t_first_ns) ++g;
  while (f < data.frames.size() && data.frames[f].t_ns < t_first_ns) ++f;
  const std::size_t progress_every = std::max<std::size_t>(1, (n - k0) / 200);
  for (std::size_t k = k0; k < n; ++k) {
    const ImuSample& imu = data.imu[k];
    while (fuse_gps && g < data.gps.size() && data.gps[g].t_ns + gps_latency_ns <= imu.t_ns) {
      // Outages asked for (run.gps_outages): a masked fix reaches neither the gate nor the
      // filter; it is the reference the outage metrics are measured against.
      if (const int o = outage_mask.OutageAt(data.gps[g].t_ns); o >= 0) {
        outage_eval.AddMaskedFix(o, data.gps[g++]);
        continue;
      }
      nav.Push(data.gps[g++]);
    }
    while (use_camera && f < data.frames.size() && data.frames[f].t_ns <= imu.t_ns) {
      nav.Push(data.frames[f++]);
    }
    if (k + 1 == n) sink.ForceNext();
    nav.Push(imu);
    if (progress && (k - k0) % progress_every == 0) {
      progress(static_cast<double>(k - k0) / static_cast<double>(n - k0));
    }
  }
  nav.Flush();
  if (progress) progress(1.0);

  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  // The estimate lives in its own gauge when nothing absolute was fused: align position + yaw
  // to the truth before measuring it (as evo / ov_eval do), and say so.
  bool aligned = false;
  if (!data.truth.empty() && nav.init_source() == InitSource::kStatic) {
    const bool any_gps = std::any_of(rec.updates.begin(), rec.updates.end(), [](const auto& u) {
      return u.accepted && u.kind == MeasurementKind::kGpsPosition;
    });
    if (!any_gps) {
      ApplyPosYaw(FitPosYaw(data.truth, rec.estimate, data.g_N), rec.estimate);
      aligned = true;
    }
  }
  // The truth kept with the record: at the estimate's timestamps (the full-rate truth of a long
  // flight would dominate the outputs; metrics use the full-rate truth below).
  rec.truth.reserve(rec.estimate.size());
  for (const EstimateSample& e : rec.estimate) {
    if (!data.truth.empty() && e.t_ns >= data.truth.front().t_ns &&
        e.t_ns <= data.truth.back().t_ns) {
      rec.truth.push_back(InterpolateTruth(data.truth, e.t_ns));
    }
  }
  const double gps_loss_t_s = fuse_gps ? GpsLossTime(data) : 0.0;
  // A run stopped before the end of the data (run.duration_s, run.end_at_last_frame) is
  // measured on the truth up to its last sample: flight time and distance are the run's.
  std::vector<TruthSample> clipped_truth;
  const TimeNs t_end_ns = data.imu[n - 1].t_ns;
  if (n < data.imu.size() && !data.truth.empty() && t_end_ns > data.truth.front().t_ns &&
      t_end_ns < data.truth.back().t_ns) {
    for (const TruthSample& s : data.truth) {
      if (s.t_ns >= t_end_ns) break;
      clipped_truth.push_back(s);
    }
    clipped_truth.push_back(InterpolateTruth(data.truth, t_end_ns));
  }
  const std::vector<TruthSample>& truth = clipped_truth.empty() ? data.truth : clipped_truth;
  if (!truth.empty() && !rec.estimate.empty()) {
    rec.errors = ComputeErrors(truth, rec.estimate, eo.g_N);
    rec.metrics = ComputeMetrics(truth, rec.estimate, rec.updates, eo.g_N, gps_loss_t_s);
  } else {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    Metrics& m = rec.metrics;
    m.flight_s = ToSeconds(data.imu[n - 1].t_ns - t_first_ns);
    m.distance_m = m.drift_pct_final = m.drift_pct_from_gps_loss = m.e2d_final_m = nan;
    m.e2d_max_m = m.e3d_final_m = m.ate_m = m.rpe_100m_m = m.nees_pos_mean = nan;
    m.nees_att_mean = m.nis_gps_mean = nan;
    m.gps_loss_t_s = gps_loss_t_s;
    for (const UpdateReport& u : rec.updates) {
      if (u.kind != MeasurementKind::kGpsPosition) continue;
      (u.accepted ? m.gps_fixes_accepted : m.gps_fixes_rejected)++;
    }
  }
  if (gatekeeper) gatekeeper->Finish(rec);
  {
    Metrics& m = rec.metrics;
    m.init_source = ToString(nav.init_source());
    m.eval_alignment = aligned ? "posyaw" : "none";
    m.status_final = nav.status() == NavStatus::kDiverged  ? "diverged"
                     : nav.status() == NavStatus::kInitialising ? "initialising"
                                                                 : "ok";
    m.diverged_at_s = nav.diverged_at_ns() >= 0 ? ToSeconds(nav.diverged_at_ns() - t_first_ns)
                                                : std::numeric_limits<double>::quiet_NaN();
    m.diverged_cause = nav.diverged_cause();
    m.gps_fixes_late = static_cast<int>(nav.stats().late_fused);
    m.imu_refused = sink.imu_refused();
  }
  // NEES after GPS loss: the consistency that matters for navigation through the outage.
  {
    const double t_loss = rec.metrics.gps_loss_t_s;
    double sp = 0.0, sa = 0.0;
    int np = 0, na = 0;
    for (const ErrorSample& e : rec.errors) {
      if (!(std::isfinite(t_loss) && ToSeconds(e.t_ns - t_first_ns) > t_loss)) continue;
      if (std::isfinite(e.nees_pos)) sp += e.nees_pos, ++np;
      if (std::isfinite(e.nees_att)) sa += e.nees_att, ++na;
    }
    const double nan = std::numeric_limits<double>::quiet_NaN();
    rec.metrics.nees_pos_mean_after_gps_loss = np > 0 ? sp / np : nan;
    rec.metrics.nees_att_mean_after_gps_loss = na > 0 ? sa / na : nan;
  }
  {
    const VisualStats* vs = nav.visual_stats();
    const double nan = std::numeric_limits<double>::quiet_NaN();
    Metrics& m = rec.metrics;
    m.camera_frames = vs ? vs->frames : 0;
    m.frame_ms_mean = m.frame_ms_p99 = m.triangulation_ms_per_frame = m.update_ms_per_frame = nan;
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
  }
  EvaluateOutagesAndOnboard(data, outage_mask, outage_eval, rec);
  rec.metrics.wall_s = wall_s;
  rec.metrics.realtime_factor = wall_s > 0.0 ? rec.metrics.flight_s / wall_s : 0.0;
  return rec;
}

RunRecord RunScenario(const Config& config, std::uint64_t seed,
                      const std::vector<PoseSample>& file_poses, const ProgressFn& progress,
                      GpsGatekeeper* gatekeeper) {
  Config seeded = config;
  seeded.run.seed = seed;
  seeded.Validate();
  const Dataset data = Simulate(seeded.sim, seed, file_poses);
  RunRecord rec = RunFilter(data, seeded, progress, gatekeeper);
  rec.seed = seed;
  return rec;
}

}  // namespace vigil
