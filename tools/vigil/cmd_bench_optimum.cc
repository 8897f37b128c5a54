// vigil bench optimum: the filter beside the full-batch MAP estimate of the same flight with the
// same measurements (issue 14 "the accuracy limit", backend/batch_map.h). Per flight: simulate,
// run the filter, give its estimate to the batch problem as the initial guess and its first
// estimate as the prior, fuse the GPS fixes the filter accepted, the frames and the IMU; compare
// the final horizontal error of both at the last node. Writes optimum.md and optimum.json.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fmt/format.h>
#include <fstream>
#include <limits>
#include <mutex>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "common.h"
#include "vigil/backend/batch_map.h"
#include "vigil/core/error.h"
#include "vigil/core/stats.h"
#include "vigil/eval/outage_rms.h"
#include "vigil/pipeline/run.h"
#include "vigil/runtime/parallel.h"
#include "vigil/sim/simulator.h"

namespace vigil::cli {
namespace {

/// An outage: a gap between fused fixes longer than this (backend.outage_min_s's default).
constexpr double kOutageMinGapS = 2.0;

struct FlightResult {
  std::string scenario;
  std::uint64_t seed = 0;
  double distance_m = 0.0;
  double filter_e2d_m = 0.0, map_e2d_m = 0.0;
  double filter_ate_m = 0.0, map_ate_m = 0.0;        ///< RMS 3-D error over the nodes
  double filter_outage_m = 0.0, map_outage_m = 0.0;  ///< RMS 3-D error over the GPS outages
  double filter_wall_s = 0.0;
  BatchMapResult map;
};

Eigen::Vector3d Horizontal(const Eigen::Vector3d& e, const Eigen::Vector3d& g_N) {
  const Eigen::Vector3d u = g_N.normalized();
  return e - e.dot(u) * u;
}

/// The truth sample at t_ns (the simulator writes one per IMU sample, as the nodes are).
const TruthSample& TruthAt(const std::vector<TruthSample>& truth, TimeNs t_ns) {
  auto it = std::lower_bound(truth.begin(), truth.end(), t_ns,
                             [](const TruthSample& s, TimeNs t) { return s.t_ns < t; });
  if (it == truth.end()) --it;
  return *it;
}

FlightResult RunFlight(const Config& base, const std::string& scenario, std::uint64_t seed,
                       const BatchMapOptions& map_options, bool all_fixes, bool air_data) {
  Config config = base;
  config.sim.scenario = scenario;
  if (!air_data) {
    // The batch problem has no barometer, pitot or magnetometer factors: the filter beside it
    // fuses what it fuses.
    config.estimator.baro.enabled = false;
    config.estimator.airspeed.enabled = false;
    config.estimator.mag.enabled = false;
  }
  config.run.seed = seed;
  config.Validate();
  const std::vector<PoseSample> poses = LoadScenarioPoses(config);
  const Dataset data = Simulate(config.sim, seed, poses);
  const RunRecord rec = RunFilter(data, config);
  if (data.truth.empty()) throw InputError("bench optimum: the simulated flight has no truth");

  BatchMapInput in;
  in.imu = &data.imu;
  in.frames = &data.frames;
  in.initial = &rec.estimate;
  in.noise = config.estimator.imu_noise_from_dataset && data.imu_noise ? *data.imu_noise
                                                                       : config.estimator.imu_noise;
  in.g_N = data.g_N;
  in.camera = data.camera ? *data.camera : config.sim.camera_sim.camera;
  in.pixel_sigma_px = data.pixel_sigma_px;
  in.gps_lever_arm_B = config.estimator.gps.lever_arm_B;
  // The fixes the filter accepted (its χ² gate), or all of them (a re-acquisition, whose
  // returning fixes the filter alone may refuse: the flight has no attack).
  if (all_fixes) in.gps = data.gps;
  for (const UpdateReport& u : rec.updates) {
    if (all_fixes) break;
    if (u.kind != MeasurementKind::kGpsPosition || !u.accepted) continue;
    const auto it = std::find_if(data.gps.begin(), data.gps.end(),
                                 [&](const GpsFix& g) { return g.t_ns == u.t_ns; });
    if (it != data.gps.end()) in.gps.push_back(*it);
  }

  FlightResult r;
  r.scenario = scenario;
  r.seed = seed;
  r.filter_wall_s = rec.metrics.wall_s;
  r.map = SolveBatchMap(in, map_options);

  const std::vector<EstimateSample>& sol = r.map.solution;
  const std::vector<EstimateSample>& ini = r.map.initial;
  double se_f = 0.0, se_m = 0.0;
  OutageRms outage_f(kOutageMinGapS, sol.front().t_ns), outage_m(kOutageMinGapS, sol.front().t_ns);
  for (const GpsFix& g : in.gps) {
    if (g.t_ns < sol.front().t_ns) continue;
    outage_f.AddFix(g.t_ns);
    outage_m.AddFix(g.t_ns);
  }
  for (std::size_t i = 0; i < sol.size(); ++i) {
    const TruthSample& t = TruthAt(data.truth, sol[i].t_ns);
    se_f += (ini[i].p_NB - t.p_NB).squaredNorm();
    se_m += (sol[i].p_NB - t.p_NB).squaredNorm();
    outage_f.AddSample(sol[i].t_ns, (ini[i].p_NB - t.p_NB).squaredNorm());
    outage_m.AddSample(sol[i].t_ns, (sol[i].p_NB - t.p_NB).squaredNorm());
  }
  outage_f.Finish(sol.back().t_ns);
  outage_m.Finish(sol.back().t_ns);
  r.filter_outage_m = outage_f.outage_rms();
  r.map_outage_m = outage_m.outage_rms();
  r.filter_ate_m = std::sqrt(se_f / static_cast<double>(sol.size()));
  r.map_ate_m = std::sqrt(se_m / static_cast<double>(sol.size()));
  const TimeNs t_last = sol.back().t_ns;
  const TruthSample& t_end = TruthAt(data.truth, t_last);
  r.filter_e2d_m = Horizontal(ini.back().p_NB - t_end.p_NB, data.g_N).norm();
  r.map_e2d_m = Horizontal(sol.back().p_NB - t_end.p_NB, data.g_N).norm();
  for (std::size_t k = 1; k < data.truth.size() && data.truth[k].t_ns <= t_last; ++k) {
    r.distance_m += Horizontal(data.truth[k].p_NB - data.truth[k - 1].p_NB, data.g_N).norm();
  }
  return r;
}

double Mean(const std::vector<double>& x) {
  double s = 0.0;
  for (double v : x) s += v;
  return x.empty() ? std::numeric_limits<double>::quiet_NaN() : s / static_cast<double>(x.size());
}

/// A figure with `digits` decimals, or "n/a" (an outage RMS of a flight without an outage).
std::string Num(double x, int digits) {
  return std::isfinite(x) ? fmt::format("{:.{}f}", x, digits) : std::string("n/a");
}

double Max(const std::vector<double>& x) {
  return x.empty() ? std::numeric_limits<double>::quiet_NaN()
                   : *std::max_element(x.begin(), x.end());
}

std::vector<std::string> SplitList(const std::string& list) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start <= list.size()) {
    const std::size_t end = std::min(list.find(',', start), list.size());
    if (end > start) out.push_back(list.substr(start, end - start));
    start = end + 1;
  }
  return out;
}

}  // namespace

