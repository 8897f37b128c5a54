#include "vigil/integrity/monitor.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "vigil/core/chi2.h"
#include "vigil/core/error.h"
#include "vigil/core/input_error_of.h"
#include "vigil/core/random.h"

namespace vigil {
namespace {

Eigen::Vector3d GravityNed() { return {0.0, 0.0, 9.81}; }
constexpr TimeNs kFixPeriodNs = 200'000'000;  // 5 Hz

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// A synthetic flight at 5 Hz, 25 m/s north: genuine GPS z = p + n_g (σ 1.5 m horizontal, 3 m
// vertical) plus a spoofing offset, and a VIO-only monitor whose position error is a random walk
// δp_j = δp_{j-1} + w_j, w ~ N(0, q dt I), from δp_0 ~ N(0, P0). Its covariance is exact:
// P_j = P0 + j q dt I, and a clone taken at fix i has P_{j,i} = P_i (random-walk increments are
// independent of the past). The clone is re-taken whenever a window completes (non-overlapping
// windows, one T2 evaluation per τ).
class SyntheticFlight {
 public:
  SyntheticFlight(std::uint64_t seed, double sigma0_h_m, double q_m2ps) : rng_(seed), q_(q_m2ps) {
    P_ = Eigen::Vector3d(sigma0_h_m * sigma0_h_m, sigma0_h_m * sigma0_h_m, 25.0).asDiagonal();
    dp_ = Eigen::LLT<Eigen::Matrix3d>(P_).matrixL() * rng_.NormalVector<3>();
    R_ = Eigen::Vector3d(2.25, 2.25, 9.0).asDiagonal();
  }

  struct Step {
    GpsFix fix;
    MonitorInputs vio;
    Eigen::Vector3d p_true_N;
  };

  // The next fix with `offset_N` added by a spoofer; the window is attached when complete.
  Step Next(const Eigen::Vector3d& offset_N, const IntegrityMonitor& monitor) {
    const double dt = ToSeconds(kFixPeriodNs);
    if (j_ > 0) {
      dp_ += std::sqrt(q_ * dt) * rng_.NormalVector<3>();
      P_ += q_ * dt * Eigen::Matrix3d::Identity();
    }
    Step s;
    s.fix.t_ns = j_ * kFixPeriodNs;
    s.p_true_N = Eigen::Vector3d(25.0 * ToSeconds(s.fix.t_ns), 0.0, -150.0);
    s.fix.p_N =
        s.p_true_N + Eigen::LLT<Eigen::Matrix3d>(R_).matrixL() * rng_.NormalVector<3>() + offset_N;
    s.fix.R_p = R_;
    s.vio.p_N = s.p_true_N - dp_;
    s.vio.P_pp = P_;
    if (clone_ && monitor.WindowComplete(clone_->t_km_ns, s.fix.t_ns)) {
      IncrementWindow w = *clone_;
      w.P_k_km = w.P_km_km;  // random walk: Cov(δp_k, δp_{k-m}) = P_{k-m}
      s.vio.window = w;
    }
    if (!clone_ || s.vio.window) clone_ = IncrementWindow{s.fix.t_ns, s.vio.p_N, P_, P_};
    ++j_;
    return s;
  }

  const Eigen::Matrix3d& R() const { return R_; }

