// Camera models: pinhole intrinsics with the standard K (K33 = 1, math.md §4.1, erratum E4), the
// distortion models none, radial-tangential (OpenCV / EuRoC "radial-tangential") and equidistant
// (Kannala-Brandt fisheye, Kalibr "equidistant"), the camera extrinsics (R_CB, p_BC; math.md §1.3)
// and the camera-frame point p_CF of a feature seen from a body pose with its error-state
// Jacobians (math.md (1.3), (4.3)).
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>

namespace vigil {

enum class DistortionModel { kNone, kRadialTangential, kEquidistant };

/// "none" | "radial-tangential" (alias "radtan") | "equidistant" (alias "fisheye");
/// nullopt for any other name.
std::optional<DistortionModel> ParseDistortionModel(const std::string& name);

/// Intrinsics, distortion and extrinsics of one camera. Defaults are scenarios.md §1: 640×480,
/// f = 400 px, principal point at the image centre, no distortion, nadir R_CB = I, p_BC = 0.
///
/// Which coefficient belongs to which model (unused ones must stay 0, Validate checks it):
///   radial-tangential: k1, k2, k3 (radial, r², r⁴, r⁶; EuRoC gives k3 = 0), p1, p2 (tangential);
///   equidistant:       k1, k2, k3, k4 (θ³, θ⁵, θ⁷, θ⁹ terms of θ_d);
///   none:              all zero.
struct CameraOptions {
  int width = 640;    ///< px
  int height = 480;   ///< px
  double fx = 400.0;  ///< px
  double fy = 400.0;  ///< px
  double cx = 319.5;  ///< px; pixel centres are at integer coordinates
  double cy = 239.5;  ///< px
  std::string distortion = "none";
  double k1 = 0.0;
  double k2 = 0.0;
  double k3 = 0.0;
  double k4 = 0.0;
  double p1 = 0.0;
  double p2 = 0.0;
  /// Rotation vector of R_CB = Exp(phi_CB) (body -> camera), rad. 0 is the nadir camera with
  /// image x -> nose, image y -> right wing, optical axis -> down (scenarios.md §1). math.md
  /// (1.2)'s image-top-to-nose variant is phi_CB = (0, 0, -π/2).
  Eigen::Vector3d phi_CB = Eigen::Vector3d::Zero();
  Eigen::Vector3d p_BC = Eigen::Vector3d::Zero();  ///< camera centre in B, m

  template <class V>
  void Visit(V& v) {
    v("width", width, "image width, px");
    v("height", height, "image height, px");
    v("fx", fx, "focal length along x, px");
    v("fy", fy, "focal length along y, px");
    v("cx", cx, "principal point x, px (pixel centres at integers)");
    v("cy", cy, "principal point y, px");
    v("distortion", distortion, "none | radial-tangential | equidistant");
    v("k1", k1, "radtan: r² coefficient; equidistant: θ³ coefficient");
    v("k2", k2, "radtan: r⁴ coefficient; equidistant: θ⁵ coefficient");
    v("k3", k3, "radtan: r⁶ coefficient; equidistant: θ⁷ coefficient");
    v("k4", k4, "equidistant only: θ⁹ coefficient");
    v("p1", p1, "radtan only: first tangential coefficient");
    v("p2", p2, "radtan only: second tangential coefficient");
    v("phi_CB", phi_CB, "rotation vector of R_CB (body -> camera), rad; 0 = nadir, x_C -> nose");
    v("p_BC", p_BC, "camera centre in the body frame, m");
  }
  /// Throws InputError naming "<where>.<field>" for a bad value, an unknown distortion model or a
  /// coefficient the chosen model does not use.
  void Validate(const std::string& where) const;
};

/// A calibrated camera. Normalised image coordinates xn = (x/z, y/z) of a point p_C; distorted
/// normalised coordinates xd = D(xn); pixels uv = (fx xd_x + cx, fy xd_y + cy).
class Camera {
 public:
  /// Points with z_C at or below this depth are "behind the camera" for Project, m.
  static constexpr double kMinDepth = 1e-9;

  /// Validates `options` (where = "camera") and builds the camera; throws InputError when invalid.
  explicit Camera(const CameraOptions& options);

