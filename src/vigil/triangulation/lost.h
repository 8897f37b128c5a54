// LOST triangulation (Henry & Christian; math.md §5): the batch linear-optimal solution with the
// law-of-sines weights (5.1)–(5.3) and its covariance Λ⁻¹ given the poses, the unweighted
// DLT-type variant for comparison, acceptance tests (parallax or κ(Λ), cheirality, reprojection
// χ²), optional Gauss–Newton refinement, and the recursive information-form LOST (5.4) with the
// three weight strategies of §5.3. Eigen only; expected numerical outcomes are a status, never an
// exception.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "vigil/core/enum_names.h"

namespace vigil {

/// One view of a feature.
struct LostView {
  Eigen::Vector3d r_N = Eigen::Vector3d::Zero();       ///< camera centre r_i in N, m
  Eigen::Matrix3d R_CN = Eigen::Matrix3d::Identity();  ///< attitude T_i = R_CB R_BN,i
  Eigen::Vector2d x_bar =
      Eigen::Vector2d::Zero();   ///< undistorted normalised point (x̄, ȳ); ray [x̄, ȳ, 1]
  double sigma_n = 0.7 / 400.0;  ///< measurement σ in normalised units, σ_px / f
};

enum class LostStatus {
  kOk,
  kInvalidInput,    ///< a non-finite value, σ_n <= 0 or a non-rotation attitude
  kTooFewViews,     ///< fewer than two usable views
  kLowParallax,     ///< max parallax <= min_parallax_deg and κ(Λ) >= max_condition
  kIllConditioned,  ///< weights or solution not computable although there is parallax
  kBehindCamera,    ///< some z_k(p̂) <= 0
  kReprojection,    ///< reprojection χ² above its quantile
};
const char* ToString(LostStatus status);

/// Weight strategies of the recursive LOST (math.md §5.3).
enum class LostWeightStrategy {
  kFrozen,    ///< 1: law-of-sines weights against the anchor (first view), frozen when added
  kEstimate,  ///< 2: q_k = 1 / (σ_n z_k(p̂_{k-1})) once p̂_{k-1} is accepted; law of sines before
  kStats,     ///< 3: per-view sufficient statistics, re-weighted at Estimate(); allows downdating
};
constexpr std::array<EnumName<LostWeightStrategy>, 3> EnumNames(LostWeightStrategy) {
  return {{{LostWeightStrategy::kFrozen, "frozen"},
           {LostWeightStrategy::kEstimate, "estimate"},
           {LostWeightStrategy::kStats, "stats"}}};
}

struct LostOptions {
  double min_parallax_deg = 2.0;  ///< accept when the max parallax exceeds this ...
  double max_condition = 1e6;     ///< ... or when κ(Λ) is below this (math.md §5.3)
  /// χ² quantile of the reprojection test; 1 = off, the default: the test takes the views'
  /// poses as exact, and while a filter's attitude still carried the initial gyro-bias error it
  /// rejected every feature in 4 of 20 straight_level seeds, locking the filter out of vision.
  /// The MSCKF's χ²(2M − 3) gate tests the same residual with the state covariance included.
  double reprojection_probability = 1.0;
  int refine_iterations = 0;  ///< Gauss–Newton steps on the reprojection error; 0 = off
  /// frozen | estimate | stats (math.md §5.3); frozen, O(1) per view, gave the same drift as
  /// stats in paper mode at 1/17 of the cost on straight_level.
  LostWeightStrategy recursive_weights = LostWeightStrategy::kFrozen;
  int reweight_iterations = 10;  ///< stats strategy: max re-weighting passes in Estimate()

  template <class V>
  void Visit(V& v) {
    v("min_parallax_deg", min_parallax_deg, "accept if the max parallax angle exceeds this, deg");
    v("max_condition", max_condition, "... or if κ(Λ) is below this");
    v("reprojection_probability", reprojection_probability,
      "χ² quantile of the reprojection test (dof 2n-3); 1 disables it");
    v("refine_iterations", refine_iterations, "Gauss–Newton refinement steps; 0 = off");
    v("recursive_weights", recursive_weights, "recursive LOST weights: frozen | estimate | stats");
    v("reweight_iterations", reweight_iterations, "stats strategy: max re-weighting passes");
  }
  void Validate(const std::string& where) const;
};

/// Result of a triangulation. p_N and P are meaningful for kOk; for kBehindCamera and
/// kReprojection they hold the rejected estimate; otherwise they are zero. Never NaN.
struct LostResult {
  LostStatus status = LostStatus::kInvalidInput;
  Eigen::Vector3d p_N = Eigen::Vector3d::Zero();     ///< feature in N, m
  Eigen::Matrix3d P = Eigen::Matrix3d::Zero();       ///< covariance given the poses, m²
  Eigen::Matrix3d Lambda = Eigen::Matrix3d::Zero();  ///< information Λ = P⁻¹, 1/m²
  int num_views = 0;                                 ///< views that entered Λ
  double max_parallax_deg = 0.0;                     ///< largest angle between two views' rays
  double condition = 0.0;     ///< κ(Λ); 0 when Λ was not formed, +inf when singular
  double chi2 = 0.0;          ///< reprojection χ² (normalised residuals / σ_n)
  int dof = 0;                ///< 2n - 3
  int refine_iterations = 0;  ///< Gauss–Newton steps taken

