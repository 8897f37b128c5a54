// vigil bench paper: the paper's flights over many seeds, every estimator mode side by side,
// written as Markdown and JSON tables plus one summary report (a band over seeds) per case.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <fstream>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "common.h"
#include "vigil/core/error.h"
#include "vigil/io/config_yaml.h"
#include "vigil/io/report_file.h"
#include "vigil/pipeline/monte_carlo.h"
#include "vigil/runtime/parallel.h"

namespace vigil::cli {
namespace {

/// An estimator mode of the table: the config overrides that select it.
struct ModeSpec {
  std::string name;
  std::vector<std::string> sets;
};

const std::vector<ModeSpec>& Modes() {
  static const std::vector<ModeSpec> modes = {
      {"msckf", {"estimator.visual.mode=msckf"}},  // the default filter (math.md §6.3-6.4)
      {"paper", {"estimator.visual.mode=paper"}},  // the paper's update (math.md §6.2 A)
      // GPS for its window, then IMU only: the baseline vision must beat.
      {"inertial", {"estimator.visual.mode=none", "sim.camera_sim.enabled=false"}},
  };
  return modes;
}

/// scenarios.md §4 aim column (mean final drift over 20 seeds), %; NaN where none is set.
double AimDriftPct(const std::string& scenario) {
  if (scenario.rfind("straight_level", 0) == 0) return 0.5;
  if (scenario.rfind("straight_descending", 0) == 0) return 0.75;
  if (scenario.rfind("zigzag_level", 0) == 0) return 1.25;
  return std::nan("");
}

std::string Pct(double v) { return std::isfinite(v) ? fmt::format("{:.3f}", v) : "n/a"; }
std::string Num(double v, const char* spec) {
  return std::isfinite(v) ? fmt::format(fmt::runtime(spec), v) : "n/a";
}

nlohmann::json Finite(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

/// Mean over the finite seeds, with how many that is when some diverged ("1.23 (18 of 20)").
std::string MeanCell(const DriftSummary& s) {
  if (s.non_finite == 0) return Pct(s.mean);
  return fmt::format("{} ({} of {})", Pct(s.mean), s.runs - s.non_finite, s.runs);
}

/// The worst seed; a diverged seed is worse than any figure, so the cell says so.
std::string WorstCell(const DriftSummary& s, std::size_t diverged) {
  if (diverged == 0) return Pct(s.worst);
  return fmt::format("diverged (finite worst {})", Pct(s.worst));
}

}  // namespace

void RegisterBench(CLI::App& app) {
  struct Args {
    ConfigArgs config;
    int seeds = 20;
    int seed_start = 101;  // evaluation seeds: defaults are tuned on 1..100 (docs/benchmarks.md)
    bool long_flights = false;
    int jobs = 1;
    std::string out = "results/bench";
    std::vector<std::string> scenarios = {"straight_level", "straight_descending", "zigzag_level"};
    std::vector<std::string> modes;
  };
  auto args = std::make_shared<Args>();
  CLI::App* bench = app.add_subcommand("bench", "Monte Carlo benchmark tables");
  bench->require_subcommand(1);
  CLI::App* cmd =
      bench->add_subcommand("paper", "the paper's flights over seeds S..S+N-1, every mode");
  cmd->add_option("--seeds", args->seeds, "number of seeds N")->check(CLI::Range(1, 1000));
  cmd->add_option("--seed-start", args->seed_start,
                  "first seed S (tuning seeds are 1..100, evaluation seeds 101 and above)")
      ->check(CLI::Range(1, 1'000'000'000));
  cmd->add_flag("--long", args->long_flights, "also the 10 km (*_long) variants");
  cmd->add_option("--jobs", args->jobs, "parallel runs")->check(CLI::Range(1, 64));
  cmd->add_option("--out", args->out, "output folder");
  cmd->add_option("--scenarios", args->scenarios, "scenarios to run");
  cmd->add_option("--modes", args->modes, "modes to run (default: all)");
  AddConfigOptions(*cmd, args->config);
  cmd->callback([args] {
    std::vector<std::string> scenarios = args->scenarios;
    if (args->long_flights) {
      for (const std::string& s : args->scenarios) scenarios.push_back(s + "_long");
    }
    std::vector<ModeSpec> modes;
    for (const ModeSpec& m : Modes()) {
      if (args->modes.empty() ||
          std::find(args->modes.begin(), args->modes.end(), m.name) != args->modes.end()) {
        modes.push_back(m);
      }
    }
    if (modes.empty()) throw InputError("--modes: no known mode selected");
    std::vector<std::uint64_t> seeds;
    seeds.reserve(static_cast<std::size_t>(args->seeds));
    for (int k = 0; k < args->seeds; ++k) {
      seeds.push_back(static_cast<std::uint64_t>(args->seed_start) + static_cast<std::uint64_t>(k));
    }
    std::filesystem::create_directories(args->out);

    const std::string md_path = (std::filesystem::path(args->out) / "paper.md").string();
    const std::string json_path = (std::filesystem::path(args->out) / "paper.json").string();
    nlohmann::json json = nlohmann::json::array();
    std::string md =
        "| flight | mode | seeds | diverged | mean drift % | median % | worst % | paper % | aim % "
        "| "
        "mean drift from GPS loss % | mean e2d final m | MC NEES pos | MC NEES att | "
        "NEES 95 % bounds | NEES pos / att after GPS loss | real-time factor | "
        "ms per frame (mean / p99) |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (const std::string& scenario : scenarios) {
      for (const ModeSpec& mode : modes) {
        std::vector<std::string> extra = mode.sets;
        extra.push_back("sim.scenario=" + scenario);
        McCase mc{
            scenario + " / " + mode.name, mode.name, LoadResolvedConfig(args->config, extra), {}};
        mc.file_poses = LoadScenarioPoses(mc.config);
        const McCaseResult r =
            RunMonteCarloCase(mc, seeds, ParallelForEach(args->jobs), TerminalProgress(mc.name));
        const double paper = PaperDriftPct(scenario);
        const std::vector<std::uint64_t> diverged = DivergedSeeds(r, seeds);
        const std::string seed_range =
            fmt::format("{} ({}..{})", r.runs.size(), seeds.front(), seeds.back());
        md += fmt::format(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | [{}, {}] | {} / {} "
            "| {} | {} / {} |\n",
            scenario, mode.name, seed_range,
            diverged.empty() ? std::string("0")
                             : fmt::format("{} ({})", diverged.size(), fmt::join(diverged, ", ")),
            MeanCell(r.drift_final), Pct(r.drift_final.median),
            WorstCell(r.drift_final, diverged.size()), Pct(paper), Pct(AimDriftPct(scenario)),
            Pct(r.drift_from_gps_loss.mean), Num(r.mean_e2d_final_m, "{:.1f}"),
            Num(r.nees.grand_mean_pos, "{:.2f}"), Num(r.nees.grand_mean_att, "{:.2f}"),
            Num(r.nees.lower, "{:.2f}"), Num(r.nees.upper, "{:.2f}"),
            Num(r.mean_nees_pos_after_loss, "{:.2f}"), Num(r.mean_nees_att_after_loss, "{:.2f}"),
            Num(r.mean_realtime_factor, "{:.0f}"), Num(r.mean_frame_ms, "{:.2f}"),
            Num(r.mean_frame_ms_p99, "{:.2f}"));
        json.push_back(
            {{"scenario", scenario},
             {"mode", mode.name},
             {"seeds", r.runs.size()},
             {"seed_first", seeds.front()},
             {"seed_last", seeds.back()},
             // Seeds that diverged (RunDiverged: detected by the navigator, or without
             // a finite final drift). mean, median and the *_finite worst are over the
             // seeds with a finite drift, a detected divergence's included;
             // drift_pct_worst is null whenever one diverged (it is the worst).
             {"seeds_diverged", diverged.size()},
             {"diverged_seeds", diverged},
             {"drift_pct_mean", Finite(r.drift_final.mean)},
             {"drift_pct_median", Finite(r.drift_final.median)},
             {"drift_pct_worst", diverged.empty() ? Finite(r.drift_final.worst) : nlohmann::json()},
             {"drift_pct_worst_finite", Finite(r.drift_final.worst)},
             {"drift_pct_from_gps_loss_mean", Finite(r.drift_from_gps_loss.mean)},
             {"e2d_final_m_mean", Finite(r.mean_e2d_final_m)},
             {"paper_drift_pct", Finite(paper)},
             {"aim_drift_pct", Finite(AimDriftPct(scenario))},
             {"mc_nees_pos_mean", Finite(r.nees.grand_mean_pos)},
             {"mc_nees_att_mean", Finite(r.nees.grand_mean_att)},
             {"mc_nees_fraction_pos_inside", Finite(r.nees.fraction_pos_inside)},
             {"mc_nees_fraction_att_inside", Finite(r.nees.fraction_att_inside)},
             {"mc_nees_lower", Finite(r.nees.lower)},
             {"mc_nees_upper", Finite(r.nees.upper)},
             {"nees_pos_after_gps_loss_mean", Finite(r.mean_nees_pos_after_loss)},
             {"nees_att_after_gps_loss_mean", Finite(r.mean_nees_att_after_loss)},
             {"frame_ms_mean", Finite(r.mean_frame_ms)},
             {"frame_ms_p99_mean", Finite(r.mean_frame_ms_p99)},
             {"realtime_factor_mean", Finite(r.mean_realtime_factor)}});
        ReportOptions ro;
        ro.title =
            fmt::format("vigil bench: {} over seeds {}..{}", mc.name, seeds.front(), seeds.back());
        ro.reference_drift_pct = paper;
        ro.band = r.runs.size() > 1;
        const std::string case_dir =
            (std::filesystem::path(args->out) / (scenario + "_" + mode.name)).string();
        std::filesystem::create_directories(case_dir);
        WriteReport(r.runs, ro, case_dir + "/report.html");
        // Written after every case, so that a long benchmark leaves its finished rows behind.
        std::ofstream(md_path) << md;
        std::ofstream(json_path) << json.dump(2) << "\n";
      }
    }
    std::printf("%s\ntables: %s, %s\nreports: %s/<flight>_<mode>/report.html\n", md.c_str(),
                md_path.c_str(), json_path.c_str(), args->out.c_str());
  });
}

}  // namespace vigil::cli
