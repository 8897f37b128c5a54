// vigil run: runs the navigation filter on a simulated scenario (or a scenario preset such as
// city_images) or a dataset folder and writes trajectory.tum (the back end's smoothed trajectory
// when the run has one), trajectory_live.tum (the filter's), estimate/truth/updates/errors CSVs,
// metrics.json, resolved_config.yaml and report.html into --out. The run streams: samples go from
// the simulator (or the dataset) through the filter to the files and the metric accumulators as
// they are made (pipeline/stream_run.h), so memory does not grow with the flight; the report is
// drawn from the written files, thinned. With images (images.source = render | folder, or a
// dataset folder with camera images under the default auto) the frames come from the image
// pipeline first, and images.json holds its figures (front-end time, track lengths, the
// pipeline's real-time factor).
#include <cstdio>
#include <filesystem>
#include <fmt/format.h>
#include <stdexcept>
#include <thread>

#include "commands.h"
#include "common.h"
#include "image_output.h"
#include "vigil/backend/backend.h"
#include "vigil/imaging/image_pipeline.h"
#include "vigil/io/config_yaml.h"
#include "vigil/io/euroc.h"
#include "vigil/io/geodetic_gps_csv.h"
#include "vigil/io/report_file.h"
#include "vigil/io/run_extras_json.h"
#include "vigil/io/run_io.h"
#include "vigil/map/rendered_map_fixes.h"
#include "vigil/pipeline/stream_run.h"
#include "vigil/runtime/async_smoother.h"
#include "vigil/sensors/stream.h"
#include "vigil/sim/simulator.h"