  bool ok() const { return status == LostStatus::kOk; }
};

/// Law of sines (math.md (5.2) without σ_n): 1/z_i of `view` from `partner`,
/// ‖ℓ_i × ℓ_j‖ / ‖d_ij × ℓ_j‖ with ℓ = T^T x̄, d_ij = r_j - r_i. nullopt when either cross product
/// vanishes (parallel rays, or the view's centre on the partner's ray).
std::optional<double> LawOfSinesInverseDepth(const LostView& view, const LostView& partner);

/// LOST weights q_i = (1/z_i) / σ_n,i (math.md (5.2)). The partner j of view i maximises
/// min(sin∠(d_ij, ℓ_j), sin∠(ℓ_i, ℓ_j)), the baseline–LOS sine of math.md §5.2 together with the
/// parallax sine (alone, the first is ≈ 1 for every pair of nadir views), among the views for
/// which (5.2) is defined; nullopt for a view without any.
std::vector<std::optional<double>> LostWeights(std::span<const LostView> views);

/// Batch LOST, math.md (5.1)–(5.3): stacked [q_i B_i] p = [q_i B_i r_i] solved by SVD (coordinates
/// relative to the first centre), P = Λ⁻¹; then the acceptance tests and optional refinement.
LostResult TriangulateLost(std::span<const LostView> views, const LostOptions& options = {});

/// The unweighted DLT-type solution (all q_i = 1, math.md E5) with the same tests. Its P is the
/// first-order covariance Λ_u⁻¹ (Σ σ_n,i² z_i(p̂)² B_iᵀB_i) Λ_u⁻¹ of that estimator, and Lambda =
/// P⁻¹.
LostResult TriangulateUnweighted(std::span<const LostView> views, const LostOptions& options = {});

/// Σ_i ‖x̄_i - π(T_i (p_N - r_i))‖² / σ_n,i², +inf if some view has z_i(p_N) <= 0.
double ReprojectionChi2(std::span<const LostView> views, const Eigen::Vector3d& p_N);

/// Recursive information-form LOST for one feature (math.md (5.4), §5.3). AddView is O(1) for the
/// frozen and estimate strategies; the stats strategy re-weights in Estimate() (O(n)). Every
/// strategy keeps a per-view record of ~25 doubles (M_k, J_k, r_k, e3ᵀT_k, unit LOS, σ_n, q_k), so
/// that Estimate() can test cheirality and χ² over all views and the stats strategy can re-weight
/// and downdate.
class RecursiveLost {
 public:
  /// Validates the options (where = "lost"); the strategy is options.recursive_weights.
  explicit RecursiveLost(const LostOptions& options = {});

  /// Adds a view and returns its id (0, 1, ... in call order). nullopt when the view is invalid
  /// (see LostStatus::kInvalidInput) or, for the frozen / estimate strategies before an accepted
  /// estimate, when its law-of-sines weight against the anchor is undefined (parallel rays); such
  /// a view does not enter Λ. The anchor (first view) enters Λ with the first later view that
  /// gives it a weight.
  std::optional<int> AddView(const LostView& view);

  /// Downdate: removes the view's contribution. Only the stats strategy supports it (the other
  /// strategies' frozen weights and running parallax would no longer describe the remaining
  /// views); returns false otherwise or for an unknown id.
  bool RemoveView(int id);

  /// Current estimate with the acceptance tests of TriangulateLost. The reprojection χ² is the
  /// weighted algebraic residual Σ q_k² ‖B_k (p̂ - r_k)‖², equal to it to first order (exactly, for
  /// the stats strategy's depth weights, math.md §5.2). No Gauss–Newton refinement.
  LostResult Estimate() const;

  LostWeightStrategy strategy() const { return strategy_; }
  /// Views in Λ (frozen / estimate) or stored (stats).
  int num_views() const { return static_cast<int>(views_.size()); }

 private:
  struct ViewRecord {
    int id = 0;
    /// J_k = [I_2, -x̄_k] T_k, so that M_k = J_kᵀ J_k = T_kᵀ N(x̄_k) T_k (math.md §5.1) and
    /// J_k (p - r_k) = z_k (π(p_C) - x̄_k): the residual without the rounding of (p-r)ᵀ M (p-r).
    Eigen::Matrix<double, 2, 3> J;
    Eigen::Matrix3d M;       ///< J_kᵀ J_k
    Eigen::Vector3d d;       ///< r_k - r_ref, m
    Eigen::Vector3d t3;      ///< e3^T T_k as a column: z_k(p) = t3 · (p - r_k)
    Eigen::Vector3d l_unit;  ///< unit LOS in N, for the parallax test
    double sigma_n = 0.0;
    double q = 0.0;  ///< weight in Λ (frozen / estimate)
  };

  ViewRecord MakeRecord(const LostView& view, int id) const;
  void Insert(const ViewRecord& record);
  LostResult Finish(const Eigen::Matrix3d& Lambda, const Eigen::Vector3d& eta,
                    double max_parallax_deg, const std::vector<double>& q) const;

  LostOptions options_;
  LostWeightStrategy strategy_;
  int next_id_ = 0;
  std::optional<LostView> anchor_;  ///< frozen / estimate: the first view, law-of-sines partner
  std::optional<ViewRecord> pending_anchor_;  ///< its record until a partner gives it a weight
  Eigen::Vector3d r_ref_ = Eigen::Vector3d::Zero();  ///< first centre; coordinates are relative
  std::vector<ViewRecord> views_;
  Eigen::Matrix3d Lambda_ = Eigen::Matrix3d::Zero();  ///< frozen / estimate
  Eigen::Vector3d eta_ = Eigen::Vector3d::Zero();     ///< Σ q² M (r - r_ref)
  double max_parallax_deg_ = 0.0;                     ///< frozen / estimate: max ∠(ℓ_a, ℓ_k)
  bool estimate_ok_ = false;  ///< estimate strategy: p_prev_ passed the acceptance tests
  Eigen::Vector3d p_prev_ = Eigen::Vector3d::Zero();  ///< estimate strategy: p̂_{k-1}
};

}  // namespace vigil
