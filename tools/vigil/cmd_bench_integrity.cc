// vigil bench integrity: the GPS integrity Monte Carlo (scenarios.md §5). Clean flights for the
// false-alarm rate next to the designed one; every attack type and magnitude for the probability
// and time of detection and the largest horizontal error during the attack, the monitor next to
// the 5σ baseline; a sweep of slow ramps (the floor where drag-off hides in VIO drift);
// re-acquisition after 60 s and 600 s of denial. Writes integrity.md and integrity.json.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "common.h"
#include "vigil/core/error.h"
#include "vigil/integrity/monitor.h"
#include "vigil/pipeline/monte_carlo.h"

namespace vigil::cli {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct AttackSpec {
  std::string name;       ///< e.g. "ramp 2 m/s"
  std::string group;      ///< jump | ramp | freeze | meaconing | tracking | ramp floor
  std::vector<std::string> sets;
};

std::vector<AttackSpec> Attacks() {
  std::vector<AttackSpec> a;
  const std::string common = "sim.gps.attack.random_direction=true";
  for (double j : {5.0, 20.0, 50.0, 100.0, 500.0}) {
    a.push_back({fmt::format("jump {:g} m", j), "jump",
                 {"sim.gps.attack.type=jump", fmt::format("sim.gps.attack.magnitude_m={}", j),
                  common}});
  }
  for (double v : {0.2, 0.5, 1.0, 2.0, 5.0, 10.0}) {
    a.push_back({fmt::format("ramp {:g} m/s", v), "ramp",
                 {"sim.gps.attack.type=ramp", fmt::format("sim.gps.attack.rate_mps={}", v),
                  common}});
  }
  a.push_back({"freeze", "freeze", {"sim.gps.attack.type=freeze"}});
  for (double d : {2.0, 10.0, 30.0}) {
    a.push_back({fmt::format("meaconing {:g} s", d), "meaconing",
                 {"sim.gps.attack.type=meaconing", fmt::format("sim.gps.attack.delay_s={}", d)}});
  }
  for (double v : {1.0, 5.0}) {
    a.push_back({fmt::format("tracking {:g} m/s", v), "tracking",
                 {"sim.gps.attack.type=tracking", fmt::format("sim.gps.attack.rate_mps={}", v),
                  common}});
  }
  return a;
}

std::vector<AttackSpec> RampFloor() {
  std::vector<AttackSpec> a;
  for (double v : {0.02, 0.05, 0.1, 0.2, 0.3}) {
    a.push_back({fmt::format("ramp {:g} m/s", v), "ramp floor",
                 {"sim.gps.attack.type=ramp", fmt::format("sim.gps.attack.rate_mps={}", v),
                  "sim.gps.attack.random_direction=true"}});
  }
  return a;
}

std::string F(double v, const char* spec = "{:.1f}") {
  return std::isfinite(v) ? fmt::format(fmt::runtime(spec), v) : std::string("n/a");
}
nlohmann::json J(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

double Median(std::vector<double> v) {
  std::erase_if(v, [](double x) { return !std::isfinite(x); });
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}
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
  s.delay_median_s = Median(delay);
  // A missed detection makes the worst delay unbounded.
  s.delay_worst_s = detected < s.runs ? std::numeric_limits<double>::infinity() : Max(delay);
  s.e2d_median_m = Median(e2d);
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
  const TimeNs t0 = run.errors.front().t_ns;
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
    int clean_flights = 10;
    int jobs = 1;
    std::string scenario = "straight_level";
    std::string out = "results/bench_integrity";
    bool skip_600s = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* bench = app.get_subcommand("bench");
  CLI::App* cmd = bench->add_subcommand(
      "integrity", "GPS spoofing/jamming detection and re-acquisition, monitor vs. baseline");
  cmd->add_option("--seeds", args->seeds, "seeds per attack case (1..N)")->check(CLI::Range(1, 1000));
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
    for (int k = 1; k <= args->seeds; ++k) seeds.push_back(static_cast<std::uint64_t>(k));
    // GPS for the whole flight, the attack at 60 s (config/attacks/*.yaml).
    const std::vector<std::string> base = {"sim.scenario=" + args->scenario,
                                           "sim.gps.available_until_s=-1",
                                           "sim.gps.attack.start_s=60"};
    auto run_case = [&](const std::string& name, std::vector<std::string> sets,
                        const std::string& mode, const std::vector<std::uint64_t>& s) {
      sets.push_back("integrity.mode=" + mode);
      McCase mc{name + " / " + mode, mode, LoadResolvedConfig(args->config, sets), {}};
      mc.file_poses = LoadScenarioPoses(mc.config);
      return RunMonteCarloCase(mc, s, args->jobs, TerminalProgress(mc.name));
    };
    nlohmann::json json = nlohmann::json::object();
    std::string md = "# GPS integrity benchmark\n\n";

    // ---- clean flights: false alarms ------------------------------------------------------
    {
      std::vector<std::uint64_t> clean_seeds;
      for (int k = 1; k <= args->clean_flights; ++k) clean_seeds.push_back(1000 + k);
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
            clean_seeds.begin() + static_cast<std::ptrdiff_t>(std::min(clean_seeds.size(), i + batch)));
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
      json["clean"] = {{"flights", flights},       {"flight_hours", hours},
                       {"fixes", fixes},                 {"monitor_false_alarms", alarms},
                       {"baseline_false_alarms", alarms_b},
                       {"designed_per_hour", J(design_per_hour)}};
    }

    // ---- attacks ---------------------------------------------------------------------------
    auto attack_table = [&](const std::vector<AttackSpec>& specs, const std::string& title,
                            const char* key) {
      md += "## " + title + "\n\n" + fmt::format("{} seeds per case, attack at 60 s.\n\n", seeds.size()) +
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
    attack_table(Attacks(), "Attacks (monitor vs. baseline)", "attacks");
    attack_table(RampFloor(), "Slow ramps: the floor against VIO drift", "ramp_floor");

    // ---- re-acquisition --------------------------------------------------------------------
    md += "## Re-acquisition after denial\n\nGPS from 0 to 30 s, denied, then genuine fixes "
          "return; medians (worst) over seeds.\n\n| denial | gate | re-admitted at s | e2d before "
          "m | e2d 10 s after m | e2d final m | largest output step m |\n|---|---|---|---|---|---|"
          "---|\n";
    nlohmann::json reacq = nlohmann::json::array();
    for (const double denial : {60.0, 600.0}) {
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
          return F(Median(v)) + " (" + F(Max(v)) + ")";
        };
        md += fmt::format("| {:g} s | {} | {} | {} | {} | {} | {} |\n", denial, mode, cell(t_in),
                          cell(before), cell(after), cell(fin), cell(step));
        reacq.push_back({{"denial_s", denial},
                         {"mode", mode},
                         {"readmit_s_median", J(Median(t_in))},
                         {"e2d_before_m_median", J(Median(before))},
                         {"e2d_after_10s_m_median", J(Median(after))},
                         {"e2d_final_m_median", J(Median(fin))},
                         {"max_step_m_worst", J(Max(step))},
                         {"e2d_before_m_worst", J(Max(before))}});
      }
    }
    json["reacquisition"] = reacq;

    const std::string md_path = (std::filesystem::path(args->out) / "integrity.md").string();
    const std::string json_path = (std::filesystem::path(args->out) / "integrity.json").string();
    std::ofstream(md_path) << md;
    std::ofstream(json_path) << json.dump(2) << "\n";
    std::printf("%s\ntables: %s, %s\n", md.c_str(), md_path.c_str(), json_path.c_str());
  });
}

}  // namespace vigil::cli