namespace vigil::cli {
namespace {

constexpr std::size_t kReportRows = 4000;  // rows per file the report reads back (it draws 2000)

// metrics.json besides the Metrics (which say how the run started and ended).
nlohmann::json RunInfo(ImageSource images_source) {
  nlohmann::json j;
  j["images_source"] = std::string(ToString(images_source));
  return j;
}

}  // namespace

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
  auto* scen = cmd->add_option("--scenario", args->scenario,
                               "simulate this scenario and run on it (default with --config: its "
                               "sim.scenario)");
  auto* data = cmd->add_option("--dataset", args->dataset, "EuRoC/ASL dataset folder to run on")
                   ->check(CLI::ExistingDirectory);
  scen->excludes(data);
  cmd->add_option("--seed", args->seed, "simulator seed (default: run.seed)");
  AddConfigOptions(*cmd, args->config);
  cmd->add_option("--out", args->out, "output folder")->required();
  cmd->add_option("--label", args->label, "label of the run in reports");
  cmd->callback([args] {
    // Without either, a configuration file says what to fly: its sim.scenario (the issue 13
    // contract: `vigil run --config config/map/davos_straight_level_long.yaml`).
    if (args->scenario.empty() && args->dataset.empty() && args->config.files.empty()) {
      throw CLI::RequiredError("--scenario, --dataset or a --config naming sim.scenario");
    }
    const ScenarioPreset* preset = nullptr;
    const Config config = LoadScenarioConfig(args->config, args->scenario, args->seed, &preset);
    std::string label, scenario;
    std::uint64_t seed = config.run.seed;
    Metrics metrics;
    std::optional<ImageRun> image_run;
    std::optional<RunRecord> record_run;
    std::optional<StreamRunResult> streamed;
    ImageSource images_source = ImageSource::kNone;
    // The global back end (backend.mode; RunStream says in the metrics when the run cannot have
    // it): trajectory.tum is then its smoothed trajectory, trajectory_live.tum the filter's. On
    // a thread of its own when there is a second core for it (backend.thread auto).
    std::unique_ptr<TrajectorySmoother> backend;
    if (config.backend.mode != BackendMode::kOff)
      backend = MakeBackend(config.backend, std::thread::hardware_concurrency() >= 2);
    TrajectorySmoother* smoother = backend.get();

    // The streaming run of `stream` into --out.
    auto stream_run = [&](SampleStream& stream, const std::string& what,
                          RenderedMapFixes* map_fixes = nullptr) {
      RunFolderWriter writer(args->out);
      streamed = RunStream(stream, config, writer, TerminalProgress("run " + what), nullptr,
                           map_fixes, smoother);
      scenario = label = streamed->name;
      if (preset) scenario = label = preset->name;
      if (!args->label.empty()) label = args->label;
      metrics = streamed->metrics;
      RunFolderSummary summary;
      summary.label = label;
      summary.scenario = scenario;
      summary.seed = seed;
      summary.g_N = streamed->g_N;
      summary.metrics = metrics;
      summary.run_info = RunInfo(images_source);
      if (map_fixes) summary.run_info["map"] = ToJson(map_fixes->stats());
      RunRecord extras;  // the outage figures (run.gps_outages), as WriteRunFolder writes them
      extras.outage = streamed->outage;
      extras.aux_final = streamed->aux_final;
      extras.mag_axes = streamed->mag_axes;
      extras.mag_axes_decided_s = streamed->mag_axes_decided_s;
      AddRunExtrasToJson(extras, summary.run_info);
      summary.integrity = streamed->integrity;
      summary.extra_updates = streamed->gate_updates;
      summary.resolved_config_yaml = DumpConfig(config);
      summary.warnings = stream.info().warnings;
      for (const std::string& w : summary.warnings) {
        std::fprintf(stderr, "vigil: warning: %s\n", w.c_str());
      }
      writer.Finish(summary);
    };

    if (config.map.enabled &&
        (!args->dataset.empty() ||
         ResolveImageSource(config.images, "", false) != ImageSource::kNone)) {
      throw std::runtime_error(
          "map.enabled: map matching runs on simulated flights with the landmark camera "
          "(images.source none) for now; recorded images are not matched yet");
    }
    if (!args->dataset.empty()) {
      Dataset dataset = ReadAslDataset(args->dataset, config.dataset);
      for (const std::string& note : dataset.notes) {
        std::fprintf(stderr, "note: %s\n", note.c_str());
      }
      seed = 0;  // recorded data has no seed
      images_source = ResolveImageSource(config.images, args->dataset, !dataset.frames.empty());
      const std::string name = dataset.name;
      if (images_source != ImageSource::kNone) {
        image_run = RunDatasetWithImages(std::move(dataset), config, args->dataset,
                                         TerminalProgress("run " + name), smoother);
      } else {
        // A recorded dataset is read whole (bounded by its files): it runs in memory, with the
        // GPS outages and the onboard comparison of eval/outage_metrics.h.
        record_run = RunFilter(dataset, config, TerminalProgress("run " + name), nullptr, smoother);
      }
    } else {
      images_source = ResolveImageSource(config.images, "", false);
      if (images_source != ImageSource::kNone) {
        image_run = RunScenarioWithImages(config, config.run.seed, LoadScenarioPoses(config),
                                          TerminalProgress("run " + config.sim.scenario), smoother);
      } else {
        // A simulated flight streams: memory does not grow with its length. Recorded GPS
        // (sim.gps.file) replaces the simulated fixes.
        const std::optional<GeodeticGpsLog> recorded_gps = LoadScenarioGps(config);
        SimulationStream stream(config.sim, config.run.seed, LoadScenarioPoses(config),
                                recorded_gps ? &*recorded_gps : nullptr);
        std::optional<RenderedMapFixes> map_fixes;
        if (config.map.enabled) map_fixes.emplace(config);
        stream_run(stream, config.sim.scenario, map_fixes ? &*map_fixes : nullptr);
      }
    }
    if (image_run) record_run = std::move(image_run->record);
    if (record_run) {
      // Image runs hold their frames (the front end's output) and run in memory, as do recorded
      // datasets.
      RunRecord& rec = *record_run;
      if (preset) rec.scenario = rec.label = preset->name;
      if (!args->label.empty()) rec.label = args->label;
      rec.resolved_config_yaml = DumpConfig(config);
      WriteRunFolder(rec, args->out, RunInfo(images_source));
      label = rec.label;
      scenario = rec.scenario;
      seed = rec.seed;
      metrics = rec.metrics;
      if (rec.geo_origin) {  // N has a geodetic origin: the estimate geodetically too
        WriteGeodeticEstimateCsv(
            (std::filesystem::path(args->out) / "trajectory_geodetic.csv").string(), rec.estimate,
            LocalFrame(*rec.geo_origin));
      }
      for (const std::string& w : rec.warnings) {
        std::fprintf(stderr, "vigil: warning: %s\n", w.c_str());
      }
    }
    ReportOptions ro;
    ro.title = "vigil run: " + label;
    ro.reference_drift_pct = PaperDriftPct(scenario);
    const std::string report = (std::filesystem::path(args->out) / "report.html").string();
    WriteReport({ReadRunFolderDecimated(args->out, kReportRows)}, ro, report);
    std::printf("%s (seed %llu)\n%s", label.c_str(), static_cast<unsigned long long>(seed),
                MetricsTable(metrics).c_str());
    if (image_run) {
      const std::string json = (std::filesystem::path(args->out) / "images.json").string();
      WriteImageRunJson(*image_run, json);
      std::printf("%s", ImageRunTable(*image_run).c_str());
    }
    std::printf("report: %s\n", report.c_str());
    if (metrics.status_final == "initialising") {
      // Written too, with the refusals that explain it; but no estimate is no navigation.
      throw std::runtime_error(
          "navigation never initialised (no GPS motion for the GPS + IMU start and no "
          "stationary period for a static one; see navigator.init and updates.csv)");
    }
    if (metrics.status_final == "diverged") {
      // The outputs are written (they show where it went wrong); the run itself failed.
      throw std::runtime_error(
          "navigation diverged at " + fmt::format("{:.2f}", metrics.diverged_at_s) + " s: " +
          (metrics.diverged_cause.empty() ? std::string("non-finite state or covariance")
                                          : metrics.diverged_cause));
    }
  });
}

}  // namespace vigil::cli
