// The streaming run: samples from a SampleStream (sensors/stream.h) go through the filter in time
// order and the outputs go to a RunSink as they are made; the metrics come from accumulators
// (eval/metrics_stream.h). Nothing grows with the flight's length except the per-fix integrity
// records and, in a run with a simulated attack, the horizontal error after the attack starts.
// The same sequencing and figures as RunFilter (pipeline/run.h) on the same data.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "vigil/eval/run_record.h"
#include "vigil/pipeline/config.h"
#include "vigil/pipeline/run.h"
#include "vigil/sensors/stream.h"

namespace vigil {

/// Receives a run's outputs as they are made, each kind in time order.
class RunSink {
 public:
  virtual ~RunSink() = default;
  virtual void OnEstimate(const EstimateSample& estimate) { (void)estimate; }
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
  std::vector<IntegrityRecord> integrity;   ///< one per GPS fix the gate saw
  std::vector<UpdateReport> gate_updates;   ///< reports of fixes the gate fused or refused itself
  std::string init_source = "truth";        ///< how the estimate was initialised
  std::string status_final = "ok";          ///< ok | diverged
  std::optional<double> diverged_at_s;      ///< s since the start, when diverged
  std::size_t estimates = 0;                ///< estimates given to the sink
  std::size_t peak_held = 0;  ///< most samples held at once by the loop and its accumulators
};

/// Runs config.estimator over `stream` (config.images is not read: the stream's frames are used)
/// and gives the outputs to `sink`. Throws InputError as RunFilter does (no truth to start from,
/// IMU timestamps not increasing, non-finite samples, frames without a calibration).
StreamRunResult RunStream(SampleStream& stream, const Config& config, RunSink& sink,
                          const ProgressFn& progress = {});

}  // namespace vigil
