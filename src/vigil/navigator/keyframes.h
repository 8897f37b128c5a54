// The front end's keyframes as a back end sees them (issue 14, docs/backend.md): a chain of
// keyframe poses, each linked to the one before by the relative pose the filter estimated with
// its covariance, and the fixes the filter fused, each tied to the newest keyframe by the offset
// of the fix from it. The keyframes are the MSCKF's own pose clones (estimator/msckf.h), every
// `every`-th of them: the filter holds both ends of a link in its state at once, so a link's
// covariance is the filter's joint covariance of the two clones, not a fixed weight.
//
// The relative pose of j seen from i (the "between" of a pose graph), with the filter's attitude
// convention R_t = Exp(δθ) R (math.md §3.1):
//   Δp = R_BN,i (p_NB,j − p_NB,i)   (in B_i),   ΔR = R_BN,j R_BN,iᵀ   (B_i → B_j),
// and its error [δΔp, ε] with Δp_t = Δp + δΔp, ΔR_t = Exp(ε) ΔR.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <deque>
#include <optional>
#include <vector>

#include "vigil/core/time.h"
#include "vigil/estimator/update.h"
#include "vigil/sensors/types.h"

namespace vigil {

class Estimator;

using Matrix6d = Eigen::Matrix<double, 6, 6>;

/// A keyframe's body pose in N.
struct KeyframePose {
  TimeNs t_ns = 0;
  Eigen::Vector3d p_NB = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_BN = Eigen::Quaterniond::Identity();
};

/// A keyframe's velocity and the IMU biases, as the filter estimated them when it took the
/// keyframe (at the keyframe's time): what a back end with IMU factors starts its nodes at.
struct KeyframeMotion {
  Eigen::Vector3d v_N = Eigen::Vector3d::Zero();
  Eigen::Vector3d beta_a = Eigen::Vector3d::Zero();
  Eigen::Vector3d beta_w = Eigen::Vector3d::Zero();
};

using Matrix15d = Eigen::Matrix<double, 15, 15>;

/// The relative pose [Δp, ΔR] of one keyframe seen from another, with the covariance of its
/// error [δΔp, ε] (6 × 6).
struct RelativePose {
  Eigen::Vector3d dp_B = Eigen::Vector3d::Zero();
  Eigen::Quaterniond dq = Eigen::Quaterniond::Identity();
  Matrix6d cov = Matrix6d::Identity();
};

/// Between(i, j): j seen from i (the covariance is left the identity).
RelativePose Between(const KeyframePose& i, const KeyframePose& j);
/// i ⊕ rel: the pose j at t_ns with Between(i, j) = rel.
KeyframePose Compose(const KeyframePose& i, const RelativePose& rel, TimeNs t_ns);
/// ∂[δΔp, ε]/∂[δp_i, δθ_i, δp_j, δθ_j] (6 × 12): with P the joint covariance of the two poses'
/// errors, the relative pose's covariance is J P Jᵀ.
///   δΔp = −R_BN,i δp_i − [Δp]_× δθ_i + R_BN,i δp_j,   ε = −ΔR δθ_i + δθ_j.
Eigen::Matrix<double, 6, 12> BetweenJacobian(const KeyframePose& i, const KeyframePose& j);

/// The first keyframe of a chain (at the start, or after the filter started again): its pose and
/// the filter's marginal covariance of it over [δp, δθ]; its motion and the covariance of the
/// whole state's errors [δp, δθ, δv_N, δβ_a, δβ_ω]; and the filter's IMU model (its noise and
/// gravity in N), for a back end that integrates the IMU between keyframes (KeyframeSink::OnImu).
struct KeyframeStart {
  KeyframePose pose;
  Matrix6d cov = Matrix6d::Identity();
  KeyframeMotion motion;
  Matrix15d cov_state = Matrix15d::Identity();
  ImuNoise imu_noise;
  Eigen::Vector3d g_N = Eigen::Vector3d(0.0, 0.0, 9.81);
};

/// Keyframe `to` linked to the keyframe before it, `from`: both as the filter estimates them when
/// `from` leaves its window, and their relative pose with its covariance (J P Jᵀ).
struct KeyframeLink {
  KeyframePose from;
  KeyframePose to;
  RelativePose relative;
  KeyframeMotion to_motion;  ///< `to`'s motion as the filter estimated it when it took `to`
};

/// A fix the filter fused, tied to the newest keyframe at its time: the measured point (the GPS
/// antenna) lies at `offset_N` from keyframe `anchor_t_ns`'s position, in N, as the filter
/// estimated both at the fix time; z_N ~ N(point, R). A 2-D fix (dims 2) measures x and y.
/// The offset is in N, not in the keyframe's body frame: the filter knows where the antenna is
/// relative to the keyframe far better than it knows the keyframe's yaw (at the start, from the
/// course, 10-20° off), and a body-frame offset rotated by a yaw the filter corrected later put the
/// back end's first nodes metres off (docs/backend.md, "Frames").
struct AnchoredFix {
  TimeNs t_ns = 0;
  TimeNs anchor_t_ns = 0;
  MeasurementKind kind = MeasurementKind::kGpsPosition;
  int dims = 3;
  Eigen::Vector3d offset_N = Eigen::Vector3d::Zero();
  Eigen::Vector3d z_N = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
};

/// Receives the keyframe chain (Navigator, NavigatorSink).
class KeyframeSink {
 public:
  virtual ~KeyframeSink() = default;
  virtual void OnKeyframeStart(const KeyframeStart& start) = 0;
  virtual void OnKeyframeLink(const KeyframeLink& link) = 0;
  virtual void OnAnchoredFix(const AnchoredFix& fix) = 0;
  /// Each IMU sample the navigator processes, in time order (samples bridging a gap included;
  /// also before the filter starts, so that the first keyframe is covered). The chain's
  /// keyframes are camera-frame times inside this stream.
  virtual void OnImu(const ImuSample& /*imu*/) {}
};

/// Picks every `every`-th pose clone of the MSCKF as a keyframe and emits the chain. Needs
/// every < max_clones, so that a keyframe's successor is in the window when it leaves; a chain
/// that breaks anyway (the window shrank) starts again with a KeyframeStart.
class KeyframeChain {
 public:
  KeyframeChain(int every, KeyframeSink* sink) : every_(every), sink_(sink) {}
  /// After a frame: takes the clones appended since the last call into account.
  void AfterFrame(const Estimator& est);
  /// Clone j is about to leave the filter (MsckfUpdater's hook): a keyframe leaving emits its
  /// link to the next one.
  void OnCloneLeaving(const Estimator& est, int j);
  /// Emits the links of the keyframes still in the window (the end of the data).
  void Flush(const Estimator& est);
  /// The filter started again: the chain starts again at its next keyframe.
  void Reset();
  /// The newest keyframe as the filter estimates it now, if any.
  std::optional<KeyframePose> Newest(const Estimator& est) const;
  /// An IMU sample the navigator processed: passed to the sink.
  void OnImu(const ImuSample& imu) {
    if (sink_) sink_->OnImu(imu);
  }
  /// A position fix fused at the estimator's current state (propagated to the fix time): the
  /// point at lever_B from the body, tied to the newest keyframe. Nothing without a keyframe.
  void OnFixFused(const Estimator& est, TimeNs t_ns, MeasurementKind kind, int dims,
                  const Eigen::Vector3d& lever_B, const Eigen::Vector3d& z_N,
                  const Eigen::Matrix3d& R);

 private:
  void Link(const Estimator& est, int i, int j, const KeyframeMotion& to_motion);

  int every_;
  KeyframeSink* sink_;
  std::deque<TimeNs> keyframes_;        ///< the keyframes in the filter's window, oldest first
  std::deque<KeyframeMotion> motions_;  ///< their motion when taken, as keyframes_
  TimeNs newest_clone_ns_ = -1;         ///< the newest clone seen by AfterFrame
  int clones_since_ = 0;                ///< clones since the last keyframe
  bool started_ = false;                ///< the chain has its KeyframeStart
};

}  // namespace vigil
