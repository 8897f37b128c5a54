// Air data and magnetometer through the whole run (issue 12): broken sensors are refused or
// detected and never drag the estimate; the air-data mode is consistent (NEES against χ²) on the
// simulator; the metrics count the updates per sensor.
#include <gtest/gtest.h>

#include <cmath>

#include "vigil/core/chi2.h"
#include "vigil/pipeline/run.h"
#include "vigil/sim/air_data.h"
#include "vigil/sim/simulator.h"

namespace vigil {
namespace {

Config Flight(double duration_s, double gps_until_s) {
  Config c;
  c.sim.scenario = "straight_level";
  c.sim.trajectory.duration_s = duration_s;
  c.sim.gps.available_until_s = gps_until_s;
  c.integrity.mode = IntegrityMode::kNone;
  return c;
}

TEST(AirDataRun, EverySensorIsFusedAndCounted) {
  const Config c = Flight(60.0, 30.0);
  const RunRecord r = RunScenario(c, 3);
  // 5 Hz each (estimator.*.max_rate_hz) from the start (GPS + IMU, within the first seconds).
  for (const int n : {r.metrics.baro_updates_accepted, r.metrics.airspeed_updates_accepted,
                      r.metrics.mag_updates_accepted}) {
    EXPECT_GT(n, 5 * 50);
    EXPECT_LE(n, 5 * 60 + 1);
  }
  EXPECT_EQ(r.metrics.baro_updates_rejected, 0);
  EXPECT_EQ(r.metrics.mag_updates_rejected, 0);
  EXPECT_GT(r.metrics.visual_ground_rows, 0);
}

TEST(AirDataRun, GpsAidedWithTheMagnetometerTheAttitudeIsConsistent) {
  // A straight flight with GPS alone leaves yaw unobservable (attitude NEES ≈ 12 over seeds
  // 101–120 without the magnetometer); the magnetometer with a known declination bounds it.
  // Mean attitude NEES (dof 3) over 5 flights against the two-sided 99 % χ² bounds of the mean.
  Config c = Flight(120.0, -1.0);
  double sum = 0.0, sum_pos = 0.0;
  int n = 0;
  for (const std::uint64_t seed : {21u, 22u, 23u, 24u, 25u}) {
    const RunRecord r = RunScenario(c, seed);
    sum += r.metrics.nees_att_mean;
    sum_pos += r.metrics.nees_pos_mean;
    ++n;
  }
  const double mean = sum / n, mean_pos = sum_pos / n;
  // The run's mean NEES averages many correlated samples: bound the mean over 5 flights by the
  // χ² of 5 independent 3-dof draws (conservative).
  EXPECT_GT(mean, ChiSquareQuantile(0.005, 3 * n) / n);
  EXPECT_LT(mean, ChiSquareQuantile(0.995, 3 * n) / n);
  EXPECT_GT(mean_pos, ChiSquareQuantile(0.005, 3 * n) / n);
  EXPECT_LT(mean_pos, ChiSquareQuantile(0.995, 3 * n) / n);
  RecordProperty("nees_att", std::to_string(mean));
  RecordProperty("nees_pos", std::to_string(mean_pos));
}

// The descent changes height by ~300 m: a baro whose height changes read 5 % long is learnt as
// a scale error (estimator.baro.scale_sigma0), not taken as a climb, and every auxiliary state
// is reported with its σ.
TEST(AirDataRun, TheBaroScaleErrorIsLearntOnADescent) {
  Config c = Flight(120.0, -1.0);
  c.sim.scenario = "straight_descending";
  c.sim.baro.scale_sigma = 0.05;
  for (const std::uint64_t seed : {31u, 32u}) {
    // The per-flight errors depend on the seed and the sensor's options only.
    const double s_true = AirDataSimulator(c.sim, seed).truth().baro_scale;
    const RunRecord r = RunScenario(c, seed);
    const AuxEstimate* s = nullptr;
    for (const AuxEstimate& a : r.aux_final) {
      EXPECT_EQ(a.value.size(), a.sigma.size()) << a.name;
      if (a.name == "baro_scale") s = &a;
    }
    ASSERT_NE(s, nullptr);
    EXPECT_LT(s->sigma[0], 0.5 * c.estimator.baro.scale_sigma0) << seed;
    EXPECT_LT(std::abs(s->value[0] - s_true), 3.0 * s->sigma[0]) << seed << ": " << s_true;
  }
}

/// The flight's dataset with `edit` applied, run with the default configuration.
template <class Edit>
RunRecord RunEdited(const Config& c, std::uint64_t seed, Edit edit) {
  Dataset d = Simulate(c.sim, seed);
  edit(d);
  return RunFilter(d, c);
}

TEST(AirDataRun, AnIcedPitotIsDetectedAndDoesNotDragTheEstimate) {
  const Config c = Flight(90.0, 30.0);
  const auto iced = [](Dataset& d) {
    for (AirspeedSample& a : d.airspeed) {
      if (a.t_ns > FromSeconds(40.0)) a.indicated_mps = 0.0;  // blocked: reads zero in flight
    }
  };
  const RunRecord r = RunEdited(c, 4, iced);
  // The reference: the same flight whose pitot stops at 40 s.
  const RunRecord ref = RunEdited(c, 4, [](Dataset& d) {
    std::erase_if(d.airspeed, [](const AirspeedSample& a) { return a.t_ns > FromSeconds(40.0); });
  });
  // Refused with a reason (one per fused-rate slot after 40 s), never fused.
  EXPECT_GT(r.metrics.airspeed_updates_rejected, 5 * 45);
  bool named = false;
  for (const UpdateReport& u : r.updates) {
    if (u.kind == MeasurementKind::kAirspeed && !u.accepted) {
      named = named || u.reason.find("blocked or iced") != std::string::npos;
    }
  }
  EXPECT_TRUE(named);
  // The estimate is the one without the pitot after 40 s.
  EXPECT_NEAR(r.metrics.e2d_final_m, ref.metrics.e2d_final_m,
              1e-6 * (1.0 + ref.metrics.e2d_final_m));
}

TEST(AirDataRun, AStuckBaroAndAStuckMagnetometerAreRefused) {
  const Config c = Flight(90.0, 30.0);
  const auto stuck = [](Dataset& d) {
    double h = 0.0;
    Eigen::Vector3d m = Eigen::Vector3d::Zero();
    for (BaroSample& b : d.baro) {
      if (b.t_ns <= FromSeconds(40.0))
        h = b.pressure_altitude_m;
      else
        b.pressure_altitude_m = h;
    }
    for (MagSample& s : d.mag) {
      if (s.t_ns <= FromSeconds(40.0))
        m = s.m_B;
      else
        s.m_B = m;
    }
  };
  const RunRecord r = RunEdited(c, 5, stuck);
  // Refused from navigator.air_data_stuck_s (3 s) after they froze: 47 s at 25 and 50 Hz.
  EXPECT_GT(r.metrics.baro_updates_rejected, 25 * 45);
  EXPECT_GT(r.metrics.mag_updates_rejected, 50 * 45);
  EXPECT_TRUE(std::isfinite(r.metrics.e2d_final_m));
}

TEST(AirDataRun, OutOfRangeAndNonFiniteSamplesAreRefusedWithAReason) {
  const Config c = Flight(60.0, 30.0);
  const auto broken = [](Dataset& d) {
    for (std::size_t i = 0; i < d.baro.size(); i += 10) {
      d.baro[i].pressure_altitude_m = i % 20 == 0 ? std::nan("") : 1e6;
    }
    for (std::size_t i = 0; i < d.airspeed.size(); i += 10) d.airspeed[i].indicated_mps = 900.0;
    for (std::size_t i = 0; i < d.mag.size(); i += 10) d.mag[i].m_B.x() = std::nan("");
  };
  const RunRecord r = RunEdited(c, 6, broken);
  const RunRecord clean = RunFilter(Simulate(c.sim, 6), c);
  EXPECT_GT(r.metrics.baro_updates_rejected, 0);
  EXPECT_GT(r.metrics.airspeed_updates_rejected, 0);
  EXPECT_GT(r.metrics.mag_updates_rejected, 0);
  for (const UpdateReport& u : r.updates) {
    if (!u.accepted && (u.kind == MeasurementKind::kBaro || u.kind == MeasurementKind::kAirspeed ||
                        u.kind == MeasurementKind::kMag)) {
      EXPECT_FALSE(u.reason.empty());
    }
  }
  EXPECT_TRUE(std::isfinite(r.metrics.e2d_final_m));
  EXPECT_LT(r.metrics.e2d_final_m, 2.0 * clean.metrics.e2d_final_m + 1.0);
}

// A magnetometer mounted with y and z reversed (as the real UMN Thor log's): the navigator finds
// its axes from the GPS-aided zig-zag and fuses it in the body's axes from then on; a correctly
// mounted one is left as it is.
TEST(AirDataRun, AMagnetometerMountedUpsideDownIsFoundInFlight) {
  Config c = Flight(120.0, -1.0);
  c.sim.scenario = "zigzag_level";
  // Wide legs: the heading swings ±59° (the default zig-zag's ±22° is too little to tell a
  // field from a hard iron, and navigator.mag_orientation waits for 90°).
  c.sim.trajectory.zigzag_amplitude_m = 250.0;
  const RunRecord right = RunEdited(c, 41, [](Dataset&) {});
  EXPECT_EQ(right.mag_axes, "x,y,z");
  EXPECT_TRUE(std::isfinite(right.mag_axes_decided_s));  // decided: the stated axes fit best
  const RunRecord flipped = RunEdited(c, 41, [](Dataset& d) {
    for (MagSample& m : d.mag) m.m_B = Eigen::Vector3d(m.m_B.x(), -m.m_B.y(), -m.m_B.z());
  });
  EXPECT_EQ(flipped.mag_axes, "x,-y,-z");
  EXPECT_LT(flipped.mag_axes_decided_s, 90.0);
  EXPECT_EQ(flipped.metrics.status_final, "ok");
  // Before the decision the gate refuses much of what the wrong axes say; after it the
  // magnetometer is fused as the correctly mounted one is.
  const auto rejected_after = [](const RunRecord& r, double t_s) {
    int n = 0;
    for (const UpdateReport& u : r.updates) {
      n += u.kind == MeasurementKind::kMag && !u.accepted &&
           ToSeconds(u.t_ns) > t_s;  // from the first IMU sample, stamped 0
    }
    return n;
  };
  const double t = flipped.mag_axes_decided_s + 1.0;
  std::printf("decided at %.1f s; magnetometer updates refused %d before, %d after (right: %d)\n",
              flipped.mag_axes_decided_s, flipped.metrics.mag_updates_rejected,
              rejected_after(flipped, t), rejected_after(right, t));
  EXPECT_LE(rejected_after(flipped, t), rejected_after(right, t) + 5);
  EXPECT_LT(flipped.metrics.nees_att_mean, 2.0 * right.metrics.nees_att_mean + 1.0);
  // Data that do not state the axes (a recorded log without mag0/sensor.yaml): nothing of the
  // magnetometer is fused before its axes are found, and all of it after.
  const RunRecord unstated = RunEdited(c, 41, [](Dataset& d) {
    for (MagSample& m : d.mag) m.m_B = Eigen::Vector3d(m.m_B.x(), -m.m_B.y(), -m.m_B.z());
    d.mag_axes_stated = false;
  });
  ASSERT_EQ(unstated.mag_axes, "x,-y,-z");
  // mag_axes_decided_s counts from the first IMU sample, which the simulator stamps 0.
  const TimeNs t_decided = FromSeconds(unstated.mag_axes_decided_s);
  int before = 0, after = 0;
  for (const UpdateReport& u : unstated.updates) {
    if (u.kind != MeasurementKind::kMag) continue;
    (u.t_ns < t_decided ? before : after) += 1;
  }
  EXPECT_EQ(before, 0);
  EXPECT_GT(after, 100);
  // A few are gated while the field and hard iron, entering mid-flight, converge (17 here).
  EXPECT_LT(unstated.metrics.mag_updates_rejected, after / 10);
}

}  // namespace
}  // namespace vigil
