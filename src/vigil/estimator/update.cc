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
    case MeasurementKind::kZupt:
      return "zupt";
    case MeasurementKind::kBaro:
      return "baro";
    case MeasurementKind::kAirspeed:
      return "airspeed";
    case MeasurementKind::kMag:
      return "mag";
    case MeasurementKind::kMagDeclination:
      return "mag_declination";
    case MeasurementKind::kMapPosition:
      return "map_position";
    case MeasurementKind::kSideslip:
      return "sideslip";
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

namespace {

/// Square with exact zeros below the diagonal.
bool IsUpperTriangular(const Eigen::MatrixXd& H) {
  if (H.rows() != H.cols()) return false;
  for (Eigen::Index j = 0; j < H.cols(); ++j) {
    for (Eigen::Index i = j + 1; i < H.rows(); ++i) {
      if (H(i, j) != 0.0) return false;
    }
  }
  return true;
}

// K = P Hᵀ S⁻¹ and the Joseph form P ← (I - K H) P (I - K H)ᵀ + K R Kᵀ, evaluated in its
// expansion, which is the same matrix for ANY gain K:
//   P ← P - K (H P) - (P Hᵀ - K S) Kᵀ          (S = H P Hᵀ + R).
// P - K S Kᵀ (= P - W Wᵀ, CovarianceForm::kOptimalGain) drops the term (P Hᵀ - K S) Kᵀ, which is
// zero only for the exact optimal gain; keeping it makes the error of the computed K enter P to
// second order only, which is the Joseph form's point. The decrement is one product
// [K, N] [P Hᵀ, K]ᵀ with N = P Hᵀ - K S, of which only the lower triangle is evaluated
// (n² m / 2 ... n² m flops): about 1.5-2× the cost of P - W Wᵀ (docs/benchmarks.md, "Numerics").
void JosephDecrement(const Eigen::MatrixXd& PHt, const Eigen::MatrixXd& S,
                     const Eigen::LLT<Eigen::MatrixXd>& llt, const Eigen::VectorXd& r,
                     Eigen::VectorXd& dx, CovarianceDecrement& d) {
  const Eigen::MatrixXd K = llt.solve(PHt.transpose()).transpose();  // n × m
  dx = K * r;
  const Eigen::Index n = PHt.rows();
  const Eigen::Index m = r.size();
  d.left.resize(n, 2 * m);
  d.right.resize(n, 2 * m);
  d.left.leftCols(m) = K;
  d.left.rightCols(m) = PHt;
  d.left.rightCols(m).noalias() -= K * S;  // N = P Hᵀ - K S
  d.right.leftCols(m) = PHt;
  d.right.rightCols(m) = K;
}

// P - K S Kᵀ = P - W Wᵀ with W = P Hᵀ L⁻ᵀ (S = L Lᵀ), and δx̂ = K r = W L⁻¹ r: n m² / 2 + n² m / 2
// flops against the Joseph expansion's 2 n m² + n² m. Exact for the optimal gain only.
void OptimalGainDecrement(const Eigen::MatrixXd& PHt, const Eigen::LLT<Eigen::MatrixXd>& llt,
                          const Eigen::VectorXd& r, Eigen::VectorXd& dx, CovarianceDecrement& d) {
  d.left = PHt;
  llt.matrixU().solveInPlace<Eigen::OnTheRight>(d.left);
  dx = d.left * llt.matrixL().solve(r);
  d.right.resize(0, 0);  // W Wᵀ
}

/// The update from P Hᵀ (n × m) and S = H P Hᵀ + R, shared by the dense and column forms.
UpdateFactors UpdateFrom(const Eigen::MatrixXd& PHt, Eigen::MatrixXd S, const Eigen::VectorXd& r,
                         double gate, TimeNs t_ns, MeasurementKind kind, CovarianceForm form) {
  UpdateFactors out;
  UpdateReport& rep = out.solution.report;
  rep.t_ns = t_ns;
  rep.kind = kind;
  const int kept = std::min<int>(static_cast<int>(r.size()), UpdateReport::kKeptRows);
  rep.innovation = r.head(kept);
  rep.dof = static_cast<int>(r.size());
  rep.gate = gate;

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
  if (form == CovarianceForm::kOptimalGain) {
    OptimalGainDecrement(PHt, llt, r, out.solution.dx, out.decrement);
  } else {
    JosephDecrement(PHt, S, llt, r, out.solution.dx, out.decrement);
  }
  rep.accepted = true;
  return out;
}

/// P ← P - L Rᵀ in the lower triangle, mirrored; checked in Debug builds.
void ApplyDecrement(Eigen::Ref<Eigen::MatrixXd>& P, const CovarianceDecrement& d) {
  const Eigen::MatrixXd& right = d.right.size() == 0 ? d.left : d.right;
  P.triangularView<Eigen::Lower>() -= d.left * right.transpose();
  P.triangularView<Eigen::StrictlyUpper>() = P.transpose();
#if !defined(NDEBUG) || defined(VIGIL_CHECK_COVARIANCE)
  VIGIL_CHECK(IsCovariance(P), "EkfUpdate: covariance not symmetric positive semi-definite");
#endif
}

UpdateSolution Applied(Eigen::Ref<Eigen::MatrixXd>& P, UpdateFactors f) {
  if (f.solution.report.accepted) ApplyDecrement(P, f.decrement);
  return std::move(f.solution);
}

}  // namespace

