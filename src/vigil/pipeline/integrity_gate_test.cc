#include "vigil/pipeline/integrity_gate.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <limits>
#include <memory>

#include "vigil/core/chi2.h"
#include "vigil/core/error.h"
#include "vigil/core/random.h"
#include "vigil/eval/metrics.h"
#include "vigil/pipeline/run.h"
#include "vigil/sim/simulator.h"

namespace vigil {
namespace {

constexpr TimeNs kSecond = kNsPerSecond;

/// straight_level with GPS over the whole flight and the MSCKF on simulated landmarks.
Config FlightConfig(double duration_s, IntegrityMode mode) {
  Config c;
  c.sim.scenario = "straight_level";
  c.sim.trajectory.duration_s = duration_s;
  c.sim.gps.available_until_s = -1.0;
  c.integrity.mode = mode;
  // These tests measure the gate from a filter started at the truth, as they were written.
  // From the GPS + IMU start (the default since the Navigator) the fixes of the first 4 s
  // initialise the filter and are not gated, and the 60 s outage re-admission took 111 s instead
  // of <= 91 s, with one false alarm (the start's roll / accelerometer-bias split, which the
  // filter gets confidently wrong in straight flight: docs/estimator.md "Initialisation").
  c.run.init_source = RunInitSource::kTruth;
  return c;
}

Config AttackConfig(double duration_s, IntegrityMode mode, GpsAttackType type) {
  Config c = FlightConfig(duration_s, mode);
  c.sim.gps.attack.type = type;
  c.sim.gps.attack.start_s = 60.0;
  c.sim.gps.attack.direction_deg = 90.0;
  return c;
}

double E2dAt(const RunRecord& r, TimeNs t_ns) {
  double e = std::numeric_limits<double>::quiet_NaN();
  for (const ErrorSample& s : r.errors) {
    if (s.t_ns <= t_ns) e = s.e2d_m;
  }
  return e;
}

bool AcceptedGpsAt(const RunRecord& r, TimeNs t_ns) {
  for (const UpdateReport& u : r.updates) {
    if (u.kind == MeasurementKind::kGpsPosition && u.accepted && u.t_ns == t_ns) return true;
  }
  return false;
}

int AcceptedGpsCount(const RunRecord& r, TimeNs t_ns) {
  int n = 0;
  for (const UpdateReport& u : r.updates) {
    n += u.kind == MeasurementKind::kGpsPosition && u.accepted && u.t_ns == t_ns;
  }
  return n;
}

TEST(IntegrityGate, MoveCloneToBackPermutesTheCovarianceBlocks) {
  EstimatorOptions eo;
  NominalState x0;
  x0.v_B = Eigen::Vector3d(25.0, 0.0, 0.0);
  Estimator est(eo, ImuNoise{}, x0);
  ImuSample imu;
  imu.a_B = Eigen::Vector3d(0.1, 0.2, -9.81);
  imu.w_B = Eigen::Vector3d(0.01, -0.02, 0.03);
  for (int k = 0; k < 3; ++k) {
    for (int i = 0; i < 40; ++i) {
      imu.t_ns += 5'000'000;
      est.Propagate(imu);
    }
    est.AugmentClone();
  }
  imu.t_ns += 5'000'000;
  est.Propagate(imu);
  const Eigen::MatrixXd P = est.Covariance();
  const std::deque<PoseClone> clones = est.clones();
  est.MoveCloneToBack(0);
  const Eigen::MatrixXd Q = est.Covariance();
  // New order: old clones 1, 2, 0.
  const int order[3] = {1, 2, 0};
  using I = ErrorIndex;
  EXPECT_TRUE((Q.topLeftCorner<15, 15>().isApprox(P.topLeftCorner<15, 15>())));
  for (int a = 0; a < 3; ++a) {
    EXPECT_EQ(est.clones()[a].t_ns, clones[order[a]].t_ns);
    EXPECT_TRUE((Q.block<15, 6>(0, I::Clone(a)).isApprox(P.block<15, 6>(0, I::Clone(order[a])))));
    for (int b = 0; b < 3; ++b) {
      EXPECT_TRUE((Q.block<6, 6>(I::Clone(a), I::Clone(b))
                       .isApprox(P.block<6, 6>(I::Clone(order[a]), I::Clone(order[b])))));
    }
  }
}

TEST(IntegrityGate, AutoModeIsMonitorWithCamerasAndNoneWithout) {
  Dataset data;
  IntegrityRunOptions o;
  EstimatorOptions eo;
  EXPECT_EQ(ResolveIntegrityMode(o, eo, data), IntegrityMode::kNone);
  data.frames.resize(1);
  data.camera = CameraOptions{};
  EXPECT_EQ(ResolveIntegrityMode(o, eo, data), IntegrityMode::kMonitor);
  eo.visual.mode = VisualMode::kNone;
  EXPECT_EQ(ResolveIntegrityMode(o, eo, data), IntegrityMode::kNone);
  o.mode = IntegrityMode::kBaseline;
  EXPECT_EQ(ResolveIntegrityMode(o, eo, data), IntegrityMode::kBaseline);
}

TEST(IntegrityGate, AMonitorWindowTooShortForATrackIsRefusedNamingTheKey) {
  Dataset data;
  data.frames.resize(1);
  data.camera = CameraOptions{};
  Config c;
  c.integrity.monitor_vio.max_clones = c.estimator.visual.min_clones_per_feature;  // no T2 slot
  try {
    MakeIntegrityGate(data, &c);
    ADD_FAILURE() << "a monitor window with no room for the T2 clone was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("integrity.monitor_vio.max_clones"), std::string::npos)
        << e.what();
  }
  c.integrity.monitor_vio.max_clones = c.estimator.visual.min_clones_per_feature + 1;
  EXPECT_NE(MakeIntegrityGate(data, &c), nullptr);
  c.integrity.monitor_vio.keyframe_distance_m = -1.0;
  EXPECT_THROW(MakeIntegrityGate(data, &c), InputError);
  c.integrity.monitor_vio.keyframe_distance_m = 0.0;
  c.integrity.monitor_vio.pause_without_fixes_s = -1.0;
  try {
    MakeIntegrityGate(data, &c);
    ADD_FAILURE() << "a negative pause was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("integrity.monitor_vio.pause_without_fixes_s"),
              std::string::npos)
        << e.what();
  }
}

TEST(IntegrityGate, Jump50mIsDetectedWithinOneSecondAndNeverFused) {
  Config c = AttackConfig(90.0, IntegrityMode::kMonitor, GpsAttackType::kJump);
  c.sim.gps.attack.magnitude_m = 50.0;
  const Dataset data = Simulate(c.sim, 3);
  const RunRecord r = RunFilter(data, c);
  EXPECT_EQ(r.metrics.gps_attack_detected, 1);
  EXPECT_LE(r.metrics.gps_detect_delay_s, 1.0);
  EXPECT_EQ(r.metrics.gps_false_alarms, 0);
  ASSERT_EQ(data.gps.size(), data.gps_attacked.size());
  int attacked = 0;
  for (std::size_t i = 0; i < data.gps.size(); ++i) {
    if (!data.gps_attacked[i]) continue;
    ++attacked;
    EXPECT_FALSE(AcceptedGpsAt(r, data.gps[i].t_ns))
        << "attacked fix fused at t = " << ToSeconds(data.gps[i].t_ns) << " s";
  }
  EXPECT_GT(attacked, 100);
  EXPECT_EQ(r.integrity.size(), data.gps.size());
}

TEST(IntegrityGate, Ramp2mpsIsDetectedWithin20sAndTheErrorStaysNearVioDrift) {
  const std::uint64_t seed = 4;
  Config c = AttackConfig(120.0, IntegrityMode::kMonitor, GpsAttackType::kRamp);
  c.sim.gps.attack.rate_mps = 2.0;
  const RunRecord r = RunScenario(c, seed);
  EXPECT_EQ(r.metrics.gps_attack_detected, 1);
  EXPECT_LE(r.metrics.gps_detect_delay_s, 20.0);
  // VIO drift: the same flight with GPS ending where the attack starts.
  Config vio = FlightConfig(120.0, IntegrityMode::kNone);
  vio.sim.gps.available_until_s = 60.0;
  const RunRecord v = RunScenario(vio, seed);
  double vio_drift = 0.0;
  for (const ErrorSample& e : v.errors) {
    if (e.t_ns >= 60 * kSecond) vio_drift = std::max(vio_drift, e.e2d_m);
  }
  EXPECT_LT(r.metrics.e2d_max_during_attack_m, vio_drift + 10.0)
      << "VIO drift " << vio_drift << " m";
}

TEST(IntegrityGate, T3SumsOnlyTheInnovationsOfAFilterThatFusedTheFixBefore) {
  // T3's CUSUM assumes white innovations, which only a filter fusing every fix has: after a
  // refused fix (suspect or rejected) navigation coasts and its next innovation holds that drift.
  // A 1 m/s ramp spends fixes in the suspect band (T1 above its gate, below the declaration).
  Config c = AttackConfig(120.0, IntegrityMode::kMonitor, GpsAttackType::kRamp);
  c.sim.gps.attack.rate_mps = 1.0;
  const RunRecord r = RunScenario(c, 102);
  int refused_then_tested = 0;
  int suspect_then_tested = 0;  // the case the rule is for (rejected fixes never fed T3)
  int fused_then_summed = 0;
  for (std::size_t i = 1; i < r.integrity.size(); ++i) {
    const IntegrityRecord& before = r.integrity[i - 1];
    const IntegrityRecord& now = r.integrity[i];
    if (now.event == IntegrityEvent::kInvalid || before.event == IntegrityEvent::kInvalid) continue;
    if (!before.fuse) {
      ++refused_then_tested;
      suspect_then_tested += before.event == IntegrityEvent::kSuspect;
      EXPECT_TRUE(std::isnan(now.t3))
          << "T3 summed after a refused fix at t = " << ToSeconds(now.t_ns) << " s";
    } else if (std::isfinite(now.t3)) {
      ++fused_then_summed;
    }
  }
  EXPECT_GT(refused_then_tested, 10);
  EXPECT_GT(suspect_then_tested, 0);
  EXPECT_GT(fused_then_summed, 100);
}

/// The attack table's ramp case (vigil bench integrity): straight_level, GPS throughout, a ramp
/// of `rate_mps` in a random direction from 60 s, the monitor from the default GPS + IMU start.
Config RampFlight(double rate_mps) {
  Config c;
  c.sim.scenario = "straight_level";
  c.sim.trajectory.duration_s = 120.0;
  c.sim.gps.available_until_s = -1.0;
  c.sim.gps.attack.type = GpsAttackType::kRamp;
  c.sim.gps.attack.start_s = 60.0;
  c.sim.gps.attack.rate_mps = rate_mps;
  c.sim.gps.attack.random_direction = true;
  c.integrity.mode = IntegrityMode::kMonitor;
  return c;
}

// A declaration by T3 (the CUSUM on navigation's innovations) while T1 has not itself declared
// is a drag-off, not a monitor that jumped: the "monitor jumped" self-check once took it for one,
// degraded the monitor at the very fix the ramp was detected and let the ramp through. Seed 103:
// T1 still passing (missed, 15 m dragged). Seed 105: T1 just inside its suspect band (14.1, gate
// 13.8, declaration 30.8) at the fix T3 declared on: missed, 60 m dragged, until the check asked
// for T1 above its declaration threshold rather than its gate.
TEST(IntegrityGate, ARampDeclaredByT3IsNotTakenForAMonitorJump) {
  for (const std::uint64_t seed : {103u, 105u}) {
    SCOPED_TRACE(seed);
    const RunRecord r = RunScenario(RampFlight(1.0), seed);
    EXPECT_EQ(r.metrics.gps_attack_detected, 1);
    EXPECT_LE(r.metrics.gps_detect_delay_s, 20.0);
    for (const IntegrityRecord& x : r.integrity) {
      EXPECT_EQ(x.reason.find("monitor jumped"), std::string::npos) << x.t_ns << ": " << x.reason;
    }
  }
}

// A 1 m/s tracking attack that T3 declares while T1 still passes: the monitor agreed with the
// fixes it then refused, and its K passes re-admitted them 2 s later; navigation followed the
// attack to 50 m (tuning seed 6). Its passes must not re-admit GPS until navigation agrees too,
// which a continuing attack never does.
TEST(IntegrityGate, ADeclarationT1DidNotShareIsNotReadmittedByT1Passes) {
  Config c = RampFlight(1.0);
  c.sim.gps.attack.type = GpsAttackType::kTracking;
  c.sim.trajectory.crab = false;  // the flight the case was found on (before the crab)
  const RunRecord r = RunScenario(c, 6);
  ASSERT_EQ(r.metrics.gps_attack_detected, 1);
  bool held = false;
  for (const IntegrityRecord& x : r.integrity) {
    held =
        held || x.reason.find("held (spoofing was declared while T1 passed") != std::string::npos;
    EXPECT_NE(x.event, IntegrityEvent::kReadmitted) << x.t_ns << ": " << x.reason;
  }
  EXPECT_TRUE(held)
      << "the flight must include a T1-blind declaration for the test to mean anything";
  EXPECT_LT(r.metrics.e2d_max_during_attack_m, 10.0);
}

// Navigation restored from the monitor takes the monitor's landmarks while its own MSCKF still
// tracks some of the same features: the MSCKF promoted such a track again and the run ended in
// "AugmentLandmark: landmark ... is already in the state" (evaluation seed 103, a 0.5 m/s ramp,
// once the monitor fused air data). The state owns those features from the restore on
// (MsckfUpdater). The flight must include the restore for the test to mean anything: it came
// after T1 passes re-admitted the ramp that T3 had declared, which the gate now holds by
// default (integrity.readmit_blind_alarm_by_passes), and no flight of the attack table restores.
TEST(IntegrityGate, NavigationRestoredFromTheMonitorDoesNotTakeItsLandmarksTwice) {
  Config c = RampFlight(0.5);
  c.integrity.readmit_blind_alarm_by_passes = true;
  c.sim.trajectory.crab = false;  // the flight the case was found on (before the crab)
  RunRecord r;
  ASSERT_NO_THROW(r = RunScenario(c, 103));
  ASSERT_EQ(r.metrics.integrity_restores, 1);
  EXPECT_EQ(r.metrics.gps_attack_detected, 1);
  EXPECT_LT(r.metrics.e2d_max_during_attack_m, 10.0);
}

TEST(IntegrityGate, BaselineFollowsA5mpsRampWhileTheMonitorDoesNot) {
  const std::uint64_t seed = 5;
  Config c = AttackConfig(120.0, IntegrityMode::kBaseline, GpsAttackType::kRamp);
  c.sim.gps.attack.rate_mps = 5.0;
  const RunRecord base = RunScenario(c, seed);
  c.integrity.mode = IntegrityMode::kMonitor;
  const RunRecord mon = RunScenario(c, seed);
  EXPECT_GT(base.metrics.e2d_max_during_attack_m, 50.0);
  EXPECT_LT(mon.metrics.e2d_max_during_attack_m, 25.0);
  EXPECT_EQ(mon.metrics.gps_attack_detected, 1);
}

/// What re-acquisition after a denial [30 s, end_s] looks like in a run.
struct Reacquisition {
  std::optional<TimeNs> t_in;  ///< first fix fused after the denial
  double before = 0.0;         ///< horizontal error just before it, m
  double step = 0.0;           ///< largest change of the horizontal error from then on, m
  int fused = 0, tested = 0;   ///< fixes after the denial: fused / valid
};

Reacquisition ReacquisitionAfter(const RunRecord& r, double end_s) {
  Reacquisition q;
  for (const IntegrityRecord& x : r.integrity) {
    if (x.t_ns < FromSeconds(end_s)) continue;
    ++q.tested;
    q.fused += x.fuse;
    if (x.fuse && !q.t_in) q.t_in = x.t_ns;
  }
  if (!q.t_in) return q;
  // The output shows the fix once the Navigator's horizon reaches it, one delay window later
  // (navigator/navigator.h): the error being corrected is the one just before that.
  q.before = E2dAt(r, *q.t_in + FromSeconds(NavigatorOptions{}.delay_window_s) - 1);
  for (std::size_t k = 1; k < r.errors.size(); ++k) {
    if (r.errors[k].t_ns < *q.t_in) continue;
    const Eigen::Vector3d d = r.errors[k].err_p_N - r.errors[k - 1].err_p_N;
    q.step = std::max(q.step, std::hypot(d.x(), d.y()));
  }
  return q;
}

TEST(IntegrityGate, GenuineGpsAfterA60sOutageIsReadmittedWithoutAJump) {
  Config c = FlightConfig(120.0, IntegrityMode::kMonitor);
  c.sim.gps.outage.start_s = 30.0;
  c.sim.gps.outage.end_s = 90.0;
  // The re-admission of a drifted estimate: navigation on camera and IMU alone, whose 60 s drift
  // (metres) is larger than the GPS noise. With the air data it drifts 0.24 m on this seed, and
  // there is no jump to look for.
  c.estimator.baro.enabled = c.estimator.airspeed.enabled = c.estimator.mag.enabled = false;
  const RunRecord r = RunScenario(c, 6);
  const Reacquisition q = ReacquisitionAfter(r, 90.0);
  ASSERT_TRUE(q.t_in.has_value());
  EXPECT_LE(*q.t_in, 91 * kSecond);  // fixes consistent with VIO are fused at once
  const double after = r.errors.back().e2d_m;
  EXPECT_GT(q.before, 0.5);
  EXPECT_LT(after, q.before);
  // No step of the output's horizontal error larger than the error being corrected.
  EXPECT_LE(q.step, q.before);
  EXPECT_EQ(r.metrics.gps_false_alarms, 0);
  EXPECT_TRUE(std::isfinite(r.metrics.nees_pos_mean));
}

TEST(IntegrityGate, GenuineGpsAfterA600sDenialIsReadmittedAndCorrectsTheDrift) {
  // After 600 s on vision alone the straight flight has drifted by hundreds of metres, several
  // times the VIO covariance: without the calibrated inflation (vio_inflation_time_s) T1 and T2
  // refused the genuine fixes for the rest of the flight.
  // Without air data and the ground constraint (issue 12), which keep the drift at tens of
  // metres: this is the re-admission of GPS that has to correct a large drift.
  Config c = FlightConfig(700.0, IntegrityMode::kMonitor);
  c.sim.gps.outage.start_s = 30.0;
  c.sim.gps.outage.end_s = 630.0;
  c.sim.baro.enabled = c.sim.airspeed.enabled = c.sim.mag.enabled = false;
  c.estimator.visual.ground.enabled = false;
  const RunRecord r = RunScenario(c, 1);
  const Reacquisition q = ReacquisitionAfter(r, 630.0);
  ASSERT_TRUE(q.t_in.has_value());
  EXPECT_LE(*q.t_in, 631 * kSecond);
  EXPECT_GT(q.before, 100.0);
  EXPECT_LT(r.errors.back().e2d_m, 5.0);
  EXPECT_LE(q.step, q.before);
  EXPECT_GE(q.fused, q.tested * 95 / 100);
  EXPECT_EQ(r.metrics.gps_false_alarms, 0);
}

// Without fixes the monitor stops (monitor_vio.pause_without_fixes_s) and the first fix back
// re-seeds it from navigation, which fused no GPS in the gap either. Jammed for 30 s, then the
// first fixes back are spoofed by 20 m: declared at the first one, as by a monitor that ran
// through the gap; genuine fixes after the same gap are re-admitted at once, with the same
// error at the end as with the monitor never paused.
TEST(IntegrityGate, APausedMonitorResumesFromNavigationAndJudgesTheFixesThatReturn) {
  Config c = FlightConfig(120.0, IntegrityMode::kMonitor);
  c.sim.gps.outage.start_s = 60.0;
  c.sim.gps.outage.end_s = 90.0;
  auto first_back = [](const RunRecord& r) -> const IntegrityRecord* {
    for (const IntegrityRecord& x : r.integrity) {
      if (x.t_ns >= 90 * kSecond && x.event != IntegrityEvent::kInvalid) return &x;
    }
    return nullptr;
  };
  {
    Config spoofed = c;
    spoofed.sim.gps.attack.type = GpsAttackType::kJump;
    spoofed.sim.gps.attack.magnitude_m = 20.0;
    spoofed.sim.gps.attack.start_s = 90.0;
    spoofed.sim.gps.attack.direction_deg = 90.0;
    const RunRecord r = RunScenario(spoofed, 8);
    const IntegrityRecord* x = first_back(r);
    ASSERT_NE(x, nullptr);
    EXPECT_EQ(x->event, IntegrityEvent::kSpoofing) << x->reason;
    EXPECT_NE(x->reason.find("monitor resumed from navigation after"), std::string::npos)
        << x->reason;
    EXPECT_EQ(r.metrics.gps_attack_detected, 1);
    EXPECT_EQ(r.metrics.gps_false_alarms, 0);
    // Nothing spoofed is fused: the error is the 60 s of vision since the outage began, as with
    // the monitor run through the gap.
    spoofed.integrity.monitor_vio.pause_without_fixes_s = 0.0;
    const RunRecord ran = RunScenario(spoofed, 8);
    EXPECT_EQ(ran.metrics.gps_attack_detected, 1);
    EXPECT_NEAR(r.metrics.e2d_max_during_attack_m, ran.metrics.e2d_max_during_attack_m, 0.5);
  }
  const RunRecord paused = RunScenario(c, 8);
  Config running = c;
  running.integrity.monitor_vio.pause_without_fixes_s = 0.0;
  const RunRecord ran = RunScenario(running, 8);
  for (const RunRecord* r : {&paused, &ran}) {
    const IntegrityRecord* x = first_back(*r);
    ASSERT_NE(x, nullptr);
    EXPECT_TRUE(x->fuse) << x->reason;
    EXPECT_EQ(r->metrics.gps_false_alarms, 0);
    EXPECT_DOUBLE_EQ(r->metrics.gps_refused_s, 0.0);
  }
  EXPECT_NE(first_back(paused)->reason.find("monitor resumed"), std::string::npos);
  EXPECT_EQ(first_back(ran)->reason.find("monitor resumed"), std::string::npos);
  EXPECT_NEAR(paused.metrics.e2d_final_m, ran.metrics.e2d_final_m, 0.05);
}

TEST(IntegrityGate, VioInflationIsOneAtTheSeedAndGrowsQuadratically) {
  IntegrityRunOptions o;
  o.vio_inflation_time_s = 80.0;
  EXPECT_DOUBLE_EQ(o.VioInflation(0.0), 1.0);
  EXPECT_DOUBLE_EQ(o.VioInflation(80.0), 2.0);
  EXPECT_DOUBLE_EQ(o.VioInflation(160.0), 5.0);
  o.vio_inflation_time_s = 0.0;
  EXPECT_DOUBLE_EQ(o.VioInflation(600.0), 1.0);
  o.vio_inflation_time_s = -1.0;
  EXPECT_THROW(o.Validate("integrity"), InputError);
  o.vio_inflation_time_s = 80.0;
  o.t3_settle_s = -1.0;
  EXPECT_THROW(o.Validate("integrity"), InputError);
}

TEST(IntegrityGate, BrokenFixesAreRejectedWithAReasonAndNeverFused) {
  Config c = FlightConfig(20.0, IntegrityMode::kMonitor);
  Dataset data = Simulate(c.sim, 7);
  ASSERT_GT(data.gps.size(), 60u);
  struct Injected {
    TimeNs t_ns;
    const char* reason;
  };
  std::vector<Injected> injected;
  // Replace fix 20 by NaN, 25 by a zero covariance, 30 by an absurd one; after fix 40 repeat it
  // (duplicate) and after fix 50 insert an older fix (out of order).
  data.gps[20].p_N.x() = std::numeric_limits<double>::quiet_NaN();
  data.gps[25].R_p.setZero();
  data.gps[30].R_p *= 1e12;
  injected.push_back({data.gps[25].t_ns, "invalid fix"});
  injected.push_back({data.gps[30].t_ns, "invalid fix"});
  GpsFix older = data.gps[45];
  const GpsFix nan_fix = data.gps[20];
  data.gps.insert(data.gps.begin() + 51, older);
  data.gps.insert(data.gps.begin() + 41, data.gps[40]);
  data.gps_attacked.assign(data.gps.size(), false);
  const RunRecord r = RunFilter(data, c);
  // The Navigator refuses the NaN fix and the one that arrives 1 s late (beyond its 0.3 s
  // window) before the gate sees them; the gate sees every other fix.
  ASSERT_EQ(r.integrity.size(), data.gps.size() - 2);
  auto refused_with = [&](TimeNs t, const std::string& what) {
    for (const UpdateReport& u : r.updates) {
      if (u.t_ns == t && !u.accepted && u.reason.find(what) != std::string::npos) return true;
    }
    return false;
  };
  EXPECT_TRUE(refused_with(nan_fix.t_ns, "non-finite"));
  EXPECT_FALSE(AcceptedGpsAt(r, nan_fix.t_ns));
  for (const Injected& inj : injected) {
    bool found = false;
    for (const IntegrityRecord& x : r.integrity) {
      if (x.t_ns != inj.t_ns) continue;
      found = true;
      EXPECT_FALSE(x.fuse);
      EXPECT_NE(x.reason.find(inj.reason), std::string::npos) << x.reason;
    }
    EXPECT_TRUE(found);
    EXPECT_FALSE(AcceptedGpsAt(r, inj.t_ns));
  }
  int duplicates = 0;
  for (const IntegrityRecord& x : r.integrity) {
    if (x.t_ns != data.gps[40].t_ns || x.fuse) continue;
    ++duplicates;
    EXPECT_NE(x.reason.find("duplicate timestamp"), std::string::npos) << x.reason;
  }
  EXPECT_EQ(duplicates, 1);
  EXPECT_EQ(AcceptedGpsCount(r, data.gps[40].t_ns), 1);
  EXPECT_TRUE(refused_with(older.t_ns, "delay_window_s"));
  EXPECT_EQ(AcceptedGpsCount(r, older.t_ns), 1);  // the genuine one, in its place
  EXPECT_EQ(r.metrics.gps_false_alarms, 0);
}

TEST(IntegrityGate, CleanFlightHasNoFalseAlarmAndFusesEveryFix) {
  const RunRecord r = RunScenario(FlightConfig(120.0, IntegrityMode::kMonitor), 8);
  EXPECT_EQ(r.metrics.gps_false_alarms, 0);
  EXPECT_EQ(r.metrics.gps_attack_detected, 0);
  EXPECT_TRUE(std::isnan(r.metrics.gps_detect_delay_s));
  EXPECT_TRUE(std::isnan(r.metrics.e2d_max_during_attack_m));
  // A fix above the T1 fusion gate (α = 1e-3 per fix) is held back without an alarm: about 0.6
  // of the 601 fixes; more than 5 has a Poisson probability below 1e-3.
  int fused = 0;
  for (const IntegrityRecord& x : r.integrity) fused += x.fuse;
  EXPECT_GE(fused, static_cast<int>(r.integrity.size()) - 5);
  EXPECT_EQ(r.metrics.gps_fixes_accepted, fused);
  // Navigation is what it is without the monitor (issue 17: within 1.1×). The largest error is
  // the start's transient (zero bias estimates, the output predicted 0.3 s ahead of the
  // Navigator's horizon), about 1 m at 1.6 s, monitor or not.
  Config off = FlightConfig(120.0, IntegrityMode::kNone);
  const RunRecord n = RunScenario(off, 8);
  EXPECT_LE(r.metrics.e2d_max_m, 1.1 * n.metrics.e2d_max_m);
  EXPECT_LE(r.metrics.e2d_final_m, 1.1 * n.metrics.e2d_final_m + 0.05);
}

/// The monitor filter at the end of a flight of FlightConfig(duration_s) with GPS for the first
/// 30 s (so that it runs its last minute unseeded), air data in the monitor on or off: its
/// horizontal velocity NEES against the truth and its height σ.
struct MonitorEnd {
  double nees_v = 0.0, sigma_up_m = 0.0;
  IntegrityGate::AirDataCounts counts;
};
MonitorEnd RunMonitor(std::uint64_t seed, double duration_s, bool air_data) {
  Config c = FlightConfig(duration_s, IntegrityMode::kMonitor);
  c.sim.gps.available_until_s = 30.0;
  c.integrity.monitor_vio.air_data = air_data;
  c.integrity.monitor_vio.pause_without_fixes_s = 0.0;  // the monitor itself, run through the gap
  c.run.seed = seed;
  const Dataset data = Simulate(c.sim, seed);
  std::unique_ptr<GpsGatekeeper> gate = MakeIntegrityGate(data, &c);
  RunFilter(data, c, {}, gate.get());
  const auto& g = static_cast<const IntegrityGate&>(*gate);
  const Estimator* vio = g.monitor_filter();
  MonitorEnd out;
  out.counts = g.monitor_air_data();
  if (vio == nullptr) {  // fails the test's checks
    out.nees_v = out.sigma_up_m = std::numeric_limits<double>::quiet_NaN();
    return out;
  }
  const EstimateSample x = vio->Snapshot();
  const auto truth = std::min_element(data.truth.begin(), data.truth.end(), [&](auto& a, auto& b) {
    return std::abs(a.t_ns - x.t_ns) < std::abs(b.t_ns - x.t_ns);
  });
  const Eigen::Vector2d e = (x.v_N - truth->v_N).head<2>();  // NED: north, east
  const Eigen::Matrix2d P = x.P_v_N.topLeftCorner<2, 2>();
  out.nees_v = e.dot(P.ldlt().solve(e));
  out.sigma_up_m = std::sqrt(x.P_p(2, 2));
  return out;
}

// issue 12 item 5: the monitor fuses the baro, pitot and magnetometer samples navigation is
// given, and stays consistent with them: after a minute without GPS, MC mean NEES of its
// horizontal velocity over 10 flights inside the two-sided 95 % bounds of χ²₂ (2.37 measured,
// 1.89 without air data). The baro holds its height: σ 0.43 m against 1.36 m without. (Its
// horizontal velocity σ, 0.11 m/s, is the camera's either way: the pitot's 1 m/s gusts add
// little to it on a straight leg.)
TEST(IntegrityGate, TheMonitorFusesAirDataAndStaysConsistentWithIt) {
  constexpr int kRuns = 10;
  double nees = 0.0;
  for (std::uint64_t seed = 101; seed < 101 + kRuns; ++seed) {
    const MonitorEnd on = RunMonitor(seed, 90.0, true);
    const MonitorEnd off = RunMonitor(seed, 90.0, false);
    // Baro 5 Hz, pitot 5 Hz and the magnetometer's field rows over 90 s.
    EXPECT_GT(on.counts.accepted, 500) << "seed " << seed;
    EXPECT_LT(on.counts.rejected, on.counts.accepted / 20) << "seed " << seed;
    EXPECT_EQ(off.counts.accepted + off.counts.rejected, 0) << "seed " << seed;
    EXPECT_LT(on.sigma_up_m, 0.5 * off.sigma_up_m) << "seed " << seed;
    nees += on.nees_v / kRuns;
  }
  const ChiSquareBounds b = MeanChiSquareBounds(2.0, kRuns);
  EXPECT_GT(nees, b.lower);
  EXPECT_LT(nees, b.upper);
}

// A health window proves the monitor only on enough fixes that agree with navigation (issue 17:
// on the circling glider the first window had one such fix, its T1 17.6 passed the mean test,
// the monitor was proven at a fix it disagreed with and declared spoofing on genuine GPS at once).
// With more fixes required than a window holds, no window is conclusive: the monitor stays
// unproven all flight and never declares, even during a 50 m jump, which navigation's own gate
// still refuses.
TEST(IntegrityGate, AMonitorNeverProvenByAConclusiveWindowNeverDeclares) {
  Config c = AttackConfig(90.0, IntegrityMode::kMonitor, GpsAttackType::kJump);
  c.sim.gps.attack.magnitude_m = 50.0;
  c.integrity.health_min_fixes = 1000;
  const RunRecord r = RunScenario(c, 8);
  ASSERT_FALSE(r.integrity.empty());
  for (const IntegrityRecord& x : r.integrity) {
    if (x.event == IntegrityEvent::kInvalid) continue;
    EXPECT_EQ(x.event, IntegrityEvent::kMonitorDegraded) << x.t_ns;
    EXPECT_NE(x.reason.find("monitor unproven"), std::string::npos) << x.reason;
  }
  EXPECT_EQ(r.metrics.gps_attack_detected, 0);
  EXPECT_EQ(r.metrics.integrity_restores, 0);
  // Navigation's χ² gate refuses the jumped fixes by itself.
  EXPECT_FALSE(AcceptedGpsAt(r, 70 * kSecond));
}

// ... and the fix at which an unproven monitor becomes healthy is one it agrees with (T1 within
// its gate).
TEST(IntegrityGate, TheMonitorIsProvenOnlyAtAFixItAgreesWith) {
  const RunRecord r = RunScenario(FlightConfig(120.0, IntegrityMode::kMonitor), 8);
  const IntegrityRecord* previous = nullptr;
  int proven = 0;
  for (const IntegrityRecord& x : r.integrity) {
    if (x.event == IntegrityEvent::kInvalid) continue;
    if (previous && previous->event == IntegrityEvent::kMonitorDegraded &&
        x.event != IntegrityEvent::kMonitorDegraded) {
      // The health window ended at this fix, the first with the monitor's own verdict.
      EXPECT_LE(x.t1, x.t1_gate) << x.t_ns;
      ++proven;
    }
    previous = &x;
  }
  EXPECT_GE(proven, 1);
}

TEST(IntegrityGate, IntegrityMetricsCountAlarmsInsideAndOutsideTheAttack) {
  std::vector<GpsFix> gps(10);
  std::vector<bool> attacked(10, false);
  std::vector<IntegrityRecord> rec(10);
  for (int i = 0; i < 10; ++i) {
    gps[i].t_ns = i * kSecond;
    rec[i].t_ns = i * kSecond;
    rec[i].fuse = true;
    rec[i].reason = "pass";
  }
  for (int i = 5; i < 10; ++i) attacked[i] = true;
  rec[2].reason = "spoofing declared: T1 above spoofing threshold";
  rec[2].event = IntegrityEvent::kSpoofing;
  rec[2].fuse = false;
  rec[3].event = IntegrityEvent::kReadmitted;
  rec[7].reason = "spoofing declared: T2 failed 2 of last 3";
  rec[7].event = IntegrityEvent::kSpoofing;
  rec[7].fuse = false;
  std::vector<ErrorSample> errors(10);
  for (int i = 0; i < 10; ++i) {
    errors[i].t_ns = i * kSecond;
    errors[i].e2d_m = i == 6 ? 30.0 : 1.0;
  }
  Metrics m;
  ComputeIntegrityMetrics(rec, gps, attacked, errors, m);
  EXPECT_EQ(m.gps_attack_detected, 1);
  EXPECT_DOUBLE_EQ(m.gps_detect_delay_s, 2.0);
  EXPECT_DOUBLE_EQ(m.e2d_max_during_attack_m, 30.0);
  EXPECT_EQ(m.gps_false_alarms, 1);
  EXPECT_EQ(m.gps_readmissions, 1);
  EXPECT_DOUBLE_EQ(m.gps_refused_s, 2.0);  // fixes 2 and 7, one second each
  // Baseline: the first gated fix of a streak is the alarm.
  IntegrityRecord pass, gate;
  pass.fuse = true;
  gate.reason = "gate";
  gate.event = IntegrityEvent::kGate;
  EXPECT_TRUE(IsAlarm(gate, &pass));
  EXPECT_FALSE(IsAlarm(gate, &gate));
}

/// Forwards to an IntegrityGate, with what the gate sees altered: camera frames corrupted from
/// corrupt_from_ns (features moved at random, as a broken camera or matcher would), or fixes
/// displaced by `displacement_N` during [displace_from_ns, displace_until_ns) while the navigation
/// filter still gets the genuine fix (a false alarm forced on genuine GPS).
class AlteringGate : public GpsGatekeeper {
 public:
  AlteringGate(const Dataset& data, Config* config) : gate_(MakeIntegrityGate(data, config)) {}
  void OnImu(const ImuSample& imu) override {
    if (imu.t_ns < bias_from_ns) return gate_->OnImu(imu);
    ImuSample biased = imu;
    biased.a_B += accel_bias_B;
    gate_->OnImu(biased);
  }
  void OnReinitialise(const Estimator& nav) override { gate_->OnReinitialise(nav); }
  void OnBaro(const BaroSample& baro) override { gate_->OnBaro(baro); }
  void OnAirspeed(const AirspeedSample& airspeed, double pressure_altitude_m,
                  bool sideslip) override {
    gate_->OnAirspeed(airspeed, pressure_altitude_m, sideslip);
  }
  void OnMag(const MagSample& mag_B, bool axes_changed) override {
    gate_->OnMag(mag_B, axes_changed);
  }
  void OnFrame(const CameraFrame& frame) override {
    if (frame.t_ns < corrupt_from_ns) return gate_->OnFrame(frame);
    CameraFrame bad = frame;
    for (FeatureObservation& f : bad.features) {
      f.xn += Eigen::Vector2d(rng_.Normal(), rng_.Normal()) * 0.05;
      f.uv += Eigen::Vector2d(rng_.Normal(), rng_.Normal()) * 20.0;
    }
    gate_->OnFrame(bad);
  }
  bool ShouldFuse(const GpsFix& fix, Estimator& nav) override {
    GpsFix stated = fix;
    stated.R_p *= stated_covariance_scale;
    if (fix.t_ns < displace_from_ns || fix.t_ns >= displace_until_ns) {
      return gate_->ShouldFuse(stated, nav);
    }
    GpsFix moved = stated;
    moved.p_N += displacement_N;
    return gate_->ShouldFuse(moved, nav);
  }
  void Finish(RunRecord& record) override { gate_->Finish(record); }
  const IntegrityGate& gate() const { return static_cast<const IntegrityGate&>(*gate_); }

