// The back end on a thread of its own (AsyncSmoother): no call of the run loop waits for a solve,
// the inner smoother gets every call in its order, and what it throws reaches the caller.
#include "vigil/runtime/async_smoother.h"

#include <gtest/gtest.h>

#include <chrono>
#include <future>
#include <string>
#include <vector>

#include "vigil/backend/backend.h"
#include "vigil/backend/backend_test_util.h"
#include "vigil/core/error.h"

namespace vigil {
namespace {

/// Records the calls it is given; its Step() can be held until the test lets it go, and can
/// throw.
class FakeSmoother : public TrajectorySmoother {
 public:
  void OnKeyframeStart(const KeyframeStart&) override { calls.push_back("start"); }
  void OnKeyframeLink(const KeyframeLink&) override { calls.push_back("link"); }
  void OnAnchoredFix(const AnchoredFix&) override { calls.push_back("fix"); }
  void OnImu(const ImuSample& imu) override { calls.push_back("imu " + std::to_string(imu.t_ns)); }
  void AddEstimate(const EstimateSample& e, const std::optional<KeyframePose>&) override {
    calls.push_back("estimate " + std::to_string(e.t_ns));
    ready.push_back({e.t_ns, e.p_NB, e.q_BN});
  }
  void Step() override {
    calls.push_back("step");
    if (hold) {
      in_step.set_value();
      release.get_future().wait();
      hold = false;
    }
    if (throw_in_step) throw InputError("fake: the solve failed");
  }
  void Finish() override { calls.push_back("finish"); }
  void TakeWritten(std::vector<PoseSample>* out) override {
    out->insert(out->end(), ready.begin(), ready.end());
    ready.clear();
  }
  LiveOutput Live(const NavOutput&) override {
    ADD_FAILURE() << "the wrapper shapes the live output itself";
    return {};
  }
  SmootherStats stats() const override {
    SmootherStats s;
    s.solves = 7;
    return s;
  }

  std::vector<std::string> calls;
  std::vector<PoseSample> ready;
  bool hold = false, throw_in_step = false;
  std::promise<void> in_step, release;
};

EstimateSample EstimateAt(TimeNs t, double x) {
  EstimateSample e;
  e.t_ns = t;
  e.p_NB = Eigen::Vector3d(x, 0.0, 0.0);
  e.v_N = Eigen::Vector3d(25.0, 0.0, 0.0);
  return e;
}

TEST(AsyncSmoother, NoCallWaitsForASolveAndEveryCallArrivesInOrder) {
  auto fake_owned = std::make_unique<FakeSmoother>();
  FakeSmoother* fake = fake_owned.get();
  fake->hold = true;
  std::future<void> stepping = fake->in_step.get_future();
  AsyncSmoother async(std::move(fake_owned), BackendOptions{}, /*wake_every=*/2);
  async.OnImu({1, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()});
  async.Step();  // the second call: the worker wakes
  ASSERT_EQ(stepping.wait_for(std::chrono::seconds(30)), std::future_status::ready)
      << "the worker never reached the held solve";
  // The solve is held: the run loop's calls must all return meanwhile. They run on a helper
  // thread so that a wrapper that blocks fails the test instead of hanging it.
  std::future<LiveOutput> loop = std::async(std::launch::async, [&] {
    async.OnImu({2, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()});
    async.AddEstimate(EstimateAt(2, 50.0), std::nullopt);
    std::vector<PoseSample> none;
    async.TakeWritten(&none);
    NavOutput out;
    out.estimate = EstimateAt(2, 50.0);
    return async.Live(out);
  });
  const bool returned = loop.wait_for(std::chrono::seconds(30)) == std::future_status::ready;
  fake->release.set_value();
  ASSERT_TRUE(returned) << "a run-loop call waited for the back end's solve";
  EXPECT_EQ(loop.get().p_NB.x(), 50.0);  // the filter's pose: the first live output
  async.Finish();
  std::vector<PoseSample> written;
  async.TakeWritten(&written);
  ASSERT_EQ(written.size(), 1u);
  EXPECT_EQ(written[0].t_ns, 2);
  const std::vector<std::string> expected = {"imu 1", "step", "imu 2", "estimate 2", "finish"};
  EXPECT_EQ(fake->calls, expected);
  EXPECT_EQ(async.stats().solves, 7);
}

TEST(AsyncSmoother, WhatTheBackEndThrowsReachesTheCaller) {
  auto fake_owned = std::make_unique<FakeSmoother>();
  fake_owned->throw_in_step = true;
  FakeSmoother* fake = fake_owned.get();
  AsyncSmoother async(std::move(fake_owned), BackendOptions{});
  async.Step();
  EXPECT_THROW(async.Finish(), InputError);
  // The inner smoother is not finished after it failed, and the error stays.
  EXPECT_EQ(fake->calls, std::vector<std::string>{"step"});
  std::vector<PoseSample> out;
  EXPECT_THROW(async.TakeWritten(&out), InputError);
}

// backend.thread: the back end gets the same calls in the same order on the worker, so it writes
// the same trajectory sample for sample (only later), with the same solves and live output.
TEST(AsyncSmoother, TheBackEndOnItsOwnThreadWritesTheSameTrajectory) {
  BackendOptions o;
  o.solve_every_keyframes = 1;  // a solve at every keyframe: as many interleavings as there can be
  Backend step(o);
  AsyncSmoother thread(std::make_unique<Backend>(o), o);
  const test::Flown a = test::Fly(step, 105);
  const test::Flown b = test::Fly(thread, 105);
  ASSERT_EQ(b.written_all.size(), a.written_all.size());
  for (std::size_t j = 0; j < a.written_all.size(); ++j) {
    ASSERT_EQ(b.written_all[j].t_ns, a.written_all[j].t_ns);
    ASSERT_EQ(b.written_all[j].p_NB, a.written_all[j].p_NB) << "sample " << j;
  }
  EXPECT_EQ(b.solves, a.solves);
  EXPECT_GT(a.solves, 10);  // 25: a solve per keyframe with new fixes
  EXPECT_EQ(b.resets, a.resets);
  EXPECT_EQ(b.max_live_step_m, a.max_live_step_m);
  EXPECT_EQ(b.window_max, a.window_max);
}

TEST(AsyncSmoother, TheBackEndIsMadeForAThreadWhenTheCallerOrTheKeySaysSo) {
  BackendOptions o;
  EXPECT_NE(dynamic_cast<Backend*>(MakeBackend(o, /*auto_thread=*/false).get()), nullptr);
  EXPECT_NE(dynamic_cast<AsyncSmoother*>(MakeBackend(o, /*auto_thread=*/true).get()), nullptr);
  o.thread = BackendThread::kOn;
  EXPECT_NE(dynamic_cast<AsyncSmoother*>(MakeBackend(o, false).get()), nullptr);
  o.thread = BackendThread::kOff;
  EXPECT_NE(dynamic_cast<Backend*>(MakeBackend(o, true).get()), nullptr);
}

}  // namespace
}  // namespace vigil
