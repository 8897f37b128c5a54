// One registration function per subcommand (git-style: vigil <command> ...). Each adds its
// subcommand with a callback; callbacks throw InputError for bad input.
#pragma once

#include <CLI/CLI.hpp>

namespace vigil::cli {

void RegisterSimulate(CLI::App& app);
void RegisterRun(CLI::App& app);
/// `live` and `replay`: the autopilot link (issue 16).
void RegisterLive(CLI::App& app);
void RegisterReplay(CLI::App& app);
void RegisterEval(CLI::App& app);
void RegisterConfig(CLI::App& app);
void RegisterReport(CLI::App& app);
void RegisterBench(CLI::App& app);
/// `bench integrity`, added under the `bench` subcommand (call after RegisterBench).
void RegisterBenchIntegrity(CLI::App& app);
/// `bench optimum`, the filter beside the full-batch MAP estimate (issue 14).
void RegisterBenchOptimum(CLI::App& app);

}  // namespace vigil::cli
