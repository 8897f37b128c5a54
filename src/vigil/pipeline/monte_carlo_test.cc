#include "vigil/pipeline/monte_carlo.h"

#include <gtest/gtest.h>

#include "vigil/core/error_test_util.h"

namespace vigil {
namespace {

// A Monte Carlo table of hundreds of runs that stops on one failing run must say which one
// failed, or it cannot be flown again on its own (a restore crash on seed 103 of the attack
// table surfaced as a bare "AugmentLandmark: ..." message).
TEST(MonteCarlo, AFailingRunNamesItsCaseAndSeed) {
  McCase mc{"from a file / msckf", "msckf", Config{}, {}};
  mc.config.sim.scenario = "from_file";  // with no poses: refused by the simulator
  const std::string message = test::MessageOf([&] { RunMonteCarloCase(mc, {101, 7}); });
  EXPECT_NE(message.find("from a file / msckf, seed "), std::string::npos) << message;
}

}  // namespace
}  // namespace vigil
