// Options of the visual update (math.md §6): the MSCKF (default, §6.3–6.4) or the paper's
// per-frame update with triangulated landmarks treated as known (§6.2 option A).
#pragma once

#include <string>

#include "vigil/core/enum_names.h"
#include "vigil/triangulation/lost.h"

namespace vigil {

/// The visual update: none (inertial + GPS only), msckf (math.md §6.3-6.4) or paper (the
/// paper's update, math.md §6.2 A).
enum class VisualMode { kNone, kMsckf, kPaper };
constexpr std::array<EnumName<VisualMode>, 3> EnumNames(VisualMode) {
  return {
      {{VisualMode::kNone, "none"}, {VisualMode::kMsckf, "msckf"}, {VisualMode::kPaper, "paper"}}};
}

/// The ground under a downward camera as a constraint on the features it sees (issue 12, docs/
/// estimator.md "Height above the ground"): a feature far enough below the camera lies on the
/// local ground, whose height along up is a state h_g (a random walk along the flight, entering
/// with the first such feature). One more row per MSCKF feature, u·p_f = h_g + n_g, before the
/// nullspace projection: with the baro holding the height, it fixes the feature depths and so
/// the scale of the visual update.
struct GroundOptions {
  bool enabled = true;
  double sigma_m = 2.0;            ///< a feature's height about the local ground height, m
  double walk_m_per_sqrt_s = 0.2;  ///< random walk of h_g (relief under the flight), m/√s
  double sigma0_m = 100.0;         ///< prior σ of h_g, m
  /// Features at least this far below the camera centre (along up) only: a camera at altitude
  /// looking at the ground, not one in a room.
  double min_depth_below_m = 20.0;
  /// Learn the relief's spread about h_g from the ground rows' innovations (their excess over
  /// what the filter predicts) and add it to sigma_m: flat ground keeps sigma_m, hills loosen it.
  bool adaptive_roughness = true;
  double roughness_gain = 0.02;  ///< weight of each feature in that running estimate
  /// Ground whose learnt relief σ exceeds this is not flat enough for one ground height (its
  /// errors are common to every feature in view): no ground rows until it is again, m.
  double max_roughness_m = 3.0;

