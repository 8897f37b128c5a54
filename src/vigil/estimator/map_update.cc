#include "vigil/estimator/map_update.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "vigil/core/chi2.h"
#include "vigil/core/so3.h"
#include "vigil/estimator/estimator.h"

namespace vigil {
namespace {

using Eigen::Matrix2d;
using Eigen::Matrix3d;
using Eigen::MatrixXd;
using Eigen::Vector2d;
using Eigen::Vector3d;
using Eigen::VectorXd;
using I = ErrorIndex;

constexpr double kMinDownCosine = 0.05;    // the line of sight at least ~3° below the horizon
constexpr double kMaxGroundSlope = 11.43;  // tan 85°

UpdateReport Rejected(TimeNs t_ns, std::string reason) {
  UpdateReport rep;
  rep.t_ns = t_ns;
  rep.kind = MeasurementKind::kMapPosition;
  rep.dof = 2;
  rep.nis = std::numeric_limits<double>::quiet_NaN();
  rep.accepted = false;
  rep.reason = std::move(reason);
  return rep;
}

}  // namespace

std::optional<MapFixPrediction> PredictMapFix(const NominalState& x, const MapFix& fix) {
  const Matrix3d R_NB = x.q_BN.toRotationMatrix().transpose();
  const Vector3d c = x.p_NB + R_NB * fix.p_BC;
  const Vector3d d = R_NB * fix.ray_B;
  // The ground's tangent plane at the fix: nᵀ(p − ground_N) = 0, n = (∂h/∂x, ∂h/∂y, 1).
  const Vector3d n(fix.ground_slope.x(), fix.ground_slope.y(), 1.0);
  const double nd = n.dot(d);
  if (!(d.z() > kMinDownCosine * d.norm())) return std::nullopt;
  if (!(nd > kMinDownCosine * n.norm() * d.norm())) return std::nullopt;  // grazing the slope
  const double s = n.dot(fix.ground_N - c) / nd;
  if (!(s > 0.0)) return std::nullopt;  // the ground is not below the camera
  MapFixPrediction out;
  out.range_scale = s;
  out.g_xy = (c + s * d).head<2>();
  const Matrix3d M = Matrix3d::Identity() - d * n.transpose() / nd;  // ∂g/∂c; ∂g/∂d = s M
  const Eigen::Matrix<double, 2, 3> M_xy = M.topRows<2>();
  out.H_p = M_xy;
  out.H_theta = M_xy * (R_NB * Skew(fix.p_BC) + s * R_NB * Skew(fix.ray_B));
  out.dg_dz_ground = d.head<2>() / nd;
  return out;
}

std::string ValidateMapFix(const MapFix& fix) {
  if (!fix.ray_B.allFinite() || !fix.p_BC.allFinite() || !fix.ground_N.allFinite()) {
    return "non-finite line of sight, camera offset or ground point";
  }
  if (fix.ray_B.norm() <= 0.0) return "zero line of sight";
  if (!fix.ground_slope.allFinite() || fix.ground_slope.norm() > kMaxGroundSlope) {
    return "ground slope not finite or steeper than 85°";
  }
  if (!fix.R_xy.allFinite() ||
      std::abs(fix.R_xy(0, 1) - fix.R_xy(1, 0)) >
          1e-9 * std::max(1.0, fix.R_xy.diagonal().cwiseAbs().maxCoeff())) {
    return "covariance not finite and symmetric";
  }
  if (!(fix.R_xy(0, 0) > 0.0) || !(fix.R_xy.determinant() > 0.0)) {
    return "covariance not positive definite";
  }
  if (!std::isfinite(fix.ground_height_sigma_m) || fix.ground_height_sigma_m < 0.0) {
    return "ground height σ negative or not finite";
  }
  if (!std::isfinite(fix.georeference_sigma_m) || fix.georeference_sigma_m < 0.0 ||
      !(fix.georeference_correlation_m > 0.0) || !std::isfinite(fix.georeference_correlation_m)) {
    return "georeferencing σ negative or correlation length not positive";
  }
  return "";
}

UpdateReport UpdateMapFix(Estimator& est, const MapFix& fix) {
  if (const std::string why = ValidateMapFix(fix); !why.empty()) return Rejected(fix.t_ns, why);
  if (fix.t_ns < est.state().t_ns) return Rejected(fix.t_ns, "older than the filter state");
  est.PropagateTo(fix.t_ns);
  const std::optional<MapFixPrediction> pred = PredictMapFix(est.state(), fix);
  if (!pred) return Rejected(fix.t_ns, "line of sight does not meet the ground below the camera");
  const double sb = fix.georeference_sigma_m;
  if (sb > 0.0) {
    // The error is correlated over distance: its correlation time follows the speed, set at
    // every fix (a first fix at take-off must not make it persist for the whole flight).
    const double speed = std::max(est.state().v_N().norm(), 1.0);
    const double tau = fix.georeference_correlation_m / speed;
    const double walk = sb * std::sqrt(2.0 / tau);
    if (est.AuxIndex(AuxKind::kMapBias) < 0) {
      est.AddIndependentAux(AuxKind::kMapBias, VectorXd::Zero(2), Matrix2d::Identity() * sb * sb,
                            walk, tau);
    } else {
      est.SetAuxProcess(AuxKind::kMapBias, walk, tau);
    }
  }
  const int ib = est.AuxIndex(AuxKind::kMapBias);
  VectorXd r = fix.ground_N.head<2>() - pred->g_xy;
  if (ib >= 0) r -= *est.Aux(AuxKind::kMapBias);
  const double sh = fix.ground_height_sigma_m;
  const Matrix2d R = fix.R_xy + sh * sh * pred->dg_dz_ground * pred->dg_dz_ground.transpose();
  MatrixXd H_c(2, ib >= 0 ? 8 : 6);
  H_c.leftCols<6>() << pred->H_p, pred->H_theta;
  std::vector<int> cols = {I::kP, I::kP + 1, I::kP + 2, I::kTheta, I::kTheta + 1, I::kTheta + 2};
  if (ib >= 0) {
    H_c.rightCols<2>() = Matrix2d::Identity();
    cols.push_back(ib);
    cols.push_back(ib + 1);
  }
  const double p = est.options().map.gate_probability;
  const double gate = p >= 1.0 ? std::numeric_limits<double>::infinity() : ChiSquareQuantile(p, 2);
  return est.Update(H_c, cols, r, MatrixXd(R), gate, MeasurementKind::kMapPosition);
}

}  // namespace vigil
