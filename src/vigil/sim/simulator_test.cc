#include "vigil/sim/simulator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "vigil/core/error.h"
#include "vigil/core/input_error_of.h"
#include "vigil/core/random.h"
#include "vigil/core/so3.h"
#include "vigil/core/units.h"
#include "vigil/sim/trajectory.h"

namespace vigil {
namespace {

constexpr double kDeg = kPi / 180.0;

SimOptions Scenario(const std::string& name) {
  SimOptions o;
  o.scenario = name;
  return o;
}

const std::vector<std::string>& FlightScenarios() {
  static const std::vector<std::string> names = {
      "straight_level",      "straight_descending",      "zigzag_level",
      "straight_level_long", "straight_descending_long", "zigzag_level_long"};
  return names;
}

bool IsLong(const std::string& name) { return name.find("_long") != std::string::npos; }

// Largest k with k * step <= end: the samples k * step of [0, end]. The tolerance keeps an end
// that is a whole number of steps (120 s in 5 ms steps) despite the rounding of end / step.
int LastStep(double end, double step) { return static_cast<int>(std::floor(end / step + 1e-9)); }

// Message of the InputError thrown by f, or "" when it does not throw.
// ---- Trajectory shapes ----------------------------------------------------------------------

TEST(SimTrajectory, StraightLevelFliesNorthAtSpeedAndAltitudeWithLevelFlightImu) {
  const SimOptions o = Scenario("straight_level");
  const auto trajectory = MakeTrajectory(o);
  EXPECT_DOUBLE_EQ(trajectory->duration_s(), 120.0);
  const double alpha = o.trajectory.alpha_deg * kDeg, g = 9.81;
  for (int i = 0; i <= 240; ++i) {
    const double t = 0.5 * i;
    const KinematicState x = trajectory->At(t);
    EXPECT_NEAR((x.p_N - Eigen::Vector3d(25.0 * t, 0.0, -150.0)).norm(), 0.0, 1e-9) << t;
    EXPECT_NEAR((x.v_N - Eigen::Vector3d(25.0, 0.0, 0.0)).norm(), 0.0, 1e-12) << t;
    EXPECT_LT(x.w_B.norm(), 1e-12) << t;
    // f_B = R_y(α)ᵀ [0, 0, -g]: the nose is pitched up by α in level flight.
    const ImuSample m = IdealImu(x, o.g_N, 0);
    EXPECT_NEAR((m.a_B - Eigen::Vector3d(g * std::sin(alpha), 0.0, -g * std::cos(alpha))).norm(),
                0.0, 1e-12)
        << t;
    EXPECT_LT(m.w_B.norm(), 1e-12);
  }
}

TEST(SimTrajectory, HeadingTurnsTheStraightFlightsAboutTheVerticalAndLeavesTheImuUnchanged) {
  for (const std::string name : {"straight_level", "straight_descending"}) {
    SimOptions north = Scenario(name);
    north.wind.speed_mps = 0.0;  // the crab into a wind from a fixed direction is not turned
    SimOptions north_west = north;
    north_west.trajectory.heading_deg = 315.0;
    const auto a = MakeTrajectory(north);
    const auto b = MakeTrajectory(north_west);
    // R_z(ψ) maps the northbound flight onto the one at heading ψ (NED: z down, ψ towards east).
    const Eigen::Matrix3d R_z =
        Eigen::AngleAxisd(315.0 * kDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    for (int i = 0; i <= 12; ++i) {
      const double t = 10.0 * i;
      const KinematicState xa = a->At(t), xb = b->At(t);
      EXPECT_NEAR((xb.p_N - R_z * xa.p_N).norm(), 0.0, 1e-9) << name << " " << t;
      EXPECT_NEAR((xb.v_N - R_z * xa.v_N).norm(), 0.0, 1e-12) << name << " " << t;
      EXPECT_NEAR((xb.R_NB - R_z * xa.R_NB).norm(), 0.0, 1e-12) << name << " " << t;
      // Heading north-west: equal north and (negative) east speeds.
      EXPECT_NEAR(xb.v_N.x(), -xb.v_N.y(), 1e-12);
      EXPECT_GT(xb.v_N.x(), 0.0);
      const ImuSample ma = IdealImu(xa, north.g_N, 0), mb = IdealImu(xb, north.g_N, 0);
      EXPECT_NEAR((ma.a_B - mb.a_B).norm(), 0.0, 1e-12);
      EXPECT_NEAR((ma.w_B - mb.w_B).norm(), 0.0, 1e-12);
    }
  }
  SimOptions zigzag = Scenario("zigzag_level");
  zigzag.trajectory.heading_deg = 10.0;
  EXPECT_NE(InputErrorOf([&] { MakeTrajectory(zigzag); }).find("sim.trajectory.heading_deg"),
            std::string::npos);
}

// A fixed-wing in coordinated flight points its nose along the air it flies in: crabbed into the
// mean wind, the air-relative velocity has no body-y part on every parametric flight; flown
// along the ground track (crab off), the crosswind is all sideslip. The data say which.
TEST(SimTrajectory, CrabbedFlightsHaveNoSideslipAgainstTheMeanWind) {
  for (const std::string name : {"straight_level", "straight_descending", "zigzag_level"}) {
    SimOptions crabbed = Scenario(name);
    SimOptions along_track = crabbed;
    along_track.trajectory.crab = false;
    const Eigen::Vector3d w = MeanWind(crabbed.wind, crabbed.g_N);
    const auto a = MakeTrajectory(crabbed);
    const auto b = MakeTrajectory(along_track);
    double max_sideslip_along_track = 0.0;
    for (int i = 0; i <= 60; ++i) {
      const double t = 2.0 * i;
      const KinematicState xa = a->At(t), xb = b->At(t);
      EXPECT_NEAR((xa.p_N - xb.p_N).norm(), 0.0, 1e-12) << name << " " << t;  // same path
      const Eigen::Vector3d air_a = xa.R_NB.transpose() * (xa.v_N - w);
      EXPECT_NEAR(air_a.y(), 0.0, 1e-9) << name << " " << t;
      const Eigen::Vector3d air_b = xb.R_NB.transpose() * (xb.v_N - w);
      max_sideslip_along_track = std::max(max_sideslip_along_track, std::abs(air_b.y()));
      // Still coordinated: no side force.
      EXPECT_NEAR(IdealImu(xa, crabbed.g_N, 0).a_B.y(), 0.0, 1e-9) << name << " " << t;
    }
    // The default wind, 5 m/s from 250°, is 4.7 m/s across a northbound flight.
    EXPECT_GT(max_sideslip_along_track, 4.0) << name;
    crabbed.trajectory.duration_s = along_track.trajectory.duration_s = 1.0;
    EXPECT_TRUE(*Simulate(crabbed, 1).zero_sideslip);
    EXPECT_FALSE(*Simulate(along_track, 1).zero_sideslip);
  }
  SimOptions calm = Scenario("straight_level");
  calm.trajectory.duration_s = 1.0;
  calm.trajectory.crab = false;
  calm.wind.speed_mps = 0.0;
  EXPECT_TRUE(*Simulate(calm, 1).zero_sideslip);
  SimOptions gale = Scenario("straight_level");
  gale.wind.speed_mps = 30.0;
  EXPECT_NE(InputErrorOf([&] { MakeTrajectory(gale); }).find("sim.wind.speed_mps"),
            std::string::npos);
}

TEST(SimTrajectory, EveryScenarioStartsAtTheOriginAtItsAltitudeAndKeepsGroundSpeed) {
  for (const std::string& name : FlightScenarios()) {
    SimOptions o = Scenario(name);
    const auto trajectory = MakeTrajectory(o);
    double start_agl = 150.0;
    if (name == "straight_descending") start_agl = 250.0;
    if (name == "straight_descending_long") start_agl = 600.0;
    const KinematicState x0 = trajectory->At(0.0);
    EXPECT_NEAR((x0.p_N - Eigen::Vector3d(0.0, 0.0, -start_agl)).norm(), 0.0, 1e-9) << name;
    const int last = LastStep(trajectory->duration_s(), 0.37);
    for (int i = 0; i <= last; ++i) {
      const double t = 0.37 * i;
      const KinematicState x = trajectory->At(t);
      EXPECT_NEAR(x.v_N.norm(), 25.0, 1e-9) << name << " t=" << t;
      if (name.find("level") != std::string::npos) {
        EXPECT_NEAR(x.p_N.z(), -150.0, 1e-9) << name << " t=" << t;
      }
    }
  }
}

TEST(SimTrajectory, ShortFlightsAre3KmAndLongFlights10KmAlongThePath) {
  for (const std::string& name : FlightScenarios()) {
    const auto trajectory = MakeTrajectory(Scenario(name));
    const double expected_duration = IsLong(name) ? 400.0 : 120.0;
    EXPECT_DOUBLE_EQ(trajectory->duration_s(), expected_duration) << name;
    // Path length from the positions themselves (chords at 0.01 s).
    double length = 0.0;
    Eigen::Vector3d p = trajectory->At(0.0).p_N;
    const int steps = static_cast<int>(expected_duration * 100.0);
    for (int k = 1; k <= steps; ++k) {
      const Eigen::Vector3d q = trajectory->At(k * 0.01).p_N;
      length += (q - p).norm();
      p = q;
    }
    EXPECT_NEAR(length, IsLong(name) ? 10000.0 : 3000.0, 0.01) << name;
  }
}

TEST(SimTrajectory, DurationOptionOverridesTheScenarioLength) {
  SimOptions o = Scenario("zigzag_level_long");
  o.trajectory.duration_s = 33.0;
  EXPECT_DOUBLE_EQ(MakeTrajectory(o)->duration_s(), 33.0);
}

TEST(SimTrajectory, StraightDescendingSinksTenMetresPer200MetresFromItsStartAltitude) {
  for (const std::string name : {"straight_descending", "straight_descending_long"}) {
    const auto trajectory = MakeTrajectory(Scenario(name));
    const double T = trajectory->duration_s();
    const int last = LastStep(T, 1.0);
    for (int i = 0; i <= last; ++i) {
      const double t = 1.0 * i;
      const KinematicState x = trajectory->At(t);
      EXPECT_NEAR(x.v_N.z() / x.v_N.head<2>().norm(), 0.05, 1e-12) << name;
      EXPECT_NEAR(x.v_N.y(), 0.0, 1e-12);
      EXPECT_LT(x.w_B.norm(), 1e-12);
    }
    const KinematicState start = trajectory->At(0.0), end = trajectory->At(T);
    const double drop = end.p_N.z() - start.p_N.z();
    const double horizontal = (end.p_N - start.p_N).head<2>().norm();
    EXPECT_NEAR(drop / horizontal, 0.05, 1e-12) << name;
    // Sink V sin γ with γ = atan(0.05) = 2.862°: 1.248 m/s, ending near 100 m AGL.
    EXPECT_NEAR(drop / T, 25.0 * std::sin(std::atan(0.05)), 1e-9) << name;
    EXPECT_NEAR(-end.p_N.z(), 100.0, 1.0) << name;
  }
}

TEST(SimTrajectory, ZigzagEastOffsetStaysWithinAmplitudeAndReachesBothPeaks300MApart) {
  for (const double amplitude : {50.0, 80.0}) {
    SimOptions o = Scenario("zigzag_level");
    o.trajectory.zigzag_amplitude_m = amplitude;
    const auto trajectory = MakeTrajectory(o);
    double max_east = -1e9, min_east = 1e9;
    std::vector<Eigen::Vector2d> peaks;  // (north, east) of local extrema of the east offset
    const double dt = 0.002;
    double e_prev2 = trajectory->At(0.0).p_N.y(), e_prev = trajectory->At(dt).p_N.y();
    const int last = LastStep(trajectory->duration_s(), dt);
    for (int k = 2; k <= last; ++k) {
      const double t = dt * k;
      const KinematicState x = trajectory->At(t);
      const double e = x.p_N.y();
      max_east = std::max(max_east, e);
      min_east = std::min(min_east, e);
      if ((e_prev - e_prev2) * (e - e_prev) < 0.0) {
        peaks.emplace_back(trajectory->At(t - dt).p_N.x(), e_prev);
      }
      e_prev2 = e_prev;
      e_prev = e;
    }
    EXPECT_LE(max_east, amplitude + 1e-6);
    EXPECT_GE(min_east, -amplitude - 1e-6);
    EXPECT_GT(max_east, amplitude - 1e-4);
    EXPECT_LT(min_east, -amplitude + 1e-4);
    // 3 km of 316 m legs: 9 corners; peaks alternate ±A and sit one 300 m leg apart north.
    ASSERT_GE(peaks.size(), 9u);
    for (std::size_t i = 0; i < peaks.size(); ++i) {
      EXPECT_NEAR(std::abs(peaks[i].y()), amplitude, 1e-4) << i;
      if (i > 0) {
        EXPECT_LT(peaks[i].y() * peaks[i - 1].y(), 0.0) << i;
        // Peak location resolution: one 5 cm step of arc.
        EXPECT_NEAR(peaks[i].x() - peaks[i - 1].x(), 300.0, 0.1) << i;
      }
    }
    EXPECT_GT(peaks[0].y(), 0.0);  // the first leg goes east
  }
}

TEST(SimTrajectory, ZigzagBankNeverExceedsTheLimitAndUsesItInCorners) {
  for (const double max_bank_deg : {30.0, 45.0}) {
    SimOptions o = Scenario("zigzag_level");
    o.trajectory.max_bank_deg = max_bank_deg;
    // The corners are sized over the ground; crabbed into a wind, the bank differs a little.
    o.wind.speed_mps = 0.0;
    const auto trajectory = MakeTrajectory(o);
    double max_bank = 0.0;
    const int last = LastStep(trajectory->duration_s(), 0.005);
    for (int i = 0; i <= last; ++i) {
      const double t = 0.005 * i;
      // The pitch offset α is about y_B, so the bank is the tilt of y_B out of the horizontal.
      const Eigen::Vector3d y_B = trajectory->At(t).R_NB.col(1);
      max_bank = std::max(max_bank, std::abs(std::asin(y_B.z())));
    }
    EXPECT_LE(max_bank, max_bank_deg * kDeg + 1e-9);
    EXPECT_GT(max_bank, (max_bank_deg - 0.01) * kDeg);
  }
}

// Largest change of ω_B between samples dt apart.
double MaxRateJump(const Trajectory& trajectory, double dt) {
  double jump = 0.0;
  Eigen::Vector3d w = trajectory.At(0.0).w_B;
  const int last = LastStep(trajectory.duration_s(), dt);
  for (int k = 1; k <= last; ++k) {
    const Eigen::Vector3d w_next = trajectory.At(dt * k).w_B;
    jump = std::max(jump, (w_next - w).norm());
    w = w_next;
  }
  return jump;
}

TEST(SimTrajectory, ZigzagBodyRateIsContinuous) {
  const auto trajectory = MakeTrajectory(Scenario("zigzag_level"));
  // A continuous ω: the largest jump shrinks in proportion to the step; a step would not.
  const double jump_5ms = MaxRateJump(*trajectory, 0.005);
  const double jump_2_5ms = MaxRateJump(*trajectory, 0.0025);
  EXPECT_LT(jump_5ms, 5e-3);
  EXPECT_LT(jump_2_5ms, 0.6 * jump_5ms);
  double max_rate = 0.0;
  for (int i = 0; i < 12000; ++i) {
    max_rate = std::max(max_rate, trajectory->At(0.01 * i).w_B.norm());
  }
  EXPECT_GT(max_rate, 0.05);  // the corners really turn
}

// p, v, R of a trajectory differentiated numerically agree with its v, a, ω and IdealImu.
void ExpectKinematicsMatchNumericalDerivatives(const Trajectory& trajectory,
                                               const Eigen::Vector3d& g_N,
                                               const std::string& label) {
  Rng rng(7);
  const double h = 1e-3;
  for (int i = 0; i < 200; ++i) {
    const double t = rng.Uniform(0.01, trajectory.duration_s() - 0.01);
    const KinematicState x = trajectory.At(t), xm = trajectory.At(t - h), xp = trajectory.At(t + h);
    const Eigen::Vector3d v_num = (xp.p_N - xm.p_N) / (2 * h);
    const Eigen::Vector3d a_num = (xp.v_N - xm.v_N) / (2 * h);
    const Eigen::Vector3d w_num = Log(xm.R_NB.transpose() * xp.R_NB) / (2 * h);
    EXPECT_LT((v_num - x.v_N).norm(), 1e-5) << label << " t=" << t;
    EXPECT_LT((a_num - x.a_N).norm(), 1e-4) << label << " t=" << t;
    EXPECT_LT((w_num - x.w_B).norm(), 1e-5) << label << " t=" << t;
    // IdealImu against the second difference of position and the attitude.
    const double H = 1e-2;
    const Eigen::Vector3d a_from_p =
        (trajectory.At(t + H).p_N - 2.0 * x.p_N + trajectory.At(t - H).p_N) / (H * H);
    const ImuSample m = IdealImu(x, g_N, 0);
    EXPECT_LT((m.a_B - x.R_NB.transpose() * (a_from_p - g_N)).norm(), 1e-3) << label << " t=" << t;
    EXPECT_EQ(m.w_B, x.w_B);
  }
}

TEST(SimTrajectory, KinematicsAndIdealImuMatchNumericalDerivatives) {
  for (const std::string& name : FlightScenarios()) {
    const SimOptions o = Scenario(name);
    ExpectKinematicsMatchNumericalDerivatives(*MakeTrajectory(o), o.g_N, name);
  }
}

// ---- Noise-free IMU integrates back to the truth --------------------------------------------

// RK4 on Ṙ_NB = R_NB [ω_B]_×, v̇_N = R_NB a_B + g_N, ṗ_N = v_N, with the inputs at the half
// step from 4-point cubic interpolation of the samples. Returns the final truth-relative errors.
struct IntegrationError {
  double position_m = 0.0;
  double velocity_mps = 0.0;
  double attitude_rad = 0.0;
};

IntegrationError IntegrateImu(const Dataset& data) {
  struct State {
    Eigen::Matrix3d R;
    Eigen::Vector3d v, p;
  };
  struct Rate {
    Eigen::Matrix3d dR;
    Eigen::Vector3d dv, dp;
  };
  const auto f = [&](const State& s, const Eigen::Vector3d& w, const Eigen::Vector3d& a) {
    return Rate{s.R * Skew(w), s.R * a + data.g_N, s.v};
  };
  const auto step = [](const State& s, const Rate& r, double h) {
    return State{s.R + h * r.dR, s.v + h * r.dv, s.p + h * r.dp};
  };
  const std::size_t n = data.imu.size();
  const auto mid = [&](std::size_t k, auto member) -> Eigen::Vector3d {
    const auto at = [&](std::size_t i) { return data.imu[i].*member; };
    if (k == 0) return (3.0 * at(0) + 6.0 * at(1) - at(2)) / 8.0;
    if (k + 2 >= n) return (-at(k - 1) + 6.0 * at(k) + 3.0 * at(k + 1)) / 8.0;
    return (-at(k - 1) + 9.0 * at(k) + 9.0 * at(k + 1) - at(k + 2)) / 16.0;
  };
  State s{data.truth[0].q_BN.toRotationMatrix().transpose(), data.truth[0].v_N, data.truth[0].p_NB};
  for (std::size_t k = 0; k + 1 < n; ++k) {
    const double h = ToSeconds(data.imu[k + 1].t_ns - data.imu[k].t_ns);
    const Eigen::Vector3d w0 = data.imu[k].w_B, w1 = data.imu[k + 1].w_B;
    const Eigen::Vector3d a0 = data.imu[k].a_B, a1 = data.imu[k + 1].a_B;
    const Eigen::Vector3d wm = mid(k, &ImuSample::w_B), am = mid(k, &ImuSample::a_B);
    const Rate k1 = f(s, w0, a0);
    const Rate k2 = f(step(s, k1, h / 2), wm, am);
    const Rate k3 = f(step(s, k2, h / 2), wm, am);
    const Rate k4 = f(step(s, k3, h), w1, a1);
    s.R += h / 6 * (k1.dR + 2 * k2.dR + 2 * k3.dR + k4.dR);
    s.v += h / 6 * (k1.dv + 2 * k2.dv + 2 * k3.dv + k4.dv);
    s.p += h / 6 * (k1.dp + 2 * k2.dp + 2 * k3.dp + k4.dp);
    s.R = Eigen::Quaterniond(s.R).normalized().toRotationMatrix();
  }
  const TruthSample& end = data.truth.back();
  return {(s.p - end.p_NB).norm(), (s.v - end.v_N).norm(),
          Log(end.q_BN.toRotationMatrix() * s.R).norm()};
}

SimOptions NoiseFree(const std::string& name) {
  SimOptions o = Scenario(name);
  o.imu.noise = ImuNoise{0.0, 0.0, 0.0, 0.0};
  o.imu.initial_beta_a.setZero();
  o.imu.initial_beta_w.setZero();
  return o;
}

TEST(SimImu, NoiseFreeImuIntegratesBackToTheTruthOver3KmFlights) {
  for (const std::string name : {"straight_level", "straight_descending", "zigzag_level"}) {
    const Dataset data = Simulate(NoiseFree(name), 1);
    const IntegrationError e = IntegrateImu(data);
    EXPECT_LT(e.position_m, 1.0) << name;
    EXPECT_LT(e.velocity_mps, 0.02) << name;
    EXPECT_LT(e.attitude_rad, 1e-5) << name;
  }
}

TEST(SimImu, NoiseFreeImuIntegratesBackToTheTruthOverThe10KmZigzag) {
  const Dataset data = Simulate(NoiseFree("zigzag_level_long"), 1);
  const IntegrationError e = IntegrateImu(data);
  EXPECT_LT(e.position_m, 1.0);
  EXPECT_LT(e.attitude_rad, 1e-5);
}

// ---- Simulate: sampling, noise, determinism, GPS ---------------------------------------------

TEST(Simulate, SamplesImuAndTruthOnTheNanosecondGridIncludingTheEnd) {
  const SimOptions o = Scenario("straight_level");
  const Dataset data = Simulate(o, 3);
  ASSERT_EQ(data.imu.size(), 24001u);
  ASSERT_EQ(data.truth.size(), data.imu.size());
  for (std::size_t k = 0; k < data.imu.size(); ++k) {
    ASSERT_EQ(data.imu[k].t_ns, static_cast<TimeNs>(k) * 5'000'000);
    ASSERT_EQ(data.truth[k].t_ns, data.imu[k].t_ns);
  }
  EXPECT_EQ(data.imu.back().t_ns, 120 * kNsPerSecond);
  EXPECT_EQ(data.name, "straight_level");
  EXPECT_EQ(data.g_N, o.g_N);
  ASSERT_TRUE(data.imu_noise.has_value());
  EXPECT_EQ(data.imu_noise->accel_noise_density, o.imu.noise.accel_noise_density);
  EXPECT_EQ(data.truth[0].beta_a, o.imu.initial_beta_a);
  EXPECT_EQ(data.truth[0].beta_w, o.imu.initial_beta_w);
}

TEST(Simulate, TruthMatchesTheTrajectoryWithSignContinuousQuaternions) {
  const SimOptions o = Scenario("zigzag_level");
  const Dataset data = Simulate(o, 8);
  const auto trajectory = MakeTrajectory(o);
  for (std::size_t k = 0; k < data.truth.size(); ++k) {
    const TruthSample& truth = data.truth[k];
    const KinematicState x = trajectory->At(ToSeconds(truth.t_ns));
    ASSERT_EQ(truth.p_NB, x.p_N);
    ASSERT_EQ(truth.v_N, x.v_N);
    ASSERT_LT((truth.q_BN.toRotationMatrix() - x.R_NB.transpose()).norm(), 1e-12);
    if (k > 0) {
      ASSERT_GT(truth.q_BN.dot(data.truth[k - 1].q_BN), 0.0) << k;
    }
  }
}

TEST(Simulate, ImuNoiseHasThePerSampleSigmaOfItsDensityAndBiasesAreAdded) {
  const SimOptions o = Scenario("zigzag_level");
  const Dataset data = Simulate(o, 11);
  const auto trajectory = MakeTrajectory(o);
  Eigen::Array3d sum_a = Eigen::Array3d::Zero(), sum2_a = sum_a, sum_w = sum_a, sum2_w = sum_a;
  const double n = static_cast<double>(data.imu.size());
  for (std::size_t k = 0; k < data.imu.size(); ++k) {
    const ImuSample ideal =
        IdealImu(trajectory->At(ToSeconds(data.imu[k].t_ns)), o.g_N, data.imu[k].t_ns);
    const Eigen::Array3d ea = (data.imu[k].a_B - ideal.a_B - data.truth[k].beta_a).array();
    const Eigen::Array3d ew = (data.imu[k].w_B - ideal.w_B - data.truth[k].beta_w).array();
    sum_a += ea;
    sum2_a += ea * ea;
    sum_w += ew;
    sum2_w += ew * ew;
  }
  // Table 2 at 200 Hz: 1 m/s² and 0.1 °/s per sample. 24001 samples: σ estimate ±0.5 % (1σ).
  const Eigen::Array3d sigma_a = (sum2_a / n).sqrt(), sigma_w = (sum2_w / n).sqrt();
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(sigma_a[i], 1.0, 0.03) << i;
    EXPECT_NEAR(sigma_w[i], 0.1 * kDeg, 0.03 * 0.1 * kDeg) << i;
    EXPECT_NEAR(sum_a[i] / n, 0.0, 5.0 / std::sqrt(n)) << i;
    EXPECT_NEAR(sum_w[i] / n, 0.0, 5.0 * 0.1 * kDeg / std::sqrt(n)) << i;
  }
}

TEST(Simulate, BiasesRandomWalkWithStepsOfDensityTimesRootDt) {
  SimOptions o = Scenario("straight_level");
  o.imu.noise.accel_random_walk = 0.02;
  o.imu.noise.gyro_random_walk = 0.003;
  const Dataset data = Simulate(o, 5);
  Eigen::Array3d s2a = Eigen::Array3d::Zero(), s2w = s2a;
  const double n = static_cast<double>(data.truth.size() - 1);
  for (std::size_t k = 1; k < data.truth.size(); ++k) {
    const Eigen::Array3d da = (data.truth[k].beta_a - data.truth[k - 1].beta_a).array();
    const Eigen::Array3d dw = (data.truth[k].beta_w - data.truth[k - 1].beta_w).array();
    s2a += da * da;
    s2w += dw * dw;
  }
  const double root_dt = std::sqrt(0.005);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(std::sqrt(s2a[i] / n), 0.02 * root_dt, 0.03 * 0.02 * root_dt) << i;
    EXPECT_NEAR(std::sqrt(s2w[i] / n), 0.003 * root_dt, 0.03 * 0.003 * root_dt) << i;
  }
}

bool SameDataset(const Dataset& a, const Dataset& b) {
  if (a.imu.size() != b.imu.size() || a.gps.size() != b.gps.size()) return false;
  for (std::size_t k = 0; k < a.imu.size(); ++k) {
    if (a.imu[k].a_B != b.imu[k].a_B || a.imu[k].w_B != b.imu[k].w_B) return false;
    if (a.truth[k].beta_a != b.truth[k].beta_a || a.truth[k].p_NB != b.truth[k].p_NB) return false;
  }
  for (std::size_t k = 0; k < a.gps.size(); ++k) {
    if (a.gps[k].p_N != b.gps[k].p_N || a.gps[k].t_ns != b.gps[k].t_ns) return false;
  }
  return true;
}

TEST(Simulate, SameSeedGivesIdenticalDataAndAnotherSeedDifferentNoise) {
  SimOptions o = Scenario("zigzag_level");
  o.trajectory.duration_s = 20.0;
  const Dataset a = Simulate(o, 42), b = Simulate(o, 42), c = Simulate(o, 43);
  EXPECT_TRUE(SameDataset(a, b));
  ASSERT_EQ(a.imu.size(), c.imu.size());
  EXPECT_NE(a.imu[10].a_B, c.imu[10].a_B);
  EXPECT_NE(a.gps[3].p_N, c.gps[3].p_N);
  EXPECT_EQ(a.truth[10].p_NB, c.truth[10].p_NB);  // the truth does not depend on the seed
}

TEST(Simulate, GpsOptionsDoNotChangeTheImuData) {
  SimOptions o = Scenario("straight_level");
  o.trajectory.duration_s = 20.0;
  SimOptions other_gps = o;
  other_gps.gps.rate_hz = 10.0;
  other_gps.gps.sigma_horizontal_m = 3.0;
  other_gps.gps.report_velocity = true;
  other_gps.gps.available_until_s = -1.0;
  const Dataset a = Simulate(o, 9), b = Simulate(other_gps, 9);
  ASSERT_EQ(a.imu.size(), b.imu.size());
  for (std::size_t k = 0; k < a.imu.size(); ++k) {
    ASSERT_EQ(a.imu[k].a_B, b.imu[k].a_B);
    ASSERT_EQ(a.imu[k].w_B, b.imu[k].w_B);
    ASSERT_EQ(a.truth[k].beta_w, b.truth[k].beta_w);
  }
}

TEST(Simulate, GpsFixesLieOnImuSamplesInsideTheAvailabilityWindow) {
  SimOptions o = Scenario("straight_level");
  const Dataset data = Simulate(o, 2);
  // Default: 5 Hz for t < 30 s.
  ASSERT_EQ(data.gps.size(), 150u);
  for (std::size_t j = 0; j < data.gps.size(); ++j) {
    EXPECT_EQ(data.gps[j].t_ns, static_cast<TimeNs>(j) * 200'000'000);
    EXPECT_EQ(data.gps[j].t_ns % 5'000'000, 0);
    EXPECT_FALSE(data.gps[j].v_N.has_value());
  }
  o.gps.available_from_s = 10.0;
  o.gps.available_until_s = -1.0;
  const Dataset late = Simulate(o, 2);
  ASSERT_EQ(late.gps.size(), 551u);  // 10 s ... 120 s inclusive
  EXPECT_EQ(late.gps.front().t_ns, 10 * kNsPerSecond);
  EXPECT_EQ(late.gps.back().t_ns, 120 * kNsPerSecond);
  // Rates that do not divide the IMU rate still land exactly on IMU samples.
  o.gps.rate_hz = 3.0;
  for (const GpsFix& fix : Simulate(o, 2).gps) EXPECT_EQ(fix.t_ns % 5'000'000, 0);
}

TEST(Simulate, GpsNoiseHasTheConfiguredHorizontalAndVerticalSigma) {
  SimOptions o = Scenario("zigzag_level_long");
  o.gps.rate_hz = 50.0;
  o.gps.available_until_s = -1.0;
  o.gps.report_velocity = true;
  const Dataset data = Simulate(o, 17);
  ASSERT_EQ(data.gps.size(), 20001u);
  std::size_t k = 0;
  Eigen::Array3d s2 = Eigen::Array3d::Zero(), s1 = s2, v2 = s2;
  for (const GpsFix& fix : data.gps) {
    while (data.truth[k].t_ns != fix.t_ns) ++k;
    const Eigen::Array3d e = (fix.p_N - data.truth[k].p_NB).array();
    s1 += e;
    s2 += e * e;
    ASSERT_TRUE(fix.v_N.has_value());
    const Eigen::Array3d ev = (*fix.v_N - data.truth[k].v_N).array();
    v2 += ev * ev;
  }
  const double n = static_cast<double>(data.gps.size());
  // σ estimate from 20001 fixes: ±0.5 % (1σ); ±3 % is a 6σ band.
  const Eigen::Vector3d sigma(0.3, 0.3, 0.5);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(std::sqrt(s2[i] / n), sigma[i], 0.03 * sigma[i]) << i;
    EXPECT_NEAR(s1[i] / n, 0.0, 5.0 * sigma[i] / std::sqrt(n)) << i;
    EXPECT_NEAR(std::sqrt(v2[i] / n), 0.1, 0.003) << i;
  }
  const Eigen::Matrix3d R_p = sigma.cwiseAbs2().asDiagonal();
  EXPECT_LT((data.gps[0].R_p - R_p).norm(), 1e-15);
  EXPECT_LT((data.gps[0].R_v - 0.01 * Eigen::Matrix3d::Identity()).norm(), 1e-15);
}

