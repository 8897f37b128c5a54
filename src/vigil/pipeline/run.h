// Runs a dataset (simulated or read from disk) through the streaming Navigator
// (navigator/navigator.h): pushes IMU, GPS (after its latency) and camera frames in arrival
// order, records the estimate, every update report and the metrics of scenarios.md §3. The filter
// starts from the sensors unless run.init_source is truth. No I/O: the CLI writes the record
// (io/run_io.h).
#pragma once

#include <functional>

#include "vigil/estimator/estimator.h"
#include "vigil/eval/run_record.h"
#include "vigil/navigator/navigator.h"
#include "vigil/pipeline/config.h"
#include "vigil/pipeline/smoother.h"
#include "vigil/sensors/types.h"

namespace vigil {

/// Called with the fraction of the flight processed, at most a few hundred times per run.
using ProgressFn = std::function<void(double fraction)>;

/// Decides, fix by fix, whether the navigation filter may fuse GPS (the integrity monitor of
/// math.md §7.2, or a baseline gate). It sees every sensor sample in time order, before the
/// navigation filter does, so that it can run filters of its own (e.g. a VIO-only monitor):
/// the Navigator calls OnImu, OnFrame and ShouldFuse (GpsGate) at its delayed horizon.
class GpsGatekeeper : public GpsGate {
 public:
  /// Called once at the end; adds the gatekeeper's records and figures to the run's record.
  virtual void Finish(RunRecord& record) { (void)record; }
};

/// Runs the filter configured by config.estimator and config.navigator over `data`, up to
/// run.duration_s after the first IMU sample and/or the last camera frame (run.end_at_last_frame);
/// the metrics then use the truth up to the run's end (none without truth). config.images is not
/// read here: the image pipeline (vigil_vision, imaging/image_pipeline.h) fills data.frames
/// before. Throws InputError when the dataset cannot be run (fewer than two IMU samples, IMU
/// timestamps not increasing, non-finite samples, run.init_source truth without a truth).
/// `smoother`: the global back end (backend/backend.h) behind the filter, as RunStream takes it;
/// its written trajectory goes into RunRecord::written, and its figures into the metrics.
RunRecord RunFilter(const Dataset& data, const Config& config, const ProgressFn& progress = {},
                    GpsGatekeeper* gatekeeper = nullptr, TrajectorySmoother* smoother = nullptr);

/// Simulates config.sim with `seed` (poses for from_file) and runs the filter on it.
RunRecord RunScenario(const Config& config, std::uint64_t seed,
                      const std::vector<PoseSample>& file_poses = {},
                      const ProgressFn& progress = {}, GpsGatekeeper* gatekeeper = nullptr);

/// Time of the last GPS fix, in seconds from the first IMU sample, when GPS stops before the
/// end of the flight; NaN when fixes last to the end; 0 when there are none.
double GpsLossTime(const Dataset& data);

}  // namespace vigil
