#include "vigil/navigator/navigator.h"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "vigil/core/chi2.h"
#include "vigil/core/error.h"
#include "vigil/core/random.h"
#include "vigil/core/so3.h"
#include "vigil/core/units.h"
#include "vigil/eval/metrics.h"
#include "vigil/pipeline/config.h"
#include "vigil/pipeline/run.h"
#include "vigil/sim/simulator.h"

namespace vigil {
namespace {

using Eigen::Vector3d;
using I = ErrorIndex;

// Keeps what the tests look at: the outputs, reports, refusals, and the filter at its start.
class TestSink : public NavigatorSink {
 public:
  void OnEstimate(const NavOutput& out) override {
    last = out;
    ++outputs;
  }
  void OnUpdate(const UpdateReport& r) override { updates.push_back(r); }
  void OnRefusal(const Refusal& r) override { refusals.push_back(r); }
  void OnStatus(NavStatus s, TimeNs t, const std::string& cause) override {
    statuses.push_back(s);
    if (nav && nav->estimator() && !started) {
      started = true;
      x0 = nav->estimator()->state();
      P0 = nav->estimator()->CoreCovariance();
    }
    (void)t, (void)cause;
  }
  const Navigator* nav = nullptr;
  NavOutput last;
  int outputs = 0;
  std::vector<UpdateReport> updates;
  std::vector<Refusal> refusals;
  std::vector<NavStatus> statuses;
  bool started = false;
  NominalState x0;
  Matrix15d P0 = Matrix15d::Zero();
};

Config ShortGpsFlight(double duration_s) {
  Config c;
  c.sim.scenario = "straight_level";
  c.sim.trajectory.duration_s = duration_s;
  c.sim.gps.available_until_s = -1.0;  // GPS the whole flight
  c.estimator.visual.mode = VisualMode::kNone;
  c.integrity.mode = IntegrityMode::kNone;
  return c;
}

// The true state at the dataset's first truth sample, as a given start.
NominalState TruthStart(const Dataset& data) {
  NominalState x0;
  x0.t_ns = data.truth.front().t_ns;
  x0.p_NB = data.truth.front().p_NB;
  x0.q_BN = data.truth.front().q_BN;
  x0.v_B = x0.q_BN * data.truth.front().v_N;
  return x0;
}

// Pushes a dataset in arrival order (fixes `latency_s` after their time of validity).
void Stream(const Dataset& data, Navigator& nav, double latency_s) {
  std::size_t g = 0;
  const TimeNs lat = FromSeconds(latency_s);
  for (const ImuSample& imu : data.imu) {
    while (g < data.gps.size() && data.gps[g].t_ns + lat <= imu.t_ns) nav.Push(data.gps[g++]);
    nav.Push(imu);
  }
  // Fixes valid before the last IMU sample that arrive after it: still delivered.
  while (g < data.gps.size() && data.gps[g].t_ns <= data.imu.back().t_ns) nav.Push(data.gps[g++]);
  nav.Flush();
}

TEST(Navigator, FixDelivered200msLateGivesTheOnTimeEstimate) {
  const Config c = ShortGpsFlight(20.0);
  const Dataset data = Simulate(c.sim, 101);
  EstimatorOptions eo = c.estimator;
  eo.g_N = data.g_N;
  TestSink on_time, late;
  Navigator a(c.navigator, eo, *data.imu_noise, std::nullopt, 0.7, &on_time);
  Navigator b(c.navigator, eo, *data.imu_noise, std::nullopt, 0.7, &late);
  Stream(data, a, 0.0);
  Stream(data, b, 0.2);
  EXPECT_GT(b.stats().late_fused, 50);
  EXPECT_EQ(b.stats().gps_refused, 0);
  ASSERT_EQ(on_time.updates.size(), late.updates.size());
  // Fused at their own time stamps from the reorder buffer: the same filter, step for step.
  EXPECT_LT((on_time.last.estimate.p_NB - late.last.estimate.p_NB).norm(), 1e-6);
  EXPECT_LT((on_time.last.estimate.v_N - late.last.estimate.v_N).norm(), 1e-6);
  EXPECT_EQ(a.status(), NavStatus::kGpsAided);
}

// Keeps every output and counts the GPS updates.
class OutputsSink : public NavigatorSink {
 public:
  void OnEstimate(const NavOutput& out) override { outputs.push_back(out); }
  void OnUpdate(const UpdateReport& r) override {
    if (r.kind == MeasurementKind::kGpsPosition && r.accepted) ++fixes;
  }
  std::vector<NavOutput> outputs;
  int fixes = 0;
};

TEST(Navigator, OutputFirstHandsOutThePredictionBeforeFusing) {
  const Config c = ShortGpsFlight(20.0);
  const Dataset data = Simulate(c.sim, 111);
  EstimatorOptions eo = c.estimator;
  eo.g_N = data.g_N;
  NavigatorOptions first = c.navigator;
  first.output_first = true;
  OutputsSink after_sink, first_sink;
  Navigator a(c.navigator, eo, *data.imu_noise, std::nullopt, 0.7, &after_sink);
  Navigator b(first, eo, *data.imu_noise, std::nullopt, 0.7, &first_sink);
  Stream(data, a, 0.0);
  Stream(data, b, 0.0);
  // The same filter: the same updates, an output at every sample.
  ASSERT_EQ(after_sink.fixes, first_sink.fixes);
  ASSERT_GT(first_sink.fixes, 50);
  ASSERT_EQ(after_sink.outputs.size(), first_sink.outputs.size());
  // The outputs differ only at the samples whose push fused a fix (there the output went out
  // before the fix), by less than the fix's correction; one sample later both have it.
  int differ = 0;
  double worst_equal = 0.0;
  for (std::size_t k = 0; k < first_sink.outputs.size(); ++k) {
    const EstimateSample& x = after_sink.outputs[k].estimate;
    const EstimateSample& y = first_sink.outputs[k].estimate;
    ASSERT_EQ(x.t_ns, y.t_ns);
    const double d = (x.p_NB - y.p_NB).norm();
    if (d > 1e-6) {
      ++differ;
      EXPECT_LT(d, 10.0) << "at " << x.t_ns;  // one fix's correction: metres at most
    } else {
      worst_equal = std::max(worst_equal, d);
    }
  }
  EXPECT_GT(differ, first_sink.fixes / 2);
  EXPECT_LE(differ, first_sink.fixes);
  EXPECT_LT(worst_equal, 1e-6);
}

TEST(Navigator, FixLaterThanTheWindowIsRefusedWithAReason) {
  const Config c = ShortGpsFlight(10.0);
  const Dataset data = Simulate(c.sim, 102);
  EstimatorOptions eo = c.estimator;
  eo.g_N = data.g_N;
  TestSink sink;
  Navigator nav(c.navigator, eo, *data.imu_noise, std::nullopt, 0.7, &sink);
  nav.SetInitialState(TruthStart(data));
  Stream(data, nav, 0.5);  // window 0.3 s
  EXPECT_EQ(nav.init_source(), InitSource::kTruth);
  EXPECT_GT(nav.stats().gps_pushed, 40);
  // All refused but the ones valid within the last window, which Stream delivers after the last
  // IMU sample (they are then no older than the horizon).
  EXPECT_GE(nav.stats().gps_refused, nav.stats().gps_pushed - 2);
  ASSERT_FALSE(sink.refusals.empty());
  EXPECT_EQ(sink.refusals.front().cause, RefusalCause::kTooLate);
  EXPECT_NE(sink.refusals.front().reason.find("delay_window_s"), std::string::npos);
  const TimeNs t_end = data.imu.back().t_ns;
  for (const UpdateReport& u : sink.updates) {
    if (u.kind == MeasurementKind::kGpsPosition) {
      EXPECT_GT(u.t_ns, t_end - FromSeconds(0.3));
    }
  }
}

TEST(Navigator, RefusesBrokenInputWithoutFusingIt) {
  const Config c = ShortGpsFlight(6.0);
  const Dataset data = Simulate(c.sim, 103);
  EstimatorOptions eo = c.estimator;
  eo.g_N = data.g_N;
  TestSink sink;
  Navigator nav(c.navigator, eo, *data.imu_noise, std::nullopt, 0.7, &sink);
  std::size_t g = 0;
  int injected_imu = 0, injected_gps = 0;
  for (std::size_t k = 0; k < data.imu.size(); ++k) {
    while (g < data.gps.size() && data.gps[g].t_ns <= data.imu[k].t_ns) {
      GpsFix bad = data.gps[g];
      bad.p_N.x() = std::numeric_limits<double>::quiet_NaN();
      nav.Push(bad);
      ++injected_gps;
      nav.Push(data.gps[g++]);
    }
    nav.Push(data.imu[k]);
    if (k % 100 == 50) {
      ImuSample nan = data.imu[k];
      nan.t_ns += 1;
      nan.a_B.y() = std::numeric_limits<double>::quiet_NaN();
      nav.Push(nan);
      ImuSample old = data.imu[k];  // same time stamp again
      nav.Push(old);
      ImuSample absurd = data.imu[k];
      absurd.t_ns += 2;
      absurd.a_B.z() = 1e4;
      nav.Push(absurd);
      injected_imu += 3;
    }
  }
  nav.Flush();
  EXPECT_EQ(nav.stats().imu_refused, injected_imu);
  EXPECT_EQ(nav.stats().gps_refused, injected_gps);
  int nan_reasons = 0, stamp_reasons = 0, absurd_reasons = 0, invalid = 0, out_of_order = 0;
  for (const Refusal& r : sink.refusals) {
    nan_reasons += r.reason.find("non-finite") != std::string::npos;
    stamp_reasons += r.reason.find("not increasing") != std::string::npos;
    absurd_reasons += r.reason.find("max_accel") != std::string::npos;
    invalid += r.cause == RefusalCause::kInvalid;
    out_of_order += r.cause == RefusalCause::kOutOfOrder;
  }
  EXPECT_EQ(nan_reasons, injected_imu / 3 + injected_gps);
  EXPECT_EQ(stamp_reasons, injected_imu / 3);
  EXPECT_EQ(absurd_reasons, injected_imu / 3);
  EXPECT_EQ(invalid, 2 * injected_imu / 3 + injected_gps);  // NaN and out-of-range samples
  EXPECT_EQ(out_of_order, injected_imu / 3);
  EXPECT_EQ(nav.init_source(), InitSource::kGps);
  EXPECT_TRUE(sink.last.estimate.p_NB.allFinite());
  EXPECT_EQ(nav.status(), NavStatus::kGpsAided);
}

TEST(Navigator, ShortImuGapIsBridgedALongOneRestarts) {
  const Config c = ShortGpsFlight(16.0);  // 4 s of fixes after the restart to start again
  const Dataset data = Simulate(c.sim, 104);
  EstimatorOptions eo = c.estimator;
  eo.g_N = data.g_N;
  TestSink sink;
  Navigator nav(c.navigator, eo, *data.imu_noise, std::nullopt, 0.7, &sink);
  std::size_t g = 0;
  for (const ImuSample& imu : data.imu) {
    const double t = ToSeconds(imu.t_ns);
    const bool short_gap = t > 4.0 && t < 4.1;  // 0.1 s: bridged in 0.02 s steps
    const bool long_gap = t > 7.0 && t < 8.0;   // 1 s: above max_imu_gap_s
    while (g < data.gps.size() && data.gps[g].t_ns <= imu.t_ns) nav.Push(data.gps[g++]);
    if (!short_gap && !long_gap) nav.Push(imu);
  }
  nav.Flush();
  EXPECT_EQ(nav.stats().imu_gaps_bridged, 1);
  EXPECT_EQ(nav.stats().restarts, 1);
  EXPECT_EQ(nav.init_source(), InitSource::kGps);  // started again from GPS after the gap
  EXPECT_EQ(nav.status(), NavStatus::kGpsAided);
  EXPECT_LT((sink.last.estimate.p_NB - data.truth.back().p_NB).norm(), 3.0);
}

// A filter whose start is wrong and overconfident (a heading 60° off with the configured 0.1°
// σ: a quadrotor's course is not its heading, a restore from a diverged monitor) refuses every
// fix. After navigator.gps_reinit_after_s of that it starts again from GPS + IMU, says so in the
// status stream, and ends where the GPS-aided flight should.
TEST(Navigator, AFilterStartedWrongIsReinitialisedFromGps) {
  const Config c = ShortGpsFlight(40.0);
  const Dataset data = Simulate(c.sim, 109);
  EstimatorOptions eo = c.estimator;
  eo.g_N = data.g_N;
  TestSink sink;
  Navigator nav(c.navigator, eo, *data.imu_noise, std::nullopt, 0.7, &sink);
  NominalState x0 = TruthStart(data);
  const Eigen::Quaterniond yaw60(Eigen::AngleAxisd(60.0 * kDegToRad, Vector3d::UnitZ()));
  x0.q_BN = x0.q_BN * yaw60;  // R_BN R_N'N: the body turned 60° about down, v_B kept
  nav.SetInitialState(x0);
  Stream(data, nav, 0.0);
  EXPECT_EQ(nav.stats().gps_reinits, 1);
  EXPECT_EQ(nav.init_source(), InitSource::kGps);
  EXPECT_EQ(nav.status(), NavStatus::kGpsAided);
  // The status stream: started (dead reckoning, then GPS-aided), initialising again, aided.
  ASSERT_GE(sink.statuses.size(), 4u);
  EXPECT_NE(std::find(sink.statuses.begin() + 1, sink.statuses.end(), NavStatus::kInitialising),
            sink.statuses.end());
  EXPECT_LT((sink.last.estimate.p_NB - data.truth.back().p_NB).norm(), 2.0);
}

// ... but fixes that jump (a spoofer's step, a receiver glitch) are the GPS's fault: the
// filter refuses them and flies on, neither starting again from them nor calling itself
// diverged. (Without an integrity monitor nothing stops the filter from accepting the jumped
// track once its own σ has grown to cover the jump: here, with the camera off and the start's
// heading σ covering the crab, after about 13 s of the 15.)
TEST(Navigator, FixesThatJumpDoNotReinitialiseTheFilter) {
  Config c = ShortGpsFlight(30.0);
  c.sim.gps.attack.type = GpsAttackType::kJump;
  c.sim.gps.attack.start_s = 15.0;
  c.sim.gps.attack.magnitude_m = 50.0;
  const Dataset data = Simulate(c.sim, 110);
  EstimatorOptions eo = c.estimator;
  eo.g_N = data.g_N;
  TestSink sink;
  Navigator nav(c.navigator, eo, *data.imu_noise, std::nullopt, 0.7, &sink);
  Stream(data, nav, 0.0);
  EXPECT_EQ(nav.init_source(), InitSource::kGps);
  EXPECT_EQ(nav.stats().gps_reinits, 0);
  EXPECT_NE(nav.status(), NavStatus::kDiverged);
  EXPECT_NE(nav.status(), NavStatus::kInitialising);
  int refused_after_jump = 0;
  for (const UpdateReport& u : sink.updates) {
    if (u.kind == MeasurementKind::kGpsPosition && u.t_ns > FromSeconds(15.5) && !u.accepted) {
      ++refused_after_jump;
    }
  }
  EXPECT_GT(refused_after_jump, 5 * 5);  // more than gps_reinit_after_s of them
}

// The initial error of the GPS + IMU initialisation against its own covariance, 20 seeds
// (101-120): the full 15-dof NEES (tilt correlated with the accelerometer bias) and the
// position and velocity blocks, inside the two-sided 99 % bounds of their Monte Carlo mean.
// Attitude is only bounded above: the heading σ has a floor for sideslip and wind
// (navigator.init.heading_sigma_deg) which the simulated coordinated flight does not have.
TEST(Navigator, GpsInitialisationErrorIsConsistentWithItsCovariance) {
  for (const std::string scenario : {"straight_level", "zigzag_level"}) {
    double nees_all = 0.0, nees_p = 0.0, nees_v = 0.0, nees_th = 0.0, nees_bw = 0.0;
    constexpr int kSeeds = 20;
    for (int seed = 101; seed < 101 + kSeeds; ++seed) {
      Config c = ShortGpsFlight(8.0);
      c.sim.scenario = scenario;
      const Dataset data = Simulate(c.sim, seed);
      EstimatorOptions eo = c.estimator;
      eo.g_N = data.g_N;
      TestSink sink;
      Navigator nav(c.navigator, eo, *data.imu_noise, std::nullopt, 0.7, &sink);
      sink.nav = &nav;
      Stream(data, nav, 0.0);
      ASSERT_TRUE(sink.started) << scenario << " seed " << seed;
      ASSERT_EQ(nav.init_source(), InitSource::kGps);
      const TruthSample t = InterpolateTruth(data.truth, sink.x0.t_ns);
      Vector15d e;
      e << t.p_NB - sink.x0.p_NB, AttitudeError(t.q_BN, sink.x0.q_BN), t.v_N - sink.x0.v_N(),
          t.beta_a - sink.x0.beta_a, t.beta_w - sink.x0.beta_w;
      const Matrix15d& P = sink.P0;
      nees_all += e.dot(P.fullPivLu().solve(e));
      nees_p +=
          e.segment<3>(I::kP).dot(P.block<3, 3>(I::kP, I::kP).inverse() * e.segment<3>(I::kP));
      nees_v +=
          e.segment<3>(I::kV).dot(P.block<3, 3>(I::kV, I::kV).inverse() * e.segment<3>(I::kV));
      nees_th += e.segment<3>(I::kTheta).dot(P.block<3, 3>(I::kTheta, I::kTheta).inverse() *
                                             e.segment<3>(I::kTheta));
      // The gyro bias from the window's mean rate minus the flight path's rotation.
      nees_bw += e.segment<3>(I::kBetaW).dot(P.block<3, 3>(I::kBetaW, I::kBetaW).inverse() *
                                             e.segment<3>(I::kBetaW));
      EXPECT_LT((P.block<3, 3>(I::kBetaW, I::kBetaW).trace()), 0.1 * 3 * 0.05 * 0.05)
          << scenario << " seed " << seed << ": gyro bias left at its prior";
    }
    auto lo = [&](int dof) { return ChiSquareQuantile(0.005, dof * kSeeds) / kSeeds; };
    auto hi = [&](int dof) { return ChiSquareQuantile(0.995, dof * kSeeds) / kSeeds; };
    nees_all /= kSeeds, nees_p /= kSeeds, nees_v /= kSeeds, nees_th /= kSeeds, nees_bw /= kSeeds;
    // Bounded above only: the attitude part of the gyro-bias σ (δ(R_BN ω_N) = [ω_B]× δθ) uses
    // an isotropic bound on the attitude variance, conservative by design (measured 1.6).
    EXPECT_LT(nees_bw, hi(3)) << scenario;
    EXPECT_LT(nees_all, hi(15)) << scenario;
    EXPECT_GT(nees_p, lo(3)) << scenario;
    EXPECT_LT(nees_p, hi(3)) << scenario;
    EXPECT_GT(nees_v, lo(3)) << scenario;
    EXPECT_LT(nees_v, hi(3)) << scenario;
    EXPECT_LT(nees_th, hi(3)) << scenario;
    RecordProperty(scenario + "_nees15", std::to_string(nees_all));
    std::printf("%s: initial NEES 15-dof %.2f, p %.2f, v %.2f, θ %.2f, βω %.2f\n", scenario.c_str(),
                nees_all, nees_p, nees_v, nees_th, nees_bw);
  }
}

// A rate that varies over the GPS window by more than the gyro noise explains is not the
// constant rotation of the flight path: the gyro bias keeps its prior.
TEST(Navigator, GpsStartKeepsTheGyroBiasPriorWhenTheRateVaried) {
  Config c = ShortGpsFlight(8.0);
  c.sim.imu.noise.gyro_noise_density *= 10.0;  // the filter believes the nominal noise
  c.estimator.imu_noise_from_dataset = false;
  // The fit's start (GyroBiasInFlight alone); the alignment estimates the bias from its prior
  // and is tested in in_flight_alignment_test.cc.
  c.navigator.init.in_flight_alignment = false;
  const Dataset data = Simulate(c.sim, 109);
  EstimatorOptions eo = c.estimator;
  eo.g_N = data.g_N;
  TestSink sink;
  Navigator nav(c.navigator, eo, c.estimator.imu_noise, std::nullopt, 0.7, &sink);
  sink.nav = &nav;
  Stream(data, nav, 0.0);
  ASSERT_TRUE(sink.started);
  ASSERT_EQ(nav.init_source(), InitSource::kGps);
  const double prior = c.estimator.initial.beta_w_rps;
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(std::sqrt(sink.P0(I::kBetaW + i, I::kBetaW + i)), prior, 1e-6);
    EXPECT_EQ(sink.x0.beta_w[i], 0.0);
  }
}

// The visual-inertial filter started from GPS + IMU stays consistent in attitude: before the
// gyro bias was estimated at the start, the filter's attitude turned with the unknown bias
// (≈ 3°/s) while the aircraft flew straight, and the linearised model took that turn as the
// rotation that separates tilt from the accelerometer bias: roll σ fell from 3.4° to 0.5° in
// 10 s with its error still ≈ 6° (seed 1; MC attitude NEES 90–140 over seeds 1–20). With the
// gyro bias from the window's mean rate the MC attitude NEES was 9.0, with first-estimate
// Jacobians for the SLAM landmarks 5.3.
McNees GpsStartedStraightFlightNees(double alignment_min_turn_deg) {
  constexpr int kSeeds = 10;
  std::vector<std::vector<ErrorSample>> runs;
  for (int seed = 101; seed < 101 + kSeeds; ++seed) {
    Config c;
    c.sim.scenario = "straight_level";
    c.sim.trajectory.duration_s = 25.0;  // within the 30 s of GPS
    c.integrity.mode = IntegrityMode::kNone;
    c.navigator.init.alignment_min_turn_deg = alignment_min_turn_deg;
    const RunRecord rec = RunScenario(c, seed);
    EXPECT_EQ(rec.metrics.init_source, "gps") << seed;
    runs.push_back(rec.errors);
  }
  McNees mc = MonteCarloNees(runs);
  std::printf("MC NEES att %.2f, pos %.2f, 95 %% bounds [%.2f, %.2f]\n", mc.grand_mean_att,
              mc.grand_mean_pos, mc.lower, mc.upper);
  return mc;
}

// The in-flight alignment over the window's IMU (forced here on a straight leg: tilt and both
// biases fitted together) is consistent: 3.79 in [1.68, 4.70].
TEST(Navigator, GpsStartedMsckfStaysConsistentInAttitudeFromTheInFlightAlignment) {
  const McNees mc = GpsStartedStraightFlightNees(0.0);
  EXPECT_LT(mc.grand_mean_att, mc.upper);
  EXPECT_GT(mc.grand_mean_att, mc.lower);
  EXPECT_LT(mc.grand_mean_pos, mc.upper);
  EXPECT_GT(mc.grand_mean_pos, mc.lower);
}

// The default start on a straight leg is the fit's (the alignment only in a turn: on straight
// legs its tilt is the looser one and one glider glide diverged from it). Without the
// magnetometer its MC attitude NEES was 5.5 (bounds [1.68, 4.70]): yaw and the z-gyro bias are
// unobservable on a straight leg with GPS alone. The magnetometer with the stated declination
// (on by default since issue 12) bounds them.
TEST(Navigator, GpsStartedMsckfStaysConsistentInAttitude) {
  const McNees mc = GpsStartedStraightFlightNees(NavInitOptions{}.alignment_min_turn_deg);
  EXPECT_LT(mc.grand_mean_att, mc.upper);
  EXPECT_GT(mc.grand_mean_att, mc.lower);
  EXPECT_LT(mc.grand_mean_pos, mc.upper);
  EXPECT_GT(mc.grand_mean_pos, mc.lower);
}

TEST(Navigator, StaticAlignmentWithoutGpsEstimatesTiltAndGyroBias) {
  // A vehicle at rest, tilted, with a gyro bias; z-up world as in EuRoC.
  const Vector3d g_N(0.0, 0.0, -9.81);
  const Eigen::Quaterniond q_BN = ExpQ(Vector3d(0.05, -0.03, 0.8));
  const Vector3d beta_w(0.002, -0.003, 0.001);
  ImuNoise noise;
  noise.accel_noise_density = 2e-3;
  noise.gyro_noise_density = 1.7e-4;
  Rng rng(105);
  EstimatorOptions eo;
  eo.g_N = g_N;
  eo.visual.mode = VisualMode::kNone;
  NavigatorOptions no;
  TestSink sink;
  Navigator nav(no, eo, noise, std::nullopt, 0.7, &sink);
  sink.nav = &nav;
  const double dt = 0.005;
  for (int k = 0; k < 600; ++k) {
    ImuSample s;
    s.t_ns = FromSeconds(k * dt);
    s.a_B = q_BN * (-g_N) + noise.accel_noise_density / std::sqrt(dt) * rng.NormalVector<3>();
    s.w_B = beta_w + noise.gyro_noise_density / std::sqrt(dt) * rng.NormalVector<3>();
    nav.Push(s);
  }
  nav.Flush();
  ASSERT_TRUE(sink.started);
  EXPECT_EQ(nav.init_source(), InitSource::kStatic);
  const Vector3d e_th = AttitudeError(q_BN, sink.x0.q_BN);
  // Tilt (rotation about axes perpendicular to gravity in B) from the accelerometer: its error
  // is the accelerometer bias (none here) and noise, within 3σ of P0.
  const Vector3d up_B = (q_BN * (-g_N)).normalized();
  const Vector3d tilt = e_th - e_th.dot(up_B) * up_B;
  EXPECT_LT(tilt.norm(), 1e-3);
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(std::abs(sink.x0.beta_w[i] - beta_w[i]), 3.0 * std::sqrt(sink.P0(12 + i, 12 + i)));
  }
  EXPECT_LT(sink.x0.v_N().norm(), 1e-9);
  EXPECT_LT(sink.x0.p_NB.norm(), 1e-9);  // the gauge: the local origin
  EXPECT_EQ(nav.status(), NavStatus::kDeadReckoning);
}

