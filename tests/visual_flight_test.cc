// End-to-end guards of accuracy and consistency of the default filter (MSCKF): each paper flight
// with GPS for 30 s, then camera and IMU only, must stay below the paper's drift figure
// (scenarios.md §4 "must"), and the Monte Carlo NEES after GPS loss must sit inside its 95 %
// χ² bounds.
#include <gtest/gtest.h>

#include "vigil/pipeline/monte_carlo.h"

namespace vigil {
namespace {

struct FlightCase {
  const char* scenario;
  double must_drift_pct;
};

class MsckfFlight : public ::testing::TestWithParam<FlightCase> {};

TEST_P(MsckfFlight, FinalDriftBelowThePapersFigure) {
  Config config;
  config.sim.scenario = GetParam().scenario;
  const RunRecord run = RunScenario(config, 1);
  EXPECT_LT(run.metrics.drift_pct_final, GetParam().must_drift_pct) << GetParam().scenario;
  EXPECT_GT(run.metrics.visual_features_used, 100);
  RecordProperty("drift_pct_final", std::to_string(run.metrics.drift_pct_final));
}

INSTANTIATE_TEST_SUITE_P(PaperFlights, MsckfFlight,
                         ::testing::Values(FlightCase{"straight_level", 1.0},
                                           FlightCase{"straight_descending", 1.5},
                                           FlightCase{"zigzag_level", 2.5}));

class MsckfConsistency : public ::testing::TestWithParam<std::string> {};

TEST_P(MsckfConsistency, MonteCarloNeesAfterGpsLossInsideBounds) {
  constexpr int kSeeds = 10;
  McCase mc;
  mc.name = GetParam() + " / msckf";
  mc.config.sim.scenario = GetParam();
  mc.config.run.init_source = "truth";
  mc.config.run.perturb_initial_state = true;
  std::vector<std::uint64_t> seeds;
  for (int k = 1; k <= kSeeds; ++k) seeds.push_back(static_cast<std::uint64_t>(k));
  const McCaseResult r = RunMonteCarloCase(mc, seeds, 2);
  // Per-epoch Monte Carlo means over the GPS-denied part, averaged over time, against the
  // bounds of a mean of 10 χ²(3) draws (conservative for a time average).
  double pos = 0.0, att = 0.0;
  int n = 0;
  const double t_loss = r.runs.front().metrics.gps_loss_t_s;
  for (std::size_t k = 0; k < r.nees.t_s.size(); ++k) {
    if (r.nees.t_s[k] <= t_loss || !std::isfinite(r.nees.nees_pos_mean[k])) continue;
    pos += r.nees.nees_pos_mean[k];
    att += r.nees.nees_att_mean[k];
    ++n;
  }
  ASSERT_GT(n, 100);
  pos /= n;
  att /= n;
  EXPECT_GT(pos, r.nees.lower);
  EXPECT_LT(pos, r.nees.upper);
  EXPECT_GT(att, r.nees.lower);
  EXPECT_LT(att, r.nees.upper);
  RecordProperty("nees_pos_after_loss", std::to_string(pos));
  RecordProperty("nees_att_after_loss", std::to_string(att));
}

INSTANTIATE_TEST_SUITE_P(PaperFlights, MsckfConsistency,
                         ::testing::Values("straight_level", "zigzag_level"));

}  // namespace
}  // namespace vigil
