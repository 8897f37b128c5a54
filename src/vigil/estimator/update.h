// Generic ESKF measurement update (math.md §3.5): innovation covariance, χ² gate, Joseph-form
// covariance update. Every measurement type returns the same UpdateReport (style.md §4), which the
// logs, the integrity monitor and the report consume.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "vigil/core/enum_names.h"
#include "vigil/core/time.h"

namespace vigil {

/// How an update evaluates the covariance (EkfUpdate). kJoseph: the Joseph form in its
/// expansion valid for any gain, P - K H P - (P Hᵀ - K S) Kᵀ, so that the rounding error of the
/// computed K enters P to second order only. kOptimalGain: P - W Wᵀ with W = P Hᵀ L⁻ᵀ, S = L Lᵀ,
/// the form that holds for the optimal gain only, at about half the cost of a full keyframe
/// update (docs/benchmarks.md, "Numerics"; symmetric by construction as well).
enum class CovarianceForm { kJoseph, kOptimalGain };
constexpr std::array<EnumName<CovarianceForm>, 2> EnumNames(CovarianceForm) {
  return {{{CovarianceForm::kJoseph, "joseph"}, {CovarianceForm::kOptimalGain, "optimal_gain"}}};
}

/// kZupt: the zero-velocity (and zero-rate) pseudo-measurement of a vehicle at rest
/// (estimator/zupt.h, navigator/zupt_detector.h).
/// kBaro, kAirspeed, kMag: air data and magnetometer (issue 12); kMagDeclination: the
/// declination pseudo-measurement on the earth-field state; kSideslip: the zero-sideslip
/// pseudo-measurement of a fixed-wing in coordinated flight.
enum class MeasurementKind {
  kGpsPosition,
  kGpsVelocity,
  kCamera,
  kZupt,
  kBaro,
  kAirspeed,
  kMag,
  kMagDeclination,
  kMapPosition,  ///< a map-matched ground point (estimator/map_update.h, issue 13)
  kSideslip
};

/// Stable lower-case name of a kind ("gps_position", ...), used in files.
const char* ToString(MeasurementKind kind);

/// What one update did. `accepted` is false when the gate rejected the measurement (then the
/// state is unchanged) or when the input itself was unusable (`reason` says why).
struct UpdateReport {
  /// Updates with more rows keep only the first kKeptRows of innovation and S (nis and dof
  /// describe the whole update): a stacked MSCKF update has hundreds of rows, and its full S in
  /// every report made a 400 s run record weigh a gigabyte.
  static constexpr int kKeptRows = 6;

  TimeNs t_ns = 0;
  MeasurementKind kind = MeasurementKind::kGpsPosition;
  Eigen::VectorXd innovation;  ///< r = z - h(x̂) (its first kKeptRows entries)
  Eigen::MatrixXd S;           ///< innovation covariance H P Hᵀ + R (its leading block)
  double nis = 0.0;            ///< rᵀ S⁻¹ r
  int dof = 0;
  double gate = 0.0;  ///< χ² threshold applied (infinity: no gate)
  bool accepted = false;
  std::string reason;  ///< empty when accepted; else "gate", "non-finite input", ...
};

}  // namespace vigil

