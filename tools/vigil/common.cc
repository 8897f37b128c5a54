#include "common.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fmt/format.h>
#include <unistd.h>

#include "vigil/core/error.h"
#include "vigil/io/config_yaml.h"
#include "vigil/io/geodetic_gps_csv.h"
#include "vigil/io/trajectory_io.h"
#include "vigil/map/terrain_grid.h"
#include "vigil/render/ground_texture.h"

namespace vigil::cli {

void AddConfigOptions(CLI::App& cmd, ConfigArgs& args) {
  cmd.add_option("--config", args.files, "YAML config file(s), applied in order over the defaults")
      ->check(CLI::ExistingFile);
  cmd.add_option("--set", args.sets, "override one key, e.g. --set estimator.initial.p_m=0.2");
}

namespace {

/// The texture folder looked for from the source tree too (FindTextureDir); when `auto` finds
/// no orthophoto and the run renders, vigil says so.
void ResolveTextureDir(Config& config) {
  GroundTextureOptions& t = config.images.render.texture;
#ifdef VIGIL_SOURCE_DIR
  t.texture_dir = FindTextureDir(t.texture_dir, VIGIL_SOURCE_DIR);
#endif
  const bool renders = config.images.source == ImageSource::kRender || config.map.enabled;
  if (renders && t.texture == TextureSource::kAuto && !HasOrthophoto(t.texture_dir)) {
    std::error_code ec;
    std::fprintf(stderr,
                 "vigil: note: no orthophoto in images.render.texture.texture_dir '%s' (from %s "
                 "or the source tree): the images are rendered on the procedural texture\n",
                 t.texture_dir.c_str(), std::filesystem::current_path(ec).string().c_str());
  }
}

}  // namespace

Config LoadResolvedConfig(const ConfigArgs& args, const std::vector<std::string>& extra_sets) {
  std::vector<std::string> sets = args.sets;
  sets.insert(sets.end(), extra_sets.begin(), extra_sets.end());
  Config config = LoadConfig(args.files, sets);
  ResolveTextureDir(config);
#ifdef VIGIL_SOURCE_DIR
  LoadTerrain(config, VIGIL_SOURCE_DIR);
#else
  LoadTerrain(config);
#endif
  return config;
}

Config LoadScenarioConfig(const ConfigArgs& args, const std::string& scenario,
                          const std::optional<std::uint64_t>& seed, const ScenarioPreset** preset) {
  const ScenarioPreset* found = scenario.empty() ? nullptr : FindScenarioPreset(scenario);
  if (preset) *preset = found;
  ConfigArgs with_preset = args;
  std::vector<std::string> extra;
  if (found) {
    with_preset.sets.insert(with_preset.sets.begin(), found->sets.begin(), found->sets.end());
    extra.push_back("sim.scenario=" + found->base_scenario);
  } else if (!scenario.empty()) {
    extra.push_back("sim.scenario=" + scenario);
  }
  if (seed) extra.push_back("run.seed=" + std::to_string(*seed));
  return LoadResolvedConfig(with_preset, extra);
}

std::vector<PoseSample> LoadScenarioPoses(const Config& config) {
  if (config.sim.scenario != "from_file") return {};
  if (config.sim.trajectory.file.empty()) {
    throw InputError(
        "sim.trajectory.file: the from_file scenario needs a trajectory file "
        "(TUM or EuRoC ground-truth CSV)");
  }
  try {
    return ReadPoseFile(config.sim.trajectory.file, config.sim.trajectory.file_format);
  } catch (const InputError& e) {
    throw InputError(std::string("sim.trajectory.file: ") + e.what());
  }
}

std::optional<GeodeticGpsLog> LoadScenarioGps(const Config& config) {
  if (config.sim.gps.file.empty()) return std::nullopt;
  return ReadSimGpsFile(config.sim.gps);
}

ProgressFn TerminalProgress(const std::string& what) {
  if (!isatty(STDERR_FILENO)) return {};
  return [what](double fraction) {
    const int width = 30;
    const int filled = static_cast<int>(std::lround(fraction * width));
    std::fprintf(stderr, "\r%s [%s%s] %3d%%", what.c_str(), std::string(filled, '#').c_str(),
                 std::string(width - filled, ' ').c_str(),
                 static_cast<int>(std::lround(100 * fraction)));
    if (fraction >= 1.0) std::fprintf(stderr, "\r%s\r", std::string(what.size() + 40, ' ').c_str());
    std::fflush(stderr);
  };
}

namespace {
std::string Fmt(double v, const char* spec = "{:.3f}") {
  return std::isfinite(v) ? fmt::format(fmt::runtime(spec), v) : std::string("n/a");
}
}  // namespace

std::string MetricsTable(const Metrics& m) {
  std::string s;
  s += fmt::format("  {:<28}{:>12}\n", "flight", Fmt(m.flight_s, "{:.1f} s"));
  s += fmt::format("  {:<28}{:>12}\n", "distance", Fmt(m.distance_m, "{:.0f} m"));
  s += fmt::format("  {:<28}{:>12}\n", "drift (final)", Fmt(m.drift_pct_final, "{:.3f} %"));
  s += fmt::format("  {:<28}{:>12}\n", "drift (from GPS loss)",
                   Fmt(m.drift_pct_from_gps_loss, "{:.3f} %"));
  s += fmt::format("  {:<28}{:>12}\n", "e2d final / max",
                   Fmt(m.e2d_final_m, "{:.1f}") + " / " + Fmt(m.e2d_max_m, "{:.1f} m"));
  s += fmt::format("  {:<28}{:>12}\n", "ATE", Fmt(m.ate_m, "{:.2f} m"));
  if (m.backend == "pose_graph") {
    s += fmt::format("  {:<28}{:>12}\n", "ATE back end / filter",
                     Fmt(m.backend_ate_m, "{:.2f}") + " / " + Fmt(m.filter_ate_m, "{:.2f} m"));
    if (std::isfinite(m.filter_ate_outage_m)) {
      s += fmt::format(
          "  {:<28}{:>12}\n", "ATE outages b.end / filter",
          Fmt(m.backend_ate_outage_m, "{:.2f}") + " / " + Fmt(m.filter_ate_outage_m, "{:.2f} m"));
    }
    s += fmt::format("  {:<28}{:>12}\n", "live step max / resets",
                     Fmt(m.live_step_max_m, "{:.2f} m") + fmt::format(" / {}", m.backend_resets));
  }
  s += fmt::format("  {:<28}{:>12}\n", "NEES pos / att (3 dof)",
                   Fmt(m.nees_pos_mean, "{:.2f}") + " / " + Fmt(m.nees_att_mean, "{:.2f}"));
  s += fmt::format("  {:<28}{:>12}\n", "GPS fixes used / rejected",
                   fmt::format("{} / {}", m.gps_fixes_accepted, m.gps_fixes_rejected));
  if (std::isfinite(m.e2d_max_during_attack_m)) {
    s += fmt::format("  {:<28}{:>12}\n", "GPS attack detected / delay",
                     std::string(m.gps_attack_detected ? "yes" : "no") + " / " +
                         Fmt(m.gps_detect_delay_s, "{:.1f} s"));
    s += fmt::format("  {:<28}{:>12}\n", "e2d max during attack",
                     Fmt(m.e2d_max_during_attack_m, "{:.1f} m"));
  }
  s += fmt::format("  {:<28}{:>12}\n", "GPS integrity false alarms",
                   fmt::format("{}", m.gps_false_alarms));
  // Two decimals near real time (a live run is about 1x, and "{:.0f}" printed it as 0x or 1x).
  s += fmt::format("  {:<28}{:>12}\n", "real-time factor",
                   Fmt(m.realtime_factor, m.realtime_factor < 10.0 ? "{:.2f}x" : "{:.0f}x"));
  return s;
}

}  // namespace vigil::cli
