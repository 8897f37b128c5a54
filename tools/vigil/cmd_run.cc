// vigil run: runs the navigation filter on a simulated scenario (or a scenario preset such as
// city_images) or a dataset folder and writes trajectory.tum, estimate/truth/updates/errors CSVs,
// metrics.json, resolved_config.yaml and report.html into --out; with images.source = render |
// folder the camera frames come from the image pipeline, and images.json holds its figures
// (front-end time, track lengths, the pipeline's real-time factor).
#include <cstdio>
#include <filesystem>
#include <stdexcept>

#include "commands.h"
#include "common.h"
#include "image_output.h"
#include "vigil/eval/report.h"
#include "vigil/io/config_yaml.h"
#include "vigil/imaging/image_pipeline.h"
#include "vigil/io/euroc.h"
#include "vigil/io/run_io.h"
#include <fmt/format.h>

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
    const ScenarioPreset* preset = nullptr;
    const Config config = LoadScenarioConfig(args->config, args->scenario, args->seed, &preset);
    RunRecord rec;
    std::optional<ImageRun> image_run;
    if (!args->dataset.empty()) {
      Dataset data = ReadAslDataset(args->dataset);
      const std::string name = data.name;
      if (config.images.source != "none") {
        image_run = RunDatasetWithImages(std::move(data), config, args->dataset,
                                         TerminalProgress("run " + name));
      } else {
        rec = RunFilter(data, config, TerminalProgress("run " + name));
      }
    } else if (config.images.source != "none") {
      image_run = RunScenarioWithImages(config, config.run.seed, LoadScenarioPoses(config),
                                        TerminalProgress("run " + args->scenario));
    } else {
      rec = RunScenario(config, config.run.seed, LoadScenarioPoses(config),
                        TerminalProgress("run " + config.sim.scenario));
    }
    if (image_run) rec = std::move(image_run->record);
    if (preset) rec.scenario = rec.label = preset->name;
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
    if (image_run) {
      const std::string json = (std::filesystem::path(args->out) / "images.json").string();
      WriteImageRunJson(*image_run, json);
      std::printf("%s", ImageRunTable(*image_run).c_str());
    }
    std::printf("report: %s\n", report.c_str());
    if (rec.metrics.status_final == "diverged") {
      // The outputs are written (they show where it went wrong); the run itself failed.
      throw std::runtime_error("navigation diverged at " +
                               fmt::format("{:.2f}", rec.metrics.diverged_at_s) +
                               " s: " + rec.metrics.diverged_cause);
    }
  });
}

}  // namespace vigil::cli
