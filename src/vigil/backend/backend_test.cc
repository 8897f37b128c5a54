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

/// A keyframe taken at t, as the navigator does it: the chain starts at the first keyframe with
/// `start_cov`, and keyframe k-2 is linked to k-1 once k is taken. pose(s) is the filter's pose of
/// the keyframe at s as of t; the link's relative pose is theirs, drifting `lateral_mps` sideways.
template <class PoseAt>
void TakeKeyframe(Backend& be, std::vector<double>& keyframes, double t, const Matrix6d& start_cov,
                  PoseAt pose, double lateral_mps) {
  keyframes.push_back(t);
  if (keyframes.size() == 1) {
    KeyframeStart st;
    st.pose = pose(t);
    st.cov = start_cov;
    be.OnKeyframeStart(st);
  }
  if (keyframes.size() < 3) return;
  const double a = keyframes[keyframes.size() - 3], b = keyframes[keyframes.size() - 2];
  KeyframeLink l;
  l.from = pose(a);
  l.to = pose(b);
  l.relative = Between(l.from, l.to);
  l.relative.dp_B.y() += lateral_mps * (b - a);
  l.relative.cov =
      (Eigen::Matrix<double, 6, 1>() << 0.1, 0.1, 0.02, 1e-6, 1e-6, 1e-6).finished().asDiagonal();
  be.OnKeyframeLink(l);
}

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

// GPS for 30 s and never again, as on the paper's flights: the filter keeps its absolute
// information (here: it knows the truth), while the relative poses of its links drift 0.15 m/s
// sideways as a chain of them would. After the last fix the graph knows nothing the filter did not,
// so the written trajectory is the filter's, carried by the last fixed node's correction, and not
// the chain's composition (20 m off at the end here).
TEST(Backend, AfterTheLastFixTheFilterIsWrittenNotTheChain) {
  BackendOptions o;
  Backend be(o);
  Rng rng(105);
  const double dt = 0.01, end_s = 200.0, fixes_until_s = 30.0;
  std::vector<double> keyframes;
  std::vector<PoseSample> written;
  for (int i = 0; i * dt <= end_s; ++i) {
    const double t = i * dt;
    be.OnImu({FromSeconds(t), Eigen::Vector3d::Zero(), Eigen::Vector3d(0.0, 0.0, -9.81)});
    if (i % static_cast<int>(kKeyframeS / dt) == 0) {
      TakeKeyframe(be, keyframes, t, 0.01 * Matrix6d::Identity(), test::TruthAt, 0.15);
    }
    const double k = keyframes.back();
    if (i % 20 == 0 && t < fixes_until_s) {
      AnchoredFix fx;
      fx.t_ns = FromSeconds(t);
      fx.anchor_t_ns = FromSeconds(k);
      fx.offset_N = test::TruthAt(t).p_NB - test::TruthAt(k).p_NB;
      fx.z_N = test::TruthAt(t).p_NB + rng.NormalVector<3>();
      fx.R = Eigen::Matrix3d::Identity();
      be.OnAnchoredFix(fx);
    }
    if (i % 10 == 0) {
      EstimateSample e;
      e.t_ns = FromSeconds(t);
      e.p_NB = test::TruthAt(t).p_NB;
      be.AddEstimate(e, test::TruthAt(k));
    }
    be.Step();
    be.TakeWritten(&written);
  }
  be.Finish();
  be.TakeWritten(&written);
  ASSERT_FALSE(written.empty());
  // One correction for every sample after the last fixed node: the smoothed position of that node
  // (its fixes' noise averaged), the same vector for all of them.
  std::optional<Eigen::Vector3d> shift;
  for (const PoseSample& w : written) {
    const double t = ToSeconds(w.t_ns);
    if (t < fixes_until_s + 2.0 * kKeyframeS) continue;
    const Eigen::Vector3d d = w.p_NB - test::TruthAt(t).p_NB;
    if (!shift) shift = d;
    EXPECT_LT((d - *shift).norm(), 1e-9) << "at " << t << " s";
  }
  ASSERT_TRUE(shift.has_value());
  EXPECT_LT(shift->norm(), 1.0);  // about 1 m / sqrt(the fixes of the last node)
}

// The start from the sensors takes the heading from the course, 10-20° from the true yaw under a
// crab, and the filter corrects it over the next seconds: its estimate of the first keyframe's yaw
// at a sample's time is not the one the graph ends with. The filter knows the positions (GPS);
// the written samples must stay on them, not swing about the node by that yaw (5 m at 30 m out).
TEST(Backend, AYawTheFilterCorrectsLaterDoesNotSwingTheWrittenSamples) {
  BackendOptions o;
  Backend be(o);
  Rng rng(106);
  const double dt = 0.01, end_s = 40.0;
  // The filter's estimate at time t of the keyframe at time k: 10° off in yaw until 2 s after it.
  auto keyframe_at = [](double k, double t) {
    KeyframePose kf = test::TruthAt(k);
    if (t < k + 2.0)
      kf.q_BN = kf.q_BN * Eigen::Quaterniond(Eigen::AngleAxisd(0.17, Eigen::Vector3d::UnitZ()));
    return kf;
  };
  std::vector<double> keyframes;
  std::vector<PoseSample> written;
  for (int i = 0; i * dt <= end_s; ++i) {
    const double t = i * dt;
    be.OnImu({FromSeconds(t), Eigen::Vector3d::Zero(), Eigen::Vector3d(0.0, 0.0, -9.81)});
    if (i % static_cast<int>(kKeyframeS / dt) == 0) {
      const Matrix6d start_cov =
          (Eigen::Matrix<double, 6, 1>() << 0.1, 0.1, 0.1, 0.01, 0.01, 0.1).finished().asDiagonal();
      TakeKeyframe(
          be, keyframes, t, start_cov, [&](double s) { return keyframe_at(s, t); }, 0.0);
    }
    const double k = keyframes.back();
    const KeyframePose kf = keyframe_at(k, t);
    if (i % 20 == 0) {  // the filter's antenna offset from the keyframe, as it estimated both
      AnchoredFix fx;
      fx.t_ns = FromSeconds(t);
      fx.anchor_t_ns = FromSeconds(k);
      fx.offset_N = test::TruthAt(t).p_NB - kf.p_NB;
      fx.z_N = test::TruthAt(t).p_NB + 0.3 * rng.NormalVector<3>();
      fx.R = 0.09 * Eigen::Matrix3d::Identity();
      be.OnAnchoredFix(fx);
    }
    if (i % 10 == 0) {
      EstimateSample e;
      e.t_ns = FromSeconds(t);
      e.p_NB = test::TruthAt(t).p_NB;
      be.AddEstimate(e, kf);
    }
    be.Step();
    be.TakeWritten(&written);
  }
  be.Finish();
  be.TakeWritten(&written);
  ASSERT_FALSE(written.empty());
  double worst = 0.0;
  for (const PoseSample& w : written) {
    worst = std::max(worst, (w.p_NB - test::TruthAt(ToSeconds(w.t_ns)).p_NB).norm());
  }
  // The fixes' noise averaged over a node (about 0.3 m / sqrt(20)), with room; a sample composed
  // in the node's body frame at the yaw of its time was up to 100 m × sin 10° = 17 m off.
  EXPECT_LT(worst, 0.5);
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
