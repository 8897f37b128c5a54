#include "vigil/estimator/update.h"

#include <Eigen/Cholesky>
#include <limits>

#include "vigil/core/error.h"

namespace vigil {

const char* ToString(MeasurementKind kind) {
  switch (kind) {
    case MeasurementKind::kGpsPosition:
      return "gps_position";
    case MeasurementKind::kGpsVelocity:
      return "gps_velocity";
    case MeasurementKind::kCamera:
      return "camera";
  }
  return "unknown";
}

UpdateSolution EkfUpdate(Eigen::Ref<Eigen::MatrixXd> P, const Eigen::MatrixXd& H,
                         const Eigen::VectorXd& r, const Eigen::MatrixXd& R, double gate,
                         TimeNs t_ns, MeasurementKind kind) {
  VIGIL_CHECK(H.cols() == P.rows() && H.rows() == r.size() && R.rows() == r.size() &&
                  R.cols() == r.size(),
              "EkfUpdate: inconsistent dimensions");
  UpdateSolution out;
  UpdateReport& rep = out.report;
  rep.t_ns = t_ns;
  rep.kind = kind;
  rep.innovation = r;
  rep.dof = static_cast<int>(r.size());
  rep.gate = gate;

  const Eigen::MatrixXd PHt = P * H.transpose();  // n × m
  Eigen::MatrixXd S = H * PHt + R;
  S = 0.5 * (S + S.transpose());
  rep.S = S;
  const Eigen::LLT<Eigen::MatrixXd> llt(S);
  if (llt.info() != Eigen::Success || !r.allFinite() || !S.allFinite()) {
    rep.nis = std::numeric_limits<double>::quiet_NaN();
    rep.accepted = false;
    rep.reason = "innovation covariance not positive definite";
    return out;
  }
  rep.nis = r.dot(llt.solve(r));
  if (!(rep.nis <= gate)) {
    rep.accepted = false;
    rep.reason = "gate";
    return out;
  }
  // K = P Hᵀ S⁻¹  ⇔  S Kᵀ = H P.
  const Eigen::MatrixXd K = llt.solve(PHt.transpose()).transpose();  // n × m
  out.dx = K * r;
  const Eigen::MatrixXd KHP = K * PHt.transpose();  // n × n
  P -= KHP + KHP.transpose();
  P += K * S * K.transpose();
  P = 0.5 * (P + P.transpose()).eval();
  rep.accepted = true;
  return out;
}

}  // namespace vigil
