// The global back end (issue 14, docs/backend.md): a sliding-window pose graph (pose_graph.h)
// over the front end's keyframe chain (navigator/keyframes.h), held to the world by the GPS
// fixes the filter fused, behind the real-time filter. The transform chain from the front end to
// the global output, for a filter pose X(t) whose keyframe (node frame) is k:
//   written(t) = X(t) + (p_k^BE − p_k^F),   attitude: the filter's
// with p_k^F the filter's estimate of keyframe k when X(t) was made and p_k^BE the back end's
// final estimate of it: the filter's pose shifted by the correction the graph made to its node's
// position, not rotated by the node's attitude, which a poses-only graph does not know better than
// the filter (docs/backend.md, "Frames"). After the last node a fix is tied to, the chain holds
// only the filter's relative poses, without the absolute information the filter kept fusing, so a
// sample there is shifted by that node's correction instead. The written trajectory is therefore
// late: a sample is final when its keyframe leaves the window (or at the end). The live output is
// the filter's X(t) itself, approached at a bounded rate when it jumps (LiveOutput): the filter
// fuses every fix the graph holds, so the graph knows nothing of the present that the filter does
// not (its newest node lags the filter by the MSCKF's window), and only the past gains from the
// smoothing.
#pragma once

#include <deque>
#include <memory>
#include <optional>
#include <vector>

#include "vigil/backend/pose_graph.h"
#include "vigil/core/stats.h"
#include "vigil/pipeline/smoother.h"

namespace vigil {

class Backend : public TrajectorySmoother {
 public:
  /// Throws InputError for options out of range (BackendOptions::Validate).
  explicit Backend(const BackendOptions& options);
  ~Backend() override;

  void OnKeyframeStart(const KeyframeStart& start) override;
  void OnKeyframeLink(const KeyframeLink& link) override;
  void OnAnchoredFix(const AnchoredFix& fix) override;
  void OnImu(const ImuSample& imu) override;
  void AddEstimate(const EstimateSample& estimate,
                   const std::optional<KeyframePose>& keyframe) override;
  void Step() override;
  void Finish() override;
  void TakeWritten(std::vector<PoseSample>* out) override;
  LiveOutput Live(const NavOutput& out) override;
  SmootherStats stats() const override;

  /// The pose graph of the current chain (null before the first keyframe).
  const PoseGraph* graph() const { return graph_.get(); }

 private:
  struct Sample {
    TimeNs t_ns = 0;
    KeyframePose filter;                   ///< the filter's pose
    std::optional<KeyframePose> keyframe;  ///< its keyframe as the filter estimated it then
  };
  void Solve();
  /// Writes the samples whose keyframe is final; all of them when `all` (the chain ends).
  void Release(bool all);
  /// A node as the filter estimated it (when it entered, or at a sample's time), and its
  /// back-end pose.
  struct NodePair {
    KeyframePose filter, be;
  };
  /// The written pose of a sample: the filter's, shifted by the correction of its node,
  /// node.be − node.filter, in position (docs/backend.md, "Frames").
  static PoseSample Written(const Sample& s, const NodePair& node);
  /// The newest node a fix is tied to (nullopt: no fix in this chain yet).
  std::optional<NodePair> LastFixedNode() const;
  /// The written pose of a sample after the last fixed node: the filter's pose carried by that
  /// node's correction (the graph holds nothing after it that the filter lacked).
  PoseSample Trailing(const Sample& s) const;
  void NoteFixAt(int node);
  void EndChain();
  /// Drops the IMU samples no later link needs: those before the last one at or before t_ns.
  void DropImuBefore(TimeNs t_ns);
  void AttachPendingFixes();

  BackendOptions options_;
  std::unique_ptr<PoseGraph> graph_;
  /// The filter's estimate of each node of graph_ when it entered (the link's `to`).
  std::deque<KeyframePose> node_filter_;
  /// Nodes that left the window (their final back-end pose), kept while samples tied to them
  /// wait.
  std::deque<NodePair> final_nodes_;
  std::deque<AnchoredFix> pending_fixes_;   ///< fixes of keyframes not yet in the graph
  TimeNs last_fix_node_t_ = -1;             ///< the newest node a fix is tied to, this chain
  std::optional<NodePair> last_fix_final_;  ///< that node once it left the window
  /// Its final estimate in the filter (the link from it), in the frame of the later samples.
  std::optional<KeyframePose> last_fix_filter_final_;
  /// IMU samples from the newest node's time on (the one before it included): what the next
  /// link integrates (bounded by the filter's clone window).
  std::vector<ImuSample> imu_;
  std::deque<Sample> samples_;  ///< written estimates not yet final
  std::vector<PoseSample> written_;
  bool dirty_ = false;     ///< new information (fixes, a stretched link) since the last solve
  bool appended_ = false;  ///< a node entered since the last Step
  int keyframes_since_solve_ = 0;  ///< nodes appended since the last solve
  bool gap_closed_ = false;        ///< a fix came after a node without any since the last solve

  LiveOutputShaper live_;  ///< the live output

  SmootherStats stats_;
  TimingHistogram solve_ms_;  ///< constant memory
};

}  // namespace vigil