UpdateSolution EkfUpdate(Eigen::Ref<Eigen::MatrixXd> P, const Eigen::MatrixXd& H,
                         const Eigen::VectorXd& r, const Eigen::MatrixXd& R, double gate,
                         TimeNs t_ns, MeasurementKind kind, CovarianceForm form) {
  VIGIL_CHECK(
      H.cols() == P.rows() && H.rows() == r.size() && R.rows() == r.size() && R.cols() == r.size(),
      "EkfUpdate: inconsistent dimensions");
  Eigen::MatrixXd PHt = P * H.transpose();  // n × m
  Eigen::MatrixXd S = H * PHt + R;
  return Applied(P, UpdateFrom(PHt, std::move(S), r, gate, t_ns, kind, form));
}

UpdateFactors EkfUpdateFactors(const Eigen::MatrixXd& P_c, const Eigen::MatrixXd& H_c,
                               const std::vector<int>& cols, const Eigen::VectorXd& r,
                               const Eigen::MatrixXd& R, double gate, TimeNs t_ns,
                               MeasurementKind kind, CovarianceForm form) {
  VIGIL_CHECK(H_c.cols() == static_cast<Eigen::Index>(cols.size()) && H_c.rows() == r.size() &&
                  R.rows() == r.size() && R.cols() == r.size() && P_c.cols() == H_c.cols(),
              "EkfUpdate: inconsistent dimensions");
  for (std::size_t i = 0; i < cols.size(); ++i) {
    VIGIL_CHECK(cols[i] >= 0 && cols[i] < P_c.rows() && (i == 0 || cols[i] > cols[i - 1]),
                "EkfUpdate: columns not increasing within the state");
  }
  // A QR-compressed H (square, upper triangular: the MSCKF's) halves both products.
  if (IsUpperTriangular(H_c)) {
    const auto T = H_c.triangularView<Eigen::Upper>();
    Eigen::MatrixXd PHt = P_c * T.transpose();  // n × m
    Eigen::MatrixXd S = T * PHt(cols, Eigen::all);
    S += R;
    return UpdateFrom(PHt, std::move(S), r, gate, t_ns, kind, form);
  }
  Eigen::MatrixXd PHt = P_c * H_c.transpose();  // n × m
  Eigen::MatrixXd S = H_c * PHt(cols, Eigen::all) + R;
  return UpdateFrom(PHt, std::move(S), r, gate, t_ns, kind, form);
}

UpdateSolution EkfUpdate(Eigen::Ref<Eigen::MatrixXd> P, const Eigen::MatrixXd& H_c,
                         const std::vector<int>& cols, const Eigen::VectorXd& r,
                         const Eigen::MatrixXd& R, double gate, TimeNs t_ns, MeasurementKind kind,
                         CovarianceForm form) {
  VIGIL_CHECK(P.rows() == P.cols(), "EkfUpdate: P not square");
  for (const int c : cols) VIGIL_CHECK(c >= 0 && c < P.rows(), "EkfUpdate: column outside P");
  const Eigen::MatrixXd P_c = P(Eigen::all, cols);  // n × c
  return Applied(P, EkfUpdateFactors(P_c, H_c, cols, r, R, gate, t_ns, kind, form));
}

UpdateSolution EkfUpdate(Eigen::Ref<Eigen::MatrixXd> P, const std::vector<UpdateBlock>& blocks,
                         double gate, TimeNs t_ns, MeasurementKind kind, CovarianceForm form) {
  VIGIL_CHECK(!blocks.empty(), "EkfUpdate: no blocks");
  Eigen::MatrixXd P_work = P;
  UpdateSolution out;
  out.dx = Eigen::VectorXd::Zero(P.rows());
  UpdateReport& rep = out.report;
  rep.nis = 0.0;
  for (std::size_t b = 0; b < blocks.size(); ++b) {
    const UpdateBlock& k = blocks[b];
    // The block's residual after the blocks before it: r - H δx̂ (H is zero outside its cols).
    const Eigen::VectorXd r = k.r - k.H_c * out.dx(k.cols);
    const UpdateSolution sol = EkfUpdate(P_work, k.H_c, k.cols, r, k.R,
                                         std::numeric_limits<double>::infinity(), t_ns, kind, form);
    if (b == 0) {
      rep = sol.report;
    } else {
      rep.nis += sol.report.nis;
      rep.dof += sol.report.dof;
    }
    if (!sol.report.accepted) {
      rep.accepted = false;
      rep.reason = sol.report.reason;
      rep.nis = std::numeric_limits<double>::quiet_NaN();
      out.dx.resize(0);
      return out;
    }
    out.dx += sol.dx;
  }
  rep.gate = gate;
  if (!(rep.nis <= gate)) {
    rep.accepted = false;
    rep.reason = "gate";
    out.dx.resize(0);
    return out;
  }
  P = P_work;
  return out;
}

}  // namespace vigil
