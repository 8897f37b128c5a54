// The back end over a synthetic keyframe chain that drifts through a GPS outage and is pulled
// back by the fixes that return: the written trajectory is corrected through the outage, the live
// output moves to the correction at a bounded rate with one reset, and the window stays bounded.
#include "vigil/backend/backend.h"

#include <gtest/gtest.h>

#include <cmath>

#include "vigil/backend/backend_test_util.h"
#include "vigil/core/random.h"
#include "vigil/core/so3.h"

namespace vigil {
namespace {

using test::Flown;
using test::Fly;
using test::kKeyframeS;

TEST(Backend, CorrectsTheTrajectoryThroughAnOutage) {
  BackendOptions o;
  for (const std::uint64_t seed : {101, 102, 103}) {
    Backend be(o);
    const Flown f = Fly(be, seed);
    EXPECT_EQ(f.written_all.size(), f.estimates);
    EXPECT_TRUE(f.in_order);
    // The heading drift is undone entirely; what is left is the random walk's bridge.
    EXPECT_LT(f.written_rms_outage, 0.3 * f.filter_rms_outage)
        << "seed " << seed << ": written " << f.written_rms_outage << " m, filter "
        << f.filter_rms_outage << " m";
    // The live output never jumps: at most max_correction_mps × 10 ms beyond its own motion.
    EXPECT_LE(f.max_live_step_m, o.max_correction_mps * 0.01 + 1e-6);
    EXPECT_EQ(f.resets, 1u);
    EXPECT_LT(f.correction_left_end_m, 1e-6);  // it has arrived by the end
  }
}

TEST(Backend, WindowIsBounded) {
  BackendOptions o;
  o.window_keyframes = 40;
  Backend be(o);
  const Flown f = Fly(be, 104);
  EXPECT_LE(f.window_max, 41);  // one more between a link and the step that marginalises
  // The IMU samples since the last link's end: a link ends at the keyframe before the newest,
  // so at most two keyframe intervals of samples (100 Hz), in a poses-only graph too.
  EXPECT_LE(f.imu_held_max, static_cast<std::size_t>(2 * kKeyframeS / 0.01) + 2);
  EXPECT_GT(f.written_before_end, f.estimates / 2);  // written as keyframes leave, not at the end
  EXPECT_EQ(f.written_all.size(), f.estimates);
  EXPECT_TRUE(f.in_order);
}

TEST(Backend, RefusesBadOptions) {
  BackendOptions o;
  o.window_keyframes = 1;
  EXPECT_THROW(Backend{o}, InputError);
  o = BackendOptions{};
  o.max_correction_mps = 0.0;
  EXPECT_THROW(Backend{o}, InputError);
}

}  // namespace
}  // namespace vigil
