// The MSCKF visual update (math.md §6.3–6.4): pose clones at keyframes chosen by distance flown
// (or by time and parallax, when slow or hovering),
// a sliding window, LOST triangulation from the current clone estimates, left-nullspace
// projection of the feature Jacobian, a χ² gate per feature with dof 2M − 3, a stacked and
// QR-compressed update, marginalisation of the oldest clone. A track still alive when the window
// would cut it becomes a landmark in the state ("SLAM feature", up to visual.max_slam_features,
// 20 by default; 0 is the pure MSCKF), updated at every keyframe from the current pose until its
// track ends.
#pragma once

#include <Eigen/Core>
#include <Eigen/QR>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <unordered_map>
#include <vector>

#include "vigil/core/stats.h"
#include "vigil/estimator/estimator.h"
#include "vigil/estimator/visual_options.h"
#include "vigil/sensors/camera.h"
#include "vigil/sensors/types.h"

namespace vigil {

/// Counters and timings of the visual update, for the run's metrics.
struct VisualStats {
  int frames = 0;
  int keyframes = 0;
  int features_used = 0;
  int features_rejected_triangulation = 0;
  std::map<std::string, int> triangulation_rejections;  ///< by LostStatus name
  int features_rejected_gate = 0;
  int features_too_short = 0;
  int updates = 0;
  int slam_initialized = 0;      ///< tracks that became state landmarks
  int slam_updates = 0;          ///< landmark observations fused (one per landmark and keyframe)
  int slam_rejected_gate = 0;    ///< landmark observations refused by the χ²₂ gate
  int slam_marginalized = 0;     ///< landmarks removed from the state
  int slam_rejected_init = 0;    ///< tracks not kept: triangulated behind or too vaguely
  int ground_rows = 0;           ///< features given the ground row (visual.ground)
  int ground_rows_rejected = 0;  ///< features below the camera whose ground row was gated out
  int ground_rows_rough = 0;     ///< ... not given one because the learnt relief is too rough
  TimingHistogram frame_ms;      ///< wall time of ProcessFrame per frame, ms (constant memory)
  double triangulation_ms_total = 0.0;  ///< LOST + Jacobians + nullspace projection
  double update_ms_total = 0.0;         ///< stacked EKF update
};

/// One feature's linearised, nullspace-projected measurement (math.md §6.4), and the three rows
/// the projection drops, which carry the feature: r_f = H_xf δx + R_f δf + n_f with R_f upper
/// triangular (what a landmark initialisation needs, Estimator::AugmentLandmark).
struct ProjectedFeature {
  Eigen::VectorXd r_o;  ///< 2M − 3 residual
  Eigen::MatrixXd H_o;  ///< (2M − 3) × n, n the error-state size at projection
  Eigen::Vector3d r_f = Eigen::Vector3d::Zero();
  Eigen::MatrixXd H_xf;  ///< 3 × n
  Eigen::Matrix3d R_f = Eigen::Matrix3d::Zero();
  /// The columns of the feature's clones (δp then δθ of each, in clone order): H_o and H_xf are
  /// zero outside them.
  std::vector<int> columns;
  double nis = 0.0;
  int dof = 0;
  /// H_x before the projection, over `columns` (2M rows, and the ground row), and the QR of H_f
  /// whose reflectors projected it: ProjectedCovariance forms H_o P H_oᵀ from their structure.
  Eigen::MatrixXd H_x_c;
  Eigen::HouseholderQR<Eigen::MatrixXd> qr_f;
};

/// Qᵀ H_x P H_xᵀ Q of a projected feature for the full covariance P at projection: its leading
/// 3 × 3 block is H_xf P H_xfᵀ (the new landmark's covariance before R_f⁻¹) and its trailing
/// dof × dof block H_o P H_oᵀ (the χ² gate's S without the pixel noise). Without a ground row
/// H_x is block diagonal (each clone's two rows see only its own six columns), so H_x P H_xᵀ
/// takes M² products of 2 × 6 blocks and the three reflectors of H_f's QR then project it:
/// about (6M)²·2M flops less than the products over the feature's columns, the same to
/// rounding. After AppendGroundRow only the trailing block is formed (densely, over the
/// columns), and the leading one is zero.
Eigen::MatrixXd ProjectedCovariance(const ProjectedFeature& pf, const Eigen::MatrixXd& P);

/// The ground row of a feature (visual.ground): 0 = u·p_f − h_g + n_g, n_g ~ N(0, sigma_m²), with
/// h_g the ground height state at error index `index`.
struct GroundRow {
  int index = -1;
  double height_m = 0.0;  ///< ĥ_g
  double sigma_m = 1.0;
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
};

/// Linearises one feature seen at `clone_indices` with normalised measurements `xn` around the
/// triangulated p_NF, and projects onto the left nullspace of H_f. With `ground`, the ground row
/// joins the stack before the projection, scaled by σ_n/σ_g so that every row has the noise σ_n
/// (dof 2M − 2). Exposed for tests.
ProjectedFeature ProjectFeature(const Estimator& est, const Camera& camera,
                                const std::vector<int>& clone_indices,
                                const std::vector<Eigen::Vector2d>& xn, const Eigen::Vector3d& p_NF,
                                double sigma_n, const GroundRow* ground = nullptr);

/// The ground row of a projected feature `pf` (ProjectFeature without `ground`) with δf eliminated
/// through its three dropped rows, the Schur complement of the stacked system: the same
/// information as ProjectFeature with `ground`, for a fraction of the cost. With gᵀ = uᵀ R_f⁻¹:
///   r' = (ĥ_g − u·p̂_f) − gᵀ r_f = −gᵀ H_xf δx − δh_g + n',  n' ~ N(0, σ_g² + σ_n²|g|²).
struct GroundInnovation {
  double r = 0.0;                 ///< r'
  Eigen::RowVectorXd H;           ///< over pf.columns then g.index
  double noise_var_pixels = 0.0;  ///< σ_n²|g|² (the triangulation's share of the noise)
  double predicted_var = 0.0;     ///< H P Hᵀ + σ_n²|g|² (without σ_g²)
};
GroundInnovation GroundRowInnovation(const ProjectedFeature& pf, const GroundRow& g,
                                     const Eigen::Vector3d& p_NF, double sigma_n,
                                     const Eigen::MatrixXd& P);
/// Appends the row, whitened to σ_n with σ_g = g.sigma_m, to pf (dof + 1, g.index joins the
/// columns).
void AppendGroundRow(ProjectedFeature& pf, const GroundInnovation& gi, const GroundRow& g,
                     double sigma_n);

/// One observation of state landmark k from the current pose: r = xn − π(p_C) ≈ H_pose [δp; δθ]
/// + H_f δf + n (math.md 4.4 at the current pose, with f = 1).
struct LandmarkObservation {
  Eigen::Vector2d r = Eigen::Vector2d::Zero();
  Eigen::Matrix<double, 2, 6> H_pose = Eigen::Matrix<double, 2, 6>::Zero();  ///< over [δp, δθ]
  Eigen::Matrix<double, 2, 3> H_f = Eigen::Matrix<double, 2, 3>::Zero();
  double depth_m = 0.0;  ///< z of the landmark in the camera frame
  int k = 0;
};

/// Linearises the observation xn (normalised) of landmark k at the estimator's current pose and
/// the landmark's current estimate, or its first estimate (`first_estimate`, FEJ: the residual
/// still uses the current one). Exposed for tests.
LandmarkObservation ObserveLandmark(const Estimator& est, const Camera& camera, int k,
                                    const Eigen::Vector2d& xn, bool first_estimate = false);

class MsckfUpdater {
 public:
  MsckfUpdater(const VisualOptions& options, const Camera& camera, double pixel_sigma_px);

