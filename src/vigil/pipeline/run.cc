#include "vigil/pipeline/run.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <algorithm>
#include <limits>

#include "vigil/core/error.h"
#include "vigil/core/random.h"
#include "vigil/core/so3.h"
#include "vigil/core/units.h"
#include "vigil/estimator/estimator.h"
#include "vigil/estimator/msckf.h"
#include "vigil/estimator/paper_update.h"
#include "vigil/eval/metrics.h"
#include "vigil/eval/outage_metrics.h"
#include "vigil/pipeline/gps_cold_start.h"
#include "vigil/pipeline/integrity_gate.h"
#include "vigil/sim/simulator.h"

namespace vigil {
namespace {

void RequireRunnable(const Dataset& data) {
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
  if (data.truth.empty()) {
    if (!data.gps.empty()) return;  // cold start from GPS (pipeline/gps_cold_start.h)
    throw InputError("dataset '" + data.name +
                     "': neither ground truth nor GPS fixes to initialise the filter from");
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
  RequireRunnable(data);
  if (!data.g_N.allFinite() || data.g_N.norm() < 1.0 || data.g_N.norm() > 20.0) {
    throw InputError("dataset '" + data.name + "': gravity g_N must have a magnitude of 1-20 m/s²");
  }
  const auto wall_start = std::chrono::steady_clock::now();

  // Outages asked for (run.gps_outages): fixes inside a window reach neither the gate nor the
  // filter; they are the reference the outage metrics are measured against.
  const GpsOutageMask outage_mask(ParseGpsOutages(config.run.gps_outages, "run.gps_outages"),
                                  data.imu.front().t_ns);
  EstimatorOptions eo = config.estimator;
  eo.g_N = data.g_N;  // the world frame is the data's
  NominalState x0;
  std::size_t k0 = 0;
  const bool cold_start = data.truth.empty();
  if (cold_start) {
    // No truth (a recorded log): start from GPS and the IMU.
    const GpsColdStart cs = ColdStartFromGps(data, outage_mask, eo.initial);
    k0 = cs.imu_index;
    x0 = cs.x0;
    eo.initial = cs.sigmas;
  }
  // Else start at the first IMU sample covered by the ground truth (math.md §8.1: known initial
  // position and attitude; zero bias estimates unless configured otherwise).
  while (!cold_start && k0 < data.imu.size() && data.imu[k0].t_ns < data.truth.front().t_ns) ++k0;
  const TruthSample truth0 =
      cold_start ? TruthSample{} : InterpolateTruth(data.truth, data.imu[k0].t_ns);
  if (!cold_start) {
    x0.t_ns = data.imu[k0].t_ns;
    x0.p_NB = truth0.p_NB;
    x0.q_BN = truth0.q_BN;
    x0.v_B = truth0.q_BN.toRotationMatrix() * truth0.v_N;
  }
  if (config.run.init_biases_from_truth && !cold_start) {
    x0.beta_a = truth0.beta_a;
    x0.beta_w = truth0.beta_w;
  }
  if (config.run.perturb_initial_state && !cold_start) {
    // A stream of its own, so that the sensors' noise does not change with this option.
    Rng rng(config.run.seed ^ 0x9e3779b97f4a7c15ULL);
    const InitialSigmas& s = eo.initial;
    x0.p_NB += s.p_m * rng.NormalVector<3>();
    x0.q_BN = (ExpQ(s.theta_deg * kDegToRad * rng.NormalVector<3>()) * x0.q_BN).normalized();
    x0.v_B += s.v_mps * rng.NormalVector<3>();
  }
  const ImuNoise noise =
      (eo.imu_noise_from_dataset && data.imu_noise) ? *data.imu_noise : eo.imu_noise;
  Estimator est(eo, noise, x0);

  RunRecord rec;
  rec.scenario = data.name;
  rec.label = data.name;
  rec.g_N = data.g_N;
  rec.warnings = data.warnings;
  const TimeNs out_dt_ns = config.run.estimate_rate_hz > 0.0
                               ? FromSeconds(1.0 / config.run.estimate_rate_hz)
                               : TimeNs{0};
  TimeNs next_out_ns = x0.t_ns;
  std::size_t g = 0;
  while (g < data.gps.size() && data.gps[g].t_ns < x0.t_ns) ++g;
  const bool fuse_gps = eo.gps.enabled;
  OutageEvaluator outage_eval(outage_mask, data.g_N);
  auto fuse_fixes_until = [&](TimeNs t, bool inclusive) {
    while (g < data.gps.size() &&
           (data.gps[g].t_ns < t || (inclusive && data.gps[g].t_ns == t))) {
      if (const int o = outage_mask.OutageAt(data.gps[g].t_ns); o >= 0) {
        outage_eval.AddMaskedFix(o, data.gps[g]);
      } else if (fuse_gps) {
        bool fuse = true;
        if (gatekeeper) {
          est.PropagateTo(data.gps[g].t_ns);
          fuse = gatekeeper->ShouldFuse(data.gps[g], est);
        }
        if (fuse) {
          for (UpdateReport& r : est.UpdateGps(data.gps[g])) rec.updates.push_back(std::move(r));
        }
      }
      ++g;
    }
  };

  // Visual update, when configured and the data has frames and a calibration.
  std::optional<MsckfUpdater> msckf;
  std::optional<PaperUpdater> paper;
  const bool use_camera = eo.visual.mode != "none" && !data.frames.empty();
  if (use_camera) {
    if (!data.camera) {
      throw InputError("dataset '" + data.name + "': camera frames without a calibration");
    }
    const Camera camera(*data.camera);
    if (eo.visual.mode == "msckf") msckf.emplace(eo.visual, camera, data.pixel_sigma_px);
    if (eo.visual.mode == "paper") paper.emplace(eo.visual, camera, data.pixel_sigma_px);
  }
  std::size_t f = 0;
  while (f < data.frames.size() && data.frames[f].t_ns < x0.t_ns) ++f;
  auto process_frames_until = [&](TimeNs t) {
    while (use_camera && f < data.frames.size() && data.frames[f].t_ns <= t) {
      est.PropagateTo(data.frames[f].t_ns);
      if (gatekeeper) gatekeeper->OnFrame(data.frames[f]);
      std::vector<UpdateReport> reports;
      if (msckf) reports = msckf->ProcessFrame(est, data.frames[f]);
      if (paper) reports = paper->ProcessFrame(est, data.frames[f]);
      for (UpdateReport& r : reports) rec.updates.push_back(std::move(r));
      ++f;
    }
  };

  // The last IMU sample of the run: run.duration_s after the start and/or the last frame.
  std::size_t n = data.imu.size();
  TimeNs t_stop_ns = data.imu.back().t_ns;
  if (config.run.duration_s > 0.0) {
    t_stop_ns = std::min(t_stop_ns, x0.t_ns + FromSeconds(config.run.duration_s));
  }
  if (config.run.end_at_last_frame && !data.frames.empty()) {
    t_stop_ns = std::min(t_stop_ns, data.frames.back().t_ns);
  }
  while (n > k0 + 1 && data.imu[n - 1].t_ns > t_stop_ns) --n;
  const std::size_t progress_every = std::max<std::size_t>(1, (n - k0) / 200);
  for (std::size_t k = k0; k < n; ++k) {
    const ImuSample& imu = data.imu[k];
    fuse_fixes_until(imu.t_ns, /*inclusive=*/false);
    process_frames_until(imu.t_ns - 1);
    if (gatekeeper) gatekeeper->OnImu(imu);
    est.Propagate(imu);
    fuse_fixes_until(imu.t_ns, /*inclusive=*/true);
    process_frames_until(imu.t_ns);
    if (imu.t_ns >= next_out_ns || k + 1 == n) {
      rec.estimate.push_back(est.Snapshot());
      next_out_ns += out_dt_ns;
      if (out_dt_ns == 0) next_out_ns = imu.t_ns + 1;
    }
    if (progress && (k - k0) % progress_every == 0) {
      progress(static_cast<double>(k - k0) / static_cast<double>(n - k0));
    }
  }
  if (progress) progress(1.0);

  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  // The truth kept with the record: at the estimate's timestamps (the full-rate truth of a long
  // flight would dominate the outputs; metrics use the full-rate truth below).
  rec.truth.reserve(rec.estimate.size());
  for (const EstimateSample& e : rec.estimate) {
    if (!data.truth.empty() && e.t_ns >= data.truth.front().t_ns && e.t_ns <= data.truth.back().t_ns) {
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
  rec.errors = ComputeErrors(truth, rec.estimate, eo.g_N);
  rec.metrics = ComputeMetrics(truth, rec.estimate, rec.updates, eo.g_N, gps_loss_t_s);
  if (gatekeeper) gatekeeper->Finish(rec);
  // NEES after GPS loss: the consistency that matters for navigation through the outage.
  {
    const double t_loss = rec.metrics.gps_loss_t_s;
    double sp = 0.0, sa = 0.0;
    int np = 0, na = 0;
    for (const ErrorSample& e : rec.errors) {
      if (!(std::isfinite(t_loss) && ToSeconds(e.t_ns - x0.t_ns) > t_loss)) continue;
      if (std::isfinite(e.nees_pos)) sp += e.nees_pos, ++np;
      if (std::isfinite(e.nees_att)) sa += e.nees_att, ++na;
    }
    const double nan = std::numeric_limits<double>::quiet_NaN();
    rec.metrics.nees_pos_mean_after_gps_loss = np > 0 ? sp / np : nan;
    rec.metrics.nees_att_mean_after_gps_loss = na > 0 ? sa / na : nan;
  }
  {
    const VisualStats* vs = msckf ? &msckf->stats() : paper ? &paper->stats() : nullptr;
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
  rec.init_source = cold_start ? "gps" : "truth";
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
