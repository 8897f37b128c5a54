// Statistical test of the GPS-aided ESKF on the simulator (style.md §5 (c)): with GPS for the
// whole flight, the 20-seed Monte Carlo position and attitude NEES stay inside the 95 % χ²
// bounds, and the bias estimates converge to the truth within 3σ.
#include <gtest/gtest.h>

#include <cmath>

#include "vigil/pipeline/monte_carlo.h"

namespace vigil {
namespace {

constexpr int kSeeds = 20;

class GpsAidedConsistency : public ::testing::TestWithParam<std::string> {};

TEST_P(GpsAidedConsistency, MonteCarloNeesInsideBoundsAndBiasesConverge) {
  McCase mc;
  mc.name = GetParam() + " / gps";
  mc.config.sim.scenario = GetParam();
  mc.config.sim.gps.available_until_s = -1.0;  // GPS for the whole flight
  mc.config.run.perturb_initial_state = true;  // initial errors drawn from P0
  std::vector<std::uint64_t> seeds;
  for (int k = 1; k <= kSeeds; ++k) seeds.push_back(static_cast<std::uint64_t>(k));
  const McCaseResult r = RunMonteCarloCase(mc, seeds, 2);

  // Average NEES over the run of the per-epoch Monte Carlo means, against the bounds of a mean of
  // 20 χ²(3) draws (conservative for a time average of correlated epochs), and the share of
  // epochs inside the per-epoch bounds (≈ 95 % for a consistent filter).
  EXPECT_GT(r.nees.grand_mean_pos, r.nees.lower);
  EXPECT_LT(r.nees.grand_mean_pos, r.nees.upper);
  EXPECT_GT(r.nees.grand_mean_att, r.nees.lower);
  EXPECT_LT(r.nees.grand_mean_att, r.nees.upper);
  EXPECT_GT(r.nees.fraction_pos_inside, 0.85);
  EXPECT_GT(r.nees.fraction_att_inside, 0.85);
  RecordProperty("mc_nees_pos", std::to_string(r.nees.grand_mean_pos));
  RecordProperty("mc_nees_att", std::to_string(r.nees.grand_mean_att));

  // Final bias errors within 3σ: 20 seeds × 6 axes; a consistent filter exceeds 3σ with
  // probability 0.27 % per axis, so more than 2 of 120 would be a failure (P < 0.5 %).
  int outside = 0;
  for (const RunRecord& run : r.runs) {
    const EstimateSample& e = run.estimate.back();
    const TruthSample& t = run.truth.back();
    for (int i = 0; i < 3; ++i) {
      if (std::abs(e.beta_a[i] - t.beta_a[i]) > 3.0 * e.sigma_beta_a[i]) ++outside;
      if (std::abs(e.beta_w[i] - t.beta_w[i]) > 3.0 * e.sigma_beta_w[i]) ++outside;
    }
  }
  EXPECT_LE(outside, 2) << "bias components outside 3σ at the end of the flight";
}

INSTANTIATE_TEST_SUITE_P(PaperFlights, GpsAidedConsistency,
                         ::testing::Values("straight_level", "straight_descending",
                                           "zigzag_level"));

}  // namespace
}  // namespace vigil
