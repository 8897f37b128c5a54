#include "vigil/estimator/update.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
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

bool IsCovariance(const Eigen::MatrixXd& P, double rel_tol) {
  if (P.rows() != P.cols() || !P.allFinite()) return false;
  if (P.size() == 0) return true;
  const double scale = std::max(P.diagonal().cwiseAbs().maxCoeff(), 1e-300);
  if ((P - P.transpose()).cwiseAbs().maxCoeff() > rel_tol * scale) return false;
  if ((P.diagonal().array() < 0.0).any()) return false;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(P, Eigen::EigenvaluesOnly);
  return eig.info() == Eigen::Success && eig.eigenvalues().minCoeff() >= -rel_tol * scale;
}

UpdateSolution EkfUpdate(Eigen::Ref<Eigen::MatrixXd> P, const Eigen::MatrixXd& H,
                         const Eigen::VectorXd& r, const Eigen::MatrixXd& R, double gate,
                         TimeNs t_ns, MeasurementKind kind) {
  VIGIL_CHECK(
      H.cols() == P.rows() && H.rows() == r.size() && R.rows() == r.size() && R.cols() == r.size(),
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
  // K = P Hᵀ S⁻¹ and the Joseph form P ← (I - K H) P (I - K H)ᵀ + K R Kᵀ, evaluated as written
  // (not as P - K S Kᵀ, which equals it only for the exact optimal gain): a sum of a congruence
  // and a Gram matrix, it stays positive semi-definite to rounding even when K carries the
  // rounding of S⁻¹. Expanded with A = I - K H and never forming the n × n A:
  //   A P = P - K (H P),  A P Aᵀ = A P - (A P Hᵀ) Kᵀ,   each an n × n × m product,
  // so the cost is O(n² m + n m²), about four times P - W Wᵀ (docs/benchmarks.md, "Joseph").
  const Eigen::MatrixXd K = llt.solve(PHt.transpose()).transpose();  // n × m
  out.dx = K * r;
  Eigen::MatrixXd AP = P;
  AP.noalias() -= K * PHt.transpose();
  const Eigen::MatrixXd APHt = AP * H.transpose();  // n × m
  Eigen::MatrixXd P_new = AP;
  P_new.noalias() -= APHt * K.transpose();
  const Eigen::MatrixXd KR = K * R;
  P_new.noalias() += KR * K.transpose();
  P = 0.5 * (P_new + P_new.transpose());
#if !defined(NDEBUG) || defined(VIGIL_CHECK_COVARIANCE)
  VIGIL_CHECK(IsCovariance(P), "EkfUpdate: covariance not symmetric positive semi-definite");
#endif
  rep.accepted = true;
  return out;
}

}  // namespace vigil
