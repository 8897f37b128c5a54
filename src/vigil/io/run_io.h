// Run folders: the files one run leaves behind (eval/run_record.h), written and read back
// strictly. trajectory.tum (the written trajectory, for standard tools: the back end's when the
// run has one), trajectory_live.tum (the filter's live output), estimate.csv (state and marginal
// covariances), truth.csv, updates.csv (one row per UpdateReport), errors.csv, integrity.csv
// (one row per IntegrityRecord), metrics.json (NaN as null) and resolved_config.yaml. CSV headers
// carry frames and units (style.md §4).
#pragma once

#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "vigil/eval/run_record.h"
#include "vigil/pipeline/stream_run.h"

namespace vigil {

/// What a run folder holds besides the streamed rows.
struct RunFolderSummary {
  std::string label;
  std::string scenario;
  std::uint64_t seed = 0;
  Eigen::Vector3d g_N = Eigen::Vector3d(0.0, 0.0, 9.81);
  Metrics metrics;
  /// Added to metrics.json: eval_alignment, init_source, status_final, diverged_at_s,
  /// images_source (MetricsFromJson tolerates these keys).
  nlohmann::json run_info = nlohmann::json::object();
  std::vector<IntegrityRecord> integrity;
  /// Reports known only at the end (the integrity gate's), merged into updates.csv by time.
  std::vector<UpdateReport> extra_updates;
  std::vector<std::string> warnings;  ///< the data's warnings, written to warnings.txt
  std::string resolved_config_yaml;
};

/// The run folder written as the run goes (a RunSink): trajectory.tum per written pose,
/// trajectory_live.tum and estimate.csv per estimate, truth.csv and errors.csv per error sample,
/// updates.csv per report, the rest at Finish. The files are those of WriteRunFolder, row for row;
/// nothing is held in memory.
class RunFolderWriter : public RunSink {
 public:
  /// Creates `dir` and opens the files; throws InputError when it cannot.
  explicit RunFolderWriter(const std::string& dir);
  ~RunFolderWriter() override;

  void OnEstimate(const EstimateSample& estimate) override;
  void OnWritten(const PoseSample& pose) override;
  void OnUpdate(const UpdateReport& report) override;
  void OnError(const TruthSample& truth, const ErrorSample& error) override;
  void WriteTruth(const TruthSample& truth);
  void WriteError(const ErrorSample& error);
  /// Closes the row files, merges summary.extra_updates into updates.csv, writes integrity.csv,
  /// metrics.json and resolved_config.yaml. Call once.
  void Finish(const RunFolderSummary& summary);

 private:
  struct Files;
  std::string dir_;
  std::unique_ptr<Files> files_;
  TimeNs last_update_ns_ = std::numeric_limits<TimeNs>::min();
  bool updates_sorted_ = true;
};

/// Writes the run folder `dir` (created if needed). Covariances are written as their upper
/// triangle (they are symmetric); the reader mirrors it. updates.csv keeps the first three
/// components of each innovation and the diagonal of S (a camera update can have dozens of dof); a
/// reason's commas and line breaks become ';' and ' '. Empty sections are written as header-only
/// files. `run_info`: extra keys of metrics.json (RunFolderSummary::run_info).
void WriteRunFolder(const RunRecord& record, const std::string& dir,
                    const nlohmann::json& run_info = nlohmann::json::object());

/// Reads a run folder written by WriteRunFolder. estimate.csv, metrics.json and
/// resolved_config.yaml are required; truth.csv, updates.csv, errors.csv and integrity.csv are
/// optional.
RunRecord ReadRunFolder(const std::string& dir);

/// ReadRunFolder with the per-estimate files (estimate, truth, errors: one common stride) and
/// updates.csv thinned to at most about `max_rows` rows each, reading line by line: a report of a
/// long run in bounded memory. The metrics are the run's own (metrics.json).
RunRecord ReadRunFolderDecimated(const std::string& dir, std::size_t max_rows);

/// Every Metrics field by name; NaN and infinities become null.
nlohmann::json MetricsToJson(const Metrics& metrics);

/// Strict inverse of MetricsToJson: every field required, null read as NaN; "label", "scenario"
/// and "seed" are tolerated, other keys are errors. Messages start with `where`.
Metrics MetricsFromJson(const nlohmann::json& json, const std::string& where = "metrics");

/// Estimates from estimate.csv (with covariance) or a TUM file (has_covariance = false, velocity
/// from central differences of the positions, zero biases), told apart by content.
std::vector<EstimateSample> ReadEstimateFile(const std::string& path);

/// Truth from truth.csv, an EuRoC ground-truth CSV or a TUM file (then velocity from central
/// differences of the positions and zero biases), told apart by content.
std::vector<TruthSample> ReadTruthFile(const std::string& path);

}  // namespace vigil