TEST(Navigator, ImuWithAbsurdNoiseIsRefusedNotFused) {
  Config c = ShortGpsFlight(20.0);
  c.sim.imu.noise.accel_noise_density *= 1000.0;  // 1000 m/s² per sample: beyond max_accel_mps2
  const RunRecord rec = RunScenario(c, 108);
  EXPECT_GT(rec.metrics.imu_refused, 1000);
  EXPECT_EQ(rec.metrics.status_final, "initialising");  // never enough sane samples to start
}

// A broken IMU diverges every filter: the re-initialisation from GPS + IMU after the first
// divergence (navigator.gps_reinit_after_s) is lost again within gps_reinit_min_interval_s, and
// that is final.
TEST(Navigator, BrokenImuIsDetectedAsDivergence) {
  Config c = ShortGpsFlight(60.0);
  c.sim.imu.noise.gyro_noise_density *= 1000.0;  // 100 °/s per sample; the filter believes 0.1
  c.estimator.imu_noise_from_dataset = false;
  const RunRecord rec = RunScenario(c, 106);
  EXPECT_EQ(rec.metrics.status_final, "diverged");
  EXPECT_GE(rec.metrics.nav_reinits, 1);
  EXPECT_TRUE(std::isfinite(rec.metrics.diverged_at_s));
  EXPECT_FALSE(rec.metrics.diverged_cause.empty());
  std::printf("diverged at %.2f s: %s\n", rec.metrics.diverged_at_s,
              rec.metrics.diverged_cause.c_str());
}

TEST(Navigator, HealthyFlightDoesNotDiverge) {
  Config c = ShortGpsFlight(40.0);
  const RunRecord rec = RunScenario(c, 107);
  EXPECT_EQ(rec.metrics.status_final, "ok");
  EXPECT_EQ(rec.metrics.init_source, "gps");
  EXPECT_EQ(rec.metrics.eval_alignment, "none");
  EXPECT_FALSE(std::isfinite(rec.metrics.diverged_at_s));
}

TEST(Navigator, OptionsAreValidated) {
  NavigatorOptions o;
  o.delay_window_s = -1.0;
  EXPECT_THROW(o.Validate("navigator"), InputError);
}

}  // namespace
}  // namespace vigil
