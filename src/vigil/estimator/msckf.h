// The MSCKF visual update (math.md §6.3–6.4): pose clones at keyframes chosen by distance flown,
// a sliding window, LOST triangulation from the current clone estimates, left-nullspace
// projection of the feature Jacobian, a χ² gate per feature with dof 2M − 3, a stacked and
// QR-compressed update, marginalisation of the oldest clone.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>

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
  std::vector<double> frame_ms;          ///< wall time of ProcessFrame, per frame
  double triangulation_ms_total = 0.0;   ///< LOST + Jacobians + nullspace projection
  double update_ms_total = 0.0;          ///< stacked EKF update
};

/// One feature's linearised, nullspace-projected measurement (math.md §6.4).
struct ProjectedFeature {
  Eigen::VectorXd r_o;  ///< 2M − 3 residual
  Eigen::MatrixXd H_o;  ///< (2M − 3) × (15 + 6N)
  double nis = 0.0;
  int dof = 0;
};

/// Linearises one feature seen at `clone_indices` with normalised measurements `xn` around the
/// triangulated p_NF, and projects onto the left nullspace of H_f. Exposed for tests.
ProjectedFeature ProjectFeature(const Estimator& est, const Camera& camera,
                                const std::vector<int>& clone_indices,
                                const std::vector<Eigen::Vector2d>& xn,
                                const Eigen::Vector3d& p_NF, double sigma_n);

class MsckfUpdater {
 public:
  MsckfUpdater(const VisualOptions& options, const Camera& camera, double pixel_sigma_px);

  /// Processes one frame. The estimator must already be propagated to frame.t_ns. Takes a
  /// clone when the keyframe distance is reached, updates with the features whose tracks ended
  /// or which the oldest clone is about to take away, and keeps the window at max_clones.
  /// Returns the update's report (none when nothing was fused).
  std::vector<UpdateReport> ProcessFrame(Estimator& est, const CameraFrame& frame);

  const VisualStats& stats() const { return stats_; }

 private:
  struct Track {
    std::vector<std::pair<TimeNs, Eigen::Vector2d>> obs;  ///< (clone time, xn) per keyframe
    TimeNs last_seen_ns = 0;
  };

  void DropClone(Estimator& est, int j);

  VisualOptions options_;
  Camera camera_;
  double sigma_n_;
  std::unordered_map<std::uint64_t, Track> tracks_;
  Eigen::Vector3d last_clone_p_ = Eigen::Vector3d::Zero();
  VisualStats stats_;
};

}  // namespace vigil
