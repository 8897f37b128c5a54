// The back end's pose graph (issue 14, docs/backend.md): the front end's keyframe poses (nodes),
// each linked to the one before by the relative pose the filter estimated between them with its
// covariance, held to the world by position fixes (GPS, map matches) under a robust loss, and by
// the prior the nodes that left the window left behind. A sliding window of at most
// options.max_nodes nodes, solved with Ceres; the oldest node leaves by marginalisation: the
// factors that touch it, linearised at the current estimate, and its error eliminated (the Schur
// complement) make a Gaussian prior on the next node.
//
// Each node is (p_NB, q_BN) with the filter's error convention, p_t = p + δp, R_t = Exp(δθ) R
// (math.md §3.1), so that the relative-pose covariance of navigator/keyframes.h applies as it is.
// The factors, as residuals r (each whitened by the square root of its information):
//   prior      r = S [p − p̄; Log(R R̄ᵀ)] + e
//   between    r = S [R_BN,i (p_j − p_i) − Δp; Log(R_BN,j R_BN,iᵀ ΔRᵀ)]
//   position   r = S (p + R_BNᵀ o_B − z)_(x, y[, z])
// With options.motion the nodes also carry the velocity v_N and the biases b = [β_a; β_ω]
// (tangent [δp, δθ, δv, δβ_a, δβ_ω], 15 per node), consecutive nodes are linked as well by the
// IMU preintegrated between them (factors.h PreintegratedImuResidual) and by the biases' random
// walk, and the prior covers the whole state: the links' relative poses then tie positions to
// velocities whose changes the accelerometer measured, instead of chaining independent steps.
#pragma once

#include <Eigen/Core>
#include <deque>
#include <memory>
#include <vector>

#include "vigil/backend/preintegration.h"
#include "vigil/core/time.h"
#include "vigil/navigator/keyframes.h"
#include "vigil/sensors/types.h"

namespace ceres {
class Problem;
class Manifold;
}  // namespace ceres

namespace vigil {

struct PoseGraphOptions {
  int max_nodes = 300;  ///< nodes held before the oldest is marginalised (MarginalizeOldest)
  /// Scale of the Cauchy loss on position fixes, in σ of the whitened residual: a fix this far
  /// off weighs half as much as at zero; 0: no robust loss.
  double loss_scale = 3.0;
  int max_iterations = 20;  ///< Levenberg–Marquardt iterations per Optimize
  /// Smallest σ of a relative pose's or prior's components (m, rad) in the square root of its
  /// information: a keeps a degenerate covariance (a static pair of clones) solvable.
  double min_sigma = 1e-6;
  /// Convergence: relative change of the cost, and of the parameters, per iteration.
  double function_tolerance = 1e-8;
  double parameter_tolerance = 1e-8;
  /// Nodes with velocity and biases, linked by IMU factors (the header's comment): Start and
  /// Append with a NodeMotion and the preintegration. The IMU model of the filter: its noise
  /// (the preintegration carries the samples' own; the biases' walk is weighted from this) and
  /// gravity in N.
  bool motion = false;
  ImuNoise imu_noise;
  Eigen::Vector3d g_N = Eigen::Vector3d(0.0, 0.0, 9.81);
};

/// What a node carries besides its pose with PoseGraphOptions::motion.
using NodeMotion = KeyframeMotion;

/// A position fix of the point at offset_B from a node in the node's body frame (a lever arm,
/// turning with the node) and then offset_N in N (a displacement the front end measured):
/// z ~ N(p_NB + R_BNᵀ offset_B + offset_N, R); dims 2 measures x and y only.
struct PositionFix {
  TimeNs t_ns = 0;
  int dims = 3;
  Eigen::Vector3d offset_B = Eigen::Vector3d::Zero();
  Eigen::Vector3d offset_N = Eigen::Vector3d::Zero();
  Eigen::Vector3d z_N = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
};

struct SolveReport {
  int iterations = 0;
  double cost_initial = 0.0;
  double cost_final = 0.0;
  double ms = 0.0;  ///< wall time of the solve
  bool usable = false;
};

/// The square root S of the information of covariance `cov` (SᵀS = cov⁻¹), each σ floored at
/// min_sigma: cov is first symmetrised and its eigenvalues raised to min_sigma².
Eigen::MatrixXd SqrtInformation(const Eigen::MatrixXd& cov, double min_sigma);

class PoseGraph {
 public:
  explicit PoseGraph(const PoseGraphOptions& options = {});
  ~PoseGraph();
  PoseGraph(const PoseGraph&) = delete;
  PoseGraph& operator=(const PoseGraph&) = delete;

