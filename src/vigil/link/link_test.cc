#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <thread>
#include <unistd.h>

#include "vigil/core/error.h"
#include "vigil/core/so3.h"
#include "vigil/link/byte_link.h"
#include "vigil/link/clock_sync.h"
#include "vigil/link/latency.h"
#include "vigil/link/live_stream.h"
#include "vigil/link/mavlink_input.h"
#include "vigil/link/mavlink_output.h"

namespace vigil {
namespace {

constexpr TimeNs kS = 1'000'000'000;

TEST(LinkEndpoint, ParsesUdpAndSerial) {
  const Endpoint u = ParseEndpoint("udp:127.0.0.1:14550", "--mavlink");
  EXPECT_EQ(u.kind, Endpoint::Kind::kUdp);
  EXPECT_EQ(u.host, "127.0.0.1");
  EXPECT_EQ(u.port, 14550);
  const Endpoint s = ParseEndpoint("serial:/dev/ttyUSB0:921600", "--mavlink");
  EXPECT_EQ(s.kind, Endpoint::Kind::kSerial);
  EXPECT_EQ(s.device, "/dev/ttyUSB0");
  EXPECT_EQ(s.baud, 921600);
  EXPECT_EQ(ParseEndpoint("/dev/ttyACM0", "x").baud, 57600);
}

TEST(LinkEndpoint, RefusesBadOnesNamingTheOption) {
  for (const char* bad :
       {"udp:127.0.0.1", "udp:127.0.0.1:0", "udp:127.0.0.1:70000", "udp:not.an.address:14550",
        "tcp:1.2.3.4:5", "serial:/dev/ttyS0:12345", "", "udp::14550"}) {
    try {
      ParseEndpoint(bad, "--mavlink");
      ADD_FAILURE() << bad << " was accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("--mavlink"), std::string::npos) << e.what();
    }
  }
}

TEST(LinkUdp, LoopbackBothWays) {
  // A port of this process's own, so that parallel test runs do not collide.
  // Below the ephemeral range (32768-60999), where a sender's own port could hold it.
  const int port = 20000 + static_cast<int>(::getpid() % 12000);
  const Endpoint e = ParseEndpoint("udp:127.0.0.1:" + std::to_string(port), "test");
  std::unique_ptr<ByteLink> server = OpenListening(e);
  std::unique_ptr<ByteLink> client = OpenConnecting(e);
  const std::vector<std::uint8_t> hello = {1, 2, 3, 4, 5};
  std::vector<std::uint8_t> got;
  EXPECT_FALSE(server->Write(hello)) << "a listening link has nobody to answer yet";
  ASSERT_TRUE(client->Write(hello));
  ASSERT_EQ(server->Read(got, 1000), hello.size());
  EXPECT_EQ(got, hello);
  // The server answers the sender of the last datagram.
  const std::vector<std::uint8_t> back = {9, 8, 7};
  ASSERT_TRUE(server->Write(back));
  got.clear();
  ASSERT_EQ(client->Read(got, 1000), back.size());
  EXPECT_EQ(got, back);
  got.clear();
  EXPECT_EQ(client->Read(got, 0), 0u) << "nothing more: a read with no wait returns at once";
}

TEST(LinkClockSync, OffsetFromAnswersWithinHalfTheRoundTrip) {
  ClockSync c;
  EXPECT_FALSE(c.known());
  const TimeNs offset = 123 * kS + 456'789;  // autopilot − companion
  for (int k = 0; k < 10; ++k) {
    const TimeNs sent = 1000 * kS + k * kS;
    const TimeNs rtt = 200'000 + (k % 3) * 300'000;  // 0.2–0.8 ms, symmetric
    c.OnAnswer(sent, sent + rtt / 2 + offset, sent + rtt);
  }
  ASSERT_TRUE(c.known());
  EXPECT_EQ(c.source(), ClockSource::kTimesync);
  const TimeNs t = 1005 * kS;
  EXPECT_NEAR(static_cast<double>(c.ToAutopilot(t) - t - offset), 0.0, 1000.0);
  EXPECT_NEAR(static_cast<double>(c.ToCompanion(c.ToAutopilot(t)) - t), 0.0, 2.0);
  EXPECT_NEAR(c.rate(), 1.0, 1e-6);
  EXPECT_EQ(c.best_rtt_ns(), 200'000);
}

TEST(LinkClockSync, FitsTheRateOfAClockRunningFaster) {
  // A replay at 5× real time: the autopilot's clock runs five times the companion's.
  ClockSync c;
  const double b = 5.0;
  const TimeNs c0 = 50 * kS, a0 = 7 * kS;
  for (int k = 0; k < 20; ++k) {
    const TimeNs sent = c0 + k * kS / 2;
    const TimeNs rtt = 100'000;
    const TimeNs mid = sent + rtt / 2;
    c.OnAnswer(sent, a0 + static_cast<TimeNs>(b * static_cast<double>(mid - c0)), sent + rtt);
  }
  EXPECT_NEAR(c.rate(), b, 1e-6);
  const TimeNs t = c0 + 12 * kS;
  EXPECT_NEAR(static_cast<double>(c.ToAutopilot(t)), static_cast<double>(a0) + b * 12e9, 10.0);
}

TEST(LinkClockSync, StaleAnswersIgnoredFixedOffsetNeverChanges) {
  ClockSync c;
  c.OnAnswer(0, 5 * kS, ClockSync::kMaxRttNs + 1);
  EXPECT_FALSE(c.known()) << "an answer slower than kMaxRttNs says nothing";
  c.OnArrival(10 * kS, 3 * kS);
  c.OnArrival(11 * kS, 4 * kS + 1'000'000);  // 1 ms more transport delay: not the offset
  EXPECT_EQ(c.source(), ClockSource::kArrival);
  EXPECT_EQ(c.ToAutopilot(0), 7 * kS);
  ClockSync fixed(2 * kS);
  fixed.OnAnswer(0, 100 * kS, 1000);
  EXPECT_EQ(fixed.source(), ClockSource::kFixed);
  EXPECT_EQ(fixed.ToAutopilot(kS), 3 * kS);
}

mavlink::Received Wrap(const mavlink::Message& m, std::uint8_t sysid = 1) {
  mavlink::Received r;
  r.header.sysid = sysid;
  r.message = m;
  return r;
}

TEST(LinkInput, HighresImuGivesEveryFlaggedSensor) {
  MavlinkSensorDecoder d({});
  ClockSync clock;
  mavlink::HighresImu m;
  m.time_usec = 1'500'000;
  m.xacc = 0.1f, m.yacc = -0.2f, m.zacc = -9.8f;
  m.xgyro = 0.01f, m.ygyro = 0.02f, m.zgyro = -0.03f;
  m.xmag = 0.2f, m.ymag = 0.01f, m.zmag = 0.4f;
  m.pressure_alt = 512.5f;
  m.diff_pressure = static_cast<float>(DifferentialPressureHpa(25.0));
  m.fields_updated = 0x3f | 0x1c0 | 0x400 | 0x800;
  std::vector<StreamSample> out;
  d.Decode(Wrap(m), 2 * kS, clock, out);
  ASSERT_EQ(out.size(), 4u);
  EXPECT_EQ(out[0].kind, SampleKind::kImu);
  EXPECT_EQ(out[0].imu.t_ns, 1'500'000'000);
  EXPECT_NEAR(out[0].imu.a_B.z(), -9.8, 1e-6);
  EXPECT_NEAR(out[0].imu.w_B.z(), -0.03, 1e-8);
  EXPECT_EQ(out[1].kind, SampleKind::kMag);
  EXPECT_NEAR(out[1].mag.m_B.z(), 0.4, 1e-7);
  EXPECT_EQ(out[2].kind, SampleKind::kBaro);
  EXPECT_NEAR(out[2].baro.pressure_altitude_m, 512.5, 1e-4);
  EXPECT_EQ(out[3].kind, SampleKind::kAirspeed);
  EXPECT_NEAR(out[3].airspeed.indicated_mps, 25.0, 1e-4);
  EXPECT_TRUE(clock.known()) << "a stamped message gives the arrival mapping";

  // The same time again: a repeated datagram is dropped and counted, never fused twice.
  m.fields_updated = 0x3f;
  out.clear();
  d.Decode(Wrap(m), 2 * kS, clock, out);
  EXPECT_TRUE(out.empty());
  EXPECT_EQ(d.stats().imu_not_increasing, 1u);
  // Non-finite: dropped and counted.
  m.time_usec += 5000;
  m.xacc = std::nanf("");
  d.Decode(Wrap(m), 2 * kS, clock, out);
  EXPECT_TRUE(out.empty());
  EXPECT_EQ(d.stats().imu_invalid, 1u);
  // Another system's messages are not ours to fuse.
  m.xacc = 0.0f;
  d.Decode(Wrap(m, 7), 2 * kS, clock, out);
  EXPECT_TRUE(out.empty());
  EXPECT_EQ(d.stats().other_system, 1u);
}

TEST(LinkInput, ScaledImuUnits) {
  MavlinkSensorDecoder d({});
  ClockSync clock;
  mavlink::ScaledImu m;
  m.time_boot_ms = 1234;
  m.zacc = -1000;  // mG
  m.xgyro = 500;   // mrad/s
  m.xmag = 250;    // mgauss
  std::vector<StreamSample> out;
  d.Decode(Wrap(m), 0, clock, out);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].imu.t_ns, 1'234'000'000);
  EXPECT_NEAR(out[0].imu.a_B.z(), -9.80665, 1e-9);
  EXPECT_NEAR(out[0].imu.w_B.x(), 0.5, 1e-12);
  EXPECT_NEAR(out[1].mag.m_B.x(), 0.25, 1e-12);
}

TEST(LinkInput, HomePositionBeforeTheFirstFixIsTheOrigin) {
  MavlinkSensorDecoder d({});
  ClockSync clock;
  mavlink::HomePosition home;
  home.latitude = 473977420;
  home.longitude = 85455940;
  home.altitude = 440000;  // MSL
  std::vector<StreamSample> out;
  d.Decode(Wrap(home), 0, clock, out);
  EXPECT_TRUE(out.empty());
  ASSERT_TRUE(d.frame());
  EXPECT_TRUE(d.stats().origin_from_home);
  EXPECT_NEAR(d.frame()->origin().lat_deg, 47.397742, 1e-9);
  EXPECT_NEAR(d.frame()->origin().h_m, 440.0, 1e-9);
  // A fix 100 m north of home, 60 m above its altitude: in N from home, not its own origin.
  mavlink::GpsRawInt m;
  m.time_usec = 10'000'000;
  m.fix_type = 3;
  m.lat = home.latitude + 8993;
  m.lon = home.longitude;
  m.alt = m.alt_ellipsoid = 500000;
  m.vel = m.cog = UINT16_MAX;
  d.Decode(Wrap(m), 0, clock, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_NEAR(out[0].gps.p_N.x(), 100.0, 0.2);
  EXPECT_NEAR(out[0].gps.p_N.z(), -60.0, 0.01);
  // A later home does not move N; one that is not a position is refused and counted.
  home.latitude += 100000;
  d.Decode(Wrap(home), 0, clock, out);
  EXPECT_NEAR(d.frame()->origin().lat_deg, 47.397742, 1e-9);
  EXPECT_EQ(d.stats().home_ignored, 1u);
  MavlinkSensorDecoder d2({});
  home.latitude = 950000000;
  d2.Decode(Wrap(home), 0, clock, out);
  EXPECT_FALSE(d2.frame());
  EXPECT_EQ(d2.stats().home_ignored, 1u);
  EXPECT_FALSE(d2.stats().last_problem.empty());
  // --origin (or use_home_position false) keeps home out.
  MavlinkInputOptions o;
  o.use_home_position = false;
  MavlinkSensorDecoder d3(o);
  home.latitude = 473977420;
  d3.Decode(Wrap(home), 0, clock, out);
  EXPECT_FALSE(d3.frame());
}

TEST(LinkInput, GpsInTheLocalFrameOfTheFirstFix) {
  MavlinkSensorDecoder d({});
  ClockSync clock;
  mavlink::GpsRawInt m;
  m.time_usec = 10'000'000;
  m.vel = m.cog = UINT16_MAX;  // no velocity stated
  m.fix_type = 2;              // 2-D: not a fix to navigate with
  m.lat = 473977420;
  m.lon = 85455940;
  m.alt = 440000;
  m.alt_ellipsoid = 488000;
  m.h_acc = 1500;
  m.v_acc = 3000;
  std::vector<StreamSample> out;
  d.Decode(Wrap(m), 0, clock, out);
  EXPECT_TRUE(out.empty());
  EXPECT_EQ(d.stats().gps_no_fix, 1u);
  EXPECT_FALSE(d.frame());

  m.fix_type = 3;
  d.Decode(Wrap(m), 0, clock, out);
  ASSERT_EQ(out.size(), 1u);
  ASSERT_TRUE(d.frame());
  EXPECT_NEAR(d.frame()->origin().h_m, 488.0, 1e-9) << "the ellipsoidal height";
  EXPECT_NEAR(out[0].gps.p_N.norm(), 0.0, 1e-6);
  EXPECT_NEAR(out[0].gps.R_p(0, 0), 1.5 * 1.5, 1e-9);
  EXPECT_NEAR(out[0].gps.R_p(2, 2), 3.0 * 3.0, 1e-9);
  ASSERT_TRUE(d.geoid_separation_m());
  EXPECT_NEAR(*d.geoid_separation_m(), 48.0, 1e-9);

  // 100 m north, no ellipsoidal height: the MSL one, counted; the stated σ defaults.
  m.time_usec += 200'000;
  m.lat += 8993;  // ≈ 100 m of latitude
  m.alt_ellipsoid = 0;
  m.h_acc = m.v_acc = 0;
  out.clear();
  d.Decode(Wrap(m), 0, clock, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_NEAR(out[0].gps.p_N.x(), 100.0, 0.2);
  EXPECT_NEAR(out[0].gps.p_N.z(), 48.0, 0.01) << "MSL 440 m is 48 m below the origin's 488 m";
  EXPECT_EQ(d.stats().gps_msl_height, 1u);
  // 100 m from the origin the fix's vertical σ leans into N's horizontal by 0.0009 deg.
  EXPECT_NEAR(out[0].gps.R_p(0, 0), 2.5 * 2.5, 1e-6);

  // No velocity stated (vel and cog UINT16_MAX): the fix has none.
  EXPECT_FALSE(out[0].gps.v_N);
  EXPECT_EQ(d.stats().gps_velocity, 0u);

  // 20 m/s on a course of 120°, ±0.3 m/s: north −10, east 17.32, nothing down.
  m.time_usec += 200'000;
  m.vel = 2000;
  m.cog = 12000;
  m.vel_acc = 300;
  out.clear();
  d.Decode(Wrap(m), 0, clock, out);
  ASSERT_EQ(out.size(), 1u);
  ASSERT_TRUE(out[0].gps.v_N);
  EXPECT_NEAR(out[0].gps.v_N->x(), -10.0, 1e-3);
  EXPECT_NEAR(out[0].gps.v_N->y(), 17.3205, 1e-3);
  EXPECT_NEAR(out[0].gps.v_N->z(), 0.0, 1e-3);
  EXPECT_NEAR(out[0].gps.R_v(0, 0), 0.09, 1e-3);
  EXPECT_GT(out[0].gps.R_v(2, 2), 1e3) << "no vertical velocity in GPS_RAW_INT";
  EXPECT_EQ(d.stats().gps_velocity, 1u);
  m.vel = m.cog = UINT16_MAX;
  m.vel_acc = 0;

  // An absurd latitude: refused with the reason.
  m.lat = 950000000;
  out.clear();
  d.Decode(Wrap(m), 0, clock, out);
  EXPECT_TRUE(out.empty());
  EXPECT_EQ(d.stats().gps_invalid, 1u);
  EXPECT_NE(d.stats().last_problem.find("latitude"), std::string::npos) << d.stats().last_problem;
}

TEST(LinkInput, AirDataConversionsInvertEachOther) {
  for (const double h : {-200.0, 0.0, 488.0, 3000.0, 10000.0}) {
    EXPECT_NEAR(PressureAltitudeM(StaticPressureHpa(h)), h, 1e-6);
  }
  EXPECT_NEAR(StaticPressureHpa(0.0), 1013.25, 1e-9);
  EXPECT_NEAR(PressureAltitudeM(898.76), 1000.0, 1.0);  // the ICAO table: 898.76 hPa at 1000 m
  for (const double v : {0.0, 5.0, 25.0, 60.0}) {
    EXPECT_NEAR(IndicatedAirspeedMps(DifferentialPressureHpa(v)), v, 1e-9);
  }
  EXPECT_EQ(IndicatedAirspeedMps(-0.1), 0.0) << "a pitot cannot read a negative airspeed";
}

NavOutput AnOutput() {
  NavOutput out;
  out.status = NavStatus::kGpsAided;
  EstimateSample& e = out.estimate;
  e.t_ns = 42 * kS;
  e.p_NB = Eigen::Vector3d(10.0, -20.0, -300.0);
  e.q_BN = ExpQ(Eigen::Vector3d(0.1, -0.2, 0.9));
  e.v_N = Eigen::Vector3d(25.0, 3.0, -1.0);
  e.P_p = Eigen::Vector3d(4.0, 9.0, 16.0).asDiagonal();
  e.P_p(0, 1) = e.P_p(1, 0) = 1.5;
  e.P_theta = Eigen::Vector3d(1e-4, 2e-4, 3e-3).asDiagonal();
  e.P_v_N = Eigen::Vector3d(0.01, 0.02, 0.03).asDiagonal();
  e.sigma_beta_w = Eigen::Vector3d(1e-3, 2e-3, 3e-3);
  return out;
}

TEST(LinkOutput, OdometryFramesAndCovarianceLayout) {
  const NavOutput out = AnOutput();
  const mavlink::Odometry m = MakeOdometry(out, Eigen::Vector3d(0.1, 0.2, 0.3), 3, 42 * kS);
  EXPECT_EQ(m.time_usec, 42'000'000u);
  EXPECT_EQ(m.frame_id, mav_enum::kFrameLocalNed);
  EXPECT_EQ(m.child_frame_id, mav_enum::kFrameBodyFrd);
  EXPECT_FLOAT_EQ(m.z, -300.0f);
  // q rotates body to N: applied to the body velocity it gives v_N.
  const Eigen::Quaterniond q_NB(m.q[0], m.q[1], m.q[2], m.q[3]);
  const Eigen::Vector3d v_B(m.vx, m.vy, m.vz);
  EXPECT_NEAR((q_NB * v_B - out.estimate.v_N).norm(), 0.0, 1e-4);
  // Upper triangle, row by row: (0,0) (0,1) ... (0,5) (1,1) ... ; x-y cross term at [1].
  EXPECT_FLOAT_EQ(m.pose_covariance[0], 4.0f);
  EXPECT_FLOAT_EQ(m.pose_covariance[1], 1.5f);
  EXPECT_FLOAT_EQ(m.pose_covariance[6], 9.0f);
  EXPECT_FLOAT_EQ(m.pose_covariance[11], 16.0f);
  EXPECT_GT(m.pose_covariance[20], 0.0f) << "yaw variance";
  EXPECT_NEAR(m.velocity_covariance[0] + m.velocity_covariance[6] + m.velocity_covariance[11], 0.06,
              1e-6)
      << "a rotation keeps the trace";
  EXPECT_NEAR(m.velocity_covariance[20], 9e-6, 1e-9);
  EXPECT_EQ(m.reset_counter, 3);
  EXPECT_FLOAT_EQ(m.rollspeed, 0.1f);

  NavOutput none = out;
  none.status = NavStatus::kInitialising;
  EXPECT_TRUE(std::isnan(MakeOdometry(none, Eigen::Vector3d::Zero(), 0, 0).pose_covariance[0]))
      << "no solution: the covariance is unknown (NaN first element)";
}

TEST(LinkOutput, RollPitchYawCovarianceMatchesNumericalJacobian) {
  // δ(φ, θ, ψ) for a body-frame attitude error δθ (R_BN ← Exp(δθ) R_BN), differentiated
  // numerically, against the analytic W⁻¹ inside RollPitchYawCovariance.
  const Eigen::Quaterniond q_BN = ExpQ(Eigen::Vector3d(0.3, -0.4, 2.0));
  Eigen::Matrix3d J;
  const double h = 1e-6;
  for (int i = 0; i < 3; ++i) {
    Eigen::Vector3d d = Eigen::Vector3d::Zero();
    d(i) = h;
    const Eigen::Vector3d plus = RollPitchYaw(ExpQ(d) * q_BN);
    const Eigen::Vector3d minus = RollPitchYaw(ExpQ(-d) * q_BN);
    J.col(i) = (plus - minus) / (2.0 * h);
  }
  Eigen::Matrix3d P = Eigen::Matrix3d::Zero();
  P(0, 0) = 1e-4, P(1, 1) = 4e-4, P(2, 2) = 9e-4, P(0, 2) = P(2, 0) = 1e-4;
  const Eigen::Matrix3d expected = J * P * J.transpose();
  EXPECT_LT((RollPitchYawCovariance(q_BN, P) - expected).norm(), 1e-8 * expected.norm() + 1e-12);
}

TEST(LinkOutput, GpsInputAndGlobalPositionAreTheEstimateGeodetically) {
  const LocalFrame frame(GeodeticPoint{47.0, 8.0, 500.0});
  NavOutput out = AnOutput();
  const mavlink::GpsInput g = MakeGpsInput(out, frame, 42 * kS, 48.0);
  const GeodeticPoint p = frame.ToGeodetic(out.estimate.p_NB);
  EXPECT_EQ(g.lat, static_cast<std::int32_t>(std::llround(p.lat_deg * 1e7)));
  EXPECT_NEAR(g.alt, p.h_m - 48.0, 1e-3) << "MSL: the ellipsoidal height less the undulation";
  EXPECT_EQ(g.fix_type, 3);
  EXPECT_NEAR(g.vn, 25.0, 0.01);
  EXPECT_NEAR(g.horiz_accuracy, std::sqrt(0.5 * (13.0 + std::sqrt(25.0 + 9.0))), 1e-3)
      << "the larger axis of the horizontal covariance";
  EXPECT_EQ(MakeGpsInput(out, frame, 0, std::nullopt).ignore_flags & 1, 1)
      << "no geoid: the altitude is flagged";
  const mavlink::GlobalPositionSensor s = MakeGlobalPositionSensor(out, frame, 42 * kS, 1500);
  EXPECT_EQ(s.lat, g.lat);
  EXPECT_NEAR(s.alt_ellipsoid, p.h_m, 1e-3);
  EXPECT_EQ(s.processing_time, 1500u);
  out.status = NavStatus::kDiverged;
  EXPECT_EQ(MakeGpsInput(out, frame, 0, 0.0).fix_type, 0);
  EXPECT_EQ(MakeGlobalPositionSensor(out, frame, 0, 0).lat, INT32_MAX);
}

TEST(LinkOutput, TextsAreCutToTheirFields) {
  const mavlink::Statustext s = MakeStatustext(2, std::string(80, 'x'));
  EXPECT_EQ(s.text[49], 'x');
  const mavlink::NamedValueInt v = MakeNamedValueInt("VGL_GPS_TOO_LONG", 2, 3 * kS);
  EXPECT_EQ(std::string(v.name.data(), 10), "VGL_GPS_TO");
  EXPECT_EQ(v.time_boot_ms, 3000u);
}

TEST(LinkLatency, QuantilesFromTheHistogram) {
  LatencyHistogram h;
  EXPECT_TRUE(std::isnan(h.QuantileMs(0.5)));
  for (int i = 1; i <= 100; ++i) h.Add(i * 100'000);  // 0.1 … 10 ms
  h.Add(500'000'000);                                 // one of 500 ms: the last bin
  EXPECT_EQ(h.count(), 101u);
  EXPECT_NEAR(h.QuantileMs(0.5), 5.1, 0.011);
  EXPECT_NEAR(h.QuantileMs(0.99), 10.0, 0.011);
  EXPECT_NEAR(h.QuantileMs(1.0), 500.0, 1e-9);
  EXPECT_NEAR(h.MaxMs(), 500.0, 1e-9);
}

TEST(LinkLiveStream, ArrivalOrderBoundedAndStoppable) {
  StreamInfo info;
  info.name = "live";
  std::atomic<bool> stop{false};
  LiveStream s(info, 50, &stop);
  std::thread producer([&] {
    for (int k = 0; k < 60; ++k) {
      StreamSample x;
      x.kind = SampleKind::kImu;
      x.imu.t_ns = k;
      s.Push(x, 1000 + k);
    }
  });
  producer.join();
  EXPECT_EQ(s.stats().dropped_full, 10u) << "the newest beyond the capacity are lost, counted";
  StreamSample got;
  for (int k = 0; k < 50; ++k) {
    ASSERT_TRUE(s.Next(got));
    EXPECT_EQ(got.imu.t_ns, k);
  }
  EXPECT_EQ(s.last_imu_rx_ns(), 1049);
  std::thread stopper([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    stop.store(true);
  });
  EXPECT_FALSE(s.Next(got)) << "an empty stream waits until it is stopped";
  stopper.join();
}

}  // namespace
}  // namespace vigil
