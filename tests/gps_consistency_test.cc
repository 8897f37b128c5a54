// Statistical test of the GPS-aided ESKF on the simulator (style.md §5 (c)): with GPS for the
// whole flight, the time-averaged position and attitude NEES of evaluation seeds 101..120 pass
// the Monte Carlo test of tests/nees_test_util.h (bounds for the average's actual variance,
// docs/statistics.md), and the bias estimates converge to the truth within 3σ.
#include <gtest/gtest.h>

#include <cmath>

#include "nees_test_util.h"
#include "vigil/core/chi2.h"
#include "vigil/pipeline/monte_carlo.h"
#include "vigil/runtime/parallel.h"

namespace vigil {
namespace {

constexpr int kSeeds = 20;

McCaseResult GpsWholeFlight(const std::string& scenario) {
  McCase mc;
  mc.name = scenario + " / gps";
  mc.config.sim.scenario = scenario;
  mc.config.sim.gps.available_until_s = -1.0;  // GPS for the whole flight
  mc.config.run.init_source = RunInitSource::kTruth;
  mc.config.run.perturb_initial_state = true;  // initial errors drawn from P0 around the truth
  // The GPS-aided ESKF alone: no camera (the visual mode has its own test), no air data and no
  // magnetometer (pipeline/air_data_run_test.cc has theirs).
  mc.config.sim.camera_sim.enabled = false;
  mc.config.estimator.visual.mode = VisualMode::kNone;
  mc.config.estimator.baro.enabled = false;
  mc.config.estimator.airspeed.enabled = false;
  mc.config.estimator.mag.enabled = false;
  return RunMonteCarloCase(mc, test::Seeds(101, kSeeds), ParallelForEach(2));
}

// Each seed's time average of the NEES over the flight, tested across seeds. The per-epoch
// share inside the per-epoch 95 % bounds is recorded, not asserted: the epochs of a run are
// strongly correlated, so that share has no usable distribution (docs/statistics.md).
void ExpectInside(const McCaseResult& r, bool attitude) {
  std::vector<double> per_run;
  for (const RunRecord& run : r.runs) {
    per_run.push_back(attitude ? run.metrics.nees_att_mean : run.metrics.nees_pos_mean);
  }
  const test::TimeAverageNeesTest t = test::TestTimeAverageNees(per_run, 3.0);
  EXPECT_TRUE(t.pass()) << (attitude ? "attitude" : "position") << " NEES: " << t.Describe();
  ::testing::Test::RecordProperty(attitude ? "nees_att" : "nees_pos", t.Describe());
  ::testing::Test::RecordProperty(
      attitude ? "epochs_att_inside" : "epochs_pos_inside",
      std::to_string(attitude ? r.nees.fraction_att_inside : r.nees.fraction_pos_inside));
}

class GpsAidedConsistency : public ::testing::TestWithParam<std::string> {};

TEST_P(GpsAidedConsistency, MonteCarloPositionNeesInsideBounds) {
  const McCaseResult r = GpsWholeFlight(GetParam());
  ExpectInside(r, /*attitude=*/false);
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
  ExpectInside(r, /*attitude=*/true);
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

// run.perturb_initial_state draws the start's errors from the P0 the filter is given. With a
// large attitude σ (4°) the draw must keep the velocity error in the frame the covariance states
// it (world): a draw on v_B under the turned attitude added δθ × v, 1.7 m/s at 25 m/s against a
// stated σ of 0.3 m/s. The first error sample of 20 seeds, summed, is χ² with 60 dof per block.
TEST(PerturbedStart, InitialErrorsFollowTheStatedCovariance) {
  McCase mc;
  mc.name = "straight_level / perturbed start";
  mc.config.sim.scenario = "straight_level";
  mc.config.sim.trajectory.duration_s = 2.0;
  mc.config.sim.gps.available_until_s = -1.0;
  mc.config.run.init_source = RunInitSource::kTruth;
  mc.config.run.perturb_initial_state = true;
  mc.config.estimator.initial.theta_deg = 4.0;
  mc.config.estimator.initial.v_mps = 0.3;
  mc.config.estimator.initial.p_m = 0.3;
  mc.config.sim.camera_sim.enabled = false;
  mc.config.estimator.visual.mode = VisualMode::kNone;
  const McCaseResult r = RunMonteCarloCase(mc, test::Seeds(101, kSeeds), ParallelForEach(2));
  double sum_v = 0.0, sum_att = 0.0;
  int n = 0;
  for (const RunRecord& run : r.runs) {
    ASSERT_FALSE(run.errors.empty());
    const ErrorSample& e = run.errors.front();
    sum_v += e.err_v_N.cwiseQuotient(e.sigma_v_N).squaredNorm();
    sum_att += e.err_theta_B.cwiseQuotient(e.sigma_theta_B).squaredNorm();
    ++n;
  }
  const double dof = 3.0 * n;
  const double lo = ChiSquareQuantile(0.001, dof), hi = ChiSquareQuantile(0.999, dof);
  EXPECT_GT(sum_v, lo);
  EXPECT_LT(sum_v, hi) << "velocity errors at the start: Σ (e/σ)² over " << n << " seeds";
  EXPECT_GT(sum_att, lo);
  EXPECT_LT(sum_att, hi) << "attitude errors at the start: Σ (e/σ)² over " << n << " seeds";
}

}  // namespace
}  // namespace vigil