  /// Starts the graph at `node` with a prior of covariance `cov` over its [δp, δθ].
  void Start(const KeyframePose& node, const Matrix6d& cov);
  /// With options.motion: starts at `node` and `motion` with a prior of covariance `cov` over
  /// [δp, δθ, δv, δβ_a, δβ_ω].
  void Start(const KeyframePose& node, const NodeMotion& motion, const Matrix15d& cov);
  /// Appends node t_ns after the newest, linked to it by `relative` (Between(newest, node) with
  /// its covariance); it starts at `initial`.
  void Append(TimeNs t_ns, const RelativePose& relative, const KeyframePose& initial);
  /// Appends node t_ns starting at newest ⊕ relative.
  void Append(TimeNs t_ns, const RelativePose& relative);
  /// With options.motion: appends node pre.t_j_ns after the newest (at pre.t_i_ns), linked by
  /// `relative`, by the IMU preintegrated between them and by the biases' walk; it starts at
  /// `initial` and `motion`. `pre` may be null (the samples were missing): the node's velocity
  /// and biases then get a weak prior at `motion` instead (σ 100 m/s, and the walk).
  void Append(TimeNs t_ns, const RelativePose& relative, const KeyframePose& initial,
              const NodeMotion& motion, const ImuPreintegration* pre);
  /// A position fix of node k (0: the oldest), under the robust loss.
  void AddPosition(int k, const PositionFix& fix);
  /// Solves the window (Levenberg–Marquardt, sparse normal Cholesky).
  SolveReport Optimize();
  /// Removes the oldest node (at least two nodes): the factors that touch it are linearised at
  /// the current estimate (robust weights included) and its error eliminated into a prior on the
  /// next node. Returns the removed node's final estimate.
  KeyframePose MarginalizeOldest();

  bool started() const { return !nodes_.empty(); }
  int size() const { return static_cast<int>(nodes_.size()); }
  /// Node k's current estimate.
  KeyframePose node(int k) const;
  /// Node k's velocity and biases (zero without options.motion).
  NodeMotion motion(int k) const;
  /// Tangent dimensions per node: 6, or 15 with options.motion.
  int node_dims() const { return options_.motion ? 15 : 6; }
  /// Node index of the node at t_ns, or -1.
  int Find(TimeNs t_ns) const;
  /// Sets node k's estimate (tests; a caller that knows better).
  void SetEstimate(int k, const KeyframePose& pose);
  /// Sets node k's velocity and biases (options.motion).
  void SetMotion(int k, const NodeMotion& motion);
  int num_positions() const { return num_positions_; }
  const PoseGraphOptions& options() const { return options_; }

  /// The Gauss–Newton system of every factor over the window at the current estimate,
  /// node_dims() columns per node (oldest first) with the robust weights applied: H = JᵀJ, b = Jᵀr.
  void Linearize(Eigen::MatrixXd* H, Eigen::VectorXd* b) const;
  /// The marginal covariance of the nodes' errors (H⁻¹), node_dims() per node: for tests.
  Eigen::MatrixXd Covariance() const;

 private:
  struct Node;
  /// A prior r = S δx + e on `node`, over its node_dims() tangent.
  void AddPrior(Node& node, const Eigen::MatrixXd& S, const Eigen::VectorXd& e);
  Node& AddNode(TimeNs t_ns, const KeyframePose& pose, const NodeMotion& motion);
  /// The node's parameter blocks, in tangent order.
  std::vector<double*> Blocks(const Node& n) const;

  PoseGraphOptions options_;
  std::unique_ptr<ceres::Manifold> quaternion_manifold_;  ///< before problem_: outlives it
  std::unique_ptr<ceres::Problem> problem_;
  std::deque<std::unique_ptr<Node>> nodes_;  ///< oldest first; parameter blocks stay in place
  int num_positions_ = 0;
};

}  // namespace vigil
