#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "vigil/core/error.h"
#include "vigil/core/random.h"
#include "vigil/core/so3.h"
#include "vigil/core/units.h"
#include "vigil/sim/simulator.h"
#include "vigil/sim/trajectory.h"

namespace vigil {
namespace {

// A known smooth motion: position, and R_NB = Exp(φ(t)) whose yaw winds past 2π so that the
// quaternions cross the sign ambiguity. ω_B = J_r(φ) φ̇.
struct Motion {
  static Eigen::Vector3d p(double t) {
    return {10.0 * std::sin(0.5 * t) + 3.0 * t, 5.0 * std::cos(0.3 * t),
            -20.0 + 2.0 * std::sin(0.7 * t)};
  }
  static Eigen::Vector3d v(double t) {
    return {5.0 * std::cos(0.5 * t) + 3.0, -1.5 * std::sin(0.3 * t), 1.4 * std::cos(0.7 * t)};
  }
  static Eigen::Vector3d a(double t) {
    return {-2.5 * std::sin(0.5 * t), -0.45 * std::cos(0.3 * t), -0.98 * std::sin(0.7 * t)};
  }
  static Eigen::Vector3d phi(double t) {
    return {0.3 * std::sin(0.4 * t), 0.2 * std::cos(0.5 * t), 0.4 * t};
  }
  static Eigen::Vector3d dphi(double t) {
    return {0.12 * std::cos(0.4 * t), -0.1 * std::sin(0.5 * t), 0.4};
  }
  static Eigen::Matrix3d R_NB(double t) { return Exp(phi(t)); }
  static Eigen::Vector3d w_B(double t) { return RightJacobian(phi(t)) * dphi(t); }
};

// Poses of Motion over [t0, t0 + span] with unequal spacing (2 ms / 8 ms with jitter), a 0.15 s
// gap and random quaternion signs.
std::vector<PoseSample> SampleMotion(double t0, double span) {
  Rng rng(3);
  std::vector<PoseSample> poses;
  double t = 0.0;
  bool short_step = true;
  while (t <= span) {
    if (t < 7.0 || t > 7.15) {
      PoseSample pose;
      pose.t_ns = FromSeconds(t0 + t);
      pose.p_NB = Motion::p(t);
      pose.q_BN = Eigen::Quaterniond(Motion::R_NB(t).transpose());
      if (rng.Uniform(0.0, 1.0) < 0.5) pose.q_BN.coeffs() *= -1.0;
      poses.push_back(pose);
    }
    t += (short_step ? 0.002 : 0.008) + rng.Uniform(-0.0005, 0.0005);
    short_step = !short_step;
  }
  return poses;
}

SimOptions FromFile() {
  SimOptions o;
  o.scenario = "from_file";
  return o;
}

TEST(SplineTrajectory, FitsASmoothMotionAndItsDerivativesDespiteUnequalSamplingAndSignFlips) {
  const std::vector<PoseSample> poses = SampleMotion(1234.5, 20.0);
  const auto trajectory = MakeTrajectory(FromFile(), poses);
  const double span = ToSeconds(poses.back().t_ns - poses.front().t_ns);
  EXPECT_DOUBLE_EQ(trajectory->duration_s(), span);
  double e_p = 0, e_v = 0, e_a = 0, e_R = 0, e_w = 0;
  // Skip the first and last knot interval, where a smoothing spline has least support: every
  // 3 ms from 0.1 s to span - 0.1 s (the tolerance only absorbs the rounding of the division).
  const int last = static_cast<int>(std::floor((span - 0.2) / 0.003 + 1e-9));
  for (int i = 0; i <= last; ++i) {
    const double t = 0.1 + 0.003 * i;
    const KinematicState x = trajectory->At(t);
    e_p = std::max(e_p, (x.p_N - Motion::p(t)).norm());
    e_v = std::max(e_v, (x.v_N - Motion::v(t)).norm());
    e_a = std::max(e_a, (x.a_N - Motion::a(t)).norm());
    e_R = std::max(e_R, Log(Motion::R_NB(t).transpose() * x.R_NB).norm());
    e_w = std::max(e_w, (x.w_B - Motion::w_B(t)).norm());
  }
  // Cubic-spline approximation orders with knots Δ = 0.1 s: Δ⁴, Δ³, Δ² times the 4th
  // derivative (≤ 0.7 m/s⁴ here): about 1e-7 m, 1e-4 m/s, 1e-3 m/s².
  EXPECT_LT(e_p, 1e-5);
  EXPECT_LT(e_v, 1e-3);
  EXPECT_LT(e_a, 2e-2);
  EXPECT_LT(e_R, 1e-5);
  EXPECT_LT(e_w, 1e-3);
}

TEST(SplineTrajectory, BodyRateAndAccelerationAreConsistentWithTheFittedCurve) {
  const auto trajectory = MakeTrajectory(FromFile(), SampleMotion(0.0, 20.0));
  const double h = 1e-4;
  for (int i = 0; i < 627; ++i) {  // t from 0.05 s to 19.8942 s
    const double t = 0.05 + 0.0317 * i;
    const KinematicState x = trajectory->At(t), xm = trajectory->At(t - h),
                         xp = trajectory->At(t + h);
    EXPECT_LT(((xp.p_N - xm.p_N) / (2 * h) - x.v_N).norm(), 1e-6) << t;
    EXPECT_LT(((xp.v_N - xm.v_N) / (2 * h) - x.a_N).norm(), 1e-5) << t;
    EXPECT_LT((Log(xm.R_NB.transpose() * xp.R_NB) / (2 * h) - x.w_B).norm(), 1e-6) << t;
  }
}

TEST(SplineTrajectory, SpeedScaleCompressesTimeAndLiftMovesAgainstGravity) {
  const std::vector<PoseSample> poses = SampleMotion(0.0, 20.0);
  SimOptions o = FromFile();
  o.trajectory.file_speed_scale = 2.0;
  o.trajectory.file_lift_m = 100.0;
  const auto base = MakeTrajectory(FromFile(), poses);
  const auto fast = MakeTrajectory(o, poses);
  EXPECT_NEAR(fast->duration_s(), 0.5 * base->duration_s(), 1e-12);
  for (int i = 0; i < 13; ++i) {  // t from 0.5 s to 8.9 s
    const double t = 0.5 + 0.7 * i;
    const KinematicState x = fast->At(t), y = base->At(2.0 * t);
    EXPECT_LT((x.p_N - (y.p_N + Eigen::Vector3d(0.0, 0.0, -100.0))).norm(), 1e-9) << t;
    EXPECT_LT((x.v_N - 2.0 * y.v_N).norm(), 1e-8) << t;
    EXPECT_LT((x.a_N - 4.0 * y.a_N).norm(), 1e-7) << t;
    EXPECT_LT((x.w_B - 2.0 * y.w_B).norm(), 1e-8) << t;
    EXPECT_LT(Log(x.R_NB.transpose() * y.R_NB).norm(), 1e-9) << t;
  }
  // In a z-up world "up" is +z.
  o.g_N = Eigen::Vector3d(0.0, 0.0, -9.81);
  EXPECT_NEAR(MakeTrajectory(o, poses)->At(1.0).p_N.z() - base->At(2.0).p_N.z(), 100.0, 1e-9);
}

TEST(SplineTrajectory, DurationOptionShortensButCannotExtendTheFile) {
  const std::vector<PoseSample> poses = SampleMotion(0.0, 20.0);
  SimOptions o = FromFile();
  o.trajectory.duration_s = 12.0;
  EXPECT_DOUBLE_EQ(MakeTrajectory(o, poses)->duration_s(), 12.0);
  o.trajectory.duration_s = 25.0;
  EXPECT_THROW(MakeTrajectory(o, poses), InputError);
}

std::string MessageOf(const SimOptions& o, const std::vector<PoseSample>& poses) {
  try {
    MakeTrajectory(o, poses);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(SplineTrajectory, RejectsPosesThatCannotMakeATrajectory) {
  const std::vector<PoseSample> poses = SampleMotion(0.0, 20.0);
  EXPECT_NE(MessageOf(FromFile(), {}).find("0 poses"), std::string::npos);
  EXPECT_NE(MessageOf(FromFile(), {poses.begin(), poses.begin() + 7}).find("7 poses"),
            std::string::npos);

  std::vector<PoseSample> repeated = poses;
  repeated[100].t_ns = repeated[99].t_ns;
  EXPECT_NE(MessageOf(FromFile(), repeated).find("pose 100"), std::string::npos);

  // 0.3 s of poses with 0.1 s knots: fewer than four knot intervals.
  std::vector<PoseSample> brief;
  for (const PoseSample& p : poses) {
    if (p.t_ns <= FromSeconds(0.3)) brief.push_back(p);
  }
  EXPECT_NE(MessageOf(FromFile(), brief).find("too short"), std::string::npos);

  // 20 s at 0.5 Hz: 11 poses for 203 control points.
  std::vector<PoseSample> sparse;
  for (const PoseSample& p : poses) {
    if (sparse.empty() || p.t_ns - sparse.back().t_ns >= 2 * kNsPerSecond) sparse.push_back(p);
  }
  EXPECT_NE(MessageOf(FromFile(), sparse).find("control points"), std::string::npos);
}

TEST(SplineTrajectory, SimulateFromPosesGivesTheFileScenarioDataset) {
  SimOptions o = FromFile();
  o.gps.available_until_s = -1.0;
  const std::vector<PoseSample> poses = SampleMotion(100.0, 20.0);
  const Dataset data = Simulate(o, 4, poses);
  EXPECT_EQ(data.name, "from_file");
  ASSERT_FALSE(data.truth.empty());
  EXPECT_EQ(data.truth.front().t_ns, 0);
  EXPECT_LT((data.truth.front().p_NB - Motion::p(0.0)).norm(), 1e-3);
  EXPECT_LT((data.truth.back().p_NB - Motion::p(ToSeconds(data.truth.back().t_ns))).norm(), 1e-3);
  EXPECT_EQ(data.gps.size(),
            static_cast<std::size_t>(std::floor(ToSeconds(data.imu.back().t_ns) * 5.0)) + 1);
}

}  // namespace
}  // namespace vigil

namespace vigil {
namespace {

TEST(FromFileConventions, EnuFluFileIsFlownAsItsNedFrdEquivalent) {
  // The same motion written in ENU/FLU: p_E = (y, x, -z), R_EB' = R_EN R_NB R_FRD→FLU.
  const std::vector<PoseSample> ned = SampleMotion(0.0, 20.0);
  Eigen::Matrix3d R_EN;
  R_EN << 0, 1, 0, 1, 0, 0, 0, 0, -1;
  const Eigen::Matrix3d R_FL = Eigen::Vector3d(1, -1, -1).asDiagonal();
  std::vector<PoseSample> enu = ned;
  for (PoseSample& p : enu) {
    p.p_NB = R_EN * p.p_NB;
    const Eigen::Matrix3d R_EB = R_EN * p.q_BN.conjugate().toRotationMatrix() * R_FL;
    p.q_BN = Eigen::Quaterniond(R_EB.transpose());
  }
  SimOptions o = FromFile();
  const auto a = MakeTrajectory(o, ned);
  o.trajectory.frame = TrajectoryFrame::kEnu;
  const auto b = MakeTrajectory(o, enu);
  for (int i = 0; i < 15; ++i) {  // t from 0.5 s to 18.7 s
    const double t = 0.5 + 1.3 * i;
    EXPECT_LT((a->At(t).p_N - b->At(t).p_N).norm(), 1e-9) << t;
    EXPECT_LT(Log(a->At(t).R_NB.transpose() * b->At(t).R_NB).norm(), 1e-9) << t;
  }
}

TEST(FromFileConventions, BodyRotationTurnsTheImuFrameAgainstTheFileBody) {
  const std::vector<PoseSample> poses = SampleMotion(0.0, 20.0);
  SimOptions o = FromFile();
  const auto a = MakeTrajectory(o, poses);
  o.trajectory.file_body_rpy_deg = Eigen::Vector3d(0.0, 0.0, 90.0);
  const auto b = MakeTrajectory(o, poses);
  const Eigen::Matrix3d Rz = Exp(Eigen::Vector3d(0.0, 0.0, kPi / 2));
  for (int i = 0; i < 15; ++i) {  // t from 0.5 s to 18.7 s
    const double t = 0.5 + 1.3 * i;
    EXPECT_LT(Log((a->At(t).R_NB * Rz).transpose() * b->At(t).R_NB).norm(), 1e-6) << t;
    EXPECT_LT((a->At(t).p_N - b->At(t).p_N).norm(), 1e-9) << t;
  }
}

TEST(FromFileConventions, BelowTheGroundAndABlindCameraWarnOrFailNamingTheKey) {
  // Motion flies 18-22 m above the ground (z_N = -20 ± 2, NED).
  const std::vector<PoseSample> poses = SampleMotion(0.0, 20.0);
  SimOptions o = FromFile();
  for (const std::string& w : Simulate(o, 101, poses).warnings) {
    EXPECT_EQ(w.find("below_ground"), std::string::npos) << w;
  }
  o.trajectory.min_height_m = 30.0;
  const Dataset low = Simulate(o, 101, poses);
  ASSERT_FALSE(low.warnings.empty());
  EXPECT_NE(low.warnings.front().find("sim.trajectory.below_ground"), std::string::npos);
  o.trajectory.below_ground = TrajectoryCheck::kError;
  try {
    Simulate(o, 101, poses);
    ADD_FAILURE() << "no error below the ground";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("sim.trajectory.below_ground"), std::string::npos);
  }
  // Upside down (body z up): the downward camera looks at the sky for the whole flight.
  SimOptions sky = FromFile();
  sky.trajectory.file_body_rpy_deg = Eigen::Vector3d(180.0, 0.0, 0.0);
  std::vector<PoseSample> level = poses;
  for (PoseSample& p : level) p.q_BN = Eigen::Quaterniond::Identity();
  const Dataset blind = Simulate(sky, 101, level);
  bool warned = false;
  for (const std::string& w : blind.warnings) {
    warned = warned || w.find("sim.trajectory.camera_blind") != std::string::npos;
  }
  EXPECT_TRUE(warned);
  sky.trajectory.camera_blind = TrajectoryCheck::kError;
  EXPECT_THROW(Simulate(sky, 101, level), InputError);
  // from_file without a file or poses names the key.
  EXPECT_NE(MessageOf(FromFile(), {}).find("sim.trajectory.file"), std::string::npos);
}

}  // namespace
}  // namespace vigil