// ---- Option validation -----------------------------------------------------------------------

TEST(SimOptionsValidate, DefaultsAreValid) {
  for (const std::string& name : ScenarioNames()) {
    EXPECT_NO_THROW(Scenario(name).Validate("sim")) << name;
  }
}

TEST(SimOptionsValidate, BadValuesThrowInputErrorNamingTheField) {
  const auto error_of = [](auto mutate) {
    SimOptions o;
    mutate(o);
    return InputErrorOf([&] { o.Validate("sim"); });
  };
  EXPECT_NE(error_of([](SimOptions& o) {
              o.imu.noise.accel_noise_density = -1.0;
            }).find("sim.imu.noise.accel_noise_density"),
            std::string::npos);
  EXPECT_NE(error_of([](SimOptions& o) { o.imu.rate_hz = 0.0; }).find("sim.imu.rate_hz"),
            std::string::npos);
  EXPECT_NE(error_of([](SimOptions& o) { o.gps.rate_hz = -5.0; }).find("sim.gps.rate_hz"),
            std::string::npos);
  EXPECT_NE(error_of([](SimOptions& o) { o.gps.rate_hz = 400.0; }).find("sim.gps.rate_hz"),
            std::string::npos);
  EXPECT_NE(error_of([](SimOptions& o) {
              o.gps.sigma_vertical_m = -0.1;
            }).find("sim.gps.sigma_vertical_m"),
            std::string::npos);
  EXPECT_NE(error_of([](SimOptions& o) {
              o.trajectory.speed_mps = 0.0;
            }).find("sim.trajectory.speed_mps"),
            std::string::npos);
  EXPECT_NE(error_of([](SimOptions& o) {
              o.trajectory.max_bank_deg = 90.0;
            }).find("sim.trajectory.max_bank_deg"),
            std::string::npos);
  EXPECT_NE(error_of([](SimOptions& o) {
              o.trajectory.file_speed_scale = 0.0;
            }).find("sim.trajectory.file_speed_scale"),
            std::string::npos);
  EXPECT_NE(error_of([](SimOptions& o) {
              o.imu.initial_beta_a.x() = NAN;
            }).find("sim.imu.initial_beta_a"),
            std::string::npos);
  EXPECT_NE(
      error_of([](SimOptions& o) { o.g_N = Eigen::Vector3d(0.0, 0.0, -9.81); }).find("sim.g_N"),
      std::string::npos);
}

