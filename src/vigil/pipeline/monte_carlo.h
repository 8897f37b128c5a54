// Monte Carlo over seeds (scenarios.md §3: a case is reported over seeds k = 1..20 as mean, median
// and worst of the final drift_pct, with the Monte Carlo NEES against its χ² bounds).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "vigil/core/for_each_index.h"
#include "vigil/eval/metrics.h"
#include "vigil/eval/run_record.h"
#include "vigil/pipeline/config.h"
#include "vigil/pipeline/run.h"

namespace vigil {

struct McCase {
  std::string name;  ///< e.g. "straight_level / inertial"
  std::string mode;  ///< the estimator mode shown in tables
  Config config;
  std::vector<PoseSample> file_poses;  ///< for from_file
};

struct McCaseResult {
  std::string name;
  std::string mode;
  std::string scenario;
  std::vector<RunRecord> runs;  ///< in seed order
  DriftSummary drift_final;
  DriftSummary drift_from_gps_loss;
  McNees nees;
  double mean_realtime_factor = 0.0;
  double mean_e2d_final_m = 0.0;
  double mean_nees_pos_after_loss = 0.0;  ///< mean over runs of the time-averaged NEES after loss
  double mean_nees_att_after_loss = 0.0;
  double mean_frame_ms = 0.0;  ///< visual update, mean over runs
  double mean_frame_ms_p99 = 0.0;
};

/// Whether a run ended diverged: the navigator said so (status_final "diverged", a detected
/// divergence whose drift may still be a finite number) or its final drift has no finite value
/// (a NaN/inf state, or a run that ended without a figure). Bench tables count and name these
/// runs (issue 11), they never leave them out silently.
bool RunDiverged(const RunRecord& run);

/// The seeds of r.runs (in seed order, as `seeds`) that RunDiverged.
std::vector<std::uint64_t> DivergedSeeds(const McCaseResult& r,
                                         const std::vector<std::uint64_t>& seeds);

/// Runs one case for every seed through `for_each` (one seed per index; SerialForEach, or
/// ParallelForEach(jobs) of runtime/parallel.h for threads; results do not depend on it).
/// progress receives the fraction of runs finished; it is called from the bodies, one call at a
/// time. A run that throws is rethrown with "<case name>, seed <seed>: " before its message
/// (an InputError stays one).
McCaseResult RunMonteCarloCase(const McCase& mc_case, const std::vector<std::uint64_t>& seeds,
                               const ForEachIndex& for_each = SerialForEach,
                               const ProgressFn& progress = {});

}  // namespace vigil
