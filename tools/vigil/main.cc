// vigil: navigation through GPS loss and spoofing with an IMU and a downward camera.
// Subcommands: simulate, run, live, replay, eval, config, report, bench. Exit codes: 0 success, 1
// runtime failure, 2 usage, config or input error.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "commands.h"
#include "common.h"
#include "vigil/core/error.h"

int main(int argc, char** argv) {
  using vigil::cli::kExitFailure;
  using vigil::cli::kExitInputError;
  using vigil::cli::kExitOk;
#if defined(__GLIBC__)
  // The filters' products allocate temporaries of hundreds of kB at every update (a window's
  // covariance, the stacked Jacobian). By default glibc maps each from the kernel and returns it
  // at its free, and trims the heap as soon as its top is free, so the same pages fault in again
  // at the next update: 40-45 % of a run's wall time (docs/benchmarks.md, session 2026-12-24 (h)).
  // Kept in the heap instead, at ~8 MB more resident memory.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 128 << 20);
#endif
  // Everything, the registration included, inside the try: no exception leaves main.
  try {
    CLI::App app{"vigil: visual-inertial navigation through GPS loss and spoofing"};
    app.require_subcommand(1);
    vigil::cli::RegisterSimulate(app);
    vigil::cli::RegisterRun(app);
    vigil::cli::RegisterLive(app);
    vigil::cli::RegisterReplay(app);
    vigil::cli::RegisterEval(app);
    vigil::cli::RegisterConfig(app);
    vigil::cli::RegisterReport(app);
    vigil::cli::RegisterBench(app);
    vigil::cli::RegisterBenchIntegrity(app);
    vigil::cli::RegisterBenchOptimum(app);
    try {
      app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
      return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
      return app.exit(e);
    } catch (const CLI::ParseError& e) {
      app.exit(e);
      return kExitInputError;
    }
  } catch (const vigil::InputError& e) {
    std::fprintf(stderr, "vigil: error: %s\n", e.what());
    return kExitInputError;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vigil: failure: %s\n", e.what());
    return kExitFailure;
  } catch (...) {
    std::fprintf(stderr, "vigil: failure: unknown exception\n");
    return kExitFailure;
  }
  return kExitOk;
}
