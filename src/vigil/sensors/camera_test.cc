#include "vigil/sensors/camera.h"

#include <gtest/gtest.h>

#include <functional>
#include <string>
#include <vector>

#include "vigil/core/error.h"
#include "vigil/core/numerical_jacobian.h"
#include "vigil/core/random.h"
#include "vigil/core/so3.h"
#include "vigil/core/units.h"

namespace vigil {
namespace {

// Central differences of f: R^n -> R^m at x, step h per coordinate (core/numerical_jacobian.h
// with fixed sizes).
template <int M, int N>
Eigen::Matrix<double, M, N> NumericJacobian(
    const std::function<Eigen::Matrix<double, M, 1>(const Eigen::Matrix<double, N, 1>&)>& f,
    const Eigen::Matrix<double, N, 1>& x, double h) {
  return NumericalJacobian(
      [&](const Eigen::VectorXd& v) -> Eigen::VectorXd {
        return f(Eigen::Matrix<double, N, 1>(v));
      },
      Eigen::VectorXd(x), h);
}

struct NamedOptions {
  std::string name;
  CameraOptions options;
};

// Every distortion model, with realistic, strong and nearly-zero coefficients.
std::vector<NamedOptions> AllModels() {
  std::vector<NamedOptions> out;
  CameraOptions none;
  out.push_back({"none", none});

  CameraOptions radtan;  // EuRoC V1_01 cam0 coefficients (mav0/cam0/sensor.yaml)
  radtan.distortion = "radial-tangential";
  radtan.k1 = -0.28340811;
  radtan.k2 = 0.07395907;
  radtan.p1 = 0.00019359;
  radtan.p2 = 1.76187114e-05;
  out.push_back({"radtan_euroc", radtan});

  CameraOptions radtan_k3 = radtan;
  radtan_k3.k3 = 0.01;  // a negative k3 folds D back inside this image (see the fold test)
  radtan_k3.p1 = 0.002;
  radtan_k3.p2 = -0.003;
  out.push_back({"radtan_k3", radtan_k3});

  CameraOptions radtan_tiny;
  radtan_tiny.distortion = "radial-tangential";
  radtan_tiny.k1 = 1e-12;
  radtan_tiny.k2 = -1e-12;
  radtan_tiny.p1 = 1e-13;
  radtan_tiny.p2 = -1e-13;
  out.push_back({"radtan_tiny", radtan_tiny});

  CameraOptions equi;  // typical Kalibr "equidistant" fisheye values
  equi.distortion = "equidistant";
  equi.k1 = 0.0034;
  equi.k2 = 0.0007;
  equi.k3 = -0.0007;
  equi.k4 = 0.0002;
  out.push_back({"equidistant", equi});

  CameraOptions equi_strong = equi;
  equi_strong.k1 = 0.1;
  equi_strong.k2 = -0.05;
  equi_strong.k3 = 0.02;
  equi_strong.k4 = -0.01;
  out.push_back({"equidistant_strong", equi_strong});

  CameraOptions equi_tiny;
  equi_tiny.distortion = "equidistant";
  equi_tiny.k1 = 1e-12;
  out.push_back({"equidistant_tiny", equi_tiny});
  return out;
}

// Normalised test points: random inside the 640×480 / f = 400 field of view, plus degenerate ones
// (the optical axis, tiny radii, the image corner).
std::vector<Eigen::Vector2d> TestPoints() {
  std::vector<Eigen::Vector2d> pts;
  pts.reserve(46);  // 40 random points and the 6 below
  Rng rng(20240611);
  for (int i = 0; i < 40; ++i) pts.emplace_back(rng.Uniform(-0.8, 0.8), rng.Uniform(-0.6, 0.6));
  pts.emplace_back(0.0, 0.0);
  pts.emplace_back(1e-10, -2e-10);
  pts.emplace_back(3e-7, 1e-7);
  pts.emplace_back(2e-5, -1e-5);
  pts.emplace_back(319.5 / 400.0, 239.5 / 400.0);  // image corner
  pts.emplace_back(-319.0 / 400.0, 0.0);           // left border
  return pts;
}

TEST(CameraOptions, DefaultsAreValid) {
  EXPECT_NO_THROW(CameraOptions().Validate("camera"));
  for (const NamedOptions& m : AllModels()) EXPECT_NO_THROW(m.options.Validate("camera")) << m.name;
}

TEST(CameraOptions, ValidateNamesTheBadField) {
  auto expect_error = [](const CameraOptions& o, const std::string& field) {
    try {
      o.Validate("cam0");
      ADD_FAILURE() << "no error for " << field;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("cam0." + field), std::string::npos) << e.what();
    }
  };
  CameraOptions o;
  o.fx = 0.0;
  expect_error(o, "fx");
  o = {};
  o.width = 0;
  expect_error(o, "width");
  o = {};
  o.distortion = "pinhole-radtan";
  expect_error(o, "distortion");
  o = {};
  o.k1 = 0.1;  // "none" uses no coefficient
  expect_error(o, "k1");
  o = {};
  o.distortion = "equidistant";
  o.p2 = 0.01;
  expect_error(o, "p2");
  o = {};
  o.distortion = "radial-tangential";
  o.k4 = 0.01;
  expect_error(o, "k4");
  o = {};
  o.p_BC.y() = std::nan("");
  expect_error(o, "p_BC");
  EXPECT_THROW(Camera{o}, InputError);
}

TEST(Camera, StandardKProjectsLikePinhole) {
  // math.md §4.1 / E4: K33 = 1, so K p_C / z_C is the homogeneous pixel [u, v, 1].
  const Camera cam{CameraOptions{}};
  const Eigen::Matrix3d K = cam.K();
  EXPECT_EQ(K(2, 2), 1.0);
  const Eigen::Vector3d p_C(12.0, -7.0, 150.0);
  const Eigen::Vector3d h = K * p_C / p_C.z();
  const std::optional<Eigen::Vector2d> uv = cam.Project(p_C);
  ASSERT_TRUE(uv);
  EXPECT_NEAR((*uv - h.head<2>()).norm(), 0.0, 1e-12);
  EXPECT_NEAR(h.z(), 1.0, 1e-15);
}

TEST(Camera, DistortJacobianMatchesNumeric) {
  for (const NamedOptions& m : AllModels()) {
    const Camera cam(m.options);
    for (const Eigen::Vector2d& xn : TestPoints()) {
      Eigen::Matrix2d J;
      cam.Distort(xn, &J);
      const Eigen::Matrix2d J_num =
          NumericJacobian<2, 2>([&](const Eigen::Vector2d& x) { return cam.Distort(x); }, xn, 1e-6);
      EXPECT_LT((J - J_num).norm(), 1e-8) << m.name << " at " << xn.transpose() << "\n"
                                          << J << "\nvs\n"
                                          << J_num;
    }
  }
}

TEST(Camera, ProjectJacobianMatchesNumeric) {
  Rng rng(77);
  for (const NamedOptions& m : AllModels()) {
    const Camera cam(m.options);
    for (const Eigen::Vector2d& xn : TestPoints()) {
      const double z = rng.Uniform(2.0, 300.0);
      const Eigen::Vector3d p_C(xn.x() * z, xn.y() * z, z);
      Eigen::Matrix<double, 2, 3> J;
      ASSERT_TRUE(cam.Project(p_C, &J));
      const Eigen::Matrix<double, 2, 3> J_num = NumericJacobian<2, 3>(
          [&](const Eigen::Vector3d& p) { return *cam.Project(p); }, p_C, 1e-5 * z);
      // Entries are O(f / z); compare relative to that scale.
      EXPECT_LT((J - J_num).norm() / (cam.fx() / z), 1e-7) << m.name << " p_C " << p_C.transpose();
    }
  }
}

TEST(Camera, ProjectRejectsPointsBehindTheCamera) {
  const Camera cam{CameraOptions{}};
  EXPECT_FALSE(cam.Project(Eigen::Vector3d(1.0, 2.0, -5.0)));
  EXPECT_FALSE(cam.Project(Eigen::Vector3d(1.0, 2.0, 0.0)));
  EXPECT_FALSE(cam.Project(Eigen::Vector3d(1.0, 2.0, 0.5 * Camera::kMinDepth)));
  EXPECT_FALSE(cam.Project(Eigen::Vector3d(std::nan(""), 2.0, 5.0)));
  EXPECT_TRUE(cam.Project(Eigen::Vector3d(1.0, 2.0, 1e-3)));
}

TEST(Camera, UnprojectInvertsProjectOverTheImage) {
  for (const NamedOptions& m : AllModels()) {
    const Camera cam(m.options);
    for (int i = 0; i <= 20; ++i) {  // u from -0.5 to 637.5 px
      const double u = -0.5 + 31.9 * i;
      for (int j = 0; j <= 20; ++j) {  // v from -0.5 to 477.5 px
        const double v = -0.5 + 23.9 * j;
        bool converged = false;
        const Eigen::Vector3d ray = cam.Unproject(Eigen::Vector2d(u, v), &converged);
        EXPECT_TRUE(converged) << m.name << " at " << u << ", " << v;
        EXPECT_EQ(ray.z(), 1.0);
        const std::optional<Eigen::Vector2d> uv = cam.Project(50.0 * ray);
        ASSERT_TRUE(uv);
        // Tolerance: the documented 1e-13 normalised accuracy times f, plus rounding.
        EXPECT_LT((*uv - Eigen::Vector2d(u, v)).norm(), 1e-9) << m.name << " at " << u << ", " << v;
      }
    }
  }
}

TEST(Camera, UndistortOfDistortIsIdentity) {
  for (const NamedOptions& m : AllModels()) {
    const Camera cam(m.options);
    for (const Eigen::Vector2d& xn : TestPoints()) {
      bool converged = false;
      const Eigen::Vector2d back = cam.Undistort(cam.Distort(xn), &converged);
      EXPECT_TRUE(converged) << m.name;
      EXPECT_LT((back - xn).norm(), 1e-12) << m.name << " at " << xn.transpose();
    }
  }
}

TEST(Camera, UndistortReportsWhereRadtanFoldsBack) {
  // With k3 < 0, r (1 + k1 r² + k2 r⁴ + k3 r⁶) has a maximum below |xd| = 1 (the 640×480 corner at
  // f = 400): no xn maps there, and Undistort must say so instead of returning a silent guess.
  CameraOptions o;
  o.distortion = "radial-tangential";
  o.k1 = -0.28340811;
  o.k2 = 0.07395907;
  o.k3 = -0.01;
  const Camera cam(o);
  bool converged = true;
  cam.Undistort(Eigen::Vector2d(0.8, 0.6), &converged);
  EXPECT_FALSE(converged);
  const Eigen::Vector2d xn(0.2, -0.1);  // well inside the invertible disc
  EXPECT_LT((cam.Undistort(cam.Distort(xn), &converged) - xn).norm(), 1e-12);
  EXPECT_TRUE(converged);
}

TEST(Camera, DefaultNadirAxes) {
  // scenarios.md §1: R_CB = I, image x -> nose, image y -> right wing, optical axis -> down.
  const Camera cam{CameraOptions{}};
  EXPECT_TRUE(cam.R_CB().isIdentity(0.0));
  const Eigen::Matrix3d R_BN = Eigen::Matrix3d::Identity();  // level, heading north
  const Eigen::Vector3d p_NB(0.0, 0.0, -150.0);              // 150 m above the z_N = 0 ground
  const auto project = [&](const Eigen::Vector3d& p_NF) {
    return *cam.Project(CameraFramePoint(cam, R_BN, p_NB, p_NF));
  };
  const Eigen::Vector2d below = project(Eigen::Vector3d(0.0, 0.0, 0.0));
  EXPECT_NEAR(below.x(), 319.5, 1e-12);
  EXPECT_NEAR(below.y(), 239.5, 1e-12);
  const Eigen::Vector2d north = project(Eigen::Vector3d(15.0, 0.0, 0.0));
  EXPECT_NEAR(north.x(), 319.5 + 400.0 * 15.0 / 150.0, 1e-9);  // ahead -> larger u
  EXPECT_NEAR(north.y(), 239.5, 1e-12);
  const Eigen::Vector2d east = project(Eigen::Vector3d(0.0, 15.0, 0.0));
  EXPECT_NEAR(east.y(), 239.5 + 400.0 * 15.0 / 150.0, 1e-9);  // right wing -> larger v
}

TEST(Camera, InImageUsesPixelCentreConvention) {
  const Camera cam{CameraOptions{}};
  EXPECT_TRUE(cam.InImage({0.0, 0.0}));
  EXPECT_TRUE(cam.InImage({-0.5, -0.5}));
  EXPECT_TRUE(cam.InImage({639.49, 479.49}));
  EXPECT_FALSE(cam.InImage({639.5, 100.0}));
  EXPECT_FALSE(cam.InImage({100.0, -0.51}));
  EXPECT_FALSE(cam.InImage({5.0, 100.0}, 10.0));
  EXPECT_TRUE(cam.InImage({10.0, 100.0}, 10.0));
  EXPECT_FALSE(cam.InImage({std::nan(""), 100.0}));
}

TEST(CameraFramePoint, EqualsAttitudeTimesOffsetFromCameraCentre) {
  // math.md (1.3): R_CB (R_BN (p_NF - p_NB) - p_BC) = T (p_NF - r_c).
  CameraOptions o;
  o.phi_CB = Eigen::Vector3d(0.0, 0.0, -0.5 * kPi);  // math.md (1.2)
  o.p_BC = Eigen::Vector3d(0.3, -0.1, 0.2);
  const Camera cam(o);
  Eigen::Matrix3d R_CB_12;
  R_CB_12 << 0, 1, 0, -1, 0, 0, 0, 0, 1;
  EXPECT_LT((cam.R_CB() - R_CB_12).norm(), 1e-15);
  const Eigen::Matrix3d R_BN = Exp(Eigen::Vector3d(0.1, -0.2, 0.7));
  const Eigen::Vector3d p_NB(10.0, -4.0, -150.0);
  const Eigen::Vector3d p_NF(40.0, 12.0, 0.0);
  const Eigen::Vector3d r_c = CameraCentre(cam, R_BN, p_NB);
  const Eigen::Matrix3d T = CameraAttitude(cam, R_BN);
  EXPECT_LT((CameraFramePoint(cam, R_BN, p_NB, p_NF) - T * (p_NF - r_c)).norm(), 1e-12);
}

TEST(CameraFramePoint, JacobiansMatchNumeric) {
  Rng rng(4242);
  for (int trial = 0; trial < 30; ++trial) {
    const Eigen::Matrix3d R_CB = Exp(rng.NormalVector<3>());
    // Half the trials without lever arm; one with the feature almost at the body origin.
    const Eigen::Vector3d p_BC = trial % 2 == 0 ? Eigen::Vector3d::Zero() : rng.NormalVector<3>();
    const Eigen::Matrix3d R_BN = Exp(rng.NormalVector<3>());
    const Eigen::Vector3d p_NB = 100.0 * rng.NormalVector<3>();
    const Eigen::Vector3d p_NF = trial == 1 ? Eigen::Vector3d(p_NB + 1e-6 * rng.NormalVector<3>())
                                            : Eigen::Vector3d(p_NB + 150.0 * rng.NormalVector<3>());
    CameraPointJacobians J;
    CameraFramePoint(R_CB, p_BC, R_BN, p_NB, p_NF, &J);

    // p_CF is linear in δp and p_NF (any step is exact up to rounding, so take a large one);
    // for δθ the step balances truncation (h² |w|) against rounding (ε |w| / h).
    const double h = 1e-3;
    const double h_theta = 1e-5;
    const Eigen::Matrix3d J_dp = NumericJacobian<3, 3>(
        [&](const Eigen::Vector3d& dp) {
          return CameraFramePoint(R_CB, p_BC, R_BN, p_NB + dp, p_NF);
        },
        Eigen::Vector3d::Zero(), h);
    const Eigen::Matrix3d J_dtheta = NumericJacobian<3, 3>(
        [&](const Eigen::Vector3d& dtheta) {  // left perturbation R_t = Exp(δθ) R (math.md §3.1)
          return CameraFramePoint(R_CB, p_BC, Exp(dtheta) * R_BN, p_NB, p_NF);
        },
        Eigen::Vector3d::Zero(), h_theta);
    const Eigen::Matrix3d J_pNF = NumericJacobian<3, 3>(
        [&](const Eigen::Vector3d& p) { return CameraFramePoint(R_CB, p_BC, R_BN, p_NB, p); }, p_NF,
        h);
    const double scale = 1.0 + (p_NF - p_NB).norm();
    EXPECT_LT((J.J_pCF_dp - J_dp).norm(), 1e-9) << trial;
    EXPECT_LT((J.J_pCF_dtheta - J_dtheta).norm() / scale, 1e-9) << trial;
    EXPECT_LT((J.J_pCF_pNF - J_pNF).norm(), 1e-9) << trial;
    EXPECT_LT((J.J_pCF_pNF + J.J_pCF_dp).norm(), 1e-15);  // math.md (4.4): H_f = -H_x,p
  }
}

TEST(CameraFramePoint, ChainedPixelJacobianMatchesNumeric) {
  // H_x blocks of math.md (4.4) through a distorted camera: ∂uv/∂δθ = J_uv_pC J_pCF_dtheta.
  for (const NamedOptions& m : AllModels()) {
    CameraOptions o = m.options;
    o.p_BC = Eigen::Vector3d(0.2, 0.05, -0.1);
    const Camera cam(o);
    const Eigen::Matrix3d R_BN = Exp(Eigen::Vector3d(0.05, -0.03, 0.4));
    const Eigen::Vector3d p_NB(3.0, 1.0, -150.0);
    // A feature that lands near the image corner.
    const Eigen::Vector3d p_C_target(0.79 * 150.0, 0.59 * 150.0, 150.0);
    const Eigen::Vector3d p_NF =
        p_NB + R_BN.transpose() * (cam.R_CB().transpose() * p_C_target + o.p_BC);
    CameraPointJacobians J;
    Eigen::Matrix<double, 2, 3> J_uv_pC;
    const Eigen::Vector3d p_C = CameraFramePoint(cam, R_BN, p_NB, p_NF, &J);
    ASSERT_TRUE(cam.Project(p_C, &J_uv_pC));
    ASSERT_TRUE(cam.InImage(*cam.Project(p_C))) << m.name;
    const Eigen::Matrix<double, 2, 3> H_theta = J_uv_pC * J.J_pCF_dtheta;
    const Eigen::Matrix<double, 2, 3> H_theta_num = NumericJacobian<2, 3>(
        [&](const Eigen::Vector3d& dtheta) {
          return *cam.Project(CameraFramePoint(cam, Exp(dtheta) * R_BN, p_NB, p_NF));
        },
        Eigen::Vector3d::Zero(), 1e-7);
    EXPECT_LT((H_theta - H_theta_num).norm() / H_theta.norm(), 1e-7) << m.name;
  }
}

}  // namespace
}  // namespace vigil
