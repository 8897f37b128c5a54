// Runs the estimator over a dataset (simulated or read from disk): initialises from the ground
// truth, sequences IMU propagation and GPS updates by time, records the estimate, every update
// report and the metrics of scenarios.md §3. No I/O: the CLI writes the record (io/run_io.h).
#pragma once

#include <functional>

#include "vigil/eval/run_record.h"
#include "vigil/pipeline/config.h"
#include "vigil/sensors/types.h"

namespace vigil {

/// Called with the fraction of the flight processed, at most a few hundred times per run.
using ProgressFn = std::function<void(double fraction)>;

/// Runs the filter configured by config.estimator over `data`. Throws InputError when the
/// dataset cannot be run (fewer than two IMU samples, no ground truth to start from, IMU
/// timestamps not increasing, non-finite samples).
RunRecord RunFilter(const Dataset& data, const Config& config, const ProgressFn& progress = {});

/// Simulates config.sim with `seed` (poses for from_file) and runs the filter on it.
RunRecord RunScenario(const Config& config, std::uint64_t seed,
                      const std::vector<PoseSample>& file_poses = {},
                      const ProgressFn& progress = {});

/// Time of the last GPS fix, in seconds from the first IMU sample, when GPS stops before the
/// end of the flight; NaN when fixes last to the end; 0 when there are none.
double GpsLossTime(const Dataset& data);

}  // namespace vigil
