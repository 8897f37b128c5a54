// vigil bench integrity: the GPS integrity Monte Carlo (scenarios.md §5). Clean flights for the
// false-alarm rate next to the designed one; every attack type and magnitude for the probability
// and time of detection and the largest horizontal error during the attack, the monitor next to
// the 5σ baseline; a sweep of slow ramps (the floor where drag-off hides in VIO drift);
// re-acquisition after 60 s and 600 s of denial. Writes integrity.md and integrity.json.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fmt/format.h>
#include <fstream>
#include <nlohmann/json.hpp>
#include <utility>
#include <vector>

#include "commands.h"
#include "common.h"
#include "vigil/core/error.h"
#include "vigil/core/stats.h"
#include "vigil/integrity/monitor.h"
#include "vigil/pipeline/monte_carlo.h"
#include "vigil/runtime/parallel.h"

namespace vigil::cli {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct AttackSpec {
  std::string name;   ///< e.g. "ramp 2 m/s"
  std::string group;  ///< jump | ramp | freeze | meaconing | tracking | ramp floor
  std::vector<std::string> sets;
};

std::vector<AttackSpec> Attacks() {
  std::vector<AttackSpec> a;
  const std::string common = "sim.gps.attack.random_direction=true";
  for (double j : {5.0, 20.0, 50.0, 100.0, 500.0}) {
    a.push_back(
        {fmt::format("jump {:g} m", j),
         "jump",
         {"sim.gps.attack.type=jump", fmt::format("sim.gps.attack.magnitude_m={}", j), common}});
  }
  for (double v : {0.2, 0.5, 1.0, 2.0, 5.0, 10.0}) {
    a.push_back(
        {fmt::format("ramp {:g} m/s", v),
         "ramp",
         {"sim.gps.attack.type=ramp", fmt::format("sim.gps.attack.rate_mps={}", v), common}});
  }
  a.push_back({"freeze", "freeze", {"sim.gps.attack.type=freeze"}});
  for (double d : {2.0, 10.0, 30.0}) {
    a.push_back({fmt::format("meaconing {:g} s", d),
                 "meaconing",
                 {"sim.gps.attack.type=meaconing", fmt::format("sim.gps.attack.delay_s={}", d)}});
  }
  for (double v : {1.0, 5.0}) {
    a.push_back(
        {fmt::format("tracking {:g} m/s", v),
         "tracking",
         {"sim.gps.attack.type=tracking", fmt::format("sim.gps.attack.rate_mps={}", v), common}});
  }
  return a;
}

std::vector<AttackSpec> RampFloor() {
  std::vector<AttackSpec> a;
  for (double v : {0.02, 0.05, 0.1, 0.2, 0.3}) {
    a.push_back({fmt::format("ramp {:g} m/s", v),
                 "ramp floor",
                 {"sim.gps.attack.type=ramp", fmt::format("sim.gps.attack.rate_mps={}", v),
                  "sim.gps.attack.random_direction=true"}});
  }
  return a;
}

/// A flight shape for the false-alarm measurement (issue 17): a name and the settings that make
/// it, with GPS over the whole flight. File shapes need the trajectory files of --drone-file and
/// --glider-file (the glider's a TUM file converted by scripts/igc_to_tum.py).
struct Shape {
  std::string name;
  std::vector<std::string> sets;
};

std::vector<Shape> Shapes(const std::string& drone, const std::string& glider_thermal,
                          const std::string& glider_glide) {
  const std::string gps = "sim.gps.available_until_s=-1";
  const auto drone_shape = [&](const std::string& name, double scale) {
    return Shape{
        name,
        {"sim.scenario=from_file", "sim.trajectory.file=" + drone, "sim.trajectory.file_lift_m=150",
         fmt::format("sim.trajectory.file_speed_scale={}", scale), gps}};
  };
  // Lifts keep the converted segments (z = 0 at their first record) 150 m or more above the
  // ground: the thermal climbs 350 m, the glide sinks 480 m (docs/trajectories.md).
  const auto glider_shape = [&](const std::string& name, const std::string& file, double lift) {
    return Shape{name,
                 {"sim.scenario=from_file", "sim.trajectory.file=" + file,
                  fmt::format("sim.trajectory.file_lift_m={}", lift),
                  "sim.trajectory.file_smoothing_knot_s=1", gps}};
  };
  return {{"straight_level_long", {"sim.scenario=straight_level_long", gps}},
          {"zigzag_level_long", {"sim.scenario=zigzag_level_long", gps}},
          {"straight_descending_long", {"sim.scenario=straight_descending_long", gps}},
          drone_shape("drone_lift150", 1.0),
          drone_shape("drone_lift150_x2", 2.0),
          drone_shape("drone_lift150_slow", 0.5),
          glider_shape("glider_thermal", glider_thermal, 200.0),
          glider_shape("glider_glide", glider_glide, 650.0)};
}

std::vector<std::string> Split(const std::string& list) {
  std::vector<std::string> out;
  std::string item;
  for (char c : list + ",") {
    if (c == ',') {
      if (!item.empty()) out.push_back(item);
      item.clear();
    } else {
      item += c;
    }
  }
  return out;
}

std::string F(double v, const char* spec = "{:.1f}") {
  return std::isfinite(v) ? fmt::format(fmt::runtime(spec), v) : std::string("n/a");
}
nlohmann::json J(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

double Max(const std::vector<double>& v) {
  double m = kNaN;
  for (double x : v) {
    if (std::isfinite(x)) m = std::isnan(m) ? x : std::max(m, x);
  }
  return m;
}

/// Detection figures of one case over its runs.
struct AttackSummary {
  int runs = 0;
  double p_detect = 0.0;
  double delay_median_s = kNaN, delay_worst_s = kNaN;
  double e2d_median_m = kNaN, e2d_worst_m = kNaN;
  int false_alarms = 0;
};

AttackSummary Summarize(const McCaseResult& r) {
  AttackSummary s;
  std::vector<double> delay, e2d;
  int detected = 0;
  for (const RunRecord& run : r.runs) {
    ++s.runs;
    detected += run.metrics.gps_attack_detected;
    if (run.metrics.gps_attack_detected) delay.push_back(run.metrics.gps_detect_delay_s);
    e2d.push_back(run.metrics.e2d_max_during_attack_m);
    s.false_alarms += run.metrics.gps_false_alarms;
  }
  s.p_detect = s.runs ? static_cast<double>(detected) / s.runs : kNaN;
  s.delay_median_s = FiniteMedian(delay);
  // A missed detection makes the worst delay unbounded.
  s.delay_worst_s = detected < s.runs ? std::numeric_limits<double>::infinity() : Max(delay);
  s.e2d_median_m = FiniteMedian(e2d);
  s.e2d_worst_m = Max(e2d);
  return s;
}

std::string Delay(double v) { return std::isinf(v) ? "missed" : F(v); }

/// Re-acquisition figures of one run: the horizontal error just before the first fused fix after
/// the outage, 10 s later and at the end, and the largest change of the horizontal error between
/// consecutive output samples after re-admission (a jump of the output relative to the truth).
struct Reacq {
  double t_readmit_s = kNaN, e2d_before_m = kNaN, e2d_after_10s_m = kNaN, e2d_final_m = kNaN,
         max_step_m = kNaN;
};

Reacq Reacquisition(const RunRecord& run, double outage_end_s) {
  Reacq q;
  if (run.errors.empty()) return q;
  // The simulated clock, which sim.gps.outage counts in, starts at 0; the errors start only when
  // the filter does (a few seconds later from the GPS + IMU start), so they are no origin.
  const TimeNs t0 = 0;
  std::optional<TimeNs> t_in;
  for (const UpdateReport& u : run.updates) {
    if (u.kind == MeasurementKind::kGpsPosition && u.accepted &&
        ToSeconds(u.t_ns - t0) >= outage_end_s) {
      t_in = u.t_ns;
      break;
    }
  }
  if (!t_in) return q;
  q.t_readmit_s = ToSeconds(*t_in - t0);
  double step = 0.0;
  for (std::size_t k = 1; k < run.errors.size(); ++k) {
    const ErrorSample& e = run.errors[k];
    if (e.t_ns < *t_in) q.e2d_before_m = e.e2d_m;
    if (e.t_ns <= *t_in + 10 * kNsPerSecond) q.e2d_after_10s_m = e.e2d_m;
    if (e.t_ns >= *t_in) {
      const Eigen::Vector3d d = e.err_p_N - run.errors[k - 1].err_p_N;
      step = std::max(step, std::hypot(d.x(), d.y()));  // NED: x, y horizontal
    }
  }
  q.e2d_final_m = run.errors.back().e2d_m;
  q.max_step_m = step;
  return q;
}

}  // namespace

void RegisterBenchIntegrity(CLI::App& app) {
  struct Args {
    ConfigArgs config;
    int seeds = 5;
    int seed_start = 1;
    int clean_flights = 10;
    std::string parts = "clean,attacks,floor,reacq";
    std::string shapes;
    double shape_hours = 2.0;
    bool shape_compare = false;
    std::string drone_file = "../shared/data/trajectories/uzhfpv_outdoor_forward_1.txt";
    std::string glider_thermal_file, glider_glide_file;
    int jobs = 1;
    std::string scenario = "straight_level";
    std::string out = "results/bench_integrity";
    bool skip_600s = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* bench = app.get_subcommand("bench");
  CLI::App* cmd = bench->add_subcommand(
      "integrity", "GPS spoofing/jamming detection and re-acquisition, monitor vs. baseline");
  cmd->add_option("--seeds", args->seeds, "seeds per attack case")->check(CLI::Range(1, 1000));
  cmd->add_option("--seed-start", args->seed_start,
                  "first seed (attack cases S..S+seeds-1, clean flights S+1000..; tune on 1-100, "
                  "report from 101)")
      ->check(CLI::Range(1, 1000000));
  cmd->add_option("--parts", args->parts,
                  "comma-separated parts to run: clean, attacks, floor, reacq, shapes");
  cmd->add_option("--shapes", args->shapes,
                  "shapes part: comma-separated flight shapes (straight_level_long, "
                  "zigzag_level_long, straight_descending_long, drone_lift150, drone_lift150_x2, "
                  "drone_lift150_slow, glider_thermal, glider_glide); default all");
  cmd->add_option("--shape-hours", args->shape_hours, "shapes part: clean flight hours per shape")
      ->check(CLI::Range(0.001, 1000.0));
  cmd->add_flag("--shape-compare", args->shape_compare,
                "shapes part: also run integrity.mode=none for the drift column");
  cmd->add_option("--drone-file", args->drone_file, "TUM file of the drone shapes");
  cmd->add_option("--glider-thermal-file", args->glider_thermal_file,
                  "TUM file of glider_thermal (scripts/igc_to_tum.py)");
  cmd->add_option("--glider-glide-file", args->glider_glide_file,
                  "TUM file of glider_glide (scripts/igc_to_tum.py)");
  cmd->add_option("--clean-flights", args->clean_flights,
                  "clean 400 s flights (*_long) for the false-alarm rate")
      ->check(CLI::Range(1, 10000));
  cmd->add_option("--jobs", args->jobs, "parallel runs")->check(CLI::Range(1, 64));
  cmd->add_option("--scenario", args->scenario, "flight of the attack cases (120 s)");
  cmd->add_option("--out", args->out, "output folder");
  cmd->add_flag("--skip-600s", args->skip_600s, "leave out the 600 s denial case (700 s flights)");
  AddConfigOptions(*cmd, args->config);
  cmd->callback([args] {
    std::filesystem::create_directories(args->out);
    std::vector<std::uint64_t> seeds;
    seeds.reserve(static_cast<std::size_t>(args->seeds));
    for (int k = 0; k < args->seeds; ++k) {
      seeds.push_back(static_cast<std::uint64_t>(args->seed_start + k));
    }
    const std::vector<std::string> parts = Split(args->parts);
    const auto part = [&](const char* name) {
      return std::find(parts.begin(), parts.end(), name) != parts.end();
    };
    // GPS for the whole flight, the attack at 60 s (config/attacks/*.yaml).
    const std::vector<std::string> base = {"sim.scenario=" + args->scenario,
                                           "sim.gps.available_until_s=-1",
                                           "sim.gps.attack.start_s=60"};
    // Every run that diverged, in any part (RunDiverged): listed at the end of the tables, so
    // that no figure above stands for a run it silently left out.
    std::vector<std::pair<std::string, std::uint64_t>> diverged;
    auto run_case = [&](const std::string& name, std::vector<std::string> sets,
                        const std::string& mode, const std::vector<std::uint64_t>& s) {
      sets.push_back("integrity.mode=" + mode);
      McCase mc{name + " / " + mode, mode, LoadResolvedConfig(args->config, sets), {}};
      mc.file_poses = LoadScenarioPoses(mc.config);
      McCaseResult r =
          RunMonteCarloCase(mc, s, ParallelForEach(args->jobs), TerminalProgress(mc.name));
      for (std::uint64_t seed : DivergedSeeds(r, s)) diverged.push_back({mc.name, seed});
      return r;
    };
    nlohmann::json json = nlohmann::json::object();
    std::string md = "# GPS integrity benchmark\n\n";

    md += fmt::format("Seeds from {}.\n\n", args->seed_start);
    json["seed_start"] = args->seed_start;

    // ---- flight shapes: false alarms per flight hour -------------------------------------
    if (part("shapes")) {
      std::vector<Shape> all =
          Shapes(args->drone_file, args->glider_thermal_file, args->glider_glide_file);
      if (!args->shapes.empty()) {
        std::vector<Shape> chosen;
        for (const std::string& name : Split(args->shapes)) {
          const auto it =
              std::find_if(all.begin(), all.end(), [&](const Shape& s) { return s.name == name; });
          if (it == all.end()) throw InputError("--shapes: unknown shape '" + name + "'");
          chosen.push_back(*it);
        }
        all = chosen;
      }
      md +=
          "## False alarms per flight hour, by flight shape (genuine GPS throughout)\n\n"
          "| shape | flights | flight hours | false alarms | per hour | monitor degraded "
          "s/h | GPS refused s/h | restores | drift max % (monitor / none) |\n"
          "|---|---|---|---|---|---|---|---|---|\n";
      nlohmann::json rows = nlohmann::json::array();
      double total_h = 0.0;
      int total_alarms = 0;
      for (const Shape& shape : all) {
        for (const std::string& set : shape.sets) {
          if (set.rfind("sim.trajectory.file=", 0) == 0 && set.size() == 20) {
            throw InputError("--shapes: shape '" + shape.name + "' needs its trajectory file");
          }
        }
        double hours = 0.0, degraded_s = 0.0, refused_s = 0.0, drift_m = 0.0, drift_n = 0.0;
        int flights = 0, alarms = 0, restores = 0;
        std::uint64_t seed = static_cast<std::uint64_t>(args->seed_start);
        while (hours < args->shape_hours) {
          const McCaseResult r = run_case(shape.name, shape.sets, "auto", {seed});
          const McCaseResult n = args->shape_compare
                                     ? run_case(shape.name, shape.sets, "none", {seed})
                                     : McCaseResult{};
          ++seed;
          for (const RunRecord& run : r.runs) {
            ++flights;
            hours += run.metrics.flight_s / 3600.0;
            alarms += run.metrics.gps_false_alarms;
            degraded_s += run.metrics.monitor_degraded_s;
            refused_s += run.metrics.gps_refused_s;
            restores += run.metrics.integrity_restores;
            drift_m = std::max(drift_m, run.metrics.drift_pct_final);
          }
          for (const RunRecord& run : n.runs) {
            drift_n = std::max(drift_n, run.metrics.drift_pct_final);
          }
          if (r.runs.empty()) break;
        }
        total_h += hours;
        total_alarms += alarms;
        md +=
            fmt::format("| {} | {} | {:.2f} | {} | {} | {:.1f} | {:.1f} | {} | {:.3f} / {:.3f} |\n",
                        shape.name, flights, hours, alarms, F(alarms / hours, "{:.2f}"),
                        degraded_s / hours, refused_s / hours, restores, drift_m, drift_n);
        rows.push_back({{"shape", shape.name},
                        {"flights", flights},
                        {"flight_hours", hours},
                        {"false_alarms", alarms},
                        {"monitor_degraded_s", degraded_s},
                        {"gps_refused_s", refused_s},
                        {"integrity_restores", restores},
                        {"drift_pct_final_max", J(drift_m)},
                        {"drift_pct_final_max_none", J(drift_n)}});
      }
      md += fmt::format("| **all** | | {:.2f} | {} | {} | | | | |\n\n", total_h, total_alarms,
                        F(total_alarms / total_h, "{:.2f}"));
      json["shapes"] = rows;
    }

    // ---- clean flights: false alarms ------------------------------------------------------
    if (part("clean")) {
      std::vector<std::uint64_t> clean_seeds;
      for (int k = 1; k <= args->clean_flights; ++k) {
        clean_seeds.push_back(static_cast<std::uint64_t>(args->seed_start + 999 + k));
      }
      std::vector<std::string> sets = {"sim.scenario=" + args->scenario + "_long",
                                       "sim.gps.available_until_s=-1"};
      // In batches, keeping only the counts: a run record holds the full-rate truth and estimate
      // (~100 MB for a 400 s flight with both filters), and 10 flight hours are 90 flights.
      double hours = 0.0;
      int flights = 0, alarms = 0, alarms_b = 0, fixes = 0;
      const std::size_t batch = static_cast<std::size_t>(std::max(4, 2 * args->jobs));
      for (std::size_t i = 0; i < clean_seeds.size(); i += batch) {
        const std::vector<std::uint64_t> part(
            clean_seeds.begin() + static_cast<std::ptrdiff_t>(i),
            clean_seeds.begin() +
                static_cast<std::ptrdiff_t>(std::min(clean_seeds.size(), i + batch)));
        const McCaseResult r = run_case("clean", sets, "monitor", part);
        for (const RunRecord& run : r.runs) {
          ++flights;
          hours += run.metrics.flight_s / 3600.0;
          alarms += run.metrics.gps_false_alarms;
          fixes += static_cast<int>(run.integrity.size());
        }
        const McCaseResult b = run_case("clean", sets, "baseline", part);
        for (const RunRecord& run : b.runs) alarms_b += run.metrics.gps_false_alarms;
      }
      const Config cfg = LoadResolvedConfig(args->config, sets);
      const IntegrityMonitor monitor(cfg.integrity.tests, cfg.sim.g_N);
      const DesignFalseAlarmRates d = monitor.design_rates();
      const double design_per_hour = d.PerHour(cfg.sim.gps.rate_hz);
      md += fmt::format(
          "## Clean flights (false alarms)\n\n{} flights of {}_long, {:.2f} flight hours, {} fixes "
          "tested.\n\n| gate | alarms | per hour | designed per hour |\n|---|---|---|---|\n"
          "| monitor | {} | {} | {} (T1 {:.1e}/fix, T2 {:.1e}/window of {:g} s, T3 {:.1e}/fix) |\n"
          "| baseline | {} | {} | – |\n\n",
          flights, args->scenario, hours, fixes, alarms, F(alarms / hours, "{:.3f}"),
          F(design_per_hour, "{:.3f}"), d.t1_per_fix, d.t2_per_evaluation, d.window_s,
          d.t3_per_aided_fix, alarms_b, F(alarms_b / hours, "{:.3f}"));
      json["clean"] = {{"flights", flights},
                       {"flight_hours", hours},
                       {"fixes", fixes},
                       {"monitor_false_alarms", alarms},
                       {"baseline_false_alarms", alarms_b},
                       {"designed_per_hour", J(design_per_hour)}};
    }

    // ---- attacks ---------------------------------------------------------------------------
    auto attack_table = [&](const std::vector<AttackSpec>& specs, const std::string& title,
                            const char* key) {
      md += "## " + title + "\n\n" +
            fmt::format("{} seeds per case, attack at 60 s.\n\n", seeds.size()) +
            "| attack | P_D | delay median s | delay worst s | e2d max median m | e2d max worst m "
            "| false alarms | baseline P_D | baseline e2d max median m | baseline e2d max worst m "
            "|\n|---|---|---|---|---|---|---|---|---|---|\n";
      nlohmann::json rows = nlohmann::json::array();
      for (const AttackSpec& a : specs) {
        std::vector<std::string> sets = base;
        sets.insert(sets.end(), a.sets.begin(), a.sets.end());
        const AttackSummary m = Summarize(run_case(a.name, sets, "monitor", seeds));
        const AttackSummary b = Summarize(run_case(a.name, sets, "baseline", seeds));
        md += fmt::format("| {} | {:.2f} | {} | {} | {} | {} | {} | {:.2f} | {} | {} |\n", a.name,
                          m.p_detect, F(m.delay_median_s), Delay(m.delay_worst_s),
                          F(m.e2d_median_m), F(m.e2d_worst_m), m.false_alarms, b.p_detect,
                          F(b.e2d_median_m), F(b.e2d_worst_m));
        rows.push_back({{"attack", a.name},
                        {"group", a.group},
                        {"runs", m.runs},
                        {"p_detect", J(m.p_detect)},
                        {"delay_median_s", J(m.delay_median_s)},
                        {"delay_worst_s", J(m.delay_worst_s)},
                        {"e2d_max_median_m", J(m.e2d_median_m)},
                        {"e2d_max_worst_m", J(m.e2d_worst_m)},
                        {"false_alarms", m.false_alarms},
                        {"baseline_p_detect", J(b.p_detect)},
                        {"baseline_e2d_max_median_m", J(b.e2d_median_m)},
                        {"baseline_e2d_max_worst_m", J(b.e2d_worst_m)}});
      }
      md += "\n";
      json[key] = rows;
    };
    if (part("attacks")) attack_table(Attacks(), "Attacks (monitor vs. baseline)", "attacks");
    if (part("floor")) {
      attack_table(RampFloor(), "Slow ramps: the floor against VIO drift", "ramp_floor");
    }

    // ---- re-acquisition --------------------------------------------------------------------
    if (part("reacq")) {
      md +=
          "## Re-acquisition after denial\n\nGPS from 0 to 30 s, denied, then genuine fixes "
          "return; medians (worst) over seeds.\n\n| denial | gate | re-admitted at s | e2d "
          "before m | e2d 10 s after m | e2d final m | largest output step m |\n|---|---|---|"
          "---|---|---|---|\n";
    }
    nlohmann::json reacq = nlohmann::json::array();
    for (const double denial : {60.0, 600.0}) {
      if (!part("reacq")) break;
      if (denial > 100.0 && args->skip_600s) continue;
      const double end_s = 30.0 + denial;
      const std::vector<std::string> sets = {
          "sim.scenario=" + args->scenario, "sim.gps.available_until_s=-1",
          fmt::format("sim.trajectory.duration_s={}", end_s + 60.0), "sim.gps.outage.start_s=30",
          fmt::format("sim.gps.outage.end_s={}", end_s)};
      for (const std::string mode : {"monitor", "baseline"}) {
        const McCaseResult r = run_case(fmt::format("denial {:g} s", denial), sets, mode, seeds);
        std::vector<double> t_in, before, after, fin, step;
        for (const RunRecord& run : r.runs) {
          const Reacq q = Reacquisition(run, end_s);
          t_in.push_back(q.t_readmit_s);
          before.push_back(q.e2d_before_m);
          after.push_back(q.e2d_after_10s_m);
          fin.push_back(q.e2d_final_m);
          step.push_back(q.max_step_m);
        }
        const auto cell = [](const std::vector<double>& v) {
          return F(FiniteMedian(v)) + " (" + F(Max(v)) + ")";
        };
        md += fmt::format("| {:g} s | {} | {} | {} | {} | {} | {} |\n", denial, mode, cell(t_in),
                          cell(before), cell(after), cell(fin), cell(step));
        reacq.push_back({{"denial_s", denial},
                         {"mode", mode},
                         {"readmit_s_median", J(FiniteMedian(t_in))},
                         {"e2d_before_m_median", J(FiniteMedian(before))},
                         {"e2d_after_10s_m_median", J(FiniteMedian(after))},
                         {"e2d_final_m_median", J(FiniteMedian(fin))},
                         {"max_step_m_worst", J(Max(step))},
                         {"e2d_before_m_worst", J(Max(before))}});
      }
    }
    json["reacquisition"] = reacq;

    md += fmt::format("## Diverged runs\n\n{} (navigator status diverged, or no finite drift)",
                      diverged.size());
    nlohmann::json div = nlohmann::json::array();
    for (const auto& [name, seed] : diverged) {
      md += fmt::format("{} {}, seed {}", &name == &diverged.front().first ? ":" : ";", name, seed);
      div.push_back({{"case", name}, {"seed", seed}});
    }
    md += ".\n";
    json["diverged_runs"] = div;

    const std::string md_path = (std::filesystem::path(args->out) / "integrity.md").string();
    const std::string json_path = (std::filesystem::path(args->out) / "integrity.json").string();
    std::ofstream(md_path) << md;
    std::ofstream(json_path) << json.dump(2) << "\n";
    std::printf("%s\ntables: %s, %s\n", md.c_str(), md_path.c_str(), json_path.c_str());
  });
}

}  // namespace vigil::cli