  template <class V>
  void Visit(V& v) {
    v("enabled", enabled,
      "MSCKF: features below the camera constrained to the ground height state");
    v("sigma_m", sigma_m, "feature height about the local ground height, m");
    v("walk_m_per_sqrt_s", walk_m_per_sqrt_s, "random walk of the ground height state, m/√s");
    v("sigma0_m", sigma0_m, "prior σ of the ground height state, m");
    v("min_depth_below_m", min_depth_below_m,
      "only features at least this far below the camera (along up), m");
    v("adaptive_roughness", adaptive_roughness,
      "learn the relief about the ground height from the innovations and add it to sigma_m");
    v("roughness_gain", roughness_gain, "weight of one feature in the learnt relief variance");
    v("max_roughness_m", max_roughness_m,
      "no ground rows while the learnt relief σ exceeds this (not flat), m");
  }
  void Validate(const std::string& where) const;
};

struct VisualOptions {
  VisualMode mode = VisualMode::kMsckf;  ///< none | msckf | paper
  /// A pose clone is taken when the body has moved this far since the last one (math.md §6.3:
  /// keyframes by distance, so that the window of clones spans 100–200 m of baseline). With the
  /// default 12-clone window: 150 m. Measured (docs/benchmarks.md): 7.5 m × 20 clones drifts a
  /// little less but runs at a third of the speed, and neither it nor 10 m × 15 kept the zig-zag
  /// attitude NEES after GPS loss inside its 95 % bounds over 10 seeds; 12.5 m × 12 did.
  double keyframe_distance_m = 12.5;
  /// MSCKF: a clone is also taken this long after the last one, so that a hovering or slow
  /// vehicle's frames still constrain it, s; 0: off, the default. Measured on the tuning seeds
  /// 1–10 of the real drone path lifted 150 m (GPS + IMU start, integrity off): with 1 s and
  /// keyframe_parallax 0.1 four of ten runs drifted > 100 %, with neither the worst was 2.95 %
  /// (docs/benchmarks.md, session 2026-12-19); the paper's flights never reach either (12.5 m take
  /// 0.5 s at 25 m/s), and a vehicle at rest is held by the zero-velocity update instead.
  double keyframe_max_interval_s = 0.0;
  /// MSCKF: ... or when the median rotation-compensated parallax of the tracks seen at the last
  /// clone reaches this, in normalised image units (0.1 ≈ 46 px at EuRoC's f = 458 px; the 3 km
  /// flights move 12.5 m / 150 m ≈ 0.083 between distance keyframes); 0: off, the default (see
  /// keyframe_max_interval_s).
  double keyframe_parallax = 0.0;
  int min_clones_per_feature = 3;    ///< MSCKF: clones a track needs before it is used
  double gate_probability = 0.95;    ///< χ² quantile of the per-feature gate (dof 2M - 3)
  int max_features_per_update = 80;  ///< MSCKF: most features stacked into one update
  /// MSCKF: the update runs at every n-th keyframe only, with the features of all n (a clone is
  /// still taken at every keyframe, and the window holds up to max_clones + n - 1 clones until the
  /// update). The update's cost is one covariance update of the whole window whatever the number
  /// of features, so n = 2 about halves it; the landmark observations of the keyframes in between
  /// are not used. The integrity monitor's VIO uses this (integrity.monitor_vio).
  int update_every_keyframes = 1;
  /// MSCKF: most tracks kept in the state as landmarks when they outlive the clone window
  /// (0 = none, pure MSCKF). Measured, 20 seeds (docs/benchmarks.md): 20 landmarks halve the
  /// straight 3 km drift (0.365 → 0.186 %) and cut the 10 km descent from 600 m from 7.1 % to
  /// 0.31 % with its NEES back inside the bounds, at about twice the update cost.
  int max_slam_features = 20;
  /// MSCKF: linearise a landmark's observations at the landmark's first estimate instead of its
  /// current one (first-estimate Jacobians, FEJ): relinearising at an estimate that every update
  /// moves gives the filter information along directions no measurement observes (docs/estimator.md
  /// "Initialisation").
  bool slam_first_estimate_jacobians = true;
  /// MSCKF: a landmark whose observation the gate refuses at this many keyframes in a row
  /// leaves the state.
  int slam_max_misses = 2;
  /// MSCKF: a track enters the state only if its largest position σ there is below this
  /// fraction of its depth (a well-triangulated ground point at 150 m has ~1 %).
  double slam_max_relative_sigma = 0.1;
  /// paper: views before a landmark is used. 40 frames (2 s, ~50 m of baseline): with 5 or 20,
  /// landmarks triangulated from poses whose attitude still drifts with the unknown gyro bias
  /// made the filter overconfident within a second and its gate then refused every GPS fix.
  int paper_min_views = 40;
  /// paper: LOST's reprojection test on each landmark (it has no other outlier check on the
  /// landmark itself; without it the paper update diverged on every seed).
  double paper_reprojection_probability = 0.999;
  /// LOST options, with LOST's own defaults (triangulation/lost.h). recursive_weights is used
  /// by paper mode only; in paper mode the reprojection test is paper_reprojection_probability
  /// (Validate refuses a lost.reprojection_probability set beside it).
  LostOptions lost;
  GroundOptions ground;

  template <class V>
  void Visit(V& v) {
    v("mode", mode, "none | msckf | paper");
    v("keyframe_distance_m", keyframe_distance_m, "distance between pose clones, m");
    v("keyframe_max_interval_s", keyframe_max_interval_s,
      "MSCKF: also a clone this long after the last one (hover, slow flight), s");
    v("keyframe_parallax", keyframe_parallax,
      "MSCKF: also a clone at this median rotation-compensated parallax (normalised units)");
    v("min_clones_per_feature", min_clones_per_feature, "MSCKF: clones a track needs (>= 2)");
    v("gate_probability", gate_probability, "χ² quantile of the per-feature gate");
    v("max_features_per_update", max_features_per_update, "MSCKF: features per update");
    v("update_every_keyframes", update_every_keyframes,
      "MSCKF: update at every n-th keyframe only, with the features of all n");
    v("max_slam_features", max_slam_features,
      "MSCKF: tracks kept in the state as landmarks once they outlive the window; 0 = none");
    v("slam_first_estimate_jacobians", slam_first_estimate_jacobians,
      "MSCKF: landmark observations linearised at the landmark's first estimate (FEJ)");
    v("slam_max_misses", slam_max_misses,
      "MSCKF: consecutive gate refusals before a landmark leaves the state");
    v("slam_max_relative_sigma", slam_max_relative_sigma,
      "MSCKF: largest landmark sigma / depth for a track to enter the state");
    v("paper_min_views", paper_min_views, "paper mode: views before a landmark is used");
    v("paper_reprojection_probability", paper_reprojection_probability,
      "paper mode: χ² quantile of LOST's reprojection test on landmarks; 1 = off");
    v("lost", lost, "LOST triangulation");
    v("ground", ground, "MSCKF: the ground height as a constraint on the features");
  }
  void Validate(const std::string& where) const;
};

}  // namespace vigil
