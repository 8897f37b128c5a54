#include "vigil/navigator/keyframes.h"

#include "vigil/core/so3.h"
#include "vigil/estimator/estimator.h"
#include "vigil/estimator/state.h"

namespace vigil {
namespace {

KeyframePose PoseOf(const PoseClone& c) { return {c.t_ns, c.p_NB, c.q_BN}; }

/// Index of the clone taken at t_ns, or -1.
int CloneAt(const Estimator& est, TimeNs t_ns) {
  const auto& clones = est.clones();
  for (int j = static_cast<int>(clones.size()) - 1; j >= 0; --j) {
    if (clones[j].t_ns == t_ns) return j;
  }
  return -1;
}

/// The estimator's motion now (at a clone just taken) and the covariance of its core errors as
/// [δp, δθ, δv_N, δβ_a, δβ_ω]: the velocity error moved to N if the filter keeps it in B
/// (δv_N = R_NB [v_B]_× δθ + R_NB δv_B, math.md §3.4).
KeyframeMotion MotionOf(const Estimator& est) {
  const NominalState& x = est.state();
  return {x.v_N(), x.beta_a, x.beta_w};
}

Matrix15d StateCovariance(const Estimator& est) {
  using I = ErrorIndex;
  const NominalState& x = est.state();
  Matrix15d J = Matrix15d::Identity();
  if (est.options().velocity_error_frame() == VelocityErrorFrame::kBody) {
    const Matrix3d R_NB = x.R_BN().transpose();
    J.block<3, 3>(I::kV, I::kTheta) = R_NB * Skew(x.v_B);
    J.block<3, 3>(I::kV, I::kV) = R_NB;
  }
  const Matrix15d P = J * est.CoreCovariance() * J.transpose();
  return 0.5 * (P + P.transpose());
}

}  // namespace

RelativePose Between(const KeyframePose& i, const KeyframePose& j) {
  RelativePose r;
  r.dp_B = i.q_BN * (j.p_NB - i.p_NB);
  r.dq = (j.q_BN * i.q_BN.conjugate()).normalized();
  return r;
}

KeyframePose Compose(const KeyframePose& i, const RelativePose& rel, TimeNs t_ns) {
  KeyframePose j;
  j.t_ns = t_ns;
  j.p_NB = i.p_NB + i.q_BN.conjugate() * rel.dp_B;
  j.q_BN = (rel.dq * i.q_BN).normalized();
  return j;
}

Eigen::Matrix<double, 6, 12> BetweenJacobian(const KeyframePose& i, const KeyframePose& j) {
  const RelativePose r = Between(i, j);
  const Matrix3d R_BN_i = i.q_BN.toRotationMatrix();
  Eigen::Matrix<double, 6, 12> J = Eigen::Matrix<double, 6, 12>::Zero();
  constexpr int kPi = 0, kThetaI = 3, kPj = 6, kThetaJ = 9;
  J.block<3, 3>(0, kPi) = -R_BN_i;
  J.block<3, 3>(0, kThetaI) = -Skew(r.dp_B);
  J.block<3, 3>(0, kPj) = R_BN_i;
  J.block<3, 3>(3, kThetaI) = -r.dq.toRotationMatrix();
  J.block<3, 3>(3, kThetaJ) = Matrix3d::Identity();
  return J;
}

void KeyframeChain::AfterFrame(const Estimator& est) {
  const auto& clones = est.clones();
  for (const PoseClone& c : clones) {
    if (c.t_ns <= newest_clone_ns_) continue;
    newest_clone_ns_ = c.t_ns;
    if (started_ && ++clones_since_ < every_) continue;
    clones_since_ = 0;
    keyframes_.push_back(c.t_ns);
    // The state is at the newest clone's time (the frame just processed); an older clone's
    // motion is not known any more, and the newest's stands in for it.
    motions_.push_back(MotionOf(est));
    if (!started_) {
      started_ = true;
      const int j = CloneAt(est, c.t_ns);
      KeyframeStart s;
      s.pose = PoseOf(c);
      s.cov = est.ClonePairCovariance(j, j).topLeftCorner<6, 6>();
      s.motion = motions_.back();
      s.cov_state = StateCovariance(est);  // the core's: the clone is its pose at this instant
      s.imu_noise = est.imu_noise();
      s.g_N = est.options().g_N;
      if (sink_) sink_->OnKeyframeStart(s);
    }
  }
}

void KeyframeChain::Link(const Estimator& est, int i, int j, const KeyframeMotion& to_motion) {
  const KeyframePose from = PoseOf(est.clones()[i]), to = PoseOf(est.clones()[j]);
  const Eigen::Matrix<double, 6, 12> J = BetweenJacobian(from, to);
  KeyframeLink link;
  link.from = from;
  link.to = to;
  link.relative = Between(from, to);
  const Matrix6d cov = J * est.ClonePairCovariance(i, j) * J.transpose();
  link.relative.cov = 0.5 * (cov + cov.transpose());
  link.to_motion = to_motion;
  if (sink_) sink_->OnKeyframeLink(link);
}

void KeyframeChain::OnCloneLeaving(const Estimator& est, int j) {
  if (keyframes_.empty() || est.clones()[j].t_ns != keyframes_.front()) return;
  keyframes_.pop_front();
  motions_.pop_front();
  const int k = keyframes_.empty() ? -1 : CloneAt(est, keyframes_.front());
  if (k < 0) {
    // Its successor is not in the window: the chain breaks and starts again.
    Reset();
    return;
  }
  Link(est, j, k, motions_.front());
}

void KeyframeChain::Flush(const Estimator& est) {
  while (keyframes_.size() >= 2) {
    const int i = CloneAt(est, keyframes_[0]), j = CloneAt(est, keyframes_[1]);
    keyframes_.pop_front();
    motions_.pop_front();
    if (i < 0 || j < 0) continue;
    Link(est, i, j, motions_.front());
  }
}

void KeyframeChain::Reset() {
  keyframes_.clear();
  motions_.clear();
  clones_since_ = 0;
  started_ = false;
}

std::optional<KeyframePose> KeyframeChain::Newest(const Estimator& est) const {
  if (keyframes_.empty()) return std::nullopt;
  const int j = CloneAt(est, keyframes_.back());
  if (j < 0) return std::nullopt;
  return PoseOf(est.clones()[j]);
}

void KeyframeChain::OnFixFused(const Estimator& est, TimeNs t_ns, MeasurementKind kind, int dims,
                               const Eigen::Vector3d& lever_B, const Eigen::Vector3d& z_N,
                               const Eigen::Matrix3d& R) {
  const std::optional<KeyframePose> a = Newest(est);
  if (!a || !sink_) return;
  const NominalState& x = est.state();
  const Vector3d point_N = x.p_NB + x.q_BN.conjugate() * lever_B;
  AnchoredFix f;
  f.t_ns = t_ns;
  f.anchor_t_ns = a->t_ns;
  f.kind = kind;
  f.dims = dims;
  f.offset_N = point_N - a->p_NB;
  f.z_N = z_N;
  f.R = R;
  sink_->OnAnchoredFix(f);
}

}  // namespace vigil
