#include "vigil/geodesy/geodetic.h"

#include <gtest/gtest.h>

#include <GeographicLib/Geodesic.hpp>
#include <cmath>
#include <limits>
#include <random>

#include "vigil/core/error.h"

namespace vigil {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

GeodeticPoint Direct(const GeodeticPoint& from, double azimuth_deg, double s_m) {
  GeodeticPoint to;
  GeographicLib::Geodesic::WGS84().Direct(from.lat_deg, from.lon_deg, azimuth_deg, s_m, to.lat_deg,
                                          to.lon_deg);
  to.h_m = from.h_m;
  return to;
}

TEST(LocalFrame, OriginIsZero) {
  const GeodeticPoint o{45.3288346, -93.2309515, 250.4};
  const LocalFrame frame(o);
  EXPECT_LT(frame.ToNed(o).norm(), 1e-9);
  EXPECT_LT((frame.R_NL(o) - Eigen::Matrix3d::Identity()).norm(), 1e-12);
}

// A point 1 km north of the origin along the ellipsoid: 1 km ahead in x_N (the chord is shorter
// than the arc by s³/(6R²) = 4 µm), nothing east, and below the tangent plane by the Earth's
// curvature s²/(2M) with the meridional radius M = 6 367 382 m at 45° N: 0.07852 m.
TEST(LocalFrame, PointOneKilometreNorth) {
  const GeodeticPoint o{45.0, 7.0, 0.0};  // on the ellipsoid, where the geodesic runs
  const LocalFrame frame(o);
  const Eigen::Vector3d p = frame.ToNed(Direct(o, 0.0, 1000.0));
  EXPECT_NEAR(p.x(), 1000.0, 1e-4);
  EXPECT_NEAR(p.y(), 0.0, 1e-9);
  EXPECT_NEAR(p.z(), 1e6 / (2.0 * 6367382.0), 2e-4);
  // East: the prime-vertical radius N = 6 388 838 m at 45°; the geodesic starts due east.
  const Eigen::Vector3d q = frame.ToNed(Direct(o, 90.0, 1000.0));
  EXPECT_NEAR(q.y(), 1000.0, 1e-4);
  EXPECT_NEAR(q.z(), 1e6 / (2.0 * 6388838.0), 2e-4);
  // Height is minus z at the origin.
  EXPECT_NEAR(frame.ToNed({45.0, 7.0, 250.0}).z(), -250.0, 1e-9);
}

TEST(LocalFrame, RoundTripIsExact) {
  std::mt19937_64 rng(101);
  std::uniform_real_distribution<double> lat(-80.0, 80.0), lon(-179.0, 179.0), h(-400.0, 9000.0),
      d(-20000.0, 20000.0);
  for (int i = 0; i < 200; ++i) {
    const LocalFrame frame({lat(rng), lon(rng), h(rng)});
    const Eigen::Vector3d p_N(d(rng), d(rng), 0.05 * d(rng));
    const GeodeticPoint g = frame.ToGeodetic(p_N);
    EXPECT_LT((frame.ToNed(g) - p_N).norm(), 1e-7) << i;
    const Eigen::Matrix3d R = frame.R_NL(g);
    EXPECT_LT((R * R.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
    EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  }
}

// The local NED axes at a point 100 km east are turned about north by the angle subtended at
// the Earth's centre, so a fix's vertical accuracy leaks into N's east axis there.
TEST(LocalFrame, CovarianceIsRotatedIntoN) {
  const GeodeticPoint o{0.0, 0.0, 0.0};
  const LocalFrame frame(o);
  const GeodeticPoint far = Direct(o, 90.0, 100000.0);
  const GeodeticFix fix = MakeGeodeticFix(5, far, 1.0, 10.0, Eigen::Vector3d(0, 10.0, 0), 0.1);
  const GpsFix local = frame.ToLocal(fix);
  const double angle = 100000.0 / 6378137.0;  // on the equator the radius is a
  EXPECT_NEAR(local.R_p(1, 1), std::pow(std::cos(angle), 2) + 100.0 * std::pow(std::sin(angle), 2),
              1e-6);
  EXPECT_NEAR(local.R_p(0, 0), 1.0, 1e-9);
  EXPECT_NEAR(local.v_N->y(), 10.0 * std::cos(angle), 1e-9);
  EXPECT_NEAR(local.v_N->z(), 10.0 * std::sin(angle), 1e-9);  // "east" there points down here
  EXPECT_EQ(local.t_ns, 5);
  // And back.
  const GeodeticFix back = frame.ToGeodetic(local);
  EXPECT_NEAR(back.position.lat_deg, far.lat_deg, 1e-12);
  EXPECT_NEAR(back.position.lon_deg, far.lon_deg, 1e-12);
  EXPECT_LT((back.R_p_NED - fix.R_p_NED).norm(), 1e-9);
  EXPECT_LT((*back.v_NED - *fix.v_NED).norm(), 1e-9);
  EXPECT_LT((back.R_v_NED - fix.R_v_NED).norm(), 1e-12);
}

TEST(LocalFrame, EstimateToGeodetic) {
  const LocalFrame frame({45.0, 7.0, 100.0});
  EstimateSample e;
  e.t_ns = 9;
  e.p_NB = {1000.0, -500.0, -50.0};
  e.v_N = {20.0, 1.0, -2.0};
  e.P_p = Eigen::Vector3d(4.0, 9.0, 16.0).asDiagonal();
  e.P_v_N = Eigen::Matrix3d::Identity() * 0.01;
  const GeodeticEstimate g = frame.ToGeodetic(e);
  EXPECT_EQ(g.t_ns, 9);
  EXPECT_LT((frame.ToNed(g.position) - e.p_NB).norm(), 1e-8);
  EXPECT_GT(g.position.lat_deg, 45.0);
  EXPECT_LT(g.position.lon_deg, 7.0);
  EXPECT_NEAR(g.position.h_m, 150.0, 0.2);
  // 1.1 km from the origin the axes differ by ~1e-4 rad: the covariance barely changes.
  EXPECT_LT((g.P_p_NED - e.P_p).norm(), 1e-2);
  EXPECT_NEAR(g.P_p_NED.trace(), e.P_p.trace(), 1e-9);
  EXPECT_NEAR(g.v_NED.norm(), e.v_N.norm(), 1e-12);
}

void ExpectRefused(const GeodeticFix& fix, const std::string& field) {
  const std::string why = ValidateGeodeticFix(fix);
  EXPECT_NE(why.find(field), std::string::npos) << "'" << why << "' should name " << field;
  try {
    RequireValidGeodeticFix(fix, "gps0/data.csv:7");
    ADD_FAILURE() << "accepted a fix with a bad " << field;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("gps0/data.csv:7: "), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
  }
}

TEST(GeodeticFix, BadInputIsRefusedNamingTheField) {
  const GeodeticPoint ok{45.0, 7.0, 100.0};
  EXPECT_EQ(ValidateGeodeticFix(MakeGeodeticFix(0, ok, 2.0, 4.0, Eigen::Vector3d(1, 2, 3), 0.2)),
            "");
  ExpectRefused(MakeGeodeticFix(0, {90.5, 7.0, 100.0}, 2.0, 4.0), "latitude");
  ExpectRefused(MakeGeodeticFix(0, {-91.0, 7.0, 100.0}, 2.0, 4.0), "latitude");
  ExpectRefused(MakeGeodeticFix(0, {kNan, 7.0, 100.0}, 2.0, 4.0), "latitude");
  ExpectRefused(MakeGeodeticFix(0, {45.0, 180.5, 100.0}, 2.0, 4.0), "longitude");
  ExpectRefused(MakeGeodeticFix(0, {45.0, -361.0, 100.0}, 2.0, 4.0), "longitude");
  ExpectRefused(MakeGeodeticFix(0, {45.0, 7.0, 2e5}, 2.0, 4.0), "height");
  ExpectRefused(MakeGeodeticFix(0, {45.0, 7.0, -6.4e6}, 2.0, 4.0), "height");
  ExpectRefused(MakeGeodeticFix(0, ok, kNan, 4.0), "position covariance");
  ExpectRefused(MakeGeodeticFix(0, ok, -2.0, 4.0), "position covariance");
  ExpectRefused(MakeGeodeticFix(0, ok, 2.0, 0.0), "position covariance");
  ExpectRefused(MakeGeodeticFix(0, ok, 2.0, 4.0, Eigen::Vector3d(kNan, 0, 0), 0.2), "velocity");
  ExpectRefused(MakeGeodeticFix(0, ok, 2.0, 4.0, Eigen::Vector3d(3000, 0, 0), 0.2), "speed");
  ExpectRefused(MakeGeodeticFix(0, ok, 2.0, 4.0, Eigen::Vector3d(1, 0, 0), kNan),
                "velocity covariance");
  ExpectRefused(MakeGeodeticFix(0, ok, 2.0, 4.0, Eigen::Vector3d(1, 0, 0), -0.1),
                "velocity covariance");
  // Boundaries are valid.
  EXPECT_EQ(ValidateGeodeticPoint({90.0, 180.0, -999.0}), "");
  EXPECT_EQ(ValidateGeodeticPoint({-90.0, -180.0, 99999.0}), "");
}

TEST(LocalFrame, BadOriginAndBadFixThrow) {
  EXPECT_THROW(LocalFrame({95.0, 0.0, 0.0}), InputError);
  const LocalFrame frame({45.0, 7.0, 100.0});
  try {
    frame.ToLocal(MakeGeodeticFix(42, {45.0, 7.0, 100.0}, kNan, 1.0));
    ADD_FAILURE() << "converted a fix with a NaN accuracy";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("t_ns 42"), std::string::npos) << e.what();
  }
}

TEST(NormalGravity, KnownValues) {
  // WGS-84 normal gravity on the ellipsoid: 9.780 325 m/s² at the equator, 9.832 185 at the pole.
  EXPECT_NEAR(NormalGravityMagnitude({0.0, 0.0, 0.0}), 9.7803253359, 1e-8);
  EXPECT_NEAR(NormalGravityMagnitude({90.0, 0.0, 0.0}), 9.8321849378, 1e-8);
  // About 3.1e-6 s^-2 less per metre of height.
  EXPECT_NEAR(
      NormalGravityMagnitude({45.0, 0.0, 1000.0}) - NormalGravityMagnitude({45.0, 0.0, 0.0}),
      -3.08e-3, 0.02e-3);
}

}  // namespace
}  // namespace vigil
