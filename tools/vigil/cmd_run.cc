// vigil run: runs the navigation filter on a simulated scenario or a dataset folder and writes
// trajectory.tum, estimate/truth/updates/errors CSVs, metrics.json, resolved_config.yaml and
// report.html into --out.
#include <cstdio>
#include <filesystem>

#include "commands.h"
#include "common.h"
#include "vigil/eval/report.h"
#include "vigil/io/config_yaml.h"
#include "vigil/io/euroc.h"
#include "vigil/io/run_io.h"

namespace vigil::cli {

void RegisterRun(CLI::App& app) {
  struct Args {
    ConfigArgs config;
    std::string scenario;
    std::string dataset;
    std::optional<std::uint64_t> seed;
    std::string out;
    std::string label;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("run", "run the filter on a simulated scenario or a dataset");
  auto* scen = cmd->add_option("--scenario", args->scenario, "simulate this scenario and run on it");
  auto* data = cmd->add_option("--dataset", args->dataset, "EuRoC/ASL dataset folder to run on")
                   ->check(CLI::ExistingDirectory);
  scen->excludes(data);
  cmd->add_option("--seed", args->seed, "simulator seed (default: run.seed)");
  AddConfigOptions(*cmd, args->config);
  cmd->add_option("--out", args->out, "output folder")->required();
  cmd->add_option("--label", args->label, "label of the run in reports");
  cmd->callback([args] {
    if (args->scenario.empty() && args->dataset.empty()) {
      throw CLI::RequiredError("--scenario or --dataset");
    }
    std::vector<std::string> extra;
    if (!args->scenario.empty()) extra.push_back("sim.scenario=" + args->scenario);
    if (args->seed) extra.push_back("run.seed=" + std::to_string(*args->seed));
    const Config config = LoadResolvedConfig(args->config, extra);
    RunRecord rec;
    if (!args->dataset.empty()) {
      const Dataset data = ReadAslDataset(args->dataset);
      rec = RunFilter(data, config, TerminalProgress("run " + data.name));
    } else {
      rec = RunScenario(config, config.run.seed, LoadScenarioPoses(config),
                        TerminalProgress("run " + config.sim.scenario));
    }
    if (!args->label.empty()) rec.label = args->label;
    rec.resolved_config_yaml = DumpConfig(config);
    WriteRunFolder(rec, args->out);
    ReportOptions ro;
    ro.title = "vigil run: " + rec.label;
    ro.reference_drift_pct = PaperDriftPct(rec.scenario);
    const std::string report = (std::filesystem::path(args->out) / "report.html").string();
    WriteReport({rec}, ro, report);
    std::printf("%s (seed %llu)\n%s", rec.label.c_str(),
                static_cast<unsigned long long>(rec.seed), MetricsTable(rec.metrics).c_str());
    std::printf("report: %s\n", report.c_str());
  });
}

}  // namespace vigil::cli
