// vigil report: rebuilds report.html from one run folder, or overlays several.
#include <cstdio>
#include <filesystem>

#include "commands.h"
#include "common.h"
#include "vigil/io/report_file.h"
#include "vigil/io/run_io.h"

namespace vigil::cli {

void RegisterReport(CLI::App& app) {
  struct Args {
    std::vector<std::string> dirs;
    std::string out;
    bool band = false;
    std::string title;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("report", "build report.html from run folders (overlaid)");
  cmd->add_option("dirs", args->dirs, "run folders written by `vigil run`")
      ->required()
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--out", args->out,
                  "output HTML file (default: report.html in the run folder, or overlay.html in "
                  "the current folder for several runs)");
  cmd->add_flag("--band", args->band, "draw many runs as a min-max band with the median");
  cmd->add_option("--title", args->title, "page title");
  cmd->callback([args] {
    std::vector<RunRecord> runs;
    for (const std::string& d : args->dirs) {
      runs.push_back(ReadRunFolder(d));
      if (runs.back().label.empty()) runs.back().label = std::filesystem::path(d).filename();
    }
    ReportOptions ro;
    ro.band = args->band;
    ro.title = !args->title.empty() ? args->title
               : runs.size() == 1   ? "vigil run: " + runs.front().label
                                    : "vigil: " + std::to_string(runs.size()) + " runs";
    ro.reference_drift_pct = PaperDriftPct(runs.front().scenario);
    std::string out = args->out;
    if (out.empty()) {
      out = runs.size() == 1 ? (std::filesystem::path(args->dirs.front()) / "report.html").string()
                             : "overlay.html";
    }
    WriteReport(runs, ro, out);
    std::printf("report: %s\n", out.c_str());
  });
}

}  // namespace vigil::cli
