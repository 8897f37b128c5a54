#include "vigil/estimator/update.h"

#include <Eigen/Cholesky>
#include <algorithm>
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
  const int kept = std::min<int>(static_cast<int>(r.size()), UpdateReport::kKeptRows);
  rep.innovation = r.head(kept);
  rep.dof = static_cast<int>(r.size());
  rep.gate = gate;

  const Eigen::MatrixXd PHt = P * H.transpose();  // n × m
  Eigen::MatrixXd S = H * PHt + R;
  S = 0.5 * (S + S.transpose());
  rep.S = S.topLeftCorner(kept, kept);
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
  // K = P Hᵀ S⁻¹ and P ← (I - K H) P (I - K H)ᵀ + K R Kᵀ. For this K the Joseph form equals
  // P - K S Kᵀ = P - W Wᵀ with W = P Hᵀ L⁻ᵀ (S = L Lᵀ); computed that way it costs a third of
  // the expanded form and is symmetric by construction.
  const Eigen::MatrixXd W = llt.matrixL().solve(PHt.transpose()).transpose();  // n × m
  out.dx = W * llt.matrixL().solve(r);
  P.selfadjointView<Eigen::Lower>().rankUpdate(W, -1.0);
  P.triangularView<Eigen::StrictlyUpper>() = P.transpose();
  rep.accepted = true;
  return out;
}

}  // namespace vigil
