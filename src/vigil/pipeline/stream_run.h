// The run loop: samples from a SampleStream (sensors/stream.h) are pushed into the streaming
// Navigator (navigator/navigator.h) in arrival order (a GPS fix StreamInfo::gps_latency_s after its
// time of validity) and its outputs go to a RunSink as they are made; the metrics come from
// accumulators (eval/metrics_stream.h). Nothing grows with the flight's length except the
// per-fix integrity records and, in a run with a simulated attack, the horizontal error after the
// attack starts. RunFilter (pipeline/run.h) is this loop over an in-memory Dataset.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "vigil/eval/outage_metrics.h"
#include "vigil/eval/run_record.h"
#include "vigil/navigator/navigator.h"
#include "vigil/pipeline/config.h"
#include "vigil/pipeline/map_fix_source.h"
#include "vigil/pipeline/run.h"
#include "vigil/pipeline/smoother.h"
#include "vigil/sensors/stream.h"

namespace vigil {

/// Receives a run's outputs as they are made, each kind in time order.
class RunSink {
 public:
  virtual ~RunSink() = default;
  virtual void OnEstimate(const EstimateSample& estimate) { (void)estimate; }
  /// Every output of the navigator as soon as it is made: at IMU rate, not thinned and not held
  /// back (OnEstimate's outputs are, by one, for the final re-emission). For a live consumer
  /// such as an autopilot link; outputs re-emitted by the final flush come again.
  virtual void OnOutput(const NavOutput& output) { (void)output; }
  /// With a back end, after OnOutput of the same output: what a live consumer is to be given
  /// (LiveOutput: the filter's pose, never jumping, with a count of its corrections).
  virtual void OnLiveOutput(const NavOutput& output, const LiveOutput& live) {
    (void)output, (void)live;
  }
  /// The written trajectory (trajectory.tum): the back end's, late and in time order, when the
  /// run has one; otherwise the estimates' poses as they come.
  virtual void OnWritten(const PoseSample& pose) { (void)pose; }
  /// The navigation filter's update reports (the integrity gate's own come in the result).
  virtual void OnUpdate(const UpdateReport& report) { (void)report; }
  /// The truth at an estimate's time and the estimate's errors (estimates inside the truth).
  virtual void OnError(const TruthSample& truth, const ErrorSample& error) {
    (void)truth;
    (void)error;
  }
};

/// What a streaming run leaves besides what went to the sink.
struct StreamRunResult {
  std::string name;
  Eigen::Vector3d g_N = Eigen::Vector3d(0.0, 0.0, 9.81);
  Metrics metrics;
  std::vector<IntegrityRecord> integrity;  ///< one per GPS fix the gate saw
  std::vector<UpdateReport> gate_updates;  ///< reports of fixes the gate fused or refused itself
  OutageMetrics outage;                    ///< run.gps_outages: errors against masked fixes
  std::size_t estimates = 0;               ///< estimates given to the sink
  std::vector<AuxEstimate> aux_final;  ///< the filter's auxiliary states at the end (if started)
  std::string mag_axes;                ///< RunRecord::mag_axes
  double mag_axes_decided_s = std::numeric_limits<double>::quiet_NaN();
  std::size_t peak_held = 0;  ///< most samples held at once by the loop and its accumulators
};

/// Runs the Navigator configured by config.estimator and config.navigator over `stream`
/// (config.images is not read: the stream's frames are used) and gives the outputs to `sink`.
/// The run starts from the sensors, or from the truth with run.init_source truth; GPS fixes
/// inside run.gps_outages are withheld and scored (StreamRunResult::outage). `gatekeeper`
/// replaces the configured integrity gate (config.integrity) when given. The metrics record how
/// the run started (init_source), how it ended (status_final, diverged_at_s, diverged_cause)
/// and, with a truth, its errors in the navigation frame (eval_alignment none). Throws
/// InputError when the stream cannot be run (fewer than two IMU samples, IMU timestamps not
/// increasing, non-finite samples, frames without a calibration, run.init_source truth without
/// a truth covering the IMU).
/// `map_source`, when given, makes map-matched fixes from the run's images (pipeline/
/// map_fix_source.h), pushed into the navigator as they are made.
/// `smoother`, when given and config.backend allows it (BackendApplies), is the global back end
/// (pipeline/smoother.h): it gets the navigator's keyframe chain and the estimates, and the
/// written trajectory is its; metrics backend_* and filter_* compare the two.
StreamRunResult RunStream(SampleStream& stream, const Config& config, RunSink& sink,
                          const ProgressFn& progress = {}, GpsGatekeeper* gatekeeper = nullptr,
                          MapFixSource* map_source = nullptr,
                          TrajectorySmoother* smoother = nullptr);

/// Whether a run over `info` with `config` has the back end: "" when it has, else why not
/// (backend.mode off; no GPS or map fixes under auto; no MSCKF keyframes; keyframe_every not
/// below estimator.max_clones under auto).
std::string BackendOffReason(const StreamInfo& info, const Config& config, bool has_map_fixes);

}  // namespace vigil
