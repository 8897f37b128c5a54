// Statistical test of the GPS-aided ESKF on the simulator (style.md §5 (c)): with GPS for the
// whole flight, the 20-seed Monte Carlo position and attitude NEES stay inside the 95 % χ²
// bounds, and the bias estimates converge to the truth within 3σ.
#include <gtest/gtest.h>

#include <cmath>

#include "vigil/pipeline/monte_carlo.h"

namespace vigil {
namespace {

constexpr int kSeeds = 20;

McCaseResult GpsWholeFlight(const std::string& scenario) {
  McCase mc;
  mc.name = scenario + " / gps";
  mc.config.sim.scenario = scenario;
  mc.config.sim.gps.available_until_s = -1.0;  // GPS for the whole flight
  mc.config.run.init_source = "truth";
  mc.config.run.perturb_initial_state = true;  // initial errors drawn from P0 around the truth
  // The GPS-aided ESKF alone: no camera (the visual mode has its own test).
  mc.config.sim.camera_sim.enabled = false;
  mc.config.estimator.visual.mode = "none";
  std::vector<std::uint64_t> seeds;
  for (int k = 1; k <= kSeeds; ++k) seeds.push_back(static_cast<std::uint64_t>(k));
  return RunMonteCarloCase(mc, seeds, 2);
}

// The average over the run of the per-epoch Monte Carlo means is checked against the bounds of a
// mean of 20 χ²(3) draws (conservative for a time average of correlated epochs), and the share of
// epochs inside the per-epoch bounds must be near the 95 % a consistent filter gives.
void ExpectInside(const McNees& n, bool attitude) {
  const double mean = attitude ? n.grand_mean_att : n.grand_mean_pos;
  const double inside = attitude ? n.fraction_att_inside : n.fraction_pos_inside;
  EXPECT_GT(mean, n.lower) << (attitude ? "attitude" : "position");
  EXPECT_LT(mean, n.upper) << (attitude ? "attitude" : "position");
  EXPECT_GT(inside, 0.85) << (attitude ? "attitude" : "position");
}

class GpsAidedConsistency : public ::testing::TestWithParam<std::string> {};

TEST_P(GpsAidedConsistency, MonteCarloPositionNeesInsideBounds) {
  const McCaseResult r = GpsWholeFlight(GetParam());
  ExpectInside(r.nees, /*attitude=*/false);
  RecordProperty("mc_nees_pos", std::to_string(r.nees.grand_mean_pos));
  RecordProperty("mc_nees_att", std::to_string(r.nees.grand_mean_att));
}

INSTANTIATE_TEST_SUITE_P(PaperFlights, GpsAidedConsistency,
                         ::testing::Values("straight_level", "straight_descending",
                                           "zigzag_level"));

// Attitude and biases are observable from GPS only when the flight accelerates horizontally: on
// the zig-zag. On the straight flights yaw and the gyro bias about the (nearly vertical) body z
// axis are unobservable with GPS alone (docs/estimator.md); there the attitude NEES is measured
// by `vigil bench`, not asserted.
TEST(GpsAidedConsistency, ZigzagAttitudeNeesInsideBoundsAndBiasesConvergeWithin3Sigma) {
  const McCaseResult r = GpsWholeFlight("zigzag_level");
  ExpectInside(r.nees, /*attitude=*/true);
  // 20 seeds × 6 axes; a consistent filter exceeds 3σ with probability 0.27 % per axis, so more
  // than 2 of 120 would be a failure (P < 0.5 %).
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

}  // namespace
}  // namespace vigil
