// Noise-free IMU synthesised from each scenario and integrated by the filter's nominal
// propagation reproduces the truth (issue: < 1 m over the 3 km flights; math.md §2.3 unit test).
#include <gtest/gtest.h>

#include "vigil/estimator/estimator.h"
#include "vigil/sim/simulator.h"

namespace vigil {
namespace {

class NoiseFreeIntegration : public ::testing::TestWithParam<std::string> {};

TEST_P(NoiseFreeIntegration, ReproducesTruthToBelowOneMetre) {
  SimOptions sim;
  sim.scenario = GetParam();
  sim.imu.noise = ImuNoise{0.0, 0.0, 0.0, 0.0};
  sim.imu.initial_beta_a.setZero();
  sim.imu.initial_beta_w.setZero();
  const Dataset data = Simulate(sim, 1);
  ASSERT_EQ(data.imu.size(), data.truth.size());

  const TruthSample& t0 = data.truth.front();
  NominalState x0;
  x0.t_ns = t0.t_ns;
  x0.p_NB = t0.p_NB;
  x0.q_BN = t0.q_BN;
  x0.v_B = t0.q_BN.toRotationMatrix() * t0.v_N;
  EstimatorOptions options;
  options.g_N = sim.g_N;
  Estimator est(options, ImuNoise{}, x0);
  double max_err = 0.0;
  for (std::size_t k = 0; k < data.imu.size(); ++k) {
    est.Propagate(data.imu[k]);
    ASSERT_EQ(est.state().t_ns, data.truth[k].t_ns);
    max_err = std::max(max_err, (est.state().p_NB - data.truth[k].p_NB).norm());
  }
  double distance = 0.0;
  for (std::size_t k = 1; k < data.truth.size(); ++k) {
    distance += (data.truth[k].p_NB - data.truth[k - 1].p_NB).head<2>().norm();
  }
  EXPECT_NEAR(distance, 3000.0, 30.0);
  EXPECT_LT(max_err, 1.0) << GetParam() << ": max position error over the flight";
  RecordProperty("max_position_error_m", std::to_string(max_err));
}

INSTANTIATE_TEST_SUITE_P(PaperFlights, NoiseFreeIntegration,
                         ::testing::Values("straight_level", "straight_descending",
                                           "zigzag_level"));

}  // namespace
}  // namespace vigil
