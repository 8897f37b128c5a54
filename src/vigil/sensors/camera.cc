#include "vigil/sensors/camera.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "vigil/core/error.h"
#include "vigil/core/projection.h"
#include "vigil/core/so3.h"
#include "vigil/core/units.h"
#include "vigil/core/validate.h"

namespace vigil {
namespace {

constexpr int kMaxUndistortIterations = 50;
constexpr double kUndistortTolerance = 1e-13;  // |D(xn) - xd|, normalised units

void RequireZero(double value, const std::string& where, const char* field,
                 const std::string& model) {
  if (value != 0.0) {
    throw InputError(FieldName(where, field) + ": not used by distortion model '" + model +
                     "', must be 0");
  }
}

}  // namespace

std::optional<DistortionModel> ParseDistortionModel(const std::string& name) {
  if (name == "none") return DistortionModel::kNone;
  if (name == "radial-tangential" || name == "radtan") return DistortionModel::kRadialTangential;
  if (name == "equidistant" || name == "fisheye") return DistortionModel::kEquidistant;
  return std::nullopt;
}

void CameraOptions::Validate(const std::string& where) const {
  RequireInRange(width, 1, 100000, where, "width");
  RequireInRange(height, 1, 100000, where, "height");
  RequirePositive(fx, where, "fx");
  RequirePositive(fy, where, "fy");
  RequireFinite(cx, where, "cx");
  RequireFinite(cy, where, "cy");
  RequireFinite(k1, where, "k1");
  RequireFinite(k2, where, "k2");
  RequireFinite(k3, where, "k3");
  RequireFinite(k4, where, "k4");
  RequireFinite(p1, where, "p1");
  RequireFinite(p2, where, "p2");
  RequireFinite(phi_CB, where, "phi_CB");
  RequireFinite(p_BC, where, "p_BC");
  const std::optional<DistortionModel> model = ParseDistortionModel(distortion);
  if (!model) {
    throw InputError(where + ".distortion: unknown model '" + distortion +
                     "' (none | radial-tangential | equidistant)");
  }
  switch (*model) {
    case DistortionModel::kNone:
      RequireZero(k1, where, "k1", distortion);
      RequireZero(k2, where, "k2", distortion);
      RequireZero(k3, where, "k3", distortion);
      RequireZero(k4, where, "k4", distortion);
      RequireZero(p1, where, "p1", distortion);
      RequireZero(p2, where, "p2", distortion);
      break;
    case DistortionModel::kRadialTangential:
      RequireZero(k4, where, "k4", distortion);
      break;
    case DistortionModel::kEquidistant:
      RequireZero(p1, where, "p1", distortion);
      RequireZero(p2, where, "p2", distortion);
      break;
  }
}

Camera::Camera(const CameraOptions& options) : options_(options) {
  options_.Validate("camera");
  model_ = *ParseDistortionModel(options_.distortion);
  R_CB_ = Exp(options_.phi_CB);
}

Eigen::Matrix3d Camera::K() const {
  Eigen::Matrix3d K;
  K << options_.fx, 0.0, options_.cx, 0.0, options_.fy, options_.cy, 0.0, 0.0, 1.0;
  return K;
}

Eigen::Vector2d Camera::Distort(const Eigen::Vector2d& xn, Eigen::Matrix2d* J) const {
  const CameraOptions& o = options_;
  const double x = xn.x();
  const double y = xn.y();
  switch (model_) {
    case DistortionModel::kNone:
      if (J) J->setIdentity();
      return xn;
    case DistortionModel::kRadialTangential: {
      const double r2 = x * x + y * y;
      const double radial = 1.0 + r2 * (o.k1 + r2 * (o.k2 + r2 * o.k3));
      Eigen::Vector2d xd(x * radial + 2.0 * o.p1 * x * y + o.p2 * (r2 + 2.0 * x * x),
                         y * radial + o.p1 * (r2 + 2.0 * y * y) + 2.0 * o.p2 * x * y);
      if (J) {
        const double d_radial_d_r2 = o.k1 + r2 * (2.0 * o.k2 + 3.0 * o.k3 * r2);
        const double off = 2.0 * x * y * d_radial_d_r2 + 2.0 * o.p1 * x + 2.0 * o.p2 * y;
        (*J)(0, 0) = radial + 2.0 * x * x * d_radial_d_r2 + 2.0 * o.p1 * y + 6.0 * o.p2 * x;
        (*J)(0, 1) = off;
        (*J)(1, 0) = off;
        (*J)(1, 1) = radial + 2.0 * y * y * d_radial_d_r2 + 6.0 * o.p1 * y + 2.0 * o.p2 * x;
      }
      return xd;
    }
    case DistortionModel::kEquidistant: {
      // θ_d = θ (1 + k1 θ² + k2 θ⁴ + k3 θ⁶ + k4 θ⁸), θ = atan r, xd = (θ_d / r) xn.
      const double r = xn.norm();
      if (r < 1e-8) {
        // Series at r = 0: s = θ_d / r = 1 + (k1 - 1/3) r² + O(r⁴); (ds/dr)/r → 2 (k1 - 1/3).
        const double c = o.k1 - 1.0 / 3.0;
        const double s = 1.0 + c * r * r;
        if (J) *J = s * Eigen::Matrix2d::Identity() + 2.0 * c * xn * xn.transpose();
        return s * xn;
      }
      const double theta = std::atan(r);
      const double t2 = theta * theta;
      const double theta_d = theta * (1.0 + t2 * (o.k1 + t2 * (o.k2 + t2 * (o.k3 + t2 * o.k4))));
      const double s = theta_d / r;
      if (J) {
        const double d_thetad_d_theta =
            1.0 + t2 * (3.0 * o.k1 + t2 * (5.0 * o.k2 + t2 * (7.0 * o.k3 + t2 * 9.0 * o.k4)));
        const double d_theta_d_r = 1.0 / (1.0 + r * r);
        const double ds_dr = (d_thetad_d_theta * d_theta_d_r * r - theta_d) / (r * r);
        *J = s * Eigen::Matrix2d::Identity() + (ds_dr / r) * xn * xn.transpose();
      }
      return s * xn;
    }
  }
  VIGIL_CHECK(false, "unknown distortion model");
  return xn;
}

Eigen::Vector2d Camera::Undistort(const Eigen::Vector2d& xd, bool* converged) const {
  if (converged) *converged = true;
  if (model_ == DistortionModel::kNone) return xd;
  if (!xd.allFinite()) {
    if (converged) *converged = false;
    return xd;
  }
  if (model_ == DistortionModel::kEquidistant) {
    const CameraOptions& o = options_;
    const double theta_d = xd.norm();
    if (theta_d < 1e-15) return xd;
    // Newton on f(θ) = θ (1 + k1 θ² + …) - θ_d, kept in [0, π/2) where r = tan θ exists.
    double theta = std::min(theta_d, 1.5);
    double f = 0.0;
    bool ok = false;
    for (int it = 0; it < kMaxUndistortIterations; ++it) {
      const double t2 = theta * theta;
      f = theta * (1.0 + t2 * (o.k1 + t2 * (o.k2 + t2 * (o.k3 + t2 * o.k4)))) - theta_d;
      if (std::abs(f) < kUndistortTolerance) {
        ok = true;
        break;
      }
      const double df =
          1.0 + t2 * (3.0 * o.k1 + t2 * (5.0 * o.k2 + t2 * (7.0 * o.k3 + t2 * 9.0 * o.k4)));
      if (!(std::abs(df) > 1e-300)) break;
      theta = std::clamp(theta - f / df, 0.0, 0.5 * kPi - 1e-9);
    }
    if (converged) *converged = ok;
    return xd * (std::tan(theta) / theta_d);
  }
  // Radial-tangential: 2-D Newton with step halving; keeps the best iterate.
  Eigen::Vector2d xn = xd;
  Eigen::Matrix2d J;
  Eigen::Vector2d e = Distort(xn, &J) - xd;
  double cost = e.norm();
  for (int it = 0; it < kMaxUndistortIterations && cost >= kUndistortTolerance; ++it) {
    const double det = J.determinant();
    if (!(std::abs(det) > 1e-12)) break;
    const Eigen::Vector2d step = J.inverse() * e;
    double alpha = 1.0;
    bool improved = false;
    for (int half = 0; half < 30; ++half, alpha *= 0.5) {
      const Eigen::Vector2d trial = xn - alpha * step;
      Eigen::Matrix2d J_trial;
      const Eigen::Vector2d e_trial = Distort(trial, &J_trial) - xd;
      if (e_trial.norm() < cost) {
        xn = trial;
        J = J_trial;
        e = e_trial;
        cost = e_trial.norm();
        improved = true;
        break;
      }
    }
    if (!improved) break;
  }
  if (converged) *converged = cost < kUndistortTolerance;
  return xn;
}

std::optional<Eigen::Vector2d> Camera::Project(const Eigen::Vector3d& p_C,
                                               Eigen::Matrix<double, 2, 3>* J_uv_pC) const {
  const double z = p_C.z();
  if (!(z > kMinDepth) || !p_C.allFinite()) return std::nullopt;
  const Eigen::Vector2d xn(p_C.x() / z, p_C.y() / z);
  Eigen::Matrix2d J_xd_xn;
  const Eigen::Vector2d xd = Distort(xn, J_uv_pC ? &J_xd_xn : nullptr);
  const Eigen::Vector2d uv(options_.fx * xd.x() + options_.cx, options_.fy * xd.y() + options_.cy);
  if (J_uv_pC) {
    const Eigen::Matrix<double, 2, 3> J_xn_pC = NormalisedProjectionJacobian(p_C);
    const Eigen::Matrix2d F = Eigen::Vector2d(options_.fx, options_.fy).asDiagonal();
    *J_uv_pC = F * J_xd_xn * J_xn_pC;
  }
  return uv;
}

Eigen::Vector3d Camera::Unproject(const Eigen::Vector2d& uv, bool* converged) const {
  const Eigen::Vector2d xd((uv.x() - options_.cx) / options_.fx,
                           (uv.y() - options_.cy) / options_.fy);
  const Eigen::Vector2d xn = Undistort(xd, converged);
  return Eigen::Vector3d(xn.x(), xn.y(), 1.0);
}

bool Camera::InImage(const Eigen::Vector2d& uv, double border_px) const {
  return uv.x() >= -0.5 + border_px && uv.x() < options_.width - 0.5 - border_px &&
         uv.y() >= -0.5 + border_px && uv.y() < options_.height - 0.5 - border_px;
}

Eigen::Vector3d CameraFramePoint(const Eigen::Matrix3d& R_CB, const Eigen::Vector3d& p_BC,
                                 const Eigen::Matrix3d& R_BN, const Eigen::Vector3d& p_NB,
                                 const Eigen::Vector3d& p_NF, CameraPointJacobians* J) {
  const Eigen::Vector3d w_B = R_BN * (p_NF - p_NB);  // math.md (4.2): w = R (p_NF - p)
  if (J) {
    const Eigen::Matrix3d R_CN = R_CB * R_BN;
    J->J_pCF_dp = -R_CN;                  // math.md (4.3)
    J->J_pCF_dtheta = -R_CB * Skew(w_B);  // Exp(δθ) w ≈ w + δθ × w = w - [w]_× δθ
    J->J_pCF_pNF = R_CN;
  }
  return R_CB * (w_B - p_BC);  // math.md (1.3)
}

Eigen::Vector3d CameraFramePoint(const Camera& camera, const Eigen::Matrix3d& R_BN,
                                 const Eigen::Vector3d& p_NB, const Eigen::Vector3d& p_NF,
                                 CameraPointJacobians* J) {
  return CameraFramePoint(camera.R_CB(), camera.p_BC(), R_BN, p_NB, p_NF, J);
}

Eigen::Vector3d CameraCentre(const Camera& camera, const Eigen::Matrix3d& R_BN,
                             const Eigen::Vector3d& p_NB) {
  return p_NB + R_BN.transpose() * camera.p_BC();
}

Eigen::Matrix3d CameraAttitude(const Camera& camera, const Eigen::Matrix3d& R_BN) {
  return camera.R_CB() * R_BN;
}

}  // namespace vigil
