#include "vigil/navigator/mag_orientation.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <cmath>
#include <set>

#include "vigil/core/random.h"
#include "vigil/core/units.h"
#include "vigil/sensors/dataset_options.h"

namespace vigil {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

TEST(MagOrientation, TheTwentyFourRotationsOfSignedAxes) {
  const auto& all = SignedAxisRotations();
  EXPECT_TRUE(all[0].isIdentity());
  std::set<std::string> names;
  for (const Matrix3d& R : all) {
    EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
    EXPECT_TRUE((R * R.transpose()).isIdentity(1e-12));
    const std::string name = SignedAxesName(R);
    names.insert(name);
    EXPECT_TRUE(SignedAxes(name, "test").isApprox(R)) << name;  // dataset.mag_axes' notation
  }
  EXPECT_EQ(names.size(), 24u);
  EXPECT_EQ(SignedAxesName(SignedAxes("x,-y,-z", "test")), "x,-y,-z");
}

// R_BN of a body at heading ψ (about z_N, NED), with a small roll and pitch.
Matrix3d Attitude(double heading, double roll, double pitch) {
  const Matrix3d R_NB =
      (Eigen::AngleAxisd(heading, Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch, Vector3d::UnitY()) *
       Eigen::AngleAxisd(roll, Vector3d::UnitX()))
          .toRotationMatrix();
  return R_NB.transpose();
}

// A turn of 120° sampled once a second; the sensor's axes are R_true from the body's.
MagOrientationFit::Result FitTurn(const Matrix3d& R_true, bool* ready_before_90) {
  MagOrientationFit fit{MagOrientationOptions{}};
  const Vector3d m_N(0.20, 0.01, 0.45), b(0.05, -0.12, 0.08);
  Rng rng(11);
  *ready_before_90 = false;
  for (int k = 0; k <= 120; ++k) {
    const double heading = k * kDegToRad;
    const Matrix3d R_BN = Attitude(heading, 0.1 * std::sin(0.3 * k), 0.05 * std::cos(0.2 * k));
    const Vector3d m_B = R_BN * m_N + b + 0.004 * rng.NormalVector<3>();
    fit.Add(R_BN, R_true.transpose() * m_B);  // what the sensor reads in its own axes
    if (k < 89 && fit.Ready()) *ready_before_90 = true;
  }
  EXPECT_TRUE(fit.Ready());
  return fit.Fit();
}

TEST(MagOrientation, AMagnetometerWithYLeftAndZUpIsFoundAfterATurn) {
  const Matrix3d R_true = SignedAxes("x,-y,-z", "test");
  bool early = false;
  const MagOrientationFit::Result r = FitTurn(R_true, &early);
  EXPECT_FALSE(early);  // not before the heading has turned 90°
  EXPECT_TRUE(r.R.isApprox(R_true)) << SignedAxesName(r.R);
  EXPECT_LT(r.rms, 0.006);                 // the noise, 0.004 per axis
  EXPECT_GT(r.rms_identity, 5.0 * r.rms);  // a clear win (the navigator asks for 2×)
  EXPECT_LT((r.m_N - Vector3d(0.20, 0.01, 0.45)).norm(), 0.01);
  EXPECT_LT((r.b - Vector3d(0.05, -0.12, 0.08)).norm(), 0.01);
}

TEST(MagOrientation, TheStatedAxesWinWhenTheyAreRight) {
  bool early = false;
  const MagOrientationFit::Result r = FitTurn(Matrix3d::Identity(), &early);
  EXPECT_TRUE(r.R.isIdentity());
  EXPECT_EQ(r.rms, r.rms_identity);
}

// On a straight leg the field and the hard iron cannot be told apart: never ready, and the
// pairs kept stay bounded however long the leg.
TEST(MagOrientation, AStraightLegNeverDecidesAndMemoryIsBounded) {
  MagOrientationOptions o;
  o.max_pairs = 100;
  MagOrientationFit fit(o);
  for (int k = 0; k < 1000; ++k) {
    fit.Add(Attitude(0.3 + 0.01 * std::sin(0.1 * k), 0.02, 0.03), Vector3d(0.2, 0.0, 0.45));
  }
  EXPECT_FALSE(fit.Ready());
  EXPECT_EQ(fit.pairs(), 100);
}

TEST(MagOrientation, OptionsAreValidatedWithTheirKey) {
  MagOrientationOptions o;
  o.max_residual_ratio = 2.0;
  try {
    o.Validate("navigator.mag_orientation");
    FAIL();
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("navigator.mag_orientation.max_residual_ratio"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace vigil
