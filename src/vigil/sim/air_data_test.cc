#include "vigil/sim/air_data.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "vigil/core/error.h"
#include "vigil/core/input_error_of.h"
#include "vigil/core/units.h"
#include "vigil/geodesy/geodetic.h"
#include "vigil/sim/simulator.h"

namespace vigil {
namespace {

// A straight level flight of `duration_s` without camera (fast), GPS over the whole flight.
SimOptions Level(double duration_s) {
  SimOptions o;
  o.scenario = "straight_level";
  o.trajectory.duration_s = duration_s;
  o.camera_sim.enabled = false;
  o.gps.available_until_s = -1.0;
  return o;
}

// Every sample of a stream, in stream order.
std::vector<StreamSample> Drain(SampleStream& stream) {
  std::vector<StreamSample> out;
  StreamSample s;
  while (stream.Next(s)) out.push_back(s);
  return out;
}

double Mean(const std::vector<double>& x) {
  double sum = 0.0;
  for (double v : x) sum += v;
  return sum / static_cast<double>(x.size());
}

double StdDev(const std::vector<double>& x) {
  const double m = Mean(x);
  double sum = 0.0;
  for (double v : x) sum += (v - m) * (v - m);
  return std::sqrt(sum / static_cast<double>(x.size() - 1));
}

// ---- Frames and standard atmosphere ----------------------------------------------------------

TEST(SimAirDataModels, NedVectorsMapIntoNedAndEnuWorlds) {
  const Eigen::Vector3d g_ned(0.0, 0.0, 9.81), g_enu(0.0, 0.0, -9.81);
  EXPECT_LT((NedAxesInWorld(g_ned) - Eigen::Matrix3d::Identity()).norm(), 1e-15);
  // ENU: north is y, east is x, down is -z.
  EXPECT_LT((NedToWorld(Eigen::Vector3d(1, 0, 0), g_enu) - Eigen::Vector3d(0, 1, 0)).norm(), 1e-15);
  EXPECT_LT((NedToWorld(Eigen::Vector3d(0, 1, 0), g_enu) - Eigen::Vector3d(1, 0, 0)).norm(), 1e-15);
  EXPECT_LT((NedToWorld(Eigen::Vector3d(0, 0, 1), g_enu) - Eigen::Vector3d(0, 0, -1)).norm(),
            1e-15);
  // The wind from 250° blows towards 70°: north and east components both positive, east larger.
  const WindSimOptions wind;
  const Eigen::Vector3d w_ned = MeanWind(wind, g_ned), w_enu = MeanWind(wind, g_enu);
  EXPECT_NEAR(w_ned.norm(), 5.0, 1e-12);
  EXPECT_NEAR(std::atan2(w_ned.y(), w_ned.x()) * kRadToDeg, 70.0, 1e-9);
  EXPECT_DOUBLE_EQ(w_ned.z(), 0.0);
  EXPECT_NEAR((w_enu - Eigen::Vector3d(w_ned.y(), w_ned.x(), 0.0)).norm(), 0.0, 1e-15);
  // Field NED = F (cos I cos D, cos I sin D, sin I): points down and slightly east of north.
  const MagSimOptions mag;
  const Eigen::Vector3d m = EarthField(mag, g_ned);
  EXPECT_NEAR(m.norm(), 0.48, 1e-15);
  EXPECT_NEAR(m.z(), 0.48 * std::sin(63.5 * kDegToRad), 1e-15);
  EXPECT_NEAR(std::atan2(m.y(), m.x()) * kRadToDeg, 2.5, 1e-9);
}

TEST(SimAirDataModels, StandardAtmosphereAtSeaLevelAndAltitude) {
  EXPECT_DOUBLE_EQ(IsaPressureKpa(0.0), 101.325);
  EXPECT_NEAR(IsaPressureKpa(1000.0), 89.875, 0.01);  // ISA table: 898.7 hPa
  EXPECT_NEAR(IsaPressureKpa(5000.0), 54.02, 0.02);   // 540.2 hPa
  EXPECT_DOUBLE_EQ(IsaDensity(0.0), kIsaSeaLevelDensity);
  EXPECT_NEAR(IsaDensity(1000.0), 1.1117, 1e-3);
  EXPECT_NEAR(IsaDensity(3000.0), 0.9093, 1e-3);
}

// ---- The stream ------------------------------------------------------------------------------

TEST(SimAirData, SampleRatesAreAsConfiguredAtExactTimesInStreamOrder) {
  for (const double imu_rate_hz : {200.0, 150.0}) {  // 150 Hz: samples between IMU ticks
    SimOptions o = Level(10.0);
    o.imu.rate_hz = imu_rate_hz;
    o.airspeed.rate_hz = 10.0;
    SimulationStream stream(o, 7);
    EXPECT_TRUE(stream.info().has_baro);
    EXPECT_TRUE(stream.info().has_airspeed);
    EXPECT_TRUE(stream.info().has_mag);
    const std::vector<StreamSample> all = Drain(stream);
    const TimeNs imu_dt_ns = std::llround(1e9 / imu_rate_hz);
    const TimeNs last_ns = FromSeconds(10.0) / imu_dt_ns * imu_dt_ns;  // the last IMU tick
    std::vector<TimeNs> baro, airspeed, mag;
    for (std::size_t i = 0; i < all.size(); ++i) {
      if (i > 0) {
        // Time order; at equal times the order of SampleKind (truth, IMU, GPS, frame, baro, ...).
        ASSERT_GE(all[i].t_ns(), all[i - 1].t_ns()) << i;
        if (all[i].t_ns() == all[i - 1].t_ns()) {
          ASSERT_GT(static_cast<int>(all[i].kind), static_cast<int>(all[i - 1].kind)) << i;
        }
      }
      if (all[i].kind == SampleKind::kBaro) baro.push_back(all[i].t_ns());
      if (all[i].kind == SampleKind::kAirspeed) airspeed.push_back(all[i].t_ns());
      if (all[i].kind == SampleKind::kMag) mag.push_back(all[i].t_ns());
    }
    const auto expect_grid = [&](const std::vector<TimeNs>& t, TimeNs period_ns) {
      ASSERT_EQ(t.size(), static_cast<std::size_t>(last_ns / period_ns + 1)) << imu_rate_hz;
      for (std::size_t j = 0; j < t.size(); ++j) {
        ASSERT_EQ(t[j], static_cast<TimeNs>(j) * period_ns) << imu_rate_hz;
      }
    };
    expect_grid(baro, 40'000'000);       // 25 Hz
    expect_grid(airspeed, 100'000'000);  // 10 Hz
    expect_grid(mag, 20'000'000);        // 50 Hz
    if (imu_rate_hz == 200.0) {
      EXPECT_EQ(baro.size(), 251u);
      EXPECT_EQ(mag.size(), 501u);
    }
  }
}

TEST(SimAirData, RecordedFixesBetweenImuTicksStayInTimeOrderBeforeAirDataOfTheSameTime) {
  SimOptions o = Level(2.0);
  o.imu.rate_hz = 150.0;  // 40 ms baro ticks fall between the IMU ticks
  GeodeticGpsLog log;
  for (const TimeNs t_ns : {TimeNs{12'345'678}, TimeNs{40'000'000}, TimeNs{80'000'001},
                            TimeNs{1'000'000'000}, TimeNs{1'960'000'000}}) {
    log.fixes.push_back(MakeGeodeticFix(t_ns, o.origin, 0.3, 0.5));
  }
  SimulationStream stream(o, 11, {}, &log);
  const std::vector<StreamSample> all = Drain(stream);
  std::size_t fixes = 0, baro = 0;
  for (std::size_t i = 1; i < all.size(); ++i) {
    ASSERT_GE(all[i].t_ns(), all[i - 1].t_ns()) << i;
    if (all[i].t_ns() == all[i - 1].t_ns()) {
      ASSERT_GT(static_cast<int>(all[i].kind), static_cast<int>(all[i - 1].kind)) << i;
    }
    fixes += all[i].kind == SampleKind::kGps;
    baro += all[i].kind == SampleKind::kBaro;
  }
  EXPECT_EQ(fixes, log.fixes.size());
  EXPECT_EQ(baro, 50u);  // 0 to 1.96 s in 40 ms steps (the last IMU tick is before 2 s)
}

TEST(SimAirData, DisabledSensorsGiveNoSamples) {
  SimOptions none = Level(5.0);
  none.baro.enabled = none.airspeed.enabled = none.mag.enabled = false;
  const Dataset d = Simulate(none, 3);
  EXPECT_TRUE(d.baro.empty());
  EXPECT_TRUE(d.airspeed.empty());
  EXPECT_TRUE(d.mag.empty());
  EXPECT_FALSE(d.imu.empty());
  SimulationStream stream(none, 3);
  EXPECT_FALSE(stream.info().has_baro);
  EXPECT_FALSE(stream.info().has_airspeed);
  EXPECT_FALSE(stream.info().has_mag);

  SimOptions only_mag = Level(5.0);
  only_mag.baro.enabled = only_mag.airspeed.enabled = false;
  const Dataset m = Simulate(only_mag, 3);
  EXPECT_TRUE(m.baro.empty());
  EXPECT_TRUE(m.airspeed.empty());
  EXPECT_EQ(m.mag.size(), 251u);
  // The magnetometer's own stream: the other sensors being off does not change it.
  const Dataset all = Simulate(Level(5.0), 3);
  ASSERT_EQ(all.mag.size(), m.mag.size());
  for (std::size_t j = 0; j < m.mag.size(); ++j) EXPECT_EQ(all.mag[j].m_B, m.mag[j].m_B);
  EXPECT_EQ(all.baro.size(), 126u);
  EXPECT_EQ(all.airspeed.size(), 126u);
}

TEST(SimAirData, ImuGpsAndFramesAreTheSameWithOrWithoutAirData) {
  SimOptions with = Level(20.0);
  with.camera_sim.enabled = true;
  with.gps.report_velocity = true;
  SimOptions without = with;
  without.baro.enabled = without.airspeed.enabled = without.mag.enabled = false;
  SimOptions other = with;  // other air-data options: more samples, other noise
  other.baro.rate_hz = 100.0;
  other.mag.rate_hz = 133.0;
  other.airspeed.noise_sigma_mps = 2.0;
  other.wind.gust_sigma_mps = 3.0;
  for (const SimOptions& air : {with, other}) {
    SimulationStream a(air, 101), b(without, 101);
    std::vector<StreamSample> sa;
    for (const StreamSample& s : Drain(a)) {
      if (s.kind != SampleKind::kBaro && s.kind != SampleKind::kAirspeed &&
          s.kind != SampleKind::kMag) {
        sa.push_back(s);
      }
    }
    const std::vector<StreamSample> sb = Drain(b);
    ASSERT_EQ(sa.size(), sb.size());
    std::size_t frames = 0, fixes = 0;
    for (std::size_t i = 0; i < sa.size(); ++i) {
      ASSERT_EQ(sa[i].kind, sb[i].kind) << i;
      ASSERT_EQ(sa[i].t_ns(), sb[i].t_ns()) << i;
      switch (sa[i].kind) {
        case SampleKind::kTruth:
          ASSERT_EQ(sa[i].truth.p_NB, sb[i].truth.p_NB);
          ASSERT_EQ(sa[i].truth.beta_a, sb[i].truth.beta_a);
          ASSERT_EQ(sa[i].truth.beta_w, sb[i].truth.beta_w);
          break;
        case SampleKind::kImu:
          ASSERT_EQ(sa[i].imu.a_B, sb[i].imu.a_B) << i;
          ASSERT_EQ(sa[i].imu.w_B, sb[i].imu.w_B) << i;
          break;
        case SampleKind::kGps:
          ++fixes;
          ASSERT_EQ(sa[i].gps.p_N, sb[i].gps.p_N) << i;
          ASSERT_EQ(*sa[i].gps.v_N, *sb[i].gps.v_N) << i;
          break;
        case SampleKind::kFrame:
          ++frames;
          ASSERT_EQ(sa[i].frame.features.size(), sb[i].frame.features.size()) << i;
          for (std::size_t f = 0; f < sa[i].frame.features.size(); ++f) {
            ASSERT_EQ(sa[i].frame.features[f].id, sb[i].frame.features[f].id);
            ASSERT_EQ(sa[i].frame.features[f].uv, sb[i].frame.features[f].uv);
          }
          break;
        default:
          FAIL() << "air data in the stream without air data";
      }
    }
    EXPECT_EQ(fixes, 101u);
    EXPECT_EQ(frames, 401u);
  }
}

TEST(SimAirData, SameSeedGivesTheSameSamplesAndAnotherSeedOtherPerFlightErrors) {
  const SimOptions o = Level(5.0);
  const Dataset a = Simulate(o, 5), b = Simulate(o, 5);
  ASSERT_EQ(a.baro.size(), b.baro.size());
  for (std::size_t j = 0; j < a.baro.size(); ++j) {
    EXPECT_EQ(a.baro[j].pressure_altitude_m, b.baro[j].pressure_altitude_m);
  }
  for (std::size_t j = 0; j < a.airspeed.size(); ++j) {
    EXPECT_EQ(a.airspeed[j].indicated_mps, b.airspeed[j].indicated_mps);
  }
  for (std::size_t j = 0; j < a.mag.size(); ++j) EXPECT_EQ(a.mag[j].m_B, b.mag[j].m_B);
  const AirDataSimulator s5(o, 5), s6(o, 6);
  EXPECT_NE(s5.truth().baro_offset_m, s6.truth().baro_offset_m);
  EXPECT_NE(s5.truth().pitot_scale, s6.truth().pitot_scale);
  EXPECT_NE(s5.truth().hard_iron_B, s6.truth().hard_iron_B);
}

// ---- Barometer -------------------------------------------------------------------------------

TEST(SimBaro, LevelFlightErrorIsTheOffsetAndItsSpreadTheNoiseSigma) {
  SimOptions o = Level(120.0);
  o.baro.drift_mps_sqrt = 0.0;
  const Dataset d = Simulate(o, 21);
  const AirDataTruth truth = AirDataSimulator(o, 21).truth();  // drawn when it is made
  ASSERT_GT(std::abs(truth.baro_offset_m), 0.5);
  const double h = 150.0;  // above the origin
  std::vector<double> error;
  for (const BaroSample& b : d.baro) {
    error.push_back(b.pressure_altitude_m - (o.origin.h_m + h));
    ASSERT_TRUE(b.static_pressure_kpa.has_value());
    EXPECT_DOUBLE_EQ(*b.static_pressure_kpa, IsaPressureKpa(b.pressure_altitude_m));
  }
  ASSERT_EQ(error.size(), 3001u);
  const double sigma = o.baro.noise_sigma_m;
  const double n = static_cast<double>(error.size());
  EXPECT_NEAR(Mean(error), truth.baro_offset_m + truth.baro_scale * h, 4.0 * sigma / std::sqrt(n));
  EXPECT_NEAR(StdDev(error), sigma, 0.1 * sigma);
}

TEST(SimBaro, DescentRecoversTheScaleOfTheHeightAboveTheOrigin) {
  SimOptions o = Level(120.0);
  o.scenario = "straight_descending";
  o.baro.noise_sigma_m = 0.0;
  o.baro.drift_mps_sqrt = 0.0;
  const Dataset d = Simulate(o, 22);
  const AirDataTruth truth = AirDataSimulator(o, 22).truth();
  ASSERT_GT(std::abs(truth.baro_scale), 1e-4);
  const auto trajectory = MakeTrajectory(o);
  for (const BaroSample& b : d.baro) {
    const double h = -trajectory->At(ToSeconds(b.t_ns)).p_N.z();
    EXPECT_NEAR(b.pressure_altitude_m,
                o.origin.h_m + (1.0 + truth.baro_scale) * h + truth.baro_offset_m, 1e-9);
  }
}

TEST(SimBaro, HeightIsAlongGravityInAZUpWorld) {
  SimOptions o;
  o.g_N = Eigen::Vector3d(0.0, 0.0, -9.81);
  o.baro.noise_sigma_m = o.baro.offset_sigma_m = o.baro.drift_mps_sqrt = o.baro.scale_sigma = 0.0;
  o.airspeed.enabled = o.mag.enabled = false;
  AirDataSimulator air(o, 1);
  KinematicState x;
  x.p_N = Eigen::Vector3d(3.0, -4.0, 100.0);
  StreamSample s;
  air.Next(x, s);
  ASSERT_EQ(s.kind, SampleKind::kBaro);
  EXPECT_NEAR(s.baro.pressure_altitude_m, o.origin.h_m + 100.0, 1e-12);
}

TEST(SimBaro, DriftIsARandomWalkOfTheConfiguredDensity) {
  SimOptions o;
  o.baro.rate_hz = 1.0;
  o.baro.noise_sigma_m = o.baro.offset_sigma_m = 0.0;
  o.airspeed.enabled = o.mag.enabled = false;
  const KinematicState x;
  std::vector<double> after_an_hour;
  for (std::uint64_t seed = 1; seed <= 200; ++seed) {
    AirDataSimulator air(o, seed);
    StreamSample s;
    while (air.next_t_ns() <= 3600 * kNsPerSecond) air.Next(x, s);
    ASSERT_EQ(s.baro.t_ns, 3600 * kNsPerSecond);
    EXPECT_NEAR(s.baro.pressure_altitude_m - o.origin.h_m, air.truth().baro_bias_m, 1e-9);
    after_an_hour.push_back(air.truth().baro_bias_m);
  }
  const double expected = o.baro.drift_mps_sqrt * std::sqrt(3600.0);  // about 2 m
  EXPECT_NEAR(StdDev(after_an_hour), expected, 0.15 * expected);
}

// ---- Airspeed and wind -----------------------------------------------------------------------

TEST(SimAirspeed, WithoutWindItIsTheGroundSpeedScaledByTheDensity) {
  SimOptions o = Level(120.0);
  o.wind.speed_mps = o.wind.gust_sigma_mps = 0.0;
  const double k = AirDataSimulator(o, 31).truth().pitot_scale;
  ASSERT_GT(std::abs(k), 1e-4);
  const double ias = 25.0 * std::sqrt(IsaDensity(o.origin.h_m + 150.0) / kIsaSeaLevelDensity);
  const double expected = (1.0 + k) * ias;
  SimOptions exact = o;
  exact.airspeed.noise_sigma_mps = 0.0;
  for (const AirspeedSample& a : Simulate(exact, 31).airspeed) {
    EXPECT_NEAR(a.indicated_mps, expected, 1e-9);
  }
  std::vector<double> error;
  for (const AirspeedSample& a : Simulate(o, 31).airspeed)
    error.push_back(a.indicated_mps - expected);
  const double sigma = o.airspeed.noise_sigma_mps, n = static_cast<double>(error.size());
  EXPECT_NEAR(Mean(error), 0.0, 4.0 * sigma / std::sqrt(n));
  EXPECT_NEAR(StdDev(error), sigma, 0.1 * sigma);
}

TEST(SimAirspeed, WindIsSubtractedFromTheGroundVelocity) {
  SimOptions o = Level(120.0);
  o.scenario = "zigzag_level";  // the air-relative velocity turns with the course
  o.airspeed.noise_sigma_mps = 0.0;
  o.baro.enabled = o.mag.enabled = false;
  o.wind.speed_mps = 8.0;
  SimulationStream stream(o, 32);
  const auto trajectory = MakeTrajectory(o);
  double smallest = 1e9, largest = 0.0;
  StreamSample s;
  std::size_t samples = 0;
  while (stream.Next(s)) {
    if (s.kind != SampleKind::kAirspeed) continue;
    ++samples;
    // The stream has made no later airspeed sample yet: its truth is this sample's.
    const AirDataTruth& truth = stream.air_data_truth();
    ASSERT_EQ(truth.wind_t_ns, s.airspeed.t_ns);
    EXPECT_DOUBLE_EQ(truth.wind_N.z(), 0.0);
    const KinematicState x = trajectory->At(ToSeconds(s.airspeed.t_ns));
    const double tas = (x.v_N - truth.wind_N).norm();
    EXPECT_NEAR(truth.true_airspeed_mps, tas, 1e-12);
    const double ias = tas * std::sqrt(IsaDensity(o.origin.h_m - x.p_N.z()) / kIsaSeaLevelDensity);
    EXPECT_NEAR(s.airspeed.indicated_mps, (1.0 + truth.pitot_scale) * ias, 1e-9);
    smallest = std::min(smallest, tas);
    largest = std::max(largest, tas);
  }
  EXPECT_EQ(samples, 3001u);
  EXPECT_GT(largest - smallest, 4.0);  // head- and tailwind components differ along the zigzag
}

TEST(SimAirspeed, GustsAreGaussMarkovAroundTheMeanWindWithTheirStationarySigma) {
  SimOptions o;
  o.airspeed.rate_hz = 1.0;
  o.baro.enabled = o.mag.enabled = false;
  const Eigen::Vector3d mean = MeanWind(o.wind, o.g_N);
  AirDataSimulator air(o, 33);
  const KinematicState x;
  std::vector<double> north, east, lag1_products;
  StreamSample s;
  double previous_north = 0.0;
  for (int j = 0; j <= 7200; ++j) {  // 2 h at 1 Hz, τ = 5 s
    air.Next(x, s);
    const Eigen::Vector3d gust = air.truth().wind_N - mean;
    EXPECT_DOUBLE_EQ(gust.z(), 0.0);
    north.push_back(gust.x());
    east.push_back(gust.y());
    if (j > 0) lag1_products.push_back(gust.x() * previous_north);
    previous_north = gust.x();
  }
  const double sigma = o.wind.gust_sigma_mps;
  EXPECT_NEAR(Mean(north), 0.0, 0.2 * sigma);
  EXPECT_NEAR(Mean(east), 0.0, 0.2 * sigma);
  EXPECT_NEAR(StdDev(north), sigma, 0.15 * sigma);
  EXPECT_NEAR(StdDev(east), sigma, 0.15 * sigma);
  // Correlation after 1 s: e^{-1/τ} ≈ 0.82.
  EXPECT_NEAR(Mean(lag1_products) / (sigma * sigma), std::exp(-1.0 / o.wind.gust_tau_s), 0.15);
}

TEST(SimAirspeed, APitotReadsNoNegativeAirspeed) {
  SimOptions o;
  o.airspeed.noise_sigma_mps = 2.0;
  o.wind.speed_mps = o.wind.gust_sigma_mps = 0.0;
  o.baro.enabled = o.mag.enabled = false;
  AirDataSimulator air(o, 34);
  const KinematicState at_rest;
  StreamSample s;
  int zeros = 0;
  for (int j = 0; j < 1000; ++j) {
    air.Next(at_rest, s);
    ASSERT_GE(s.airspeed.indicated_mps, 0.0);
    zeros += s.airspeed.indicated_mps == 0.0;
  }
  EXPECT_GT(zeros, 400);  // half of zero-mean noise is clamped
}

// ---- Magnetometer ----------------------------------------------------------------------------

TEST(SimMag, NormIsTheFieldIntensityWithoutIronOrNoise) {
  SimOptions o = Level(120.0);
  o.scenario = "zigzag_level";  // the body turns
  o.mag.hard_iron_sigma_gauss = o.mag.soft_iron_sigma = o.mag.noise_sigma_gauss = 0.0;
  const Dataset d = Simulate(o, 41);
  const auto trajectory = MakeTrajectory(o);
  const Eigen::Vector3d m_N = EarthField(o.mag, o.g_N);
  ASSERT_EQ(d.mag.size(), 6001u);
  for (const MagSample& m : d.mag) {
    EXPECT_NEAR(m.m_B.norm(), o.mag.intensity_gauss, 1e-12);
    const Eigen::Matrix3d R_NB = trajectory->At(ToSeconds(m.t_ns)).R_NB;
    EXPECT_LT((R_NB * m.m_B - m_N).norm(), 1e-12);
  }
}

TEST(SimMag, HardAndSoftIronAndNoiseAreAppliedAsModelled) {
  SimOptions o = Level(120.0);
  o.scenario = "zigzag_level";
  o.baro.enabled = o.airspeed.enabled = false;
  const AirDataTruth truth = AirDataSimulator(o, 42).truth();
  const Eigen::Matrix3d& A = truth.soft_iron;
  EXPECT_LT((A - A.transpose()).norm(), 1e-15);
  EXPECT_GT((A - Eigen::Matrix3d::Identity()).norm(), 1e-4);
  EXPECT_GT(truth.hard_iron_B.norm(), 1e-4);
  const auto trajectory = MakeTrajectory(o);
  const auto model = [&](const MagSample& m) {
    const Eigen::Matrix3d R_BN = trajectory->At(ToSeconds(m.t_ns)).R_NB.transpose();
    return (A * R_BN * truth.field_N + truth.hard_iron_B).eval();
  };
  SimOptions exact = o;
  exact.mag.noise_sigma_gauss = 0.0;
  for (const MagSample& m : Simulate(exact, 42).mag) EXPECT_LT((m.m_B - model(m)).norm(), 1e-12);
  std::vector<double> residual;
  for (const MagSample& m : Simulate(o, 42).mag) {
    const Eigen::Vector3d r = m.m_B - model(m);
    residual.insert(residual.end(), {r.x(), r.y(), r.z()});
  }
  const double sigma = o.mag.noise_sigma_gauss;
  EXPECT_NEAR(Mean(residual), 0.0, 4.0 * sigma / std::sqrt(static_cast<double>(residual.size())));
  EXPECT_NEAR(StdDev(residual), sigma, 0.1 * sigma);
}

// ---- Options ---------------------------------------------------------------------------------

// Collects the dotted keys and descriptions of an options struct's Visit.
struct KeyCollector {
  std::string prefix;
  std::vector<std::pair<std::string, std::string>> keys;
  template <class T>
  void operator()(const char* name, T& field, const char* doc) {
    if constexpr (requires(T & t, KeyCollector & c) { t.Visit(c); }) {
      KeyCollector inner{prefix + name + ".", {}};
      field.Visit(inner);
      keys.insert(keys.end(), inner.keys.begin(), inner.keys.end());
    } else {
      keys.emplace_back(prefix + name, doc);
    }
  }
};

TEST(SimAirDataOptions, VisitNamesEveryKeyWithADescription) {
  SimOptions o;
  KeyCollector c{"sim.", {}};
  o.Visit(c);
  std::set<std::string> names;
  for (const auto& [key, doc] : c.keys) {
    names.insert(key);
    EXPECT_FALSE(doc.empty()) << key;
  }
  for (const char* key : {"sim.baro.enabled",
                          "sim.baro.rate_hz",
                          "sim.baro.noise_sigma_m",
                          "sim.baro.offset_sigma_m",
                          "sim.baro.drift_mps_sqrt",
                          "sim.baro.scale_sigma",
                          "sim.airspeed.enabled",
                          "sim.airspeed.rate_hz",
                          "sim.airspeed.noise_sigma_mps",
                          "sim.airspeed.scale_sigma",
                          "sim.wind.speed_mps",
                          "sim.wind.from_deg",
                          "sim.wind.gust_sigma_mps",
                          "sim.wind.gust_tau_s",
                          "sim.mag.enabled",
                          "sim.mag.rate_hz",
                          "sim.mag.intensity_gauss",
                          "sim.mag.inclination_deg",
                          "sim.mag.declination_deg",
                          "sim.mag.hard_iron_sigma_gauss",
                          "sim.mag.soft_iron_sigma",
                          "sim.mag.noise_sigma_gauss"}) {
    EXPECT_TRUE(names.count(key)) << key;
  }
}

TEST(SimAirDataOptions, ValidateRejectsNegativeRatesAndSigmasNamingTheKey) {
  const auto error_of = [](auto mutate) {
    SimOptions o;
    mutate(o);
    return InputErrorOf([&] { o.Validate("sim"); });
  };
  const auto names = [&](auto mutate, const std::string& key) {
    const std::string e = error_of(mutate);
    EXPECT_NE(e.find(key), std::string::npos) << key << ": '" << e << "'";
  };
  names([](SimOptions& o) { o.baro.rate_hz = -25.0; }, "sim.baro.rate_hz");
  names([](SimOptions& o) { o.baro.rate_hz = 0.0; }, "sim.baro.rate_hz");
  names([](SimOptions& o) { o.baro.noise_sigma_m = -0.1; }, "sim.baro.noise_sigma_m");
  names([](SimOptions& o) { o.baro.offset_sigma_m = -1.0; }, "sim.baro.offset_sigma_m");
  names([](SimOptions& o) { o.baro.drift_mps_sqrt = NAN; }, "sim.baro.drift_mps_sqrt");
  names([](SimOptions& o) { o.baro.scale_sigma = -0.01; }, "sim.baro.scale_sigma");
  names([](SimOptions& o) { o.airspeed.rate_hz = -1.0; }, "sim.airspeed.rate_hz");
  names([](SimOptions& o) { o.airspeed.noise_sigma_mps = -0.5; }, "sim.airspeed.noise_sigma_mps");
  names([](SimOptions& o) { o.airspeed.scale_sigma = -0.02; }, "sim.airspeed.scale_sigma");
  names([](SimOptions& o) { o.wind.speed_mps = -5.0; }, "sim.wind.speed_mps");
  names([](SimOptions& o) { o.wind.from_deg = INFINITY; }, "sim.wind.from_deg");
  names([](SimOptions& o) { o.wind.gust_sigma_mps = -1.0; }, "sim.wind.gust_sigma_mps");
  names([](SimOptions& o) { o.wind.gust_tau_s = 0.0; }, "sim.wind.gust_tau_s");
  names([](SimOptions& o) { o.mag.rate_hz = -50.0; }, "sim.mag.rate_hz");
  names([](SimOptions& o) { o.mag.intensity_gauss = -0.48; }, "sim.mag.intensity_gauss");
  names([](SimOptions& o) { o.mag.inclination_deg = 91.0; }, "sim.mag.inclination_deg");
  names([](SimOptions& o) { o.mag.hard_iron_sigma_gauss = -0.05; },
        "sim.mag.hard_iron_sigma_gauss");
  names([](SimOptions& o) { o.mag.soft_iron_sigma = -0.02; }, "sim.mag.soft_iron_sigma");
  names([](SimOptions& o) { o.mag.noise_sigma_gauss = -0.005; }, "sim.mag.noise_sigma_gauss");
  EXPECT_EQ(error_of([](SimOptions&) {}), "");
  // The simulator refuses them as well.
  SimOptions bad = Level(5.0);
  bad.mag.rate_hz = -1.0;
  EXPECT_NE(InputErrorOf([&] { SimulationStream s(bad, 1); }).find("sim.mag.rate_hz"),
            std::string::npos);
}

}  // namespace
}  // namespace vigil
