// vigil eval: the metrics of scenarios.md §3 from a ground-truth file and an estimate file.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>

#include "commands.h"
#include "common.h"
#include "vigil/core/error.h"
#include "vigil/eval/metrics.h"
#include "vigil/io/run_io.h"

namespace vigil::cli {

void RegisterEval(CLI::App& app) {
  struct Args {
    std::string groundtruth;
    std::string estimate;
    std::string out;
    double gps_loss_s = std::numeric_limits<double>::quiet_NaN();
    bool z_up = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "eval",
      "metrics from a ground-truth file (truth.csv, EuRoC GT CSV or TUM) and an estimate "
      "(estimate.csv or TUM)");
  cmd->add_option("--groundtruth", args->groundtruth, "ground-truth file")->required();
  cmd->add_option("--estimate", args->estimate, "estimate file")->required();
  cmd->add_option("--out", args->out, "folder for metrics.json and errors.csv");
  cmd->add_option("--gps-loss-s", args->gps_loss_s,
                  "time of GPS loss in seconds from the truth's start (for drift from loss)");
  cmd->add_flag("--z-up", args->z_up,
                "world z axis points up (EuRoC); default: NED, z down. Sets 'horizontal'.");
  cmd->callback([args] {
    RunRecord rec;
    rec.label = std::filesystem::path(args->estimate).filename().string();
    rec.truth = ReadTruthFile(args->groundtruth);
    rec.estimate = ReadEstimateFile(args->estimate);
    const Eigen::Vector3d g_N(0.0, 0.0, args->z_up ? -9.81 : 9.81);
    rec.errors = ComputeErrors(rec.truth, rec.estimate, g_N);
    rec.metrics = ComputeMetrics(rec.truth, rec.estimate, {}, g_N, args->gps_loss_s);
    if (!args->out.empty()) {
      std::filesystem::create_directories(args->out);
      const std::string path = (std::filesystem::path(args->out) / "metrics.json").string();
      std::ofstream out(path);
      out << MetricsToJson(rec.metrics).dump(2) << "\n";
      if (!out) throw InputError(path + ": cannot write");
    }
    std::printf("%s", MetricsTable(rec.metrics).c_str());
  });
}

}  // namespace vigil::cli