  /// Processes one frame. The estimator must already be propagated to frame.t_ns. Takes a
  /// clone when the keyframe distance is reached, updates (at every visual.update_every_keyframes
  /// keyframe) with the features whose tracks ended or which the clones about to leave take
  /// away, and then keeps the window at max_clones.
  /// Returns the update's report (none when nothing was fused).
  std::vector<UpdateReport> ProcessFrame(Estimator& est, const CameraFrame& frame);

  const VisualStats& stats() const { return stats_; }

  /// Called with the estimator and the clone's index just before a clone leaves the window
  /// (after the last update it takes part in): e.g. a back end's keyframe link
  /// (navigator/keyframes.h).
  using CloneLeavingFn = std::function<void(const Estimator&, int)>;
  void SetCloneLeavingHook(CloneLeavingFn fn) { on_clone_leaving_ = std::move(fn); }

 private:
  struct Track {
    std::vector<std::pair<TimeNs, Eigen::Vector2d>> obs;  ///< (clone time, xn) per keyframe
    TimeNs first_seen_ns = -1;                            ///< -1 until the first frame
    TimeNs last_seen_ns = 0;
    int slam_misses = 0;  ///< consecutive gate refusals while a landmark
  };

  void DropClone(Estimator& est, int j);
  /// Whether a feature triangulated at p_NF would enter the state in front of the camera with
  /// its largest σ below visual.slam_max_relative_sigma × depth.
  /// `C_f`: H_xf P H_xfᵀ (ProjectedCovariance's leading block).
  bool WellLocated(const Estimator& est, const ProjectedFeature& pf, const Eigen::Matrix3d& C_f,
                   const Eigen::Vector3d& p_NF) const;
  /// Landmarks whose track is not in this frame (or lost behind the camera) leave the state.
  void MarginalizeLostLandmarks(Estimator& est, const CameraFrame& frame);
  /// Gated landmark observations of this keyframe.
  std::vector<LandmarkObservation> SlamObservations(const Estimator& est, const CameraFrame& frame,
                                                    const Eigen::MatrixXd& P);

  VisualOptions options_;
  Camera camera_;
  double sigma_n_;
  std::unordered_map<std::uint64_t, Track> tracks_;
  /// Median parallax, rotation-compensated with the attitude estimate, of this frame's features
  /// against their observation at the last clone (normalised units; 0 without any).
  double MedianParallax(const Estimator& est, const CameraFrame& frame) const;

  Eigen::Vector3d last_clone_p_ = Eigen::Vector3d::Zero();
  Eigen::Quaterniond last_clone_q_ = Eigen::Quaterniond::Identity();
  TimeNs last_clone_t_ns_ = 0;
  int keyframes_since_update_ = 0;  ///< keyframes since the last update (update_every_keyframes)
  /// Running mean of the ground rows' unexplained squared innovation (visual.ground), m²: the
  /// relief's variance about the ground height state when positive.
  double ground_roughness_var_ = 0.0;
  VisualStats stats_;
  CloneLeavingFn on_clone_leaving_;
};

}  // namespace vigil