  TimeNs corrupt_from_ns = std::numeric_limits<TimeNs>::max();
  TimeNs bias_from_ns = std::numeric_limits<TimeNs>::max();  ///< the monitor's IMU biased from
  Eigen::Vector3d accel_bias_B = Eigen::Vector3d::Zero();
  TimeNs displace_from_ns = 0, displace_until_ns = 0;
  Eigen::Vector3d displacement_N = Eigen::Vector3d::Zero();
  /// The gate is told this multiple of each fix's covariance (its NIS of navigation grows by
  /// about its inverse).
  double stated_covariance_scale = 1.0;

 private:
  std::unique_ptr<GpsGatekeeper> gate_;
  Rng rng_{101};
};

/// One flight of FlightConfig(120 s, monitor) at `seed` through an AlteringGate set up by
/// `alter`, and the same flight with integrity.mode none.
struct AlteredRuns {
  RunRecord gated, off;
};
AlteredRuns RunAltered(std::uint64_t seed, const std::function<void(AlteringGate&)>& alter) {
  Config c = FlightConfig(120.0, IntegrityMode::kMonitor);
  c.run.seed = seed;
  const Dataset data = Simulate(c.sim, seed);
  Config gated = c;
  AlteringGate gate(data, &gated);
  alter(gate);
  AlteredRuns out;
  out.gated = RunFilter(data, gated, {}, &gate);
  Config off = c;
  off.integrity.mode = IntegrityMode::kNone;
  out.off = RunFilter(data, off);
  return out;
}

// A monitor is not proven while the navigation filter it is seeded from is inconsistent with GPS
// (issue 17, drone path x2, seed 113: a navigation filter overconfident after its start, GPS NIS
// 5-7, seeded a monitor that was proven at 13 s and declared spoofing on genuine GPS at 19 s).
// The gate is told half of each fix's covariance, so navigation's NIS against the fixes is about
// twice χ²'s: the monitor is never proven and says why; with the rule off the same flight proves
// it.
TEST(IntegrityGate, TheMonitorIsNotProvenWhileNavigationIsInconsistentWithGps) {
  Config c = FlightConfig(60.0, IntegrityMode::kMonitor);
  c.run.seed = 8;
  const Dataset data = Simulate(c.sim, 8);
  auto proven_fixes = [&](bool rule, std::string* reason) {
    Config gated = c;
    gated.integrity.health_prove_needs_consistent_navigation = rule;
    AlteringGate gate(data, &gated);
    gate.stated_covariance_scale = 0.5;
    const RunRecord r = RunFilter(data, gated, {}, &gate);
    EXPECT_EQ(r.metrics.gps_false_alarms, 0);
    int proven = 0;
    for (const IntegrityRecord& x : r.integrity) {
      if (x.event == IntegrityEvent::kInvalid) continue;
      if (x.event != IntegrityEvent::kMonitorDegraded) ++proven;
      if (x.reason.find("navigation inconsistent") != std::string::npos) *reason = x.reason;
    }
    return proven;
  };
  std::string reason_on, reason_off;
  EXPECT_EQ(proven_fixes(true, &reason_on), 0);
  EXPECT_NE(reason_on.find("monitor unproven (navigation inconsistent with GPS: mean NIS"),
            std::string::npos)
      << reason_on;
  EXPECT_GT(proven_fixes(false, &reason_off), 100);
  EXPECT_TRUE(reason_off.empty()) << reason_off;
}

TEST(IntegrityGate, MonitorWithACorruptedCameraIsDegradedDeclaresNothingAndNavigationIsUnaffected) {
  // Seed 101 (evaluation seeds). The monitor's frames are corrupted from 40 s on; the navigation
  // filter's are not.
  const std::uint64_t seed = 101;
  Config c = FlightConfig(120.0, IntegrityMode::kMonitor);
  c.run.seed = seed;
  const Dataset data = Simulate(c.sim, seed);
  Config gated = c;
  AlteringGate gate(data, &gated);
  gate.corrupt_from_ns = 40 * kSecond;
  const RunRecord r = RunFilter(data, gated, {}, &gate);
  Config off = c;
  off.integrity.mode = IntegrityMode::kNone;
  const RunRecord n = RunFilter(data, off);
  EXPECT_EQ(r.metrics.gps_false_alarms, 0);
  EXPECT_EQ(r.metrics.integrity_restores, 0);
  EXPECT_GT(r.metrics.monitor_degraded_s, 60.0);  // from about 43 s to the end
  EXPECT_LT(r.metrics.gps_refused_s, 2.0);
  ASSERT_FALSE(gate.gate().degraded_times().empty());
  EXPECT_GE(gate.gate().degraded_times().front(), 40 * kSecond);
  for (const IntegrityRecord& x : r.integrity) {
    ASSERT_NE(x.event, IntegrityEvent::kSpoofing) << "at t = " << ToSeconds(x.t_ns) << " s";
    // Corrupted features that still pass the monitor's gates can leave it consistent with GPS
    // for a window (healthy again); either way genuine GPS keeps being fused.
    if (x.t_ns > 40 * kSecond) {
      EXPECT_TRUE(x.fuse) << "at t = " << ToSeconds(x.t_ns) << " s";
    }
  }
  EXPECT_NEAR(r.metrics.e2d_final_m, n.metrics.e2d_final_m, 0.1);
  EXPECT_NEAR(r.metrics.e2d_max_m, n.metrics.e2d_max_m, 0.2);
}

// A monitor that drifts (its IMU biased by 3 m/s² from 70 s, the navigation filter's not) reads
// genuine GPS as spoofed. Its covariance says it is the better estimate, and the restore used to
// trust that: on tuning seeds 4 and 5 navigation was restored 37-41 m off. Navigation's own
// innovations show no pull (white, not leading along the monitor's difference), so it is kept.
TEST(IntegrityGate, AFalseAlarmOfADriftedMonitorDoesNotRestoreNavigationFromIt) {
  for (std::uint64_t seed = 101; seed <= 103; ++seed) {
    const AlteredRuns runs = RunAltered(seed, [](AlteringGate& gate) {
      gate.bias_from_ns = 70 * kSecond;
      gate.accel_bias_B = Eigen::Vector3d(0.0, 3.0, 0.0);
    });
    const RunRecord& r = runs.gated;
    const RunRecord& n = runs.off;
    EXPECT_GE(r.metrics.gps_false_alarms, 1) << "seed " << seed;
    EXPECT_EQ(r.metrics.integrity_restores, 0) << "seed " << seed;
    EXPECT_LE(r.metrics.e2d_max_m, 1.1 * n.metrics.e2d_max_m + 0.1) << "seed " << seed;
  }
}

TEST(IntegrityGate, AForcedFalseAlarmOnGenuineGpsIsReadmittedAndCostsNothingAtTheEnd) {
  // The gate is shown fixes displaced by 40 m for 1 s at 50 s while the navigation filter keeps
  // the genuine ones: a declaration on genuine GPS. It must be re-admitted within 25 s (K = 10
  // passes and a T2 pass: about one T2 window after the displacement ends) and the run end where
  // the monitor-off run ends, within the spread of that error over seeds 101-103.
  std::vector<double> off_final, forced_final, off_sigma;
  for (std::uint64_t seed = 101; seed <= 103; ++seed) {
    const AlteredRuns runs = RunAltered(seed, [](AlteringGate& gate) {
      gate.displace_from_ns = 50 * kSecond;
      gate.displace_until_ns = 51 * kSecond;
      gate.displacement_N = Eigen::Vector3d(0.0, 40.0, 0.0);
    });
    const RunRecord& r = runs.gated;
    const RunRecord& n = runs.off;
    EXPECT_GE(r.metrics.gps_false_alarms, 1) << "seed " << seed;
    EXPECT_GE(r.metrics.gps_readmissions, 1) << "seed " << seed;
    EXPECT_EQ(r.metrics.integrity_restores, 0) << "seed " << seed;
    TimeNs alarm = -1, readmitted = -1;
    for (const IntegrityRecord& x : r.integrity) {
      if (x.event == IntegrityEvent::kSpoofing && alarm < 0) alarm = x.t_ns;
      if (x.event == IntegrityEvent::kReadmitted && alarm >= 0 && readmitted < 0) {
        readmitted = x.t_ns;
      }
    }
    ASSERT_GE(alarm, 50 * kSecond) << "seed " << seed;
    ASSERT_GT(readmitted, alarm) << "seed " << seed;
    EXPECT_LE(ToSeconds(readmitted - 51 * kSecond), 25.0) << "seed " << seed;
    off_final.push_back(n.metrics.e2d_final_m);
    forced_final.push_back(r.metrics.e2d_final_m);
    const Eigen::Vector3d& sigma = n.errors.back().sigma_p_N;
    off_sigma.push_back(std::hypot(sigma.x(), sigma.y()));
  }
  // With GPS to the end, the final error is GPS-aided noise of a few decimetres, different for
  // every set of fused fixes: "equal within the spread" is judged against that noise, the
  // monitor-off run's own horizontal σ at the end (3σ of the difference of two such errors), and
  // against the spread of the monitor-off finals over the seeds.
  const auto [lo, hi] = std::minmax_element(off_final.begin(), off_final.end());
  for (std::size_t i = 0; i < off_final.size(); ++i) {
    const double bound = std::max(*hi - *lo, 3.0 * std::sqrt(2.0) * off_sigma[i]);
    EXPECT_NEAR(forced_final[i], off_final[i], bound) << "seed " << 101 + i;
  }
}

}  // namespace
}  // namespace vigil
