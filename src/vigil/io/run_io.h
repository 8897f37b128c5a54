// Run folders: the files one run leaves behind (eval/run_record.h), written and read back
// strictly. trajectory.tum (estimate poses, for standard tools), estimate.csv (state and marginal
// covariances), truth.csv, updates.csv (one row per UpdateReport), errors.csv, integrity.csv
// (one row per IntegrityRecord), metrics.json (NaN as null) and resolved_config.yaml. CSV headers carry frames and units (style.md §4).
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "vigil/eval/run_record.h"

namespace vigil {

/// Writes the run folder `dir` (created if needed). Covariances are written as their upper
/// triangle (they are symmetric); the reader mirrors it. updates.csv keeps the first three components
/// of each innovation and the diagonal of S (a camera update can have dozens of dof); a reason's
/// commas and line breaks become ';' and ' '. Empty sections are written as header-only files.
void WriteRunFolder(const RunRecord& record, const std::string& dir);

/// Reads a run folder written by WriteRunFolder. estimate.csv, metrics.json and
/// resolved_config.yaml are required; truth.csv, updates.csv, errors.csv and integrity.csv are
/// optional.
RunRecord ReadRunFolder(const std::string& dir);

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
