#include "vigil/pipeline/monte_carlo.h"

#include <atomic>
#include <cmath>
#include <mutex>
#include <stdexcept>
#include <string>

#include "vigil/core/error.h"

namespace vigil {

McCaseResult RunMonteCarloCase(const McCase& mc_case, const std::vector<std::uint64_t>& seeds,
                               const ForEachIndex& for_each, const ProgressFn& progress) {
  McCaseResult out;
  out.name = mc_case.name;
  out.mode = mc_case.mode;
  out.scenario = mc_case.config.sim.scenario;
  out.runs.resize(seeds.size());

  std::atomic<std::size_t> done{0};
  std::mutex progress_mutex;
  for_each(seeds.size(), [&](std::size_t i) {
    // A failing run names its case and seed, so that it can be flown again on its own.
    const auto where = [&] { return mc_case.name + ", seed " + std::to_string(seeds[i]) + ": "; };
    try {
      out.runs[i] = RunScenario(mc_case.config, seeds[i], mc_case.file_poses);
    } catch (const InputError& e) {
      throw InputError(where() + e.what());
    } catch (const std::exception& e) {
      throw std::runtime_error(where() + e.what());
    }
    out.runs[i].label = mc_case.name;
    const std::size_t finished = ++done;
    if (progress) {
      const std::lock_guard<std::mutex> lock(progress_mutex);
      progress(static_cast<double>(finished) / static_cast<double>(seeds.size()));
    }
  });

  std::vector<double> final_drift, loss_drift;
  std::vector<std::vector<ErrorSample>> errors;
  double rtf = 0.0, e2d = 0.0;
  for (const RunRecord& r : out.runs) {
    final_drift.push_back(r.metrics.drift_pct_final);
    loss_drift.push_back(r.metrics.drift_pct_from_gps_loss);
    errors.push_back(r.errors);
    rtf += r.metrics.realtime_factor;
    e2d += r.metrics.e2d_final_m;
  }
  out.drift_final = SummarizeDrift(final_drift);
  out.drift_from_gps_loss = SummarizeDrift(loss_drift);
  out.nees = MonteCarloNees(errors);
  out.mean_realtime_factor = out.runs.empty() ? 0.0 : rtf / out.runs.size();
  out.mean_e2d_final_m = out.runs.empty() ? 0.0 : e2d / out.runs.size();
  auto mean_of = [&](auto field) {
    double s = 0.0;
    for (const RunRecord& r : out.runs) s += r.metrics.*field;
    return out.runs.empty() ? 0.0 : s / static_cast<double>(out.runs.size());
  };
  out.mean_nees_pos_after_loss = mean_of(&Metrics::nees_pos_mean_after_gps_loss);
  out.mean_nees_att_after_loss = mean_of(&Metrics::nees_att_mean_after_gps_loss);
  out.mean_frame_ms = mean_of(&Metrics::frame_ms_mean);
  out.mean_frame_ms_p99 = mean_of(&Metrics::frame_ms_p99);
  return out;
}

bool RunDiverged(const RunRecord& run) {
  return run.metrics.status_final == "diverged" || !std::isfinite(run.metrics.drift_pct_final);
}

std::vector<std::uint64_t> DivergedSeeds(const McCaseResult& r,
                                         const std::vector<std::uint64_t>& seeds) {
  std::vector<std::uint64_t> out;
  for (std::size_t i = 0; i < r.runs.size() && i < seeds.size(); ++i) {
    if (RunDiverged(r.runs[i])) out.push_back(seeds[i]);
  }
  return out;
}

}  // namespace vigil