namespace vigil {

/// Result of the linear-algebra part of an update.
struct UpdateSolution {
  UpdateReport report;
  Eigen::VectorXd dx;  ///< δx̂ = K r (empty when rejected)
};

/// EKF update on a full covariance (math.md §3.5): S = H P Hᵀ + R, NIS gate against `gate`
/// (pass +infinity for none), K = P Hᵀ S⁻¹, δx̂ = K r and, when accepted, the covariance in
/// `form`: by default the Joseph form P ← (I - K H) P (I - K H)ᵀ + K R Kᵀ, evaluated in its
/// expansion valid for any gain, P - K H P - (P Hᵀ - K S) Kᵀ; or P - W Wᵀ (CovarianceForm). Both
/// compute the lower triangle and mirror it (symmetric by construction). In
/// Debug builds, or with VIGIL_CHECK_COVARIANCE defined, the result is checked with IsCovariance
/// and a failure aborts (VIGIL_CHECK): a non-PSD P is an internal bug. The caller injects dx into
/// the nominal state and applies the reset. True when P is square, finite, symmetric and positive
/// semi-definite, each to `rel_tol` times its largest diagonal entry (smallest eigenvalue ≥
/// -rel_tol · max diag). O(n³): for checks.
bool IsCovariance(const Eigen::MatrixXd& P, double rel_tol = 1e-9);

UpdateSolution EkfUpdate(Eigen::Ref<Eigen::MatrixXd> P, const Eigen::MatrixXd& H,
                         const Eigen::VectorXd& r, const Eigen::MatrixXd& R, double gate,
                         TimeNs t_ns, MeasurementKind kind,
                         CovarianceForm form = CovarianceForm::kJoseph);

/// The same update for an H that is zero outside the columns `cols` (strictly increasing, each
/// in [0, n)): `H_c` holds those columns only (m × c). P Hᵀ = P(:, cols) H_cᵀ and S = H_c (P
/// Hᵀ)(cols, :)
/// + R then cost n·c·m and c·m² instead of n²·m and n·m²; the result is the dense update's.
UpdateSolution EkfUpdate(Eigen::Ref<Eigen::MatrixXd> P, const Eigen::MatrixXd& H_c,
                         const std::vector<int>& cols, const Eigen::VectorXd& r,
                         const Eigen::MatrixXd& R, double gate, TimeNs t_ns, MeasurementKind kind,
                         CovarianceForm form = CovarianceForm::kJoseph);

/// An accepted update's covariance change as two factors: the posterior is P - L Rᵀ, of which
/// the lower triangle is evaluated and mirrored. `right` empty: R = L (the optimal-gain form's
/// W Wᵀ).
struct CovarianceDecrement {
  Eigen::MatrixXd left;   ///< n × k
  Eigen::MatrixXd right;  ///< n × k, or empty
};

/// The column-form update's solution and covariance change.
struct UpdateFactors {
  UpdateSolution solution;
  CovarianceDecrement decrement;  ///< empty when rejected
};

/// The column-form update from P(:, cols) alone (`P_c`, n × c), without P: the report, δx̂ and,
/// when accepted, the covariance change, for a caller that stores P in blocks (Estimator keeps
/// its core, cross and clone parts apart, and a scalar air-data update then touches each once
/// instead of assembling and splitting the whole matrix). EkfUpdate(P, H_c, cols, ...) is this
/// followed by P ← P - L Rᵀ.
UpdateFactors EkfUpdateFactors(const Eigen::MatrixXd& P_c, const Eigen::MatrixXd& H_c,
                               const std::vector<int>& cols, const Eigen::VectorXd& r,
                               const Eigen::MatrixXd& R, double gate, TimeNs t_ns,
                               MeasurementKind kind, CovarianceForm form = CovarianceForm::kJoseph);

/// One block of a stacked measurement r = H δx + n: H is zero outside `cols` (strictly
/// increasing) and `H_c` holds those columns; n ~ N(0, R), independent of the other blocks'.
struct UpdateBlock {
  Eigen::MatrixXd H_c;
  std::vector<int> cols;
  Eigen::VectorXd r;
  Eigen::MatrixXd R;
};

/// The update by the blocks stacked into one measurement, computed block after block: each
/// block's residual is taken at the correction of the blocks before it (r - H δx̂), which for a
/// linearised measurement is the stacked update exactly (posterior, δx̂ and NIS, the NIS being
/// the sum of the blocks'), at the cost of the blocks' sizes instead of the stack's (an MSCKF
/// update: its features' QR-compressed rows over their clones, and its landmarks' few rows over
/// the current pose and the landmarks; docs/estimator.md "Visual update"). The report has the
/// stack's dof and NIS, the first block's leading innovation and S, and `gate` applies to the
/// total. All or nothing: P is changed only when every block is well posed and the total
/// passes the gate.
UpdateSolution EkfUpdate(Eigen::Ref<Eigen::MatrixXd> P, const std::vector<UpdateBlock>& blocks,
                         double gate, TimeNs t_ns, MeasurementKind kind,
                         CovarianceForm form = CovarianceForm::kJoseph);

}  // namespace vigil
