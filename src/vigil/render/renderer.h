// Synthetic camera images of a textured world by exact ray casting: every pixel's ray (unprojected
// through the camera model once, kept in the camera frame) is rotated into N, R_NC = R_CNᵀ
// (math.md §1.3), and intersected with the ground and buildings of a World; the surface is shaded
// with patterns box-filtered to the pixel's footprint (from ray differentials). On top, a sensor
// model: exposure gain varying over time, Gaussian pixel noise (seeded per frame), and motion
// blur as the average of sub-renders along the motion during the exposure.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "vigil/core/time.h"
#include "vigil/render/ground_texture.h"
#include "vigil/render/world.h"
#include "vigil/sensors/camera.h"
#include "vigil/vision_options/render_options.h"

namespace vigil {

/// A body pose: attitude R_BN (world -> body) and position p_NB.
struct BodyPose {
  Eigen::Matrix3d R_BN = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p_NB = Eigen::Vector3d::Zero();
};

class GroundRenderer {
 public:
  /// Validates `options` (where = "render") and loads the texture they choose (InputError for a
  /// missing file, see LoadGroundTexture).
  GroundRenderer(const RenderOptions& options, const Camera& camera);
  /// Same with a given texture (options.texture is then ignored).
  GroundRenderer(const RenderOptions& options, const Camera& camera,
                 std::shared_ptr<const GroundTexture> texture);

  /// The ideal image (no gain, noise or blur) seen from the body pose: 8-bit grey,
  /// camera width × height.
  cv::Mat Render(const Eigen::Matrix3d& R_BN, const Eigen::Vector3d& p_NB) const;

  /// The sensor's image at t_ns: the average of ideal renders at the poses sampled over the
  /// exposure (one pose: no blur), times the exposure gain at t_ns, plus pixel noise seeded by
  /// (seed, t_ns); rounded and saturated to 8 bits.
  cv::Mat RenderSensor(TimeNs t_ns, const std::vector<BodyPose>& exposure_poses) const;

  /// Time offsets from the frame time of the poses RenderSensor expects: {0} without motion
  /// blur, else motion_blur_samples offsets evenly over [-T/2, T/2] (T = exposure time).
  std::vector<TimeNs> ExposureOffsets() const;

  /// Exposure gain at t_ns.
  double Gain(TimeNs t_ns) const;

  /// Where the ray of pixel uv (distorted pixel coordinates) meets the world; nullopt for sky or
  /// when the pixel cannot be undistorted.
  std::optional<RayHit> RayCast(const Eigen::Matrix3d& R_BN, const Eigen::Vector3d& p_NB,
                                const Eigen::Vector2d& uv) const;

  const Camera& camera() const { return camera_; }
  const World& world() const { return world_; }
  const GroundTexture& texture() const { return *texture_; }
  const RenderOptions& options() const { return options_; }

 private:
  /// Adds the ideal image of one pose, times `weight`, to `accumulator` (CV_32F).
  void Accumulate(const BodyPose& pose, float weight, cv::Mat& accumulator) const;

  RenderOptions options_;
  Camera camera_;
  std::shared_ptr<const GroundTexture> texture_;
  World world_;
  /// Per pixel, row-major: the camera-frame ray [x̄, ȳ, 1]; NaN where undistortion failed.
  std::vector<Eigen::Vector3d> rays_C_;
};

}  // namespace vigil