void RegisterBenchOptimum(CLI::App& app) {
  struct Args {
    ConfigArgs config;
    std::string scenarios = "straight_level,straight_descending,zigzag_level";
    int seeds = 20;
    int seed_start = 101;
    int jobs = 1;
    std::string out = "results/bench_optimum";
    BatchMapOptions map;
    std::string fixes = "accepted";
    bool air_data = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* bench = app.get_subcommand("bench");
  CLI::App* cmd = bench->add_subcommand(
      "optimum", "the filter's final drift beside the full-batch MAP estimate of the same flight");
  cmd->add_option("--scenarios", args->scenarios, "comma-separated scenarios");
  cmd->add_option("--seeds", args->seeds, "flights per scenario")->check(CLI::Range(1, 1000));
  cmd->add_option("--seed-start", args->seed_start, "first seed (tune on 1-100, report from 101)")
      ->check(CLI::Range(1, 1000000));
  cmd->add_option("--jobs", args->jobs, "parallel flights")->check(CLI::Range(1, 64));
  cmd->add_option("--out", args->out, "output folder");
  cmd->add_option("--bias-segment-s", args->map.bias_segment_s,
                  "batch problem: bias block length, s (0: one block)");
  cmd->add_option("--max-iterations", args->map.max_iterations, "batch problem: LM iterations")
      ->check(CLI::Range(1, 10000));
  cmd->add_option("--min-parallax-deg", args->map.min_parallax_deg,
                  "batch problem: landmarks whose rays span less are left out, deg");
  cmd->add_option("--min-observations", args->map.min_observations,
                  "batch problem: landmarks seen fewer times are left out")
      ->check(CLI::Range(2, 100000));
  cmd->add_option("--fixes", args->fixes,
                  "GPS fixes of the batch problem: accepted (those the filter fused) | all")
      ->check(CLI::IsMember({"accepted", "all"}));
  cmd->add_flag("--filter-air-data", args->air_data,
                "let the filter fuse baro, pitot and magnetometer (the batch problem does not)");
  AddConfigOptions(*cmd, args->config);
  cmd->callback([args] {
    std::filesystem::create_directories(args->out);
    const Config base = LoadResolvedConfig(args->config, {});
    const std::vector<std::string> scenarios = SplitList(args->scenarios);
    struct Job {
      std::string scenario;
      std::uint64_t seed;
    };
    std::vector<Job> jobs;
    for (const std::string& s : scenarios) {
      for (int k = 0; k < args->seeds; ++k) {
        jobs.push_back({s, static_cast<std::uint64_t>(args->seed_start + k)});
      }
    }
    std::vector<FlightResult> results(jobs.size());
    std::mutex print;
    std::size_t done = 0;
    ParallelForEach(args->jobs)(jobs.size(), [&](std::size_t j) {
      results[j] = RunFlight(base, jobs[j].scenario, jobs[j].seed, args->map, args->fixes == "all",
                             args->air_data);
      const FlightResult& r = results[j];
      const std::lock_guard<std::mutex> lock(print);
      ++done;
      fmt::print(stderr,
                 "[{}/{}] {} seed {}: final e2d filter {:.2f} m, MAP {:.2f} m; outage RMS filter "
                 "{} m, MAP {} m ({} iterations, {:.0f} s, {})\n",
                 done, jobs.size(), r.scenario, r.seed, r.filter_e2d_m, r.map_e2d_m,
                 Num(r.filter_outage_m, 2), Num(r.map_outage_m, 2), r.map.iterations, r.map.solve_s,
                 r.map.converged ? "converged" : "not converged");
    });

    nlohmann::json json;
    json["seed_start"] = args->seed_start;
    json["seeds"] = args->seeds;
    json["bias_segment_s"] = args->map.bias_segment_s;
    json["fixes"] = args->fixes;
    json["filter_air_data"] = args->air_data;
    std::string md = fmt::format(
        "# The filter beside the full-batch MAP estimate\n\n"
        "Seeds {}–{}. Final horizontal error at the last node as % of the distance flown; ATE over "
        "the nodes (camera frames and GPS fixes). Ratio: filter / MAP, per flight.\n\n"
        "| scenario | flights | filter drift % mean / median / max | MAP drift % mean / median / "
        "max "
        "| ratio mean (min–max) | ratio of means | ATE m filter / MAP | outage RMS m filter / MAP "
        "| "
        "MAP solve s mean / max | converged |\n|---|---|---|---|---|---|---|---|---|---|\n",
        args->seed_start, args->seed_start + args->seeds - 1);
    for (const std::string& s : scenarios) {
      std::vector<double> df, dm, ratio, af, am, of, om, solve;
      int converged = 0;
      nlohmann::json flights = nlohmann::json::array();
      for (const FlightResult& r : results) {
        if (r.scenario != s) continue;
        df.push_back(100.0 * r.filter_e2d_m / r.distance_m);
        dm.push_back(100.0 * r.map_e2d_m / r.distance_m);
        ratio.push_back(r.filter_e2d_m / r.map_e2d_m);
        af.push_back(r.filter_ate_m);
        am.push_back(r.map_ate_m);
        of.push_back(r.filter_outage_m);
        om.push_back(r.map_outage_m);
        solve.push_back(r.map.solve_s);
        converged += r.map.converged ? 1 : 0;
        flights.push_back({{"seed", r.seed},
                           {"distance_m", r.distance_m},
                           {"filter_e2d_final_m", r.filter_e2d_m},
                           {"map_e2d_final_m", r.map_e2d_m},
                           {"filter_ate_m", r.filter_ate_m},
                           {"map_ate_m", r.map_ate_m},
                           {"filter_outage_rms_m", r.filter_outage_m},
                           {"map_outage_rms_m", r.map_outage_m},
                           {"nodes", r.map.solution.size()},
                           {"landmarks", r.map.landmarks},
                           {"landmarks_dropped", r.map.landmarks_dropped},
                           {"camera_observations", r.map.camera_observations},
                           {"observations_dropped", r.map.observations_dropped},
                           {"gps_fixes", r.map.gps_fixes},
                           {"snapped", r.map.snapped},
                           {"initial_cost", r.map.initial_cost},
                           {"final_cost", r.map.final_cost},
                           {"residuals", r.map.residuals},
                           {"parameters", r.map.parameters},
                           {"iterations", r.map.iterations},
                           {"converged", r.map.converged},
                           {"solve_s", r.map.solve_s},
                           {"termination", r.map.termination}});
      }
      if (df.empty()) continue;
      const auto mean = [](const std::vector<double>& x) { return Mean(x); };
      md += fmt::format(
          "| {} | {} | {:.3f} / {:.3f} / {:.3f} | {:.3f} / {:.3f} / {:.3f} | {:.2f} "
          "({:.2f}–{:.2f}) "
          "| {:.2f} | {:.2f} / {:.2f} | {} / {} | {:.0f} / {:.0f} | {} of {} |\n",
          s, df.size(), mean(df), Median(df), Max(df), mean(dm), Median(dm), Max(dm), mean(ratio),
          *std::min_element(ratio.begin(), ratio.end()),
          *std::max_element(ratio.begin(), ratio.end()), mean(df) / mean(dm), mean(af), mean(am),
          Num(mean(of), 2), Num(mean(om), 2), mean(solve), Max(solve), converged, df.size());
      json["scenarios"][s] = {{"filter_drift_pct_mean", mean(df)},
                              {"map_drift_pct_mean", mean(dm)},
                              {"ratio_mean", mean(ratio)},
                              {"ratio_of_means", mean(df) / mean(dm)},
                              {"filter_outage_rms_m_mean", mean(of)},
                              {"map_outage_rms_m_mean", mean(om)},
                              {"flights", flights}};
    }
    std::ofstream(args->out + "/optimum.md") << md;
    std::ofstream(args->out + "/optimum.json") << json.dump(2) << "\n";
    fmt::print("{}", md);
  });
}

}  // namespace vigil::cli
