#include "vigil/sim/gps_faults.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "vigil/core/error.h"
#include "vigil/core/input_error_of.h"
#include "vigil/core/units.h"
#include "vigil/sim/simulator.h"

namespace vigil {
namespace {

// GPS over the whole straight flight (60 s), 5 Hz unless changed.
SimOptions FullGps() {
  SimOptions o;
  o.scenario = "straight_level";
  o.trajectory.duration_s = 60.0;
  o.gps.available_until_s = -1.0;
  return o;
}

// The genuine fix at time t_ns in `clean`, which must exist.
const GpsFix& FixAt(const Dataset& clean, TimeNs t_ns) {
  for (const GpsFix& f : clean.gps) {
    if (f.t_ns == t_ns) return f;
  }
  ADD_FAILURE() << "no genuine fix at " << t_ns;
  return clean.gps.front();
}

TEST(HorizontalDirection, AzimuthIsFromNorthTowardsEastInTheHorizontalPlane) {
  const Eigen::Vector3d g_NED(0.0, 0.0, 9.81);
  EXPECT_LT((HorizontalDirection(0.0, g_NED) - Eigen::Vector3d(1, 0, 0)).norm(), 1e-15);
  EXPECT_LT((HorizontalDirection(90.0, g_NED) - Eigen::Vector3d(0, 1, 0)).norm(), 1e-15);
  // z-up world (EuRoC): still perpendicular to gravity and of unit length.
  const Eigen::Vector3d g_up(0.0, 0.0, -9.81);
  const Eigen::Vector3d u = HorizontalDirection(30.0, g_up);
  EXPECT_NEAR(u.norm(), 1.0, 1e-15);
  EXPECT_NEAR(u.dot(g_up), 0.0, 1e-12);
  EXPECT_NEAR(u.x(), std::cos(30.0 * kPi / 180.0), 1e-15);
}

TEST(GpsFaults, JumpAddsTheMagnitudeAlongTheAzimuthInsideTheWindowOnly) {
  const SimOptions clean_options = FullGps();
  SimOptions o = clean_options;
  o.gps.attack.type = GpsAttackType::kJump;
  o.gps.attack.start_s = 20.0;
  o.gps.attack.duration_s = 15.0;
  o.gps.attack.magnitude_m = 120.0;
  o.gps.attack.direction_deg = 45.0;
  const Dataset clean = Simulate(clean_options, 5), data = Simulate(o, 5);
  ASSERT_EQ(data.gps.size(), clean.gps.size());
  ASSERT_EQ(data.gps_attacked.size(), data.gps.size());
  const Eigen::Vector3d expected = 120.0 * Eigen::Vector3d(std::sqrt(0.5), std::sqrt(0.5), 0.0);
  int attacked = 0;
  for (std::size_t j = 0; j < data.gps.size(); ++j) {
    const double t = ToSeconds(data.gps[j].t_ns);
    const bool inside = t >= 20.0 && t < 35.0;
    EXPECT_EQ(data.gps_attacked[j], inside) << t;
    const Eigen::Vector3d offset = data.gps[j].p_N - clean.gps[j].p_N;
    EXPECT_LT((offset - (inside ? expected : Eigen::Vector3d::Zero())).norm(), 1e-9) << t;
    EXPECT_EQ(data.gps[j].R_p, clean.gps[j].R_p);  // the spoofer does not announce itself
    attacked += inside;
  }
  EXPECT_EQ(attacked, 75);  // 15 s at 5 Hz
}

TEST(GpsFaults, RampGrowsAtTheConfiguredRate) {
  SimOptions o = FullGps();
  o.gps.attack.type = GpsAttackType::kRamp;
  o.gps.attack.start_s = 10.0;
  o.gps.attack.rate_mps = 3.0;
  o.gps.attack.direction_deg = 180.0;  // south
  const Dataset clean = Simulate(FullGps(), 6), data = Simulate(o, 6);
  ASSERT_EQ(data.gps.size(), clean.gps.size());
  for (std::size_t j = 0; j < data.gps.size(); ++j) {
    const double t = ToSeconds(data.gps[j].t_ns);
    const Eigen::Vector3d expected =
        t >= 10.0 ? Eigen::Vector3d(-3.0 * (t - 10.0), 0.0, 0.0) : Eigen::Vector3d::Zero();
    EXPECT_LT((data.gps[j].p_N - clean.gps[j].p_N - expected).norm(), 1e-9) << t;
    EXPECT_EQ(data.gps_attacked[j], t >= 10.0);  // duration 0: until the end
  }
}

TEST(GpsFaults, RandomDirectionIsHorizontalUnitAndFixedBySeed) {
  SimOptions o = FullGps();
  o.gps.attack.type = GpsAttackType::kJump;
  o.gps.attack.random_direction = true;
  o.gps.attack.magnitude_m = 10.0;
  const Dataset clean = Simulate(FullGps(), 8);
  const Dataset a = Simulate(o, 8), b = Simulate(o, 8), c = Simulate(o, 9);
  const std::size_t j = a.gps.size() - 1;
  const Eigen::Vector3d offset = a.gps[j].p_N - clean.gps[j].p_N;
  EXPECT_NEAR(offset.norm(), 10.0, 1e-9);
  EXPECT_NEAR(offset.z(), 0.0, 1e-9);
  EXPECT_EQ(a.gps[j].p_N, b.gps[j].p_N);
  const Dataset clean_c = Simulate(FullGps(), 9);
  EXPECT_GT((c.gps[j].p_N - clean_c.gps[j].p_N - offset).norm(), 1e-6);  // another direction
}

TEST(GpsFaults, FreezeHoldsTheFirstFixOfTheWindow) {
  SimOptions o = FullGps();
  o.gps.attack.type = GpsAttackType::kFreeze;
  o.gps.attack.start_s = 12.0;
  o.gps.attack.duration_s = 20.0;
  const Dataset clean = Simulate(FullGps(), 3), data = Simulate(o, 3);
  const Eigen::Vector3d held = FixAt(clean, 12 * kNsPerSecond).p_N;
  ASSERT_EQ(data.gps.size(), clean.gps.size());
  for (std::size_t j = 0; j < data.gps.size(); ++j) {
    const double t = ToSeconds(data.gps[j].t_ns);
    EXPECT_EQ(data.gps[j].t_ns, clean.gps[j].t_ns);  // time keeps running
    EXPECT_EQ(data.gps[j].p_N, (t >= 12.0 && t < 32.0) ? held : clean.gps[j].p_N) << t;
  }
}

TEST(GpsFaults, MeaconingReplaysTheGenuineStreamDelayed) {
  SimOptions o = FullGps();
  o.gps.attack.type = GpsAttackType::kMeaconing;
  o.gps.attack.start_s = 20.0;
  o.gps.attack.delay_s = 7.0;
  const Dataset clean = Simulate(FullGps(), 4), data = Simulate(o, 4);
  ASSERT_EQ(data.gps.size(), clean.gps.size());
  int replayed = 0;
  for (std::size_t j = 0; j < data.gps.size(); ++j) {
    const TimeNs t_ns = data.gps[j].t_ns;
    if (t_ns < 20 * kNsPerSecond) {
      EXPECT_EQ(data.gps[j].p_N, clean.gps[j].p_N);
      continue;
    }
    EXPECT_EQ(data.gps[j].p_N, FixAt(clean, t_ns - 7 * kNsPerSecond).p_N) << t_ns;
    // The replayed position lags the truth by delay × speed (25 m/s north).
    EXPECT_NEAR(clean.gps[j].p_N.x() - data.gps[j].p_N.x(), 7.0 * 25.0, 3.0);
    ++replayed;
  }
  EXPECT_EQ(replayed, 201);  // 20 s ... 60 s inclusive at 5 Hz
}

TEST(GpsFaults, TrackingSpooferHasNoStepAtCaptureThenDragsOffAsARamp) {
  SimOptions o = FullGps();
  o.gps.rate_hz = 50.0;  // more fixes for the statistics
  o.gps.attack.type = GpsAttackType::kTracking;
  o.gps.attack.start_s = 5.0;
  o.gps.attack.capture_s = 25.0;
  o.gps.attack.rate_mps = 2.0;
  o.gps.attack.direction_deg = 90.0;  // east
  const Dataset data = Simulate(o, 11);
  const double sh = o.gps.sigma_horizontal_m;
  // The offset from the truth, along east: zero mean with the genuine σ during the capture; a
  // least-squares line after it has slope v_s and starts at zero at t_c (no step).
  double sum = 0.0, sum2 = 0.0;
  int n_capture = 0;
  double st = 0.0, se = 0.0, stt = 0.0, ste = 0.0;
  int n_drag = 0;
  for (std::size_t j = 0; j < data.gps.size(); ++j) {
    const double t = ToSeconds(data.gps[j].t_ns);
    const TruthSample& truth = data.truth[static_cast<std::size_t>(data.gps[j].t_ns / 5'000'000)];
    ASSERT_EQ(truth.t_ns, data.gps[j].t_ns);
    const double e = data.gps[j].p_N.y() - truth.p_NB.y();
    EXPECT_EQ(data.gps_attacked[j], t >= 5.0);
    if (t >= 5.0 && t < 30.0) {
      sum += e;
      sum2 += e * e;
      ++n_capture;
    } else if (t >= 30.0) {
      const double x = t - 30.0;
      st += x;
      se += e;
      stt += x * x;
      ste += x * e;
      ++n_drag;
    }
  }
  ASSERT_EQ(n_capture, 1250);
  const double mean = sum / n_capture;
  EXPECT_LT(std::abs(mean), 4.0 * sh / std::sqrt(n_capture));
  // Sample variance of n normal draws: relative standard error √(2/n).
  EXPECT_NEAR(sum2 / n_capture / (sh * sh), 1.0, 4.0 * std::sqrt(2.0 / n_capture));
  const double n = n_drag;
  const double slope = (n * ste - st * se) / (n * stt - st * st);
  const double intercept = (se - slope * st) / n;
  // Standard errors of the least-squares line with noise σ_h: Var(slope) = σ²/Sxx,
  // Var(intercept) = σ² Σx² / (n Sxx).
  const double sxx = stt - st * st / n;
  EXPECT_NEAR(slope, 2.0, 4.0 * sh / std::sqrt(sxx));
  EXPECT_NEAR(intercept, 0.0, 4.0 * sh * std::sqrt(stt / (n * sxx)));
}

TEST(GpsFaults, JammingGrowsTheNoiseTenfoldOverFiveSecondsThenStopsTheFixes) {
  SimOptions o = FullGps();
  o.gps.rate_hz = 100.0;
  o.gps.attack.type = GpsAttackType::kJamming;
  o.gps.attack.start_s = 20.0;
  o.gps.attack.duration_s = 20.0;
  SimOptions clean_fast = FullGps();
  clean_fast.gps.rate_hz = 100.0;
  const Dataset genuine = Simulate(clean_fast, 12), data = Simulate(o, 12);
  // Residual from the genuine fix, normalised by √(s²-1) σ per axis, is standard normal.
  double sum2 = 0.0;
  int n = 0;
  bool fixes_after_growth = false, fixes_after_end = false;
  for (std::size_t j = 0; j < data.gps.size(); ++j) {
    const TimeNs t_ns = data.gps[j].t_ns;
    const double t = ToSeconds(t_ns);
    const GpsFix& g = FixAt(genuine, t_ns);
    if (t < 20.0) {
      EXPECT_EQ(data.gps[j].p_N, g.p_N);
      continue;
    }
    if (t >= 25.0 && t < 40.0) fixes_after_growth = true;
    if (t >= 40.0) {
      fixes_after_end = true;
      EXPECT_EQ(data.gps[j].p_N, g.p_N);
      EXPECT_FALSE(data.gps_attacked[j]);
      continue;
    }
    const double s = 1.0 + 9.0 * (t - 20.0) / 5.0;
    EXPECT_TRUE(data.gps_attacked[j]);
    EXPECT_LT((data.gps[j].R_p - s * s * g.R_p).norm(), 1e-12 * s * s) << t;
    const Eigen::Vector3d d = data.gps[j].p_N - g.p_N;
    const double k = std::sqrt(s * s - 1.0);
    if (k == 0.0) continue;  // t = t0: no extra noise yet
    const Eigen::Vector3d sigma(o.gps.sigma_horizontal_m, o.gps.sigma_horizontal_m,
                                o.gps.sigma_vertical_m);
    for (int i = 0; i < 3; ++i) {
      const double z = d[i] / (k * sigma[i]);
      sum2 += z * z;
      ++n;
    }
  }
  EXPECT_FALSE(fixes_after_growth);
  EXPECT_TRUE(fixes_after_end);
  ASSERT_GT(n, 1000);
  EXPECT_NEAR(sum2 / n, 1.0, 4.0 * std::sqrt(2.0 / n));
}

TEST(GpsFaults, OutageRemovesFixesInItsHalfOpenWindowAndCombinesWithAnAttack) {
  SimOptions o = FullGps();
  o.gps.outage.start_s = 10.0;
  o.gps.outage.end_s = 25.0;
  o.gps.attack.type = GpsAttackType::kJump;
  o.gps.attack.start_s = 20.0;
  o.gps.attack.magnitude_m = 30.0;
  const Dataset clean = Simulate(FullGps(), 13), data = Simulate(o, 13);
  ASSERT_EQ(data.gps.size(), clean.gps.size() - 75);  // 15 s at 5 Hz
  bool saw_last_before = false, saw_first_after = false;
  for (std::size_t j = 0; j < data.gps.size(); ++j) {
    const TimeNs t_ns = data.gps[j].t_ns;
    EXPECT_FALSE(t_ns >= 10 * kNsPerSecond && t_ns < 25 * kNsPerSecond) << t_ns;
    saw_last_before |= t_ns == 9'800'000'000;
    if (t_ns == 25 * kNsPerSecond) {
      saw_first_after = true;
      EXPECT_TRUE(data.gps_attacked[j]);  // the re-acquired fixes are already spoofed
      EXPECT_NEAR((data.gps[j].p_N - FixAt(clean, t_ns).p_N).norm(), 30.0, 1e-9);
    }
  }
  EXPECT_TRUE(saw_last_before);
  EXPECT_TRUE(saw_first_after);
}

TEST(GpsFaults, AttackOptionsNeverChangeTheImuOrTheGenuineFixesOutsideTheWindow) {
  SimOptions o = FullGps();
  o.gps.attack.type = GpsAttackType::kTracking;
  o.gps.attack.start_s = 30.0;
  o.gps.attack.random_direction = true;
  const Dataset clean = Simulate(FullGps(), 21), a = Simulate(o, 21), b = Simulate(o, 21);
  ASSERT_EQ(a.imu.size(), clean.imu.size());
  for (std::size_t k = 0; k < a.imu.size(); ++k) {
    ASSERT_EQ(a.imu[k].a_B, clean.imu[k].a_B);
    ASSERT_EQ(a.imu[k].w_B, clean.imu[k].w_B);
    ASSERT_EQ(a.truth[k].beta_a, clean.truth[k].beta_a);
  }
  ASSERT_EQ(a.gps.size(), b.gps.size());
  for (std::size_t j = 0; j < a.gps.size(); ++j) {
    EXPECT_EQ(a.gps[j].p_N, b.gps[j].p_N);  // deterministic for a seed
    if (a.gps[j].t_ns < 30 * kNsPerSecond) {
      EXPECT_EQ(a.gps[j].p_N, clean.gps[j].p_N);
    }
  }
  // No attack: labels exist and are all false.
  ASSERT_EQ(clean.gps_attacked.size(), clean.gps.size());
  for (bool attacked : clean.gps_attacked) EXPECT_FALSE(attacked);
}

TEST(GpsFaults, ValidateNamesTheBadField) {
  const auto error_of = [](auto mutate) {
    SimOptions o;
    mutate(o);
    return InputErrorOf([&] { o.Validate("sim"); });
  };
  EXPECT_NE(
      error_of([](SimOptions& o) { o.gps.attack.rate_mps = -1.0; }).find("sim.gps.attack.rate_mps"),
      std::string::npos);
  EXPECT_NE(
      error_of([](SimOptions& o) { o.gps.attack.start_s = NAN; }).find("sim.gps.attack.start_s"),
      std::string::npos);
  EXPECT_NE(
      error_of([](SimOptions& o) { o.gps.attack.delay_s = 0.0; }).find("sim.gps.attack.delay_s"),
      std::string::npos);
  EXPECT_NE(error_of([](SimOptions& o) {
              o.gps.attack.jamming_noise_factor = 0.5;
            }).find("sim.gps.attack.jamming_noise_factor"),
            std::string::npos);
  EXPECT_NE(error_of([](SimOptions& o) {
              o.gps.outage.start_s = 50.0;
              o.gps.outage.end_s = 40.0;
            }).find("sim.gps.outage.end_s"),
            std::string::npos);
  EXPECT_EQ(error_of([](SimOptions&) {}), "");
}

TEST(GpsFaults, TrackingWithoutTruthIsAnInputError) {
  GpsFix fix;
  fix.t_ns = kNsPerSecond;
  GpsAttackOptions attack;
  attack.type = GpsAttackType::kTracking;
  attack.start_s = 0.0;
  EXPECT_NE(InputErrorOf([&] {
              ApplyGpsFaults({fix}, {}, attack, GpsOutageOptions{}, Eigen::Vector3d(0, 0, 9.81), 1);
            }).find("tracking"),
            std::string::npos);
}

}  // namespace
}  // namespace vigil
