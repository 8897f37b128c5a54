// The paper's visual update (math.md §6.2 option A), kept for comparison and for users
// reproducing the paper: each landmark is triangulated by recursive LOST (§5.4) from the poses
// at which it was seen, then used as a known landmark in a per-frame EKF update of the current
// state, with S inflated by H_f P_f H_fᵀ (P_f = Λ⁻¹). The current frame is excluded from the
// landmark estimate it is compared with (it is added after the update). Inconsistent by design
// (the landmark error is correlated with the state and reused every frame, §6.1).
#pragma once

#include <cstdint>
#include <unordered_map>
#include <vector>

#include "vigil/estimator/estimator.h"
#include "vigil/estimator/msckf.h"
#include "vigil/estimator/visual_options.h"
#include "vigil/sensors/camera.h"
#include "vigil/triangulation/lost.h"

namespace vigil {

class PaperUpdater {
 public:
  PaperUpdater(const VisualOptions& options, const Camera& camera, double pixel_sigma_px);

  /// One update of the current state with every landmark of the frame that has at least
  /// options.paper_min_views views and an accepted LOST estimate; each feature is gated with
  /// χ²₂(gate_probability). The estimator must be propagated to frame.t_ns.
  std::vector<UpdateReport> ProcessFrame(Estimator& est, const CameraFrame& frame);

  const VisualStats& stats() const { return stats_; }

 private:
  struct Landmark {
    explicit Landmark(const LostOptions& o) : lost(o) {}
    RecursiveLost lost;
    TimeNs last_seen_ns = 0;
  };

  VisualOptions options_;
  Camera camera_;
  double sigma_n_;
  std::unordered_map<std::uint64_t, Landmark> landmarks_;
  VisualStats stats_;
};

}  // namespace vigil