TEST(SimOptionsValidate, UnknownScenarioListsTheValidNames) {
  const std::string message = InputErrorOf([] { Scenario("loop_the_loop").Validate("sim"); });
  EXPECT_NE(message.find("sim.scenario"), std::string::npos) << message;
  EXPECT_NE(message.find("loop_the_loop"), std::string::npos) << message;
  for (const std::string& name : ScenarioNames()) {
    EXPECT_NE(message.find(name), std::string::npos) << name;
  }
}

TEST(SimOptionsValidate, ImpossibleGeometryThrowsInputError) {
  SimOptions tight = Scenario("zigzag_level");
  tight.trajectory.max_bank_deg = 2.0;  // corner radius far larger than the legs
  EXPECT_NE(InputErrorOf([&] { MakeTrajectory(tight); }).find("zig-zag"), std::string::npos);
  SimOptions crash = Scenario("straight_descending");
  crash.trajectory.descent_start_agl_m = 120.0;
  EXPECT_NE(InputErrorOf([&] { MakeTrajectory(crash); }).find("descent_start_agl_m"),
            std::string::npos);
  EXPECT_NE(InputErrorOf([] { MakeTrajectory(Scenario("from_file")); }).find("from_file"),
            std::string::npos);
}

}  // namespace
}  // namespace vigil
