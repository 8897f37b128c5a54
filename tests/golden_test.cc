// Golden regression: seed-fixed figures of the default filter compared with stored values
// (tests/golden/golden.txt) within a tight tolerance, so that any behaviour change shows here and
// the stored values are updated on purpose: scripts/update-golden.sh rewrites the file
// (VIGIL_UPDATE_GOLDEN=1) and `git diff tests/golden` shows what moved. Seed 101 (an evaluation
// seed) of each paper flight with the default MSCKF, and the detection delay of the ramp attack
// (config/attacks/ramp.yaml) on straight_level. The accuracy bounds themselves are tested in
// visual_flight_test.cc; this file only pins the numbers.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "vigil/io/config_yaml.h"
#include "vigil/pipeline/run.h"

namespace vigil {
namespace {

constexpr std::uint64_t kSeed = 101;
// Runs are bit-for-bit reproducible on one compiler; 1e-6 relative leaves room for another libm
// or FMA contraction, and is far below any behaviour change worth seeing.
constexpr double kRelTol = 1e-6;
constexpr double kAbsTol = 1e-9;

std::string GoldenPath() { return std::string(VIGIL_SOURCE_DIR) + "/tests/golden/golden.txt"; }

std::map<std::string, double> ReadGolden() {
  std::map<std::string, double> out;
  std::ifstream in(GoldenPath());
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream is(line);
    std::string key, value;
    is >> key >> value;
    out[key] = value == "nan" ? std::nan("") : std::stod(value);
  }
  return out;
}

/// The figures, by stable key (flight.figure).
std::map<std::string, double> ComputeFigures() {
  std::map<std::string, double> f;
  for (const char* scenario : {"straight_level", "straight_descending", "zigzag_level"}) {
    Config config;
    config.sim.scenario = scenario;
    const RunRecord run = RunScenario(config, kSeed);
    const std::string k = std::string(scenario) + ".";
    f[k + "drift_pct_final"] = run.metrics.drift_pct_final;
    f[k + "e3d_final_m"] = run.metrics.e3d_final_m;
    f[k + "nees_pos_mean_after_gps_loss"] = run.metrics.nees_pos_mean_after_gps_loss;
    f[k + "nees_att_mean_after_gps_loss"] = run.metrics.nees_att_mean_after_gps_loss;
    f[k + "visual_features_used"] = run.metrics.visual_features_used;
  }
  // The default filter with its camera: the integrity monitor needs the visual reference.
  Config ramp = LoadConfig({std::string(VIGIL_SOURCE_DIR) + "/config/attacks/ramp.yaml"},
                           {"sim.scenario=straight_level"});
  const RunRecord run = RunScenario(ramp, kSeed);
  f["ramp_attack.gps_attack_detected"] = run.metrics.gps_attack_detected;
  f["ramp_attack.gps_detect_delay_s"] = run.metrics.gps_detect_delay_s;
  f["ramp_attack.gps_false_alarms"] = run.metrics.gps_false_alarms;
  return f;
}

void WriteGolden(const std::map<std::string, double>& figures) {
  std::ofstream out(GoldenPath());
  out << "# Golden figures (tests/golden_test.cc), seed " << kSeed
      << ". Regenerate on purpose: scripts/update-golden.sh\n";
  out.precision(17);
  for (const auto& [key, value] : figures) out << key << " " << value << "\n";
}

TEST(Golden, SeedFixedFiguresMatchTheStoredValues) {
  const std::map<std::string, double> figures = ComputeFigures();
  const char* update = std::getenv("VIGIL_UPDATE_GOLDEN");
  if (update != nullptr && std::string(update) == "1") {
    WriteGolden(figures);
    GTEST_SKIP() << "rewrote " << GoldenPath();
  }
  const std::map<std::string, double> golden = ReadGolden();
  ASSERT_FALSE(golden.empty()) << GoldenPath() << " missing: run scripts/update-golden.sh";
  for (const auto& [key, value] : figures) {
    const auto it = golden.find(key);
    if (it == golden.end()) {
      ADD_FAILURE() << key << " has no stored value (run scripts/update-golden.sh)";
      continue;
    }
    const double stored = it->second;
    if (std::isnan(stored) || std::isnan(value)) {
      EXPECT_EQ(std::isnan(stored), std::isnan(value)) << key << ": " << value << " vs " << stored;
      continue;
    }
    EXPECT_NEAR(value, stored, kAbsTol + kRelTol * std::abs(stored))
        << key << " moved (stored " << stored << "); if on purpose: scripts/update-golden.sh";
  }
  for (const auto& [key, stored] : golden) {
    EXPECT_TRUE(figures.count(key)) << key << " is stored but no longer computed";
  }
}

}  // namespace
}  // namespace vigil
