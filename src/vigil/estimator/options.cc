#include "vigil/estimator/options.h"

#include "vigil/core/error.h"
#include "vigil/core/validate.h"

namespace vigil {

void InitialSigmas::Validate(const std::string& where) const {
  RequirePositive(p_m, where, "p_m");
  RequirePositive(theta_deg, where, "theta_deg");
  RequirePositive(v_mps, where, "v_mps");
  RequirePositive(beta_a_mps2, where, "beta_a_mps2");
  RequirePositive(beta_w_rps, where, "beta_w_rps");
}

void GpsUpdateOptions::Validate(const std::string& where) const {
  RequireInRange(gate_probability, 0.5, 1.0, where, "gate_probability");
  RequireFinite(lever_arm_B, where, "lever_arm_B");
}

void EstimatorOptions::Validate(const std::string& where) const {
  RequireFinite(g_N, where, "g_N");
  if (g_N.norm() < 1.0 || g_N.norm() > 20.0) {
    throw InputError(where + ".g_N: gravity magnitude must be between 1 and 20 m/s²");
  }
  imu_noise.Validate(where + ".imu_noise");
  initial.Validate(where + ".initial");
  gps.Validate(where + ".gps");
  RequireInRange(max_clones, 0, 200, where, "max_clones");
  visual.Validate(where + ".visual");
  if (visual.mode == VisualMode::kMsckf && max_clones < visual.min_clones_per_feature) {
    throw InputError(where +
                     ".max_clones: the MSCKF needs at least visual.min_clones_per_feature (" +
                     std::to_string(visual.min_clones_per_feature) + ") clones");
  }
}

}  // namespace vigil

namespace vigil {

void VisualOptions::Validate(const std::string& where) const {
  if (mode == VisualMode::kPaper && lost.reprojection_probability != 1.0) {
    throw InputError(where + ".lost.reprojection_probability: paper mode tests reprojection with " +
                     where + ".paper_reprojection_probability; leave this at 1");
  }
  RequirePositive(keyframe_distance_m, where, "keyframe_distance_m");
  RequireDuration(keyframe_max_interval_s, where, "keyframe_max_interval_s");
  RequireNonNegative(keyframe_parallax, where, "keyframe_parallax");
  RequireInRange(min_clones_per_feature, 2, 1000, where, "min_clones_per_feature");
  RequireInRange(gate_probability, 0.5, 1.0, where, "gate_probability");
  RequireInRange(max_features_per_update, 1, 100000, where, "max_features_per_update");
  RequireInRange(update_every_keyframes, 1, 100, where, "update_every_keyframes");
  RequireInRange(max_slam_features, 0, 1000, where, "max_slam_features");
  RequireInRange(slam_max_misses, 1, 1000, where, "slam_max_misses");
  RequireInRange(slam_max_relative_sigma, 1e-6, 10.0, where, "slam_max_relative_sigma");
  RequireInRange(paper_min_views, 2, 100000, where, "paper_min_views");
  RequireInRange(paper_reprojection_probability, 0.5, 1.0, where, "paper_reprojection_probability");
  lost.Validate(where + ".lost");
}

}  // namespace vigil