 private:
  Rng rng_;
  double q_;
  Eigen::Matrix3d P_, R_;
  Eigen::Vector3d dp_;
  std::int64_t j_ = 0;
  std::optional<IncrementWindow> clone_;
};

TEST(IntegrityMonitor, ThresholdsFollowFromTheFalseAlarmRates) {
  IntegrityOptions o;
  const IntegrityMonitor horizontal(o, GravityNed());
  EXPECT_EQ(horizontal.dof(), 2);
  EXPECT_NEAR(horizontal.t1_threshold(), ChiSquareQuantile(1.0 - 2e-7, 2), 1e-6);
  EXPECT_EQ(horizontal.t1_gate(), ChiSquareQuantile(1.0 - 1e-3, 2));
  EXPECT_NEAR(horizontal.t2_threshold(), ChiSquareQuantile(1.0 - 1e-5, 2), 1e-6);
  // Each of the 4 one-sided CUSUMs carries ARL₀ · 4 so that their union has ARL₀.
  const CusumDesign per_chart = DesignCusum(4.0 * o.cusum_arl0_samples, o.cusum_shift_sigma);
  EXPECT_EQ(horizontal.cusum().h, per_chart.h);
  EXPECT_EQ(horizontal.cusum().kappa, 0.5);
  o.horizontal_only = false;
  o.t2_alpha = 1e-2;
  const IntegrityMonitor full(o, GravityNed());
  EXPECT_EQ(full.dof(), 3);
  EXPECT_EQ(full.t2_threshold(), ChiSquareQuantile(1.0 - 1e-2, 3));

  // Design rates: a T2 declaration needs the current window to fail: α per evaluation.
  const DesignFalseAlarmRates d = horizontal.design_rates();
  EXPECT_EQ(d.t1_per_fix, 2e-7);
  EXPECT_EQ(d.t2_per_evaluation, 1e-5);
  EXPECT_EQ(d.t3_per_aided_fix, 1.0 / 3.6e6);
  // At 5 Hz: 18 000 fixes/h · (2e-7 + 1/3.6e6) + 360 evaluations/h · 1e-5: ~1 per 80 h.
  EXPECT_NEAR(d.PerHour(5.0), 0.0036 + 0.005 + 0.0036, 1e-12);
}

TEST(IntegrityMonitor, BadFixesAreRejectedWithAReasonAndNeverFused) {
  IntegrityOptions o;
  IntegrityMonitor monitor(o, GravityNed());
  MonitorInputs vio;
  vio.P_pp = 4.0 * Eigen::Matrix3d::Identity();
  GpsFix good;
  good.t_ns = kNsPerSecond;
  good.R_p = Eigen::Vector3d(2.25, 2.25, 9.0).asDiagonal();
  ASSERT_TRUE(monitor.Check(good, vio, std::nullopt).fuse);

  const double nan = std::numeric_limits<double>::quiet_NaN();
  struct Case {
    std::string name;
    GpsFix fix;
    std::string reason;
  };
  std::vector<Case> cases;
  GpsFix f = good;
  f.t_ns += kFixPeriodNs;
  cases.push_back({"nan", f, "non-finite position"});
  cases.back().fix.p_N.x() = nan;
  cases.push_back({"zero", f, "zero covariance"});
  cases.back().fix.R_p.setZero();
  cases.push_back({"tiny", f, "covariance too small"});
  cases.back().fix.R_p = 1e-8 * Eigen::Matrix3d::Identity();
  cases.push_back({"absurd", f, "covariance absurd"});
  cases.back().fix.R_p = 1e10 * Eigen::Matrix3d::Identity();
  cases.push_back({"not pd", f, "covariance not positive definite"});
  cases.back().fix.R_p(2, 2) = -1.0;
  cases.push_back({"duplicate", good, "duplicate timestamp"});
  cases.push_back({"out of order", good, "timestamp out of order"});
  cases.back().fix.t_ns -= kFixPeriodNs;
  for (const Case& c : cases) {
    const IntegrityRecord r = monitor.Check(c.fix, vio, std::nullopt);
    EXPECT_FALSE(r.fuse) << c.name;
    EXPECT_TRUE(Contains(r.reason, "invalid fix: " + c.reason)) << c.name << ": " << r.reason;
    EXPECT_EQ(r.state, IntegrityState::kTrusted) << c.name;  // nothing else changes
  }
  // The next good fix is fused again.
  EXPECT_TRUE(monitor.Check(f, vio, std::nullopt).fuse);

  BaselineGate baseline(o.baseline, GravityNed());
  Innovation zero;
  zero.S = good.R_p;
  ASSERT_TRUE(baseline.Check(good, zero).fuse);
  for (const Case& c : cases) {
    const IntegrityRecord r = baseline.Check(c.fix, zero);
    EXPECT_FALSE(r.fuse) << c.name;
    EXPECT_TRUE(Contains(r.reason, c.reason)) << c.name << ": " << r.reason;
  }
}

// Fixes that pass or fail T1 on demand: the VIO estimate is the fix minus a chosen offset.
struct T1Driver {
  IntegrityMonitor& monitor;
  TimeNs t_ns = 0;
  IntegrityRecord Feed(double offset_m) {
    GpsFix fix;
    fix.t_ns = (t_ns += kFixPeriodNs);
    fix.p_N = Eigen::Vector3d(100.0, 0.0, -150.0);
    fix.R_p = Eigen::Matrix3d::Identity();
    MonitorInputs vio;
    vio.p_N = fix.p_N - Eigen::Vector3d(offset_m, 0.0, 0.0);
    vio.P_pp = Eigen::Matrix3d::Zero();  // S = R_p = I: T1 = offset²
    return monitor.Check(fix, vio, std::nullopt);
  }
};

TEST(IntegrityMonitor, StateMachineGoesSuspectRejectedAndBackAfterExactlyKPasses) {
  IntegrityOptions o;
  o.readmit_passes = 7;
  o.readmit_requires_t2 = false;  // T1 only here; the T2 requirement is tested below
  IntegrityMonitor monitor(o, GravityNed());
  T1Driver drive{monitor};
  const double gate = std::sqrt(monitor.t1_gate()), spoof = std::sqrt(monitor.t1_threshold());
  const double between = 0.5 * (gate + spoof);

  IntegrityRecord r = drive.Feed(0.0);
  EXPECT_EQ(r.state, IntegrityState::kTrusted);
  EXPECT_TRUE(r.fuse);
  EXPECT_EQ(r.reason, "pass");

  r = drive.Feed(between);  // above the gate, below the spoofing threshold
  EXPECT_EQ(r.state, IntegrityState::kSuspect);
  EXPECT_FALSE(r.fuse);
  EXPECT_TRUE(Contains(r.reason, "T1 above gate")) << r.reason;
  r = drive.Feed(0.0);
  EXPECT_EQ(r.state, IntegrityState::kTrusted);
  EXPECT_TRUE(r.fuse);

  r = drive.Feed(between);
  EXPECT_EQ(r.state, IntegrityState::kSuspect);
  r = drive.Feed(spoof * 1.01);
  EXPECT_EQ(r.state, IntegrityState::kRejected);
  EXPECT_FALSE(r.fuse);
  EXPECT_TRUE(Contains(r.reason, "spoofing declared: T1 above spoofing threshold")) << r.reason;
  EXPECT_NEAR(r.t1, spoof * spoof * 1.0201, 1e-9);

  // Passes interrupted by a gated fix start again from zero.
  for (int i = 1; i <= 4; ++i) {
    r = drive.Feed(0.0);
    EXPECT_FALSE(r.fuse);
    EXPECT_TRUE(Contains(r.reason, "pass " + std::to_string(i) + " of 7")) << r.reason;
  }
  r = drive.Feed(between);
  EXPECT_EQ(r.state, IntegrityState::kRejected);
  EXPECT_FALSE(r.fuse);
  for (int i = 1; i <= 6; ++i) {
    r = drive.Feed(0.0);
    EXPECT_EQ(r.state, IntegrityState::kRejected) << i;
    EXPECT_FALSE(r.fuse) << i;
  }
  r = drive.Feed(0.0);  // the 7th consecutive pass
  EXPECT_EQ(r.state, IntegrityState::kTrusted);
  EXPECT_TRUE(r.fuse);
  EXPECT_EQ(r.reason, "re-admitted after 7 consecutive passes");
  EXPECT_TRUE(drive.Feed(0.0).fuse);
}

TEST(IntegrityMonitor, ReadmissionWaitsForAnEvaluatedT2Pass) {
  IntegrityOptions o;
  o.readmit_passes = 3;
  o.window_s = 2.0;
  IntegrityMonitor monitor(o, GravityNed());
  T1Driver drive{monitor};
  ASSERT_EQ(drive.Feed(10.0).state, IntegrityState::kRejected);
  for (int i = 0; i < 5; ++i) {
    const IntegrityRecord r = drive.Feed(0.0);
    EXPECT_EQ(r.state, IntegrityState::kRejected);
    EXPECT_TRUE(Contains(r.reason, "waiting for a T2 pass")) << r.reason;
  }
  // A passing T2 evaluation (identical increments) completes the re-admission.
  GpsFix fix;
  fix.t_ns = drive.t_ns + kFixPeriodNs;
  fix.p_N = Eigen::Vector3d(100.0, 0.0, -150.0);
  fix.R_p = Eigen::Matrix3d::Identity();
  MonitorInputs vio;
  vio.p_N = fix.p_N;
  vio.P_pp = Eigen::Matrix3d::Zero();
  vio.window =
      IncrementWindow{drive.t_ns, fix.p_N, Eigen::Matrix3d::Zero(), Eigen::Matrix3d::Zero()};
  const IntegrityRecord r = monitor.Check(fix, vio, std::nullopt);
  EXPECT_NEAR(r.t2, 0.0, 1e-12);
  EXPECT_EQ(r.state, IntegrityState::kTrusted);
  EXPECT_TRUE(r.fuse);
}

TEST(IntegrityMonitor, T2DetectsARampWithinTheExpectedWindowBeforeT1) {
  // math.md §7.2 example: σ_v ≈ 0.2 m/s (q = 0.4 m²/s: a 2 m increment σ over τ = 10 s), σ_g =
  // 1.5 m, so σ_Δ ≈ 2.9 m; VIO σ_h = 15 m makes T1 blind to a slow drag-off for ~36 s.
  IntegrityOptions o;
  IntegrityMonitor monitor(o, GravityNed());
  SyntheticFlight flight(707, 15.0, 0.4);
  const double rate = 2.5, start_s = 41.3;
  const Eigen::Vector3d u = Eigen::Vector3d(1.0, 1.0, 0.0).normalized();
  // A full window inside the ramp carries a 25 m increment: per-window P_D > 0.999 (λ = 74, at
  // the α = 1e-5 threshold), so two full windows both fail with probability P_D² > 0.998.
  const double sigma_delta2 = 0.4 * 10.0 + 2.0 * 2.25;
  const double lambda = std::pow(rate * 10.0, 2) / sigma_delta2;
  ASSERT_GT(NoncentralChiSquareSf(monitor.t2_threshold(), 2, lambda), 0.999);
  double detected_s = -1.0;
  IntegrityRecord at_detection;
  for (int j = 0; j < 600 && detected_s < 0.0; ++j) {
    const double t = j * ToSeconds(kFixPeriodNs);
    const Eigen::Vector3d offset =
        t >= start_s ? (rate * (t - start_s) * u).eval() : Eigen::Vector3d::Zero().eval();
    const SyntheticFlight::Step s = flight.Next(offset, monitor);
    const IntegrityRecord r = monitor.Check(s.fix, s.vio, std::nullopt);
    if (t < start_s) {
      ASSERT_NE(r.state, IntegrityState::kRejected) << "false alarm at " << t << ": " << r.reason;
    }
    if (r.state == IntegrityState::kRejected) {
      detected_s = t;
      at_detection = r;
    }
  }
  RecordProperty("detection_delay_s", std::to_string(detected_s - start_s));
  ASSERT_GT(detected_s, start_s);
  // Windows are 10 s long and non-overlapping: the second window lying fully inside the ramp ends
  // by start + 3τ, and 2 failures of 3 declare spoofing.
  EXPECT_LE(detected_s, start_s + 3.0 * o.window_s);
  EXPECT_TRUE(Contains(at_detection.reason, "T2 failed 2 of last")) << at_detection.reason;
  EXPECT_FALSE(Contains(at_detection.reason, "T1 above spoofing")) << at_detection.reason;
}

// A GPS-aided navigation filter reduced to what the baseline sees: accurate dead reckoning
// (position random walk, q m²/s) corrected by the fused fixes with a KF position update.
struct AidedFilter {
  Eigen::Vector3d p_hat_N;
  Eigen::Matrix3d P;
  double q;
  void Predict(const Eigen::Vector3d& v_N, double dt) {
    p_hat_N += v_N * dt;
    P += q * dt * Eigen::Matrix3d::Identity();
  }
  Innovation InnovationOf(const GpsFix& fix) const {
    return Innovation{fix.p_N - p_hat_N, P + fix.R_p};
  }
  void Fuse(const GpsFix& fix, bool reset) {
    if (reset) {
      p_hat_N = fix.p_N;
      P = fix.R_p;
      return;
    }
    const Eigen::Matrix3d K = P * (P + fix.R_p).inverse();
    p_hat_N += K * (fix.p_N - p_hat_N);
    P = (Eigen::Matrix3d::Identity() - K) * P;
  }
};

TEST(IntegrityMonitor, BaselineFollowsA5MpsRampWhileT2CatchesIt) {
  // peers.md: a per-fix 5σ gate with a reset to GPS after 5 s hands a slow spoofer the vehicle.
  IntegrityOptions o;
  o.window_s = 5.0;
  IntegrityMonitor monitor(o, GravityNed());
  BaselineGate baseline(o.baseline, GravityNed());
  SyntheticFlight flight(808, 20.0, 0.4);
  AidedFilter aided{Eigen::Vector3d(0.0, 0.0, -150.0), 2.25 * Eigen::Matrix3d::Identity(), 0.05};
  const double rate = 5.0, start_s = 30.0, end_s = 90.0, dt = ToSeconds(kFixPeriodNs);
  const Eigen::Vector3d u(0.0, 1.0, 0.0);  // east, across the track
  double monitor_detected_s = -1.0;
  std::string monitor_reason;
  int resets = 0;
  double last_error = 0.0;
  for (int j = 0; j * dt <= end_s; ++j) {
    const double t = j * dt;
    if (j > 0) aided.Predict(Eigen::Vector3d(25.0, 0.0, 0.0), dt);
    const Eigen::Vector3d offset =
        t >= start_s ? (rate * (t - start_s) * u).eval() : Eigen::Vector3d::Zero().eval();
    const SyntheticFlight::Step s = flight.Next(offset, monitor);
    const IntegrityRecord m = monitor.Check(s.fix, s.vio, std::nullopt);
    if (monitor_detected_s < 0.0 && m.state == IntegrityState::kRejected) {
      monitor_detected_s = t;
      monitor_reason = m.reason;
    }
    const IntegrityRecord b = baseline.Check(s.fix, aided.InnovationOf(s.fix));
    resets += b.reset_to_gps;
    if (b.fuse) aided.Fuse(s.fix, b.reset_to_gps);
    last_error = (aided.p_hat_N - s.p_true_N).dot(u);
  }
  // The baseline ends up on the spoofer: its cross-track error trails the 300 m offset by at most
  // the 5 s of rejections before a reset (plus one fix period and the GPS noise).
  const double final_offset = rate * (end_s - start_s);
  RecordProperty("baseline_final_cross_track_error_m", std::to_string(last_error));
  RecordProperty("baseline_resets", resets);
  RecordProperty("monitor_detection_delay_s", std::to_string(monitor_detected_s - start_s));
  EXPECT_GE(last_error, final_offset - rate * (o.baseline.reset_after_s + dt) - 3.0 * 1.5);
  EXPECT_GT(resets, 0);
  // The monitor declares spoofing from T2 within 2-3 windows, before T1 (20 m VIO σ: ~19 s).
  ASSERT_GT(monitor_detected_s, start_s);
  EXPECT_LE(monitor_detected_s, start_s + 3.0 * o.window_s);
  EXPECT_TRUE(Contains(monitor_reason, "T2 failed 2 of last")) << monitor_reason;
}

TEST(IntegrityMonitor, BaselineResetsToGpsAfterFiveSecondsOfRejections) {
  IntegrityOptions o;
  BaselineGate baseline(o.baseline, GravityNed());
  GpsFix fix;
  fix.R_p = Eigen::Matrix3d::Identity();
  Innovation far;
  far.nu = Eigen::Vector3d(6.0, 0.0, 0.0);  // 6σ with S = I
  far.S = Eigen::Matrix3d::Identity();
  Innovation near = far;
  near.nu.x() = 4.9;
  fix.t_ns = 0;
  EXPECT_TRUE(baseline.Check(fix, near).fuse);
  // First rejection at 0.2 s; every fix up to 5.0 s (4.8 s of rejections) stays gated.
  for (int j = 1; j <= 25; ++j) {
    fix.t_ns = j * kFixPeriodNs;
    const IntegrityRecord r = baseline.Check(fix, far);
    EXPECT_FALSE(r.fuse) << j;
    EXPECT_FALSE(r.reset_to_gps) << j;
    EXPECT_EQ(r.reason, "gate");
    EXPECT_NEAR(r.t1, 36.0, 1e-12);
    EXPECT_EQ(r.t1_threshold, 25.0);
  }
  fix.t_ns = 26 * kFixPeriodNs;  // 5.2 s: 5 s after the first rejection
  const IntegrityRecord r = baseline.Check(fix, far);
  EXPECT_TRUE(r.fuse);
  EXPECT_TRUE(r.reset_to_gps);
  EXPECT_EQ(r.reason, "reset to GPS after rejections");
  // The timer starts again: the next rejected fix is gated.
  fix.t_ns += kFixPeriodNs;
  EXPECT_FALSE(baseline.Check(fix, far).fuse);
}

TEST(IntegrityMonitor, CombinedCusumInControlRunLengthMatchesTheDesign) {
  // T3 alone (T1 = 0: the VIO estimate equals the fix), white aided innovations with a
  // correlated S. 4 one-sided charts each designed for 4·ARL₀: the union alarms every ~ARL₀
  // fixes. Tolerance: 4 standard errors of the mean run length (≈ ARL₀/√runs, geometric run
  // lengths) plus 3 % for Siegmund's approximation and the union rule.
  IntegrityOptions o;
  o.cusum_arl0_samples = 300.0;
  Rng rng(909);
  Eigen::Matrix3d S;
  S << 4.0, 1.2, 0.3, 1.2, 2.0, -0.2, 0.3, -0.2, 9.0;
  const Eigen::Matrix3d L = Eigen::LLT<Eigen::Matrix3d>(S).matrixL();
  const int runs = 1500;
  double total = 0.0;
  for (int run = 0; run < runs; ++run) {
    IntegrityMonitor monitor(o, GravityNed());
    GpsFix fix;
    fix.R_p = Eigen::Matrix3d::Identity();
    MonitorInputs vio;
    vio.P_pp = Eigen::Matrix3d::Identity();
    for (int k = 1;; ++k) {
      fix.t_ns = k * kFixPeriodNs;
      const IntegrityRecord r = monitor.Check(fix, vio, Innovation{L * rng.NormalVector<3>(), S});
      if (r.state == IntegrityState::kRejected) {
        ASSERT_TRUE(Contains(r.reason, "T3 CUSUM alarm")) << r.reason;
        total += k;
        break;
      }
    }
  }
  const double mean = total / runs;
  RecordProperty("empirical_arl0", std::to_string(mean));
  EXPECT_NEAR(mean, 300.0, 4.0 * 300.0 / std::sqrt(runs) + 0.03 * 300.0);
}

TEST(IntegrityMonitor, CleanFlightRaisesNoSpoofingAlarmAtTheDesignRate) {
  // One hour at 5 Hz with a consistent VIO monitor and white aided innovations: the design rate
  // is d.PerHour(5) ≈ 0.0122 expected declarations. The rates are ensemble rates: within one
  // flight T1 is strongly time-correlated through the VIO random walk (math.md §7.2), so the count
  // is over-dispersed and only Markov's bound applies: P(≥ 1) ≤ 0.0122. Fixed seed.
  IntegrityOptions o;
  IntegrityMonitor monitor(o, GravityNed());
  SyntheticFlight flight(1001, 5.0, 0.4);
  Rng rng(1002);
  int declarations = 0, fused = 0;
  const int fixes = 18000;
  for (int j = 0; j < fixes; ++j) {
    const SyntheticFlight::Step s = flight.Next(Eigen::Vector3d::Zero(), monitor);
    const Eigen::Matrix3d S = s.fix.R_p + 0.25 * Eigen::Matrix3d::Identity();
    const Innovation aided{Eigen::LLT<Eigen::Matrix3d>(S).matrixL() * rng.NormalVector<3>(), S};
    const IntegrityState before = monitor.state();
    const IntegrityRecord r = monitor.Check(s.fix, s.vio, aided);
    declarations += before != IntegrityState::kRejected && r.state == IntegrityState::kRejected;
    fused += r.fuse;
  }
  RecordProperty("declarations", declarations);
  RecordProperty("fused", fused);
  EXPECT_NEAR(monitor.design_rates().PerHour(5.0), 0.0122, 0.0005);
  EXPECT_EQ(declarations, 0);
  // Only the T1 gate (α = 1e-3) and the windows after a failed T2 withhold clean fixes.
  EXPECT_GT(fused, 0.99 * fixes);
}

TEST(IntegrityOptions, ValidateNamesTheBadField) {
  const auto error_of = [](auto mutate) {
    IntegrityOptions o;
    mutate(o);
    return InputErrorOf([&] { o.Validate("integrity"); });
  };
  EXPECT_EQ(error_of([](IntegrityOptions&) {}), "");
  EXPECT_TRUE(
      Contains(error_of([](IntegrityOptions& o) { o.t1_alpha = 0.0; }), "integrity.t1_alpha"));
  EXPECT_TRUE(Contains(error_of([](IntegrityOptions& o) { o.t1_alpha = 1e-2; }),
                       "integrity.t1_alpha"));  // above the gate's α
  EXPECT_TRUE(
      Contains(error_of([](IntegrityOptions& o) { o.t2_alpha = 0.7; }), "integrity.t2_alpha"));
  EXPECT_TRUE(
      Contains(error_of([](IntegrityOptions& o) { o.t2_votes = 4; }), "integrity.t2_votes"));
  EXPECT_TRUE(
      Contains(error_of([](IntegrityOptions& o) { o.window_s = -1.0; }), "integrity.window_s"));
  EXPECT_TRUE(Contains(error_of([](IntegrityOptions& o) { o.cusum_arl0_samples = 1.0; }),
                       "integrity.cusum_arl0_samples"));
  EXPECT_TRUE(Contains(error_of([](IntegrityOptions& o) { o.cusum_shift_sigma = 0.0; }),
                       "integrity.cusum_shift_sigma"));
  EXPECT_TRUE(Contains(error_of([](IntegrityOptions& o) { o.readmit_passes = 0; }),
                       "integrity.readmit_passes"));
  EXPECT_TRUE(Contains(error_of([](IntegrityOptions& o) { o.max_sigma_m = 1e-4; }),
                       "integrity.max_sigma_m"));
  EXPECT_TRUE(Contains(error_of([](IntegrityOptions& o) { o.baseline.gate_sigma = -5.0; }),
                       "integrity.baseline.gate_sigma"));
  EXPECT_TRUE(Contains(InputErrorOf([] {
                         IntegrityOptions o;
                         o.t2_of = 0;
                         IntegrityMonitor monitor(o);
                       }),
                       "integrity.t2_of"));
}

TEST(IntegrityRecord, ColumnNamesAreStable) {
  EXPECT_EQ(IntegrityRecord::ColumnNames(),
            (std::vector<std::string>{"t_ns", "t1", "t1_gate", "t1_threshold", "t2", "t2_threshold",
                                      "t3", "t3_threshold", "state", "fuse", "reset_to_gps",
                                      "reason", "event", "jamming"}));
  EXPECT_STREQ(ToString(IntegrityState::kSuspect), "suspect");
  for (const IntegrityEvent e :
       {IntegrityEvent::kPass, IntegrityEvent::kInvalid, IntegrityEvent::kNotTested,
        IntegrityEvent::kSuspect, IntegrityEvent::kSpoofing, IntegrityEvent::kRejected,
        IntegrityEvent::kReadmitted, IntegrityEvent::kGate, IntegrityEvent::kReset,
        IntegrityEvent::kMonitorDegraded}) {
    EXPECT_EQ(ParseIntegrityEvent(ToString(e)), e) << ToString(e);
  }
  EXPECT_FALSE(ParseIntegrityEvent("spoofed").has_value());
}

}  // namespace
}  // namespace vigil
