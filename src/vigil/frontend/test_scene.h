// Synthetic images for the front-end tests and benchmark (not part of the library): a random-blob
// texture on the ground plane z_N = 0 (NED) seen by a nadir camera, rendered exactly through the
// plane-to-image homography K R_CN [e1 e2 −c_N] (no distortion) or pixel by pixel through the
// camera model (with distortion), so that every feature's true motion is known.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <utility>

#include "vigil/sensors/camera.h"

namespace vigil::test {

/// Grey texture of random anti-aliased blobs, Gaussian-blurred so that bilinear sampling stays
/// smooth. Deterministic for a seed.
inline cv::Mat BlobTexture(int width, int height, std::uint64_t seed, double blur_sigma_px = 1.5) {
  cv::RNG rng(seed);
  cv::Mat tex(height, width, CV_8UC1, cv::Scalar(128));
  const int blobs = width * height / 250;
  for (int i = 0; i < blobs; ++i) {
    const cv::Point centre(rng.uniform(0, width), rng.uniform(0, height));
    const cv::Size axes(rng.uniform(2, 12), rng.uniform(2, 12));
    cv::ellipse(tex, centre, axes, rng.uniform(0.0, 180.0), 0.0, 360.0,
                cv::Scalar(rng.uniform(0, 256)), cv::FILLED, cv::LINE_AA);
  }
  cv::GaussianBlur(tex, tex, cv::Size(0, 0), blur_sigma_px);
  return tex;
}

/// Camera pose: attitude R_CN (N -> C) and centre c_N (NED, m; the ground is z_N = 0).
struct CameraPose {
  Eigen::Matrix3d R_CN = Eigen::Matrix3d::Identity();
  Eigen::Vector3d c_N = Eigen::Vector3d(0.0, 0.0, -150.0);
};

/// Nadir camera attitude from yaw ψ, pitch θ, roll φ (rad) of a body with R_CB = I:
/// R_BN = (Rz(ψ) Ry(θ) Rx(φ))ᵀ.
inline Eigen::Matrix3d NadirAttitude(double yaw, double pitch, double roll) {
  const Eigen::Matrix3d R_NB = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                                Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                                Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                                   .toRotationMatrix();
  return R_NB.transpose();
}

class GroundScene {
 public:
  /// `texture` covers the ground at `m_per_px`, centred on the origin of N.
  GroundScene(cv::Mat texture, double m_per_px, const Camera& camera)
      : texture_(std::move(texture)), m_per_px_(m_per_px), camera_(camera) {
    S_ << m_per_px_, 0.0, -m_per_px_ * 0.5 * (texture_.cols - 1),  //
        0.0, m_per_px_, -m_per_px_ * 0.5 * (texture_.rows - 1),    //
        0.0, 0.0, 1.0;
  }

  /// Homography from ground (x_N, y_N, 1) to undistorted pixels.
  Eigen::Matrix3d H_img_ground(const CameraPose& pose) const {
    Eigen::Matrix3d A;
    A.col(0) = Eigen::Vector3d::UnitX();
    A.col(1) = Eigen::Vector3d::UnitY();
    A.col(2) = -pose.c_N;
    return camera_.K() * pose.R_CN * A;
  }

  /// The image of the ground seen from `pose` (CV_8UC1, calibration size).
  cv::Mat Render(const CameraPose& pose) const {
    const CameraOptions& c = camera_.options();
    cv::Mat out;
    if (camera_.distortion_model() == DistortionModel::kNone) {
      const Eigen::Matrix3d H = H_img_ground(pose) * S_;
      cv::Mat Hcv(3, 3, CV_64F);
      for (int r = 0; r < 3; ++r) {
        for (int k = 0; k < 3; ++k) Hcv.at<double>(r, k) = H(r, k);
      }
      cv::warpPerspective(texture_, out, Hcv, cv::Size(c.width, c.height), cv::INTER_LINEAR,
                          cv::BORDER_REFLECT_101);
      return out;
    }
    // Through the camera model: pixel -> ray -> ground -> texture.
    cv::Mat map_x(c.height, c.width, CV_32FC1), map_y(c.height, c.width, CV_32FC1);
    const Eigen::Matrix3d R_NC = pose.R_CN.transpose();
    for (int v = 0; v < c.height; ++v) {
      for (int u = 0; u < c.width; ++u) {
        const Eigen::Vector3d ray_N = R_NC * camera_.Unproject(Eigen::Vector2d(u, v));
        const Eigen::Vector3d p_N = pose.c_N + ray_N * (-pose.c_N.z() / ray_N.z());
        map_x.at<float>(v, u) = static_cast<float>(p_N.x() / m_per_px_ + 0.5 * (texture_.cols - 1));
        map_y.at<float>(v, u) = static_cast<float>(p_N.y() / m_per_px_ + 0.5 * (texture_.rows - 1));
      }
    }
    cv::remap(texture_, out, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_REFLECT_101);
    return out;
  }

  /// Where the ground point seen at (distorted) pixel uv from pose `from` appears from pose `to`.
  Eigen::Vector2d Transfer(const Eigen::Vector2d& uv, const CameraPose& from,
                           const CameraPose& to) const {
    const Eigen::Vector3d ray_N = from.R_CN.transpose() * camera_.Unproject(uv);
    const Eigen::Vector3d p_N = from.c_N + ray_N * (-from.c_N.z() / ray_N.z());
    return *camera_.Project(to.R_CN * (p_N - to.c_N));
  }

  const Camera& camera() const { return camera_; }

 private:
  cv::Mat texture_;
  double m_per_px_;
  Camera camera_;
  Eigen::Matrix3d S_;  ///< texture pixel -> ground (x_N, y_N, 1)
};

}  // namespace vigil::test