  /// Pixel of p_C (camera frame, m); nullopt when z_C <= kMinDepth. J_uv_pC: ∂uv/∂p_C (2×3).
  std::optional<Eigen::Vector2d> Project(const Eigen::Vector3d& p_C,
                                         Eigen::Matrix<double, 2, 3>* J_uv_pC = nullptr) const;

  /// Distortion xd = D(xn) in normalised coordinates; J = ∂xd/∂xn.
  Eigen::Vector2d Distort(const Eigen::Vector2d& xn, Eigen::Matrix2d* J = nullptr) const;

  /// Inverse of Distort by Newton iteration (radtan: 2-D with the analytic Jacobian; equidistant:
  /// 1-D in θ). Converged means |D(xn) - xd| < 1e-13 (normalised units, i.e. below 1e-10 px at
  /// f = 400) within 50 iterations; `converged` reports it when given. Where D is not invertible
  /// (beyond the radius at which a strong radtan model folds back) the best iterate is returned
  /// with converged = false.
  Eigen::Vector2d Undistort(const Eigen::Vector2d& xd, bool* converged = nullptr) const;

  /// Normalised ray [x̄, ȳ, 1] of pixel uv (undistorted, math.md §4.1).
  Eigen::Vector3d Unproject(const Eigen::Vector2d& uv, bool* converged = nullptr) const;

  /// True when uv lies on the sensor shrunk by border_px: pixel centres are at integers, so the
  /// sensor spans [-0.5, width - 0.5) × [-0.5, height - 0.5).
  bool InImage(const Eigen::Vector2d& uv, double border_px = 0.0) const;

  const CameraOptions& options() const { return options_; }
  DistortionModel distortion_model() const { return model_; }
  double fx() const { return options_.fx; }
  double fy() const { return options_.fy; }
  const Eigen::Matrix3d& R_CB() const { return R_CB_; }
  const Eigen::Vector3d& p_BC() const { return options_.p_BC; }
  /// Standard pinhole matrix K with K33 = 1 (math.md (4.1)).
  Eigen::Matrix3d K() const;

 private:
  CameraOptions options_;
  DistortionModel model_ = DistortionModel::kNone;
  Eigen::Matrix3d R_CB_ = Eigen::Matrix3d::Identity();
};

/// Jacobians of p_CF with respect to the filter's error state of the body pose (math.md §3.1:
/// p_NB,t = p_NB + δp, R_BN,t = Exp(δθ) R_BN) and to the feature position. math.md (4.3).
struct CameraPointJacobians {
  Eigen::Matrix3d J_pCF_dp;      ///< -R_CB R_BN
  Eigen::Matrix3d J_pCF_dtheta;  ///< -R_CB [R_BN (p_NF - p_NB)]_×  (p_BC does not enter)
  Eigen::Matrix3d J_pCF_pNF;     ///< R_CB R_BN
};

/// Feature in the camera frame from the body pose: p_CF = R_CB (R_BN (p_NF - p_NB) - p_BC),
/// math.md (1.3).
Eigen::Vector3d CameraFramePoint(const Eigen::Matrix3d& R_CB, const Eigen::Vector3d& p_BC,
                                 const Eigen::Matrix3d& R_BN, const Eigen::Vector3d& p_NB,
                                 const Eigen::Vector3d& p_NF, CameraPointJacobians* J = nullptr);

/// Same, with the camera's extrinsics.
Eigen::Vector3d CameraFramePoint(const Camera& camera, const Eigen::Matrix3d& R_BN,
                                 const Eigen::Vector3d& p_NB, const Eigen::Vector3d& p_NF,
                                 CameraPointJacobians* J = nullptr);

/// Camera centre in N, r_c = p_NB + R_BN^T p_BC, and attitude R_CN = R_CB R_BN (math.md §1.3).
Eigen::Vector3d CameraCentre(const Camera& camera, const Eigen::Matrix3d& R_BN,
                             const Eigen::Vector3d& p_NB);
Eigen::Matrix3d CameraAttitude(const Camera& camera, const Eigen::Matrix3d& R_BN);

}  // namespace vigil
