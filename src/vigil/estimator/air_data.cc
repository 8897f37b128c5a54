#include "vigil/estimator/air_data.h"

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "vigil/core/chi2.h"
#include "vigil/core/error.h"
#include "vigil/core/ned_axes.h"
#include "vigil/core/so3.h"
#include "vigil/core/units.h"
#include "vigil/estimator/estimator.h"

namespace vigil {

using Eigen::Matrix3d;
using Eigen::MatrixXd;
using Eigen::Vector2d;
using Eigen::Vector3d;
using Eigen::VectorXd;
using I = ErrorIndex;

Vector3d UpDirection(const Vector3d& g_N) { return -g_N.normalized(); }

double AirDensityRatio(double pressure_altitude_m) {
  // ISA troposphere: T = T₀ − L h, ρ/ρ₀ = (T/T₀)^(g M / (R L) − 1).
  constexpr double kT0 = 288.15, kLapse = 0.0065, kExponent = 4.255876;
  const double t = std::max(1.0 - kLapse * pressure_altitude_m / kT0, 0.2);
  return std::pow(t, kExponent);
}

double PredictBaro(const Vector3d& up, const Vector3d& p_NB, double offset_m, double scale,
                   double ref_height_m) {
  const double h = up.dot(p_NB);
  return h + scale * (h - ref_height_m) + offset_m;
}

AirspeedPrediction PredictAirspeed(const NominalState& x, const Vector2d& wind_xy,
                                   VelocityErrorFrame frame) {
  AirspeedPrediction out;
  const Matrix3d R_NB = x.R_BN().transpose();
  const Vector3d a = R_NB * x.v_B - Vector3d(wind_xy.x(), wind_xy.y(), 0.0);
  out.tas_mps = a.norm();
  if (out.tas_mps <= 0.0) return out;
  const Eigen::RowVector3d u = (a / out.tas_mps).transpose();
  if (frame == VelocityErrorFrame::kWorld) {
    out.H_v = u;
  } else {
    // δv_N = Rᵀ[v_b]_× δθ + Rᵀ δv_b (math.md §3.4).
    out.H_theta = u * R_NB * Skew(x.v_B);
    out.H_v = u * R_NB;
  }
  out.H_w = -u.head<2>();
  return out;
}

SideslipPrediction PredictSideslip(const NominalState& x, const Vector2d& wind_xy,
                                   VelocityErrorFrame frame) {
  SideslipPrediction out;
  const Matrix3d R_BN = x.R_BN();
  const Vector3d w_N(wind_xy.x(), wind_xy.y(), 0.0);
  const Vector3d a_B = x.v_B - R_BN * w_N;
  out.air_speed_mps = a_B.norm();
  if (out.air_speed_mps <= 0.0) return out;
  out.sin_beta = a_B.y() / out.air_speed_mps;
  // ∂s/∂a_B = (e_y − s a_B/|a|)ᵀ / |a|
  const Eigen::RowVector3d g =
      (Vector3d::UnitY() - out.sin_beta * a_B / out.air_speed_mps).transpose() / out.air_speed_mps;
  if (frame == VelocityErrorFrame::kWorld) {
    // a_B = R_BN (v_N − w): δa_B = −[a_B]_× δθ + R_BN δv_N.
    out.H_theta = -g * Skew(a_B);
    out.H_v = g * R_BN;
  } else {
    // a_B = v_B − R_BN w: δa_B = δv_B + [R_BN w]_× δθ.
    out.H_theta = g * Skew(R_BN * w_N);
    out.H_v = g;
  }
  out.H_w = -(g * R_BN).head<2>();
  return out;
}

MagPrediction PredictMag(const NominalState& x, const Vector3d& m_N, const Vector3d& b_B) {
  MagPrediction out;
  const Matrix3d R = x.R_BN();
  const Vector3d Rm = R * m_N;
  out.m_B = Rm + b_B;
  out.H_theta = -Skew(Rm);
  out.H_field = R;
  return out;
}

namespace {

double WrapPi(double a) { return std::atan2(std::sin(a), std::cos(a)); }

UpdateReport Rejected(TimeNs t_ns, MeasurementKind kind, int dof, std::string reason) {
  UpdateReport rep;
  rep.t_ns = t_ns;
  rep.kind = kind;
  rep.dof = dof;
  rep.nis = std::numeric_limits<double>::quiet_NaN();
  rep.accepted = false;
  rep.reason = std::move(reason);
  return rep;
}

/// A state that entered from its own measurement: accepted, no innovation (dof 0).
UpdateReport Initialised(TimeNs t_ns, MeasurementKind kind) {
  UpdateReport rep;
  rep.t_ns = t_ns;
  rep.kind = kind;
  rep.dof = 0;
  rep.nis = 0.0;
  rep.gate = std::numeric_limits<double>::infinity();
  rep.accepted = true;
  rep.reason = "";
  return rep;
}

double Gate(double probability, int dof) {
  return probability >= 1.0 ? std::numeric_limits<double>::infinity()
                            : ChiSquareQuantile(probability, dof);
}

bool GravityAlongZ(const Vector3d& g_N) {
  return std::abs(g_N.x()) + std::abs(g_N.y()) <= 1e-9 * g_N.norm();
}

}  // namespace

DeclinationPrediction PredictDeclination(const Vector3d& m_N, const Vector3d& g_N) {
  const Matrix3d ned = NedAxesInWorld(g_N);
  const Vector3d north = ned.col(0), east = ned.col(1);
  const double a = m_N.dot(north), b = m_N.dot(east);
  DeclinationPrediction out;
  out.rad = std::atan2(b, a);
  const double h2 = a * a + b * b;
  if (h2 > 0.0) out.H_field = (a * east.transpose() - b * north.transpose()) / h2;
  return out;
}

UpdateReport Estimator::UpdateBaro(const BaroSample& baro) {
  constexpr MeasurementKind kKind = MeasurementKind::kBaro;
  const BaroUpdateOptions& o = options_.baro;
  if (baro.t_ns < x_.t_ns) return Rejected(baro.t_ns, kKind, 1, "older than the filter state");
  if (!std::isfinite(baro.pressure_altitude_m)) {
    return Rejected(baro.t_ns, kKind, 1, "non-finite pressure altitude");
  }
  if (baro.pressure_altitude_m < o.min_altitude_m || baro.pressure_altitude_m > o.max_altitude_m) {
    return Rejected(baro.t_ns, kKind, 1,
                    "pressure altitude " + std::to_string(baro.pressure_altitude_m) +
                        " m outside [baro.min_altitude_m, baro.max_altitude_m]");
  }
  PropagateTo(baro.t_ns);
  const Vector3d up = UpDirection(options_.g_N);
  const MatrixXd R = MatrixXd::Constant(1, 1, o.sigma_m * o.sigma_m);
  const int ib = AuxIndex(AuxKind::kBaroOffset);
  if (ib < 0) {
    // b_h = z − u·p − n: all of the first sample goes into the offset (AugmentLandmark's
    // delayed initialisation with H_f = 1).
    const int n = ErrorSize();
    MatrixXd H_x = MatrixXd::Zero(1, n);
    H_x.block<1, 3>(0, I::kP) = up.transpose();
    const MatrixXd P = Covariance();
    const MatrixXd HP = H_x * P;
    const MatrixXd P_bb = HP * H_x.transpose() + R;
    AddAux(AuxKind::kBaroOffset, VectorXd::Constant(1, baro.pressure_altitude_m - up.dot(x_.p_NB)),
           -HP, P_bb, o.offset_walk_m_per_sqrt_s);
    // The scale error of height changes is measured from here: at h_ref it contributes nothing.
    baro_ref_height_m_ = up.dot(x_.p_NB);
    if (o.scale_sigma0 > 0.0) {
      AddIndependentAux(AuxKind::kBaroScale, VectorXd::Zero(1),
                        MatrixXd::Constant(1, 1, o.scale_sigma0 * o.scale_sigma0),
                        o.scale_walk_per_sqrt_s);
    }
    return Initialised(baro.t_ns, kKind);
  }
  const double offset = (*Aux(AuxKind::kBaroOffset))(0);
  const int is = AuxIndex(AuxKind::kBaroScale);
  const double scale = is >= 0 ? (*Aux(AuxKind::kBaroScale))(0) : 0.0;
  VectorXd r(1);
  r(0) = baro.pressure_altitude_m - PredictBaro(up, x_.p_NB, offset, scale, baro_ref_height_m_);
  std::vector<int> cols = {I::kP, I::kP + 1, I::kP + 2, ib};
  MatrixXd H_c(1, is >= 0 ? 5 : 4);
  H_c.leftCols<4>() << (1.0 + scale) * up.transpose(), 1.0;
  if (is >= 0) {
    // The scale entered after the offset (above): the columns increase.
    VIGIL_CHECK(ib < is, "UpdateBaro: state order");
    H_c(0, 4) = up.dot(x_.p_NB) - baro_ref_height_m_;
    cols.push_back(is);
  }
  UpdateReport rep = Update(H_c, cols, r, R, Gate(o.gate_probability, 1), kKind);
  rep.t_ns = baro.t_ns;
  return rep;
}

UpdateReport Estimator::UpdateAirspeed(const AirspeedSample& airspeed, double pressure_altitude_m) {
  constexpr MeasurementKind kKind = MeasurementKind::kAirspeed;
  const AirspeedUpdateOptions& o = options_.airspeed;
  const TimeNs t = airspeed.t_ns;
  if (t < x_.t_ns) return Rejected(t, kKind, 1, "older than the filter state");
  if (!std::isfinite(airspeed.indicated_mps)) return Rejected(t, kKind, 1, "non-finite airspeed");
  if (airspeed.indicated_mps > o.max_mps) {
    return Rejected(
        t, kKind, 1,
        "airspeed " + std::to_string(airspeed.indicated_mps) + " m/s above airspeed.max_mps");
  }
  if (airspeed.indicated_mps < o.min_mps) {
    return Rejected(t, kKind, 1, "below the pitot's range (airspeed.min_mps)");
  }
  if (!GravityAlongZ(options_.g_N)) {
    return Rejected(t, kKind, 1, "the wind states need gravity along z_N");
  }
  PropagateTo(t);
  const double ratio =
      std::isfinite(pressure_altitude_m) ? AirDensityRatio(pressure_altitude_m) : 1.0;
  const double tas = airspeed.indicated_mps / std::sqrt(ratio);
  if (AuxIndex(AuxKind::kWind) < 0) {
    const double s0 = o.wind_sigma0_mps;
    AddAux(AuxKind::kWind, VectorXd::Zero(2), MatrixXd::Zero(2, ErrorSize()),
           Eigen::Matrix2d::Identity() * s0 * s0, o.wind_walk_mps_per_sqrt_s);
  }
  if (o.gust_sigma_mps > 0.0 && AuxIndex(AuxKind::kGust) < 0) {
    // Stationary start: g ~ N(0, σ_g²), driving density σ_g·√(2/τ).
    const double sg = o.gust_sigma_mps;
    AddIndependentAux(AuxKind::kGust, VectorXd::Zero(2), Eigen::Matrix2d::Identity() * sg * sg,
                      sg * std::sqrt(2.0 / o.gust_tau_s), o.gust_tau_s);
  }
  const int iw = AuxIndex(AuxKind::kWind), ig = AuxIndex(AuxKind::kGust);
  // The air moves at w + g; both enter the prediction alike (H_g = H_w).
  Vector2d air = *Aux(AuxKind::kWind);
  if (ig >= 0) air += *Aux(AuxKind::kGust);
  const AirspeedPrediction pred = PredictAirspeed(x_, air, options_.velocity_error_frame());
  if (pred.tas_mps < 1.0) {
    return Rejected(t, kKind, 1, "the estimated air-relative speed is near zero");
  }
  VectorXd r(1);
  r(0) = tas - pred.tas_mps;
  std::vector<int> cols = {I::kTheta, I::kTheta + 1, I::kTheta + 2, I::kV, I::kV + 1, I::kV + 2,
                           iw,        iw + 1};
  MatrixXd H_c(1, ig >= 0 ? 10 : 8);
  H_c.leftCols<8>() << pred.H_theta, pred.H_v, pred.H_w;
  if (ig >= 0) {
    VIGIL_CHECK(iw < ig, "UpdateAirspeed: state order");  // the gust entered after the wind
    H_c.rightCols<2>() = pred.H_w;
    cols.push_back(ig);
    cols.push_back(ig + 1);
  }
  const MatrixXd R = MatrixXd::Constant(1, 1, o.sigma_mps * o.sigma_mps);
  UpdateReport rep = Update(H_c, cols, r, R, Gate(o.gate_probability, 1), kKind);
  rep.t_ns = t;
  return rep;
}

UpdateReport Estimator::UpdateSideslip(TimeNs t) {
  constexpr MeasurementKind kKind = MeasurementKind::kSideslip;
  const AirspeedUpdateOptions& o = options_.airspeed;
  if (t < x_.t_ns) return Rejected(t, kKind, 1, "older than the filter state");
  const int iw = AuxIndex(AuxKind::kWind);
  if (iw < 0) return Rejected(t, kKind, 1, "no wind state yet (no airspeed fused)");
  PropagateTo(t);
  const SideslipPrediction pred =
      PredictSideslip(x_, *Aux(AuxKind::kWind), options_.velocity_error_frame());
  if (pred.air_speed_mps < 1.0) {
    return Rejected(t, kKind, 1, "the estimated air-relative speed is near zero");
  }
  VectorXd r(1);
  r(0) = -pred.sin_beta;
  const std::vector<int> cols = {
      I::kTheta, I::kTheta + 1, I::kTheta + 2, I::kV, I::kV + 1, I::kV + 2, iw, iw + 1};
  MatrixXd H_c(1, 8);
  H_c << pred.H_theta, pred.H_v, pred.H_w;
  const double s = std::sin(o.sideslip_sigma_deg * kDegToRad);
  UpdateReport rep =
      Update(H_c, cols, r, MatrixXd::Constant(1, 1, s * s), Gate(o.gate_probability, 1), kKind);
  rep.t_ns = t;
  return rep;
}

std::vector<UpdateReport> Estimator::UpdateMag(const MagSample& mag) {
  constexpr MeasurementKind kKind = MeasurementKind::kMag;
  const MagUpdateOptions& o = options_.mag;
  const TimeNs t = mag.t_ns;
  if (t < x_.t_ns) return {Rejected(t, kKind, 3, "older than the filter state")};
  if (!mag.m_B.allFinite()) return {Rejected(t, kKind, 3, "non-finite magnetometer sample")};
  if (mag.m_B.norm() <= 0.0) return {Rejected(t, kKind, 3, "magnetometer sample of zero norm")};
  PropagateTo(t);
  const Matrix3d R_BN = x_.R_BN();
  if (AuxIndex(AuxKind::kMagField) < 0) {
    // The scale of the sensor's units: σ and priors are fractions of it.
    mag_norm_ = mag.m_B.norm();
    const double sb = o.bias_sigma0_relative * mag_norm_;
    if (AuxIndex(AuxKind::kMagBias) < 0) {
      AddAux(AuxKind::kMagBias, VectorXd::Zero(3), MatrixXd::Zero(3, ErrorSize()),
             Matrix3d::Identity() * sb * sb, o.bias_walk_relative_per_sqrt_s * mag_norm_);
    }
    // m_N from the sample (delayed initialisation, as AugmentLandmark): 0 = H_x δx + R δm + n
    // with H_x = [−[R m̂]_× on δθ, I on δb].
    const Vector3d b = *Aux(AuxKind::kMagBias);
    const Vector3d m_N = R_BN.transpose() * (mag.m_B - b);
    const int n = ErrorSize();
    MatrixXd H_x = MatrixXd::Zero(3, n);
    H_x.block<3, 3>(0, I::kTheta) = -Skew(R_BN * m_N);
    H_x.block<3, 3>(0, AuxIndex(AuxKind::kMagBias)) = Matrix3d::Identity();
    const double sm = o.sigma_relative * mag_norm_;
    const MatrixXd P = Covariance();
    const MatrixXd HP = H_x * P;
    const Matrix3d Hf_inv = R_BN.transpose();
    const MatrixXd P_ff =
        Hf_inv * (HP * H_x.transpose() + Matrix3d::Identity() * sm * sm) * Hf_inv.transpose();
    AddAux(AuxKind::kMagField, m_N, -Hf_inv * HP, P_ff,
           o.field_walk_relative_per_sqrt_s * mag_norm_);
    std::vector<UpdateReport> reports = {Initialised(t, kKind)};
    if (std::isfinite(o.declination_deg)) {
      const DeclinationPrediction d = PredictDeclination(m_N, options_.g_N);
      VectorXd r(1);
      r(0) = WrapPi(o.declination_deg * kDegToRad - d.rad);
      const int im = AuxIndex(AuxKind::kMagField);
      const std::vector<int> cols = {im, im + 1, im + 2};
      const double sd = o.declination_sigma_deg * kDegToRad;
      UpdateReport rep =
          Update(MatrixXd(d.H_field), cols, r, MatrixXd::Constant(1, 1, sd * sd),
                 std::numeric_limits<double>::infinity(), MeasurementKind::kMagDeclination);
      rep.t_ns = t;
      reports.push_back(std::move(rep));
    }
    return reports;
  }
  const int im = AuxIndex(AuxKind::kMagField), ib = AuxIndex(AuxKind::kMagBias);
  const MagPrediction pred = PredictMag(x_, *Aux(AuxKind::kMagField), *Aux(AuxKind::kMagBias));
  const VectorXd r = mag.m_B - pred.m_B;
  // The hard-iron offset entered the state before the field (above): the columns increase.
  VIGIL_CHECK(ib < im, "UpdateMag: state order");
  MatrixXd H_c(3, 9);
  H_c << pred.H_theta, pred.H_bias, pred.H_field;
  const std::vector<int> cols = {I::kTheta, I::kTheta + 1, I::kTheta + 2, ib, ib + 1, ib + 2,
                                 im,        im + 1,        im + 2};
  const double sm = o.sigma_relative * mag_norm_;
  UpdateReport rep = Update(H_c, cols, r, MatrixXd(Matrix3d::Identity() * sm * sm),
                            Gate(o.gate_probability, 3), kKind);
  rep.t_ns = t;
  return {rep};
}

}  // namespace vigil
