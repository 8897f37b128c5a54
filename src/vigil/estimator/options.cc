#include "vigil/estimator/options.h"

#include <cmath>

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

void BaroUpdateOptions::Validate(const std::string& where) const {
  RequirePositive(sigma_m, where, "sigma_m");
  RequireNonNegative(offset_walk_m_per_sqrt_s, where, "offset_walk_m_per_sqrt_s");
  RequireInRange(scale_sigma0, 0.0, 0.5, where, "scale_sigma0");
  RequireNonNegative(scale_walk_per_sqrt_s, where, "scale_walk_per_sqrt_s");
  RequirePositive(max_rate_hz, where, "max_rate_hz");
  RequireInRange(gate_probability, 0.5, 1.0, where, "gate_probability");
  RequireFinite(min_altitude_m, where, "min_altitude_m");
  RequireFinite(max_altitude_m, where, "max_altitude_m");
  if (min_altitude_m >= max_altitude_m) {
    throw InputError(where + ".min_altitude_m: must be below max_altitude_m");
  }
}

void AirspeedUpdateOptions::Validate(const std::string& where) const {
  RequirePositive(sigma_mps, where, "sigma_mps");
  RequirePositive(wind_sigma0_mps, where, "wind_sigma0_mps");
  RequireNonNegative(wind_walk_mps_per_sqrt_s, where, "wind_walk_mps_per_sqrt_s");
  RequireNonNegative(gust_sigma_mps, where, "gust_sigma_mps");
  RequireInRange(gust_tau_s, 0.01, 3600.0, where, "gust_tau_s");
  RequireInRange(sideslip_sigma_deg, 0.01, 45.0, where, "sideslip_sigma_deg");
  RequirePositive(sideslip_max_rate_hz, where, "sideslip_max_rate_hz");
  RequireNonNegative(min_mps, where, "min_mps");
  RequirePositive(max_mps, where, "max_mps");
  if (min_mps >= max_mps) throw InputError(where + ".min_mps: must be below max_mps");
  RequirePositive(max_rate_hz, where, "max_rate_hz");
  RequireInRange(gate_probability, 0.5, 1.0, where, "gate_probability");
}

void MagUpdateOptions::Validate(const std::string& where) const {
  RequirePositive(sigma_relative, where, "sigma_relative");
  RequirePositive(bias_sigma0_relative, where, "bias_sigma0_relative");
  RequireNonNegative(bias_walk_relative_per_sqrt_s, where, "bias_walk_relative_per_sqrt_s");
  RequireNonNegative(field_walk_relative_per_sqrt_s, where, "field_walk_relative_per_sqrt_s");
  if (!std::isnan(declination_deg))
    RequireInRange(declination_deg, -180.0, 180.0, where, "declination_deg");
  RequirePositive(declination_sigma_deg, where, "declination_sigma_deg");
  RequirePositive(max_rate_hz, where, "max_rate_hz");
  RequireInRange(gate_probability, 0.5, 1.0, where, "gate_probability");
}

void MapUpdateOptions::Validate(const std::string& where) const {
  RequireInRange(gate_probability, 0.5, 1.0, where, "gate_probability");
}

void EstimatorOptions::Validate(const std::string& where) const {
  RequireFinite(g_N, where, "g_N");
  if (g_N.norm() < 1.0 || g_N.norm() > 20.0) {
    throw InputError(where + ".g_N: gravity magnitude must be between 1 and 20 m/s²");
  }
  imu_noise.Validate(where + ".imu_noise");
  initial.Validate(where + ".initial");
  gps.Validate(where + ".gps");
  baro.Validate(where + ".baro");
  airspeed.Validate(where + ".airspeed");
  mag.Validate(where + ".mag");
  map.Validate(where + ".map");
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

void GroundOptions::Validate(const std::string& where) const {
  RequirePositive(sigma_m, where, "sigma_m");
  RequireNonNegative(walk_m_per_sqrt_s, where, "walk_m_per_sqrt_s");
  RequirePositive(sigma0_m, where, "sigma0_m");
  RequireNonNegative(min_depth_below_m, where, "min_depth_below_m");
  RequireInRange(roughness_gain, 1e-6, 1.0, where, "roughness_gain");
  RequirePositive(max_roughness_m, where, "max_roughness_m");
}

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
  ground.Validate(where + ".ground");
}

}  // namespace vigil
