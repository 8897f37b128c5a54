#include "vigil/backend/backend.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "vigil/backend/preintegration.h"
#include "vigil/core/error.h"

namespace vigil {
namespace {

KeyframePose PoseOf(const EstimateSample& e) { return {e.t_ns, e.p_NB, e.q_BN}; }

PositionFix FixOf(const AnchoredFix& f) {
  PositionFix p;
  p.t_ns = f.t_ns;
  p.dims = f.dims;
  p.offset_N = f.offset_N;
  p.z_N = f.z_N;
  p.R = f.R;
  return p;
}

}  // namespace

Backend::Backend(const BackendOptions& options)
    : options_(options), live_(options.max_correction_mps, options.reset_threshold_m) {
  options_.Validate("backend");
}

Backend::~Backend() = default;

void Backend::OnKeyframeStart(const KeyframeStart& start) {
  if (graph_) EndChain();
  PoseGraphOptions go;
  go.max_nodes = options_.window_keyframes;
  go.loss_scale = options_.loss_scale;
  go.max_iterations = options_.max_iterations;
  go.motion = options_.imu_factors;
  go.imu_noise = start.imu_noise;
  go.g_N = start.g_N;
  graph_ = std::make_unique<PoseGraph>(go);
  last_fix_node_t_ = -1;
  last_fix_final_.reset();
  last_fix_filter_final_.reset();
  if (go.motion) {
    graph_->Start(start.pose, start.motion, start.cov_state);
  } else {
    graph_->Start(start.pose, start.cov);
  }
  DropImuBefore(start.pose.t_ns);
  node_filter_.assign(1, start.pose);
  ++stats_.chains;
  ++stats_.keyframes;
  // Fixes of the old chain's keyframes that never entered are lost with it.
  while (!pending_fixes_.empty() && pending_fixes_.front().anchor_t_ns < start.pose.t_ns) {
    pending_fixes_.pop_front();
    ++stats_.fixes_orphaned;
  }
  AttachPendingFixes();
  dirty_ = true;
}

void Backend::OnKeyframeLink(const KeyframeLink& link) {
  const auto t0 = std::chrono::steady_clock::now();
  if (!graph_ || graph_->node(graph_->size() - 1).t_ns != link.from.t_ns ||
      link.to.t_ns <= link.from.t_ns) {
    return;  // not the chain's next link (a chain that broke): its keyframes never enter
  }
  // The newest node leaves the filter's window: its final estimate there.
  if (link.from.t_ns == last_fix_node_t_) last_fix_filter_final_ = link.from;
  // The new node starts where the filter puts it relative to the newest node's back-end pose:
  // the newest node as the filter estimated it when it entered, mapped to its back-end pose.
  // After a returning fix moved the filter, the new node therefore starts where the fix is, and
  // the link stretched between them is what the solve spreads over the chain.
  const KeyframePose initial = Compose(graph_->node(graph_->size() - 1),
                                       Between(node_filter_.back(), link.to), link.to.t_ns);
  // A node that starts where its link puts it adds no information to the solution: solve only
  // when the link is stretched (the filter was moved by a fix) or fixes came.
  const KeyframePose chained =
      Compose(graph_->node(graph_->size() - 1), link.relative, link.to.t_ns);
  if ((chained.p_NB - initial.p_NB).norm() > 1e-3) dirty_ = true;
  if (graph_->options().motion) {
    // The velocity turned as the node's pose was (the back end's newest node against the
    // filter's estimate of it), the biases as the filter had them; the IMU integrated from the
    // newest node with its current biases.
    const int last = graph_->size() - 1;
    const KeyframePose be = graph_->node(last);
    const Eigen::Quaterniond turn = be.q_BN.conjugate() * node_filter_.back().q_BN;
    NodeMotion motion = link.to_motion;
    motion.v_N = turn * motion.v_N;
    const NodeMotion m_i = graph_->motion(last);
    std::optional<ImuPreintegration> pre;
    if (!imu_.empty() && imu_.front().t_ns <= link.from.t_ns && imu_.back().t_ns >= link.to.t_ns) {
      pre = Preintegrate(imu_, link.from.t_ns, link.to.t_ns, m_i.beta_a, m_i.beta_w,
                         graph_->options().imu_noise);
      ++stats_.imu_links;
    } else {
      ++stats_.imu_links_missing;
    }
    graph_->Append(link.to.t_ns, link.relative, initial, motion, pre ? &*pre : nullptr);
  } else {
    graph_->Append(link.to.t_ns, link.relative, initial);
  }
  // Only the next link integrates the samples: poses-only graphs too, or the samples of the
  // whole flight pile up (40 MB an hour at 200 Hz).
  DropImuBefore(link.to.t_ns);
  appended_ = true;
  node_filter_.push_back(link.to);
  ++stats_.keyframes;
  stats_.window_max = std::max(stats_.window_max, graph_->size());
  AttachPendingFixes();
  stats_.ms_total +=
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

void Backend::AttachPendingFixes() {
  while (!pending_fixes_.empty()) {
    const AnchoredFix& f = pending_fixes_.front();
    const int k = graph_->Find(f.anchor_t_ns);
    if (k < 0) {
      if (f.anchor_t_ns > graph_->node(graph_->size() - 1).t_ns) return;  // still to come
      ++stats_.fixes_orphaned;
    } else {
      graph_->AddPosition(k, FixOf(f));
      NoteFixAt(k);
      ++stats_.fixes;
      dirty_ = true;
    }
    pending_fixes_.pop_front();
  }
}

void Backend::OnImu(const ImuSample& imu) {
  if (!imu_.empty() && imu.t_ns <= imu_.back().t_ns) return;  // the filter's order is kept
  imu_.push_back(imu);
  // Before the first keyframe only the newest sample can be needed (the one before it).
  if (!graph_ && imu_.size() > 1) imu_.erase(imu_.begin(), imu_.end() - 1);
  stats_.imu_held_max = std::max(stats_.imu_held_max, imu_.size());
}

void Backend::DropImuBefore(TimeNs t_ns) {
  // Keep the last sample at or before t_ns: the interpolation at the next link's start needs it.
  std::size_t k = 0;
  while (k + 1 < imu_.size() && imu_[k + 1].t_ns <= t_ns) ++k;
  imu_.erase(imu_.begin(), imu_.begin() + static_cast<std::ptrdiff_t>(k));
}

void Backend::OnAnchoredFix(const AnchoredFix& fix) {
  if (graph_) {
    if (const int k = graph_->Find(fix.anchor_t_ns); k >= 0) {
      graph_->AddPosition(k, FixOf(fix));
      NoteFixAt(k);
      ++stats_.fixes;
      dirty_ = true;
      return;
    }
  }
  pending_fixes_.push_back(fix);
  if (graph_) AttachPendingFixes();
}

void Backend::NoteFixAt(int node) {
  const TimeNs t = graph_->node(node).t_ns;
  if (last_fix_node_t_ >= 0 && t > last_fix_node_t_) {
    // The end of an outage: a node between this one and the last fixed one had no fix (or the
    // last fixed one has left the window).
    const int previous = graph_->Find(last_fix_node_t_);
    if (previous < 0 || node - previous > 1) gap_closed_ = true;
  }
  if (t > last_fix_node_t_) last_fix_filter_final_.reset();
  last_fix_node_t_ = std::max(last_fix_node_t_, t);
}

std::optional<Backend::NodePair> Backend::LastFixedNode() const {
  if (last_fix_node_t_ < 0) return std::nullopt;
  if (graph_) {
    if (const int k = graph_->Find(last_fix_node_t_); k >= 0) {
      return NodePair{node_filter_[static_cast<std::size_t>(k)], graph_->node(k)};
    }
  }
  return last_fix_final_;
}

PoseSample Backend::Trailing(const Sample& s) const {
  std::optional<NodePair> a = LastFixedNode();
  if (!a) return {s.t_ns, s.filter.p_NB, s.filter.q_BN};
  if (last_fix_filter_final_) a->filter = *last_fix_filter_final_;  // the filter's final estimate
  return Written(s, *a);
}

void Backend::AddEstimate(const EstimateSample& estimate,
                          const std::optional<KeyframePose>& keyframe) {
  Sample s;
  s.t_ns = estimate.t_ns;
  s.filter = PoseOf(estimate);
  s.keyframe = keyframe;
  samples_.push_back(std::move(s));
  stats_.held_max = std::max(stats_.held_max, samples_.size());
  Release(false);
}

void Backend::Solve() {
  if (!graph_ || !dirty_) return;
  const SolveReport rep = graph_->Optimize();
  dirty_ = false;
  gap_closed_ = false;
  keyframes_since_solve_ = 0;
  ++stats_.solves;
  solve_ms_.Add(rep.ms);
  stats_.solve_ms_max = std::max(stats_.solve_ms_max, rep.ms);
}

void Backend::Step() {
  if (!graph_) return;
  // One solve per keyframe at most: fixes wait for the next node (they come at 5 Hz; a solve
  // per fix would cost the filter's time for nothing the written trajectory needs now). While
  // the fixes are continuous, one every solve_every_keyframes; at an outage's end, at once.
  if (!appended_ && graph_->size() <= options_.window_keyframes) return;
  if (appended_) ++keyframes_since_solve_;
  appended_ = false;
  const auto t0 = std::chrono::steady_clock::now();
  if (gap_closed_ || keyframes_since_solve_ >= options_.solve_every_keyframes) Solve();
  bool released = false;
  while (graph_->size() > options_.window_keyframes) {
    const KeyframePose be = graph_->MarginalizeOldest();
    const NodePair left{node_filter_.front(), be};
    if (left.filter.t_ns == last_fix_node_t_) last_fix_final_ = left;
    final_nodes_.push_back(left);
    node_filter_.pop_front();
    released = true;
  }
  if (released) Release(false);
  stats_.ms_total +=
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

PoseSample Backend::Written(const Sample& s, const NodePair& node) {
  // Translation only: a poses-only graph knows a node's position better than the filter did (its
  // fixes smoothed with those of its neighbours) but not its attitude. Composed in the node's body
  // frame, a yaw the graph holds 10° from the filter's at the sample's time (the start, whose
  // heading comes from the course) moved a sample 30 m ahead by 5 m; and after the last fix a turn
  // of 0.05° about the node would move a trailing 3 km by 2.6 m.
  return {s.t_ns, s.filter.p_NB + (node.be.p_NB - node.filter.p_NB), s.filter.q_BN};
}

void Backend::Release(bool all) {
  while (!samples_.empty()) {
    const Sample& s = samples_.front();
    if (!s.keyframe) {
      written_.push_back({s.t_ns, s.filter.p_NB, s.filter.q_BN});
      samples_.pop_front();
      continue;
    }
    const TimeNs k = s.keyframe->t_ns;
    if (k > last_fix_node_t_) {
      // No fix at or after its keyframe (yet): the chain since the last fixed node holds only the
      // filter's relative poses, without the absolute information the filter kept fusing (baro,
      // gravity, the camera's ground), so the filter's own pose is written, carried by the last
      // fixed node's correction. Final once its keyframe has left the window, or at the end.
      const bool final = all || !graph_ || graph_->node(0).t_ns > k;
      if (!final) return;
      written_.push_back(Trailing(s));
      samples_.pop_front();
      continue;
    }
    // A final node: the sample's own, or (a keyframe that never entered) the newest before it.
    while (final_nodes_.size() > 1 && final_nodes_[1].filter.t_ns <= k) final_nodes_.pop_front();
    if (!final_nodes_.empty() && final_nodes_.front().filter.t_ns == k) {
      written_.push_back(Written(s, {*s.keyframe, final_nodes_.front().be}));
      samples_.pop_front();
      continue;
    }
    if (!all) return;
    // The chain ends: the sample's node in the graph, or the newest node before its keyframe.
    int n = -1;
    if (graph_) {
      for (int j = graph_->size() - 1; j >= 0; --j) {
        if (graph_->node(j).t_ns <= k) {
          n = j;
          break;
        }
      }
    }
    if (n >= 0) {
      // Its own node, with the filter's estimate of it at the sample's time; or the newest node
      // before its keyframe, with the filter's estimate of that node when it entered.
      const KeyframePose& filter = graph_->node(n).t_ns == k ? *s.keyframe : node_filter_[n];
      written_.push_back(Written(s, {filter, graph_->node(n)}));
    } else if (!final_nodes_.empty() && final_nodes_.front().filter.t_ns <= k) {
      written_.push_back(Written(s, final_nodes_.front()));
    } else {
      written_.push_back({s.t_ns, s.filter.p_NB, s.filter.q_BN});
    }
    samples_.pop_front();
  }
}

void Backend::EndChain() {
  Solve();
  Release(true);
  graph_.reset();
  node_filter_.clear();
  final_nodes_.clear();
}

void Backend::Finish() {
  if (graph_) {
    EndChain();
  } else {
    Release(true);
  }
  stats_.resets = live_.resets();
}

void Backend::TakeWritten(std::vector<PoseSample>* out) {
  out->insert(out->end(), written_.begin(), written_.end());
  written_.clear();
}

LiveOutput Backend::Live(const NavOutput& out) { return live_.Next(out.estimate); }

SmootherStats Backend::stats() const {
  SmootherStats s = stats_;
  s.solve_ms_mean = solve_ms_.Mean();
  s.solve_ms_p99 = solve_ms_.Quantile(0.99);
  s.resets = live_.resets();
  s.live_step_max_m = live_.live_step_max_m();
  s.filter_step_max_m = live_.filter_step_max_m();
  return s;
}

}  // namespace vigil
