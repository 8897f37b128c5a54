#include "vigil/geodesy/geodetic.h"

#include <Eigen/Eigenvalues>
#include <GeographicLib/LocalCartesian.hpp>
#include <GeographicLib/NormalGravity.hpp>
#include <cmath>
#include <sstream>
#include <vector>

#include "vigil/core/error.h"

namespace vigil {
namespace {

std::string Text(double x) {
  std::ostringstream s;
  s.precision(12);
  s << x;
  return s.str();
}

/// N (NED) components from ENU ones, for vectors and for the rows/columns of a rotation.
const Eigen::Matrix3d& NedFromEnu() {
  static const Eigen::Matrix3d S = (Eigen::Matrix3d() << 0, 1, 0, 1, 0, 0, 0, 0, -1).finished();
  return S;
}

std::string CovarianceProblem(const Eigen::Matrix3d& R, const char* name) {
  if (!R.allFinite()) return std::string(name) + " is not finite (NaN or infinite accuracy)";
  if ((R - R.transpose()).cwiseAbs().maxCoeff() > 1e-9 * (1.0 + R.cwiseAbs().maxCoeff())) {
    return std::string(name) + " is not symmetric";
  }
  const Eigen::Vector3d eig = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(R).eigenvalues();
  if (!(eig.minCoeff() > 0.0)) {
    return std::string(name) + " is not positive definite (smallest eigenvalue " +
           Text(eig.minCoeff()) + "; a zero or negative accuracy)";
  }
  return "";
}

}  // namespace

struct LocalFrame::Impl {
  GeographicLib::LocalCartesian enu;
};

GeodeticFix MakeGeodeticFix(TimeNs t_ns, const GeodeticPoint& position, double sigma_h_m,
                            double sigma_v_m, const std::optional<Eigen::Vector3d>& v_NED,
                            double sigma_vel_mps) {
  GeodeticFix fix;
  fix.t_ns = t_ns;
  fix.position = position;
  // Signed squares keep a negative accuracy visible to ValidateGeodeticFix.
  auto var = [](double s) { return std::copysign(s * s, s); };
  fix.R_p_NED = Eigen::Vector3d(var(sigma_h_m), var(sigma_h_m), var(sigma_v_m)).asDiagonal();
  fix.v_NED = v_NED;
  if (v_NED) fix.R_v_NED = Eigen::Matrix3d::Identity() * var(sigma_vel_mps);
  return fix;
}

std::string ValidateGeodeticPoint(const GeodeticPoint& p) {
  if (!std::isfinite(p.lat_deg) || p.lat_deg < -90.0 || p.lat_deg > 90.0) {
    return "latitude " + Text(p.lat_deg) + " deg is outside [-90, 90]";
  }
  if (!std::isfinite(p.lon_deg) || p.lon_deg < -180.0 || p.lon_deg > 180.0) {
    return "longitude " + Text(p.lon_deg) + " deg is outside [-180, 180]";
  }
  if (!std::isfinite(p.h_m) || p.h_m < kMinGeodeticHeightM || p.h_m > kMaxGeodeticHeightM) {
    return "height " + Text(p.h_m) + " m is outside [" + Text(kMinGeodeticHeightM) + ", " +
           Text(kMaxGeodeticHeightM) + "] (WGS-84 ellipsoidal)";
  }
  return "";
}

std::string ValidateGeodeticFix(const GeodeticFix& fix) {
  std::string why = ValidateGeodeticPoint(fix.position);
  if (!why.empty()) return why;
  why = CovarianceProblem(fix.R_p_NED, "position covariance");
  if (!why.empty()) return why;
  if (fix.v_NED) {
    if (!fix.v_NED->allFinite()) return "velocity is not finite";
    if (fix.v_NED->norm() > kMaxGpsSpeedMps) {
      return "speed " + Text(fix.v_NED->norm()) + " m/s is above " + Text(kMaxGpsSpeedMps);
    }
    why = CovarianceProblem(fix.R_v_NED, "velocity covariance");
    if (!why.empty()) return why;
  }
  return "";
}

void RequireValidGeodeticFix(const GeodeticFix& fix, const std::string& where) {
  const std::string why = ValidateGeodeticFix(fix);
  if (!why.empty()) throw InputError(where + ": " + why);
}

LocalFrame::LocalFrame(const GeodeticPoint& origin) : origin_(origin) {
  const std::string why = ValidateGeodeticPoint(origin);
  if (!why.empty()) throw InputError("geodetic origin: " + why);
  impl_ = std::make_unique<Impl>(
      Impl{GeographicLib::LocalCartesian(origin.lat_deg, origin.lon_deg, origin.h_m)});
}

LocalFrame::~LocalFrame() = default;
LocalFrame::LocalFrame(const LocalFrame& other)
    : origin_(other.origin_), impl_(std::make_unique<Impl>(*other.impl_)) {}
LocalFrame& LocalFrame::operator=(const LocalFrame& other) {
  if (this != &other) {
    origin_ = other.origin_;
    impl_ = std::make_unique<Impl>(*other.impl_);
  }
  return *this;
}

Eigen::Vector3d LocalFrame::ToNed(const GeodeticPoint& p) const {
  double e = 0.0, n = 0.0, u = 0.0;
  impl_->enu.Forward(p.lat_deg, p.lon_deg, p.h_m, e, n, u);
  return {n, e, -u};
}

GeodeticPoint LocalFrame::ToGeodetic(const Eigen::Vector3d& p_N) const {
  GeodeticPoint p;
  impl_->enu.Reverse(p_N.y(), p_N.x(), -p_N.z(), p.lat_deg, p.lon_deg, p.h_m);
  return p;
}

Eigen::Matrix3d LocalFrame::R_NL(const GeodeticPoint& p) const {
  double e = 0.0, n = 0.0, u = 0.0;
  std::vector<double> m(9);
  impl_->enu.Forward(p.lat_deg, p.lon_deg, p.h_m, e, n, u, m);
  // m (row-major) maps ENU at the point to ENU at the origin; conjugate by the ENU/NED swap.
  const Eigen::Matrix3d M_enu =
      Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(m.data());
  return NedFromEnu() * M_enu * NedFromEnu();
}

GpsFix LocalFrame::ToLocal(const GeodeticFix& fix) const {
  RequireValidGeodeticFix(fix, "GPS fix at t_ns " + std::to_string(fix.t_ns));
  const Eigen::Matrix3d R = R_NL(fix.position);
  GpsFix out;
  out.t_ns = fix.t_ns;
  out.p_N = ToNed(fix.position);
  out.R_p = R * fix.R_p_NED * R.transpose();
  if (fix.v_NED) {
    out.v_N = R * *fix.v_NED;
    out.R_v = R * fix.R_v_NED * R.transpose();
  }
  return out;
}

GeodeticFix LocalFrame::ToGeodetic(const GpsFix& fix) const {
  GeodeticFix out;
  out.t_ns = fix.t_ns;
  out.position = ToGeodetic(fix.p_N);
  const Eigen::Matrix3d R = R_NL(out.position);
  out.R_p_NED = R.transpose() * fix.R_p * R;
  if (fix.v_N) {
    out.v_NED = R.transpose() * *fix.v_N;
    out.R_v_NED = R.transpose() * fix.R_v * R;
  }
  return out;
}

GeodeticEstimate LocalFrame::ToGeodetic(const EstimateSample& e) const {
  GeodeticEstimate out;
  out.t_ns = e.t_ns;
  out.position = ToGeodetic(e.p_NB);
  const Eigen::Matrix3d R = R_NL(out.position);
  out.P_p_NED = R.transpose() * e.P_p * R;
  out.v_NED = R.transpose() * e.v_N;
  out.P_v_NED = R.transpose() * e.P_v_N * R;
  return out;
}

double NormalGravityMagnitude(const GeodeticPoint& p) {
  double gy = 0.0, gz = 0.0;
  GeographicLib::NormalGravity::WGS84().Gravity(p.lat_deg, p.h_m, gy, gz);
  return std::hypot(gy, gz);
}

}  // namespace vigil
