// Shared pieces of the vigil subcommands: config loading with CLI overrides, progress on a
// terminal, and the short metrics table a run prints.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "vigil/eval/run_record.h"
#include "vigil/pipeline/config.h"
#include "vigil/pipeline/run.h"
#include "vigil/pipeline/scenario_presets.h"

namespace vigil::cli {

/// Exit codes of the tool (the CLI contract): 0 success, 1 runtime failure, 2 usage, config or
/// input error.
constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitInputError = 2;

struct ConfigArgs {
  std::vector<std::string> files;
  std::vector<std::string> sets;
};

/// Adds --config FILE (repeatable) and --set key=value (repeatable).
void AddConfigOptions(CLI::App& cmd, ConfigArgs& args);

/// Defaults, then each --config file, then each --set, then `extra_sets` (flags such as
/// --scenario and --seed, which win), validated.
Config LoadResolvedConfig(const ConfigArgs& args, const std::vector<std::string>& extra_sets);

/// The configuration of a run or simulation of `scenario` (may be empty: the config's own):
/// a scenario preset (pipeline/scenario_presets.h) contributes its assignments after the
/// --config files and before the --set ones, and its base scenario becomes sim.scenario; then
/// `seed` (run.seed) when given. `preset` is set to the preset used, or nullptr.
Config LoadScenarioConfig(const ConfigArgs& args, const std::string& scenario,
                          const std::optional<std::uint64_t>& seed,
                          const ScenarioPreset** preset = nullptr);

/// Poses of the from_file scenario (empty for the others).
std::vector<PoseSample> LoadScenarioPoses(const Config& config);

/// The recorded GPS of sim.gps.file (io/geodetic_gps_csv.h ReadSimGpsFile), none when unset.
std::optional<GeodeticGpsLog> LoadScenarioGps(const Config& config);

/// A progress callback drawing a one-line bar on stderr when it is a terminal; empty otherwise.
ProgressFn TerminalProgress(const std::string& what);

/// The short metrics table of one run (a few lines).
std::string MetricsTable(const Metrics& m);

}  // namespace vigil::cli
