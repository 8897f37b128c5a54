// The core's camera model (sensors/camera.h, OpenCV-free so that the filter and the simulator
// build without OpenCV) against OpenCV's calib3d, which the vision library links: both
// distortion models must be OpenCV's, and Camera::Undistort must invert them.
#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>
#include <vector>

#include "vigil/sensors/camera.h"

namespace vigil {
namespace {

CameraOptions Radtan() {
  CameraOptions o;  // EuRoC cam0's calibration
  o.width = 752;
  o.height = 480;
  o.fx = 458.654;
  o.fy = 457.296;
  o.cx = 367.215;
  o.cy = 248.375;
  o.distortion = "radial-tangential";
  o.k1 = -0.28340811;
  o.k2 = 0.07395907;
  o.p1 = 0.00019359;
  o.p2 = 1.76187114e-05;
  return o;
}

CameraOptions Equidistant() {
  CameraOptions o;
  o.fx = o.fy = 300.0;
  o.distortion = "equidistant";
  o.k1 = -0.013;
  o.k2 = 0.021;
  o.k3 = -0.012;
  o.k4 = 0.0025;
  return o;
}

/// Pixels of OpenCV's projection of the rays (x̄, ȳ, 1).
std::vector<cv::Point2d> OpenCvProject(const CameraOptions& o,
                                       const std::vector<cv::Point3d>& rays) {
  const cv::Matx33d K(o.fx, 0, o.cx, 0, o.fy, o.cy, 0, 0, 1);
  const cv::Vec3d zero(0, 0, 0);
  std::vector<cv::Point2d> uv;
  if (o.distortion == "equidistant") {
    cv::fisheye::projectPoints(rays, uv, zero, zero, K, cv::Vec4d(o.k1, o.k2, o.k3, o.k4));
  } else {
    cv::projectPoints(rays, zero, zero, K, std::vector<double>{o.k1, o.k2, o.p1, o.p2, o.k3}, uv);
  }
  return uv;
}

TEST(CameraAgainstOpenCv, DistortionAndUndistortionAreOpenCvsModels) {
  for (const CameraOptions& o : {Radtan(), Equidistant()}) {
    const Camera cam(o);
    std::vector<Eigen::Vector2d> xd;  // distorted normalised points over the whole image
    for (int v = 0; v <= o.height; v += o.height / 8) {
      for (int u = 0; u <= o.width; u += o.width / 8) {
        xd.emplace_back((u - o.cx) / o.fx, (v - o.cy) / o.fy);
      }
    }
    std::vector<cv::Point3d> rays;
    for (const Eigen::Vector2d& d : xd) {
      bool converged = false;
      const Eigen::Vector2d xn = cam.Undistort(d, &converged);
      ASSERT_TRUE(converged) << o.distortion << " " << d.transpose();
      rays.emplace_back(xn.x(), xn.y(), 1.0);
    }
    const std::vector<cv::Point2d> uv = OpenCvProject(o, rays);
    for (std::size_t i = 0; i < xd.size(); ++i) {
      // OpenCV re-distorts our undistorted ray onto the pixel it came from ...
      EXPECT_NEAR(uv[i].x, o.fx * xd[i].x() + o.cx, 1e-6) << o.distortion << " point " << i;
      EXPECT_NEAR(uv[i].y, o.fy * xd[i].y() + o.cy, 1e-6) << o.distortion << " point " << i;
      // ... and our forward model agrees with OpenCV's.
      const Eigen::Vector2d d = cam.Distort(Eigen::Vector2d(rays[i].x, rays[i].y));
      EXPECT_NEAR(o.fx * d.x() + o.cx, uv[i].x, 1e-6) << o.distortion << " point " << i;
      EXPECT_NEAR(o.fy * d.y() + o.cy, uv[i].y, 1e-6) << o.distortion << " point " << i;
    }
  }
}

}  // namespace
}  // namespace vigil
