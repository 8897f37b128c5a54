#include "vigil/pipeline/run.h"

#include <algorithm>
#include <limits>

#include "vigil/core/error.h"
#include "vigil/estimator/estimator.h"
#include "vigil/eval/align.h"
#include "vigil/eval/metrics.h"
#include "vigil/eval/outage_metrics.h"
#include "vigil/pipeline/stream_run.h"
#include "vigil/sensors/stream.h"
#include "vigil/sim/simulator.h"

namespace vigil {
namespace {

/// Collects a run's outputs into a record.
class RecordingSink : public RunSink {
 public:
  /// keep_written: a back end writes the trajectory (otherwise it is the estimate, kept once).
  RecordingSink(RunRecord& rec, bool keep_written) : rec_(rec), keep_written_(keep_written) {}
  void OnEstimate(const EstimateSample& e) override { rec_.estimate.push_back(e); }
  void OnWritten(const PoseSample& pose) override {
    if (keep_written_) rec_.written.push_back(pose);
  }
  void OnUpdate(const UpdateReport& r) override { rec_.updates.push_back(r); }
  void OnError(const TruthSample& truth, const ErrorSample& error) override {
    rec_.truth.push_back(truth);
    rec_.errors.push_back(error);
  }

 private:
  RunRecord& rec_;
  bool keep_written_ = false;
};

/// The estimate lives in its own gauge when it started from a static alignment and nothing
/// absolute was fused: aligns position + yaw to the truth (as evo / ov_eval do) and measures the
/// aligned estimate again. Returns whether it aligned.
bool AlignGaugeToTruth(const Dataset& data, RunRecord& rec) {
  if (data.truth.empty() || rec.estimate.empty() || rec.metrics.init_source != "static") {
    return false;
  }
  const bool any_gps = std::any_of(rec.updates.begin(), rec.updates.end(), [](const auto& u) {
    return u.accepted && u.kind == MeasurementKind::kGpsPosition;
  });
  if (any_gps) return false;
  ApplyPosYaw(FitPosYaw(data.truth, rec.estimate, data.g_N), rec.estimate);
  // The truth up to the run's last estimate (a run stopped before the end of the data).
  std::vector<TruthSample> truth;
  const TimeNs t_end_ns = rec.estimate.back().t_ns;
  for (const TruthSample& s : data.truth) {
    if (s.t_ns >= t_end_ns) break;
    truth.push_back(s);
  }
  if (t_end_ns >= data.truth.front().t_ns && t_end_ns <= data.truth.back().t_ns) {
    truth.push_back(InterpolateTruth(data.truth, t_end_ns));
  }
  rec.errors = ComputeErrors(truth, rec.estimate, data.g_N);
  const Metrics aligned =
      ComputeMetrics(truth, rec.estimate, rec.updates, data.g_N, rec.metrics.gps_loss_t_s);
  Metrics& m = rec.metrics;
  m.drift_pct_final = aligned.drift_pct_final;
  m.drift_pct_from_gps_loss = aligned.drift_pct_from_gps_loss;
  m.e2d_final_m = aligned.e2d_final_m;
  m.e2d_max_m = aligned.e2d_max_m;
  m.e3d_final_m = aligned.e3d_final_m;
  m.ate_m = aligned.ate_m;
  m.rpe_100m_m = aligned.rpe_100m_m;
  m.e2d_rms_after_gps_loss_m = aligned.e2d_rms_after_gps_loss_m;
  m.nees_pos_mean = aligned.nees_pos_mean;
  m.nees_att_mean = aligned.nees_att_mean;
  m.eval_alignment = "posyaw";
  return true;
}

}  // namespace

double GpsLossTime(const Dataset& data) {
  if (data.gps.empty() || data.imu.empty()) return 0.0;
  const TimeNs t0 = data.imu.front().t_ns;
  const TimeNs t_end = data.imu.back().t_ns;
  const TimeNs t_last = data.gps.back().t_ns;
  // Fixes that last to within two typical intervals of the end: GPS was never lost.
  const TimeNs interval = data.gps.size() > 1 ? (t_last - data.gps.front().t_ns) /
                                                    static_cast<TimeNs>(data.gps.size() - 1)
                                              : kNsPerSecond;
  if (t_end - t_last <= 2 * interval) return std::numeric_limits<double>::quiet_NaN();
  return ToSeconds(t_last - t0);
}

RunRecord RunFilter(const Dataset& data, const Config& config, const ProgressFn& progress,
                    GpsGatekeeper* gatekeeper, TrajectorySmoother* smoother) {
  config.Validate();
  RunRecord rec;
  rec.scenario = data.name;
  rec.label = data.name;
  rec.g_N = data.g_N;
  rec.warnings = data.warnings;
  DatasetStream stream(data);
  RecordingSink sink(rec, smoother != nullptr);
  StreamRunResult run = RunStream(stream, config, sink, progress, gatekeeper, nullptr, smoother);
  if (run.metrics.backend.rfind("off", 0) == 0) rec.written.clear();
  rec.metrics = run.metrics;
  rec.integrity = std::move(run.integrity);
  // The gate's reports (known only at the end) by time; at equal times the filter's first.
  rec.updates.insert(rec.updates.end(), run.gate_updates.begin(), run.gate_updates.end());
  std::stable_sort(rec.updates.begin(), rec.updates.end(),
                   [](const UpdateReport& a, const UpdateReport& b) { return a.t_ns < b.t_ns; });
  rec.outage = std::move(run.outage);
  rec.aux_final = std::move(run.aux_final);
  rec.mag_axes = run.mag_axes;
  rec.mag_axes_decided_s = run.mag_axes_decided_s;
  AlignGaugeToTruth(data, rec);
  // Against the dataset's onboard solution, over the GPS-aided samples (outside the outages).
  if (!data.imu.empty()) {
    const GpsOutageMask mask(ParseGpsOutages(config.run.gps_outages, "run.gps_outages"),
                             data.imu.front().t_ns);
    OnboardComparator onboard(data.onboard, data.g_N);
    for (const EstimateSample& e : rec.estimate) {
      if (mask.OutageAt(e.t_ns) < 0) onboard.AddEstimate(e.t_ns, e.p_NB, e.q_BN);
    }
    rec.onboard = onboard.Result();
  }
  rec.geo_origin = data.geo_origin;
  rec.imu_repeats_dropped = static_cast<int>(data.imu_repeats_dropped.size());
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
