// Nominal state, pose clones and error-state indexing of the ESKF (math.md §3.1, §6.4).
// Error state: [δp, δθ, δv_b, δβ_a, δβ_ω] (15) followed by one [δp_j, δθ_j] block (6) per pose
// clone, then one δp_f block (3) per SLAM landmark (math.md §6.2 option B kept in the state). δθ is
// the left perturbation of q_BN: R_t = Exp(δθ) R (a body-frame error).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>

#include "vigil/core/enum_names.h"
#include "vigil/core/time.h"

namespace vigil {

/// Which velocity error the covariance carries at ErrorIndex::kV. math.md §3.1 defines the body
/// error v_b,t = v_b + δv_b; kWorld uses δv_N with v_N,t = v_N + δv_N instead (the nominal state
/// keeps v_b either way; math.md §3.4 gives the linear map between the two). In the body form the
/// yaw direction of the error state depends on v̂_b, so every velocity correction moves it and a
/// GPS-aided filter gains spurious yaw information on straight legs (docs/estimator.md measures
/// it); the world form does not, and is the default.
enum class VelocityErrorFrame { kWorld, kBody };
constexpr std::array<EnumName<VelocityErrorFrame>, 2> EnumNames(VelocityErrorFrame) {
  return {{{VelocityErrorFrame::kWorld, "world"}, {VelocityErrorFrame::kBody, "body"}}};
}

/// Named offsets into the error state and its covariance (style.md §2: no bare literals).
struct ErrorIndex {
  static constexpr int kP = 0;
  static constexpr int kTheta = 3;
  static constexpr int kV = 6;
  static constexpr int kBetaA = 9;
  static constexpr int kBetaW = 12;
  static constexpr int kCoreSize = 15;
  static constexpr int kCloneSize = 6;   ///< [δp_j, δθ_j]
  static constexpr int kCloneP = 0;      ///< offset of δp_j inside a clone block
  static constexpr int kCloneTheta = 3;  ///< offset of δθ_j inside a clone block

  /// First index of clone j's block.
  static constexpr int Clone(int j) { return kCoreSize + kCloneSize * j; }
  static constexpr int kLandmarkSize = 3;  ///< δp_f of a SLAM landmark, in N

  /// Size of the error state with n clones (and no landmarks): also the first landmark index.
  static constexpr int Size(int n_clones) { return kCoreSize + kCloneSize * n_clones; }
  /// First index of landmark k's block, with n clones.
  static constexpr int Landmark(int n_clones, int k) { return Size(n_clones) + kLandmarkSize * k; }
  /// Size of the error state with n clones and m landmarks.
  static constexpr int Size(int n_clones, int n_landmarks) {
    return Size(n_clones) + kLandmarkSize * n_landmarks;
  }
};

using Matrix15d = Eigen::Matrix<double, ErrorIndex::kCoreSize, ErrorIndex::kCoreSize>;
using Vector15d = Eigen::Matrix<double, ErrorIndex::kCoreSize, 1>;

/// Nominal state (math.md §2.2): position p_NB in N, attitude q_BN, body-frame ground velocity
/// v_B, accelerometer bias β_a, gyro bias β_ω.
struct NominalState {
  TimeNs t_ns = 0;
  Eigen::Vector3d p_NB = Eigen::Vector3d::Zero();            ///< m
  Eigen::Quaterniond q_BN = Eigen::Quaterniond::Identity();  ///< world -> body
  Eigen::Vector3d v_B = Eigen::Vector3d::Zero();             ///< m/s, in B
  Eigen::Vector3d beta_a = Eigen::Vector3d::Zero();          ///< m/s²
  Eigen::Vector3d beta_w = Eigen::Vector3d::Zero();          ///< rad/s

  Eigen::Matrix3d R_BN() const { return q_BN.toRotationMatrix(); }
  Eigen::Vector3d v_N() const { return R_BN().transpose() * v_B; }
};

/// Auxiliary states (issue 12): sensor calibration and the environment, kept after the
/// landmarks, each entering the state at its sensor's first sample. The IMU transition leaves
/// them constant; each is a random walk, or a Gauss–Markov process (AuxBlock::tau_s). Additive:
/// δa = a_t − â.
enum class AuxKind {
  kBaroOffset,    ///< b_h, pressure altitude minus height along the up direction, m (1)
  kWind,          ///< horizontal wind in N, m/s: the two components orthogonal to gravity (2)
  kMagField,      ///< earth magnetic field in N, sensor units (3)
  kMagBias,       ///< magnetometer hard-iron offset in B, sensor units (3)
  kGroundHeight,  ///< height along up of the ground under the camera, m (1)
  kBaroScale,     ///< s, fractional scale error of pressure-altitude changes (1)
  kGust,          ///< horizontal gust in N, m/s: a first-order Gauss–Markov process (2)
  /// the map's georeferencing error under the aircraft, x and y in N, m: a Gauss–Markov process
  /// over the distance flown (estimator/map_update.h) (2)
  kMapBias,
};
constexpr std::array<EnumName<AuxKind>, 8> EnumNames(AuxKind) {
  return {{{AuxKind::kBaroOffset, "baro_offset"},
           {AuxKind::kWind, "wind"},
           {AuxKind::kMagField, "mag_field"},
           {AuxKind::kMagBias, "mag_bias"},
           {AuxKind::kGroundHeight, "ground_height"},
           {AuxKind::kBaroScale, "baro_scale"},
           {AuxKind::kGust, "gust"},
           {AuxKind::kMapBias, "map_bias"}}};
}
/// Dimension of an auxiliary state.
constexpr int AuxSize(AuxKind kind) {
  return kind == AuxKind::kBaroOffset || kind == AuxKind::kGroundHeight ||
                 kind == AuxKind::kBaroScale
             ? 1
         : kind == AuxKind::kWind || kind == AuxKind::kGust || kind == AuxKind::kMapBias ? 2
                                                                                         : 3;
}

struct AuxBlock {
  AuxKind kind = AuxKind::kBaroOffset;
  Eigen::VectorXd value;
  double walk = 0.0;  ///< random-walk density of each component, units/√s
  /// 0: a random walk. > 0: a first-order Gauss–Markov process of correlation time tau_s,
  /// ȧ = −a/τ + w with w of density `walk` (stationary σ = walk·√(τ/2)).
  double tau_s = 0.0;
};

/// A stochastic clone of the body pose at a keyframe (math.md §6.4).
struct PoseClone {
  TimeNs t_ns = 0;
  Eigen::Vector3d p_NB = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_BN = Eigen::Quaterniond::Identity();
};

/// A ground point kept in the state (a "SLAM feature"): a track that outlived the clone window.
struct StateLandmark {
  std::uint64_t id = 0;                           ///< the feature track's id
  Eigen::Vector3d p_N = Eigen::Vector3d::Zero();  ///< m, in N
  /// The estimate it entered the state with: the linearisation point of its observations when
  /// estimator.visual.slam_first_estimate_jacobians is on (first-estimate Jacobians).
  Eigen::Vector3d p_N_first = Eigen::Vector3d::Zero();
};

}  // namespace vigil
