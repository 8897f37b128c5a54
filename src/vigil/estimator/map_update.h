// The map-matched position update (issue 13; docs/estimator.md "Map fixes"). A MapFix says that
// the ground point seen along the line of sight ray_B (body frame) from the camera centre lies at
// ground_N, on ground of slope ∇h (MapFix::ground_slope). The filter predicts where that line of
// sight meets the ground's tangent plane nᵀ(p − ground_N) = 0, n = (∂h/∂x, ∂h/∂y, 1) (the level
// plane z_N = ground_N.z for ∇h = 0), from its own pose,
//   c = p_NB + R_NB p_BC,   d = R_NB ray_B,   s = nᵀ(ground_N − c) / nᵀd,   g = c + s d,
// and fuses z = ground_N.xy against h(x) = g.xy. With the left attitude error of math.md §3.1
// (R_BN,t = Exp(δθ) R_BN, so R_NB,t ≈ R_NB (I − [δθ]×)) and M = I − d nᵀ / nᵀd:
//   ∂g/∂δp = M,   ∂g/∂δθ = M (R_NB [p_BC]× + s R_NB [ray_B]×),   ∂g/∂z_g = d / nᵀd,
// the last carrying the map's height error into the noise: R = R_xy + σ_h² (d_xy/nᵀd)(d_xy/nᵀd)ᵀ.
// The slope matters off nadir: with a 30° bank over a 1:2 slope, a level plane would make the
// predicted point move 1.4 times too little with the pose.
// An attitude error moves the predicted ground point by s·δθ (150 m × 1 mrad = 15 cm): the fix
// corrects attitude as well as position, which a plain position update would have corrupted.
//
// A map is never placed exactly: its georeferencing error is the same for every fix over the same
// ground, so fixes a few metres apart share it and fusing them as independent makes the filter
// overconfident. When the fix states that error (MapFix::georeference_sigma_m), the filter
// carries it as a state b (AuxKind::kMapBias, z = g.xy + b + n): a first-order Gauss–Markov
// process of stationary σ_b and correlation time τ = georeference_correlation_m / |v| (distance
// turned into time at the speed of each fix, at least 1 m/s), started at N(0, σ_b² I). The position
// is then known no better than the map is placed, which is the truth.
#pragma once

#include <Eigen/Core>
#include <optional>

#include "vigil/estimator/state.h"
#include "vigil/estimator/update.h"
#include "vigil/sensors/types.h"

namespace vigil {

class Estimator;

/// The predicted ground point of a map fix and its Jacobians.
struct MapFixPrediction {
  Eigen::Vector2d g_xy = Eigen::Vector2d::Zero();          ///< h(x), m
  Eigen::Matrix<double, 2, 3> H_p;                         ///< ∂h/∂δp
  Eigen::Matrix<double, 2, 3> H_theta;                     ///< ∂h/∂δθ
  Eigen::Vector2d dg_dz_ground = Eigen::Vector2d::Zero();  ///< ∂h/∂z_g
  double range_scale = 0.0;                                ///< s: the ground point is c + s·d
};

/// The prediction from the nominal state; nullopt when the line of sight does not point at the
/// ground below the camera (d_z ≤ 0.05 |d|, i.e. within 3° of the horizon, nᵀd ≤ 0.05 |n||d|,
/// within 3° of the slope, or the ground above).
std::optional<MapFixPrediction> PredictMapFix(const NominalState& x, const MapFix& fix);

/// Why a fix cannot be fused ("" when it can): non-finite fields, a covariance that is not
/// positive definite, a zero line of sight, a slope steeper than 85°, a negative height σ.
std::string ValidateMapFix(const MapFix& fix);

/// Propagates `est` to the fix time and fuses it through Estimator::Update with the χ² gate of
/// estimator.map.gate_probability (dof 2). Invalid fixes, fixes older than the filter state and
/// lines of sight that miss the ground are rejected with a reason, never fused. Adds the map-bias
/// state at the first fix that states a georeferencing error.
UpdateReport UpdateMapFix(Estimator& est, const MapFix& fix);

}  // namespace vigil
