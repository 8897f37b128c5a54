#include "vigil/backend/pose_graph.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <ceres/autodiff_cost_function.h>
#include <ceres/autodiff_manifold.h>
#include <ceres/crs_matrix.h>
#include <ceres/loss_function.h>
#include <ceres/problem.h>
#include <ceres/solver.h>
#include <chrono>
#include <cmath>
#include <string>

#include "vigil/backend/factors.h"
#include "vigil/core/error.h"

namespace vigil {
namespace {

using backend_detail::BetweenResidual;
using backend_detail::BiasWalkResidual;
using backend_detail::LeftQuaternionPlus;
using backend_detail::PositionResidual;
using backend_detail::PreintegratedImuResidual;
using backend_detail::PriorResidual;
using backend_detail::StatePriorResidual;

/// Residuals and dense Jacobian (tangent space, robust weights applied) of `blocks` over
/// `params`, in their order.
void EvaluateBlocks(ceres::Problem& problem, const std::vector<double*>& params,
                    const std::vector<ceres::ResidualBlockId>& blocks, Eigen::MatrixXd* J,
                    Eigen::VectorXd* r) {
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = params;
  eo.residual_blocks = blocks;
  eo.apply_loss_function = true;
  double cost = 0.0;
  std::vector<double> res;
  ceres::CRSMatrix crs;
  VIGIL_CHECK(problem.Evaluate(eo, &cost, &res, nullptr, &crs), "pose graph: evaluation failed");
  J->setZero(crs.num_rows, crs.num_cols);
  for (int row = 0; row < crs.num_rows; ++row) {
    for (int k = crs.rows[row]; k < crs.rows[row + 1]; ++k) (*J)(row, crs.cols[k]) = crs.values[k];
  }
  *r = Eigen::Map<const Eigen::VectorXd>(res.data(), static_cast<Eigen::Index>(res.size()));
}

}  // namespace

struct PoseGraph::Node {
  TimeNs t_ns = 0;
  double p[3] = {0.0, 0.0, 0.0};
  double q[4] = {0.0, 0.0, 0.0, 1.0};            ///< q_BN, Eigen's (x, y, z, w)
  double v[3] = {0.0, 0.0, 0.0};                 ///< v_N (options.motion)
  double b[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};  ///< [β_a; β_ω] (options.motion)
  ceres::ResidualBlockId prior = nullptr;
  ceres::ResidualBlockId link_to_next = nullptr;
  ceres::ResidualBlockId imu_to_next = nullptr;   ///< the IMU factor to the next node, or null
  ceres::ResidualBlockId walk_to_next = nullptr;  ///< the biases' walk to the next node
  ceres::ResidualBlockId motion_prior = nullptr;  ///< weak prior of a node without IMU
  std::vector<ceres::ResidualBlockId> positions;

  KeyframePose Pose() const {
    KeyframePose k;
    k.t_ns = t_ns;
    k.p_NB = Eigen::Map<const Eigen::Vector3d>(p);
    k.q_BN = Eigen::Map<const Eigen::Quaterniond>(q);
    return k;
  }
  void Set(const KeyframePose& k) {
    Eigen::Map<Eigen::Vector3d> p_NB(p);
    Eigen::Map<Eigen::Quaterniond> q_BN(q);
    p_NB = k.p_NB;
    q_BN = k.q_BN.normalized();
  }
  NodeMotion Motion() const {
    NodeMotion m;
    m.v_N = Eigen::Map<const Eigen::Vector3d>(v);
    m.beta_a = Eigen::Map<const Eigen::Vector3d>(b);
    m.beta_w = Eigen::Map<const Eigen::Vector3d>(b + 3);
    return m;
  }
  void SetMotion(const NodeMotion& m) {
    Eigen::Map<Eigen::Vector3d> v_N(v), beta_a(b), beta_w(b + 3);
    v_N = m.v_N;
    beta_a = m.beta_a;
    beta_w = m.beta_w;
  }
};

Eigen::MatrixXd SqrtInformation(const Eigen::MatrixXd& cov, double min_sigma) {
  const Eigen::MatrixXd C = 0.5 * (cov + cov.transpose());
  if (!C.allFinite()) throw InputError("pose graph: a covariance is not finite");
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(C);
  const Eigen::VectorXd lambda = es.eigenvalues().cwiseMax(min_sigma * min_sigma);
  // S = Λ^(-1/2) Vᵀ: SᵀS = V Λ⁻¹ Vᵀ = cov⁻¹.
  return lambda.cwiseSqrt().cwiseInverse().asDiagonal() * es.eigenvectors().transpose();
}

PoseGraph::PoseGraph(const PoseGraphOptions& options) : options_(options) {
  if (options_.max_nodes < 2) throw InputError("pose graph: max_nodes must be at least 2");
  if (!(options_.loss_scale >= 0.0)) throw InputError("pose graph: loss_scale must be >= 0");
  if (options_.max_iterations < 1) throw InputError("pose graph: max_iterations must be >= 1");
  if (!(options_.min_sigma > 0.0)) throw InputError("pose graph: min_sigma must be > 0");
  quaternion_manifold_ = std::make_unique<ceres::AutoDiffManifold<LeftQuaternionPlus, 4, 3>>();
  ceres::Problem::Options po;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.enable_fast_removal = true;
  problem_ = std::make_unique<ceres::Problem>(po);
}

PoseGraph::~PoseGraph() = default;

void PoseGraph::AddPrior(Node& node, const Eigen::MatrixXd& S, const Eigen::VectorXd& e) {
  if (!options_.motion) {
    auto* f = new ceres::AutoDiffCostFunction<PriorResidual, 6, 3, 4>(
        new PriorResidual{Eigen::Map<const Eigen::Vector3d>(node.p),
                          Eigen::Map<const Eigen::Quaterniond>(node.q), S, e});
    node.prior = problem_->AddResidualBlock(f, nullptr, node.p, node.q);
    return;
  }
  auto* f =
      new ceres::AutoDiffCostFunction<StatePriorResidual, 15, 3, 4, 3, 6>(new StatePriorResidual{
          Eigen::Map<const Eigen::Vector3d>(node.p), Eigen::Map<const Eigen::Vector3d>(node.v),
          Eigen::Map<const Eigen::Quaterniond>(node.q),
          Eigen::Map<const Eigen::Matrix<double, 6, 1>>(node.b), S, e});
  node.prior = problem_->AddResidualBlock(f, nullptr, node.p, node.q, node.v, node.b);
}

PoseGraph::Node& PoseGraph::AddNode(TimeNs t_ns, const KeyframePose& pose,
                                    const NodeMotion& motion) {
  Node& n = *nodes_.emplace_back(std::make_unique<Node>());
  n.t_ns = t_ns;
  n.Set(pose);
  problem_->AddParameterBlock(n.p, 3);
  problem_->AddParameterBlock(n.q, 4, quaternion_manifold_.get());
  if (options_.motion) {
    n.SetMotion(motion);
    problem_->AddParameterBlock(n.v, 3);
    problem_->AddParameterBlock(n.b, 6);
  }
  return n;
}

std::vector<double*> PoseGraph::Blocks(const Node& n) const {
  auto* m = const_cast<Node*>(&n);
  if (options_.motion) return {m->p, m->q, m->v, m->b};
  return {m->p, m->q};
}

void PoseGraph::Start(const KeyframePose& pose, const Matrix6d& cov) {
  VIGIL_CHECK(nodes_.empty(), "PoseGraph::Start: the graph has started");
  if (!pose.p_NB.allFinite() || !pose.q_BN.coeffs().allFinite()) {
    throw InputError("pose graph: the first keyframe is not finite");
  }
  VIGIL_CHECK(!options_.motion, "PoseGraph::Start: a graph with motion starts with a NodeMotion");
  const Eigen::MatrixXd S = SqrtInformation(cov, options_.min_sigma);
  Node& n = AddNode(pose.t_ns, pose, {});
  AddPrior(n, S, Eigen::VectorXd::Zero(6));
}

void PoseGraph::Start(const KeyframePose& pose, const NodeMotion& motion, const Matrix15d& cov) {
  VIGIL_CHECK(nodes_.empty(), "PoseGraph::Start: the graph has started");
  VIGIL_CHECK(options_.motion, "PoseGraph::Start: a graph without motion starts with a pose");
  if (!pose.p_NB.allFinite() || !pose.q_BN.coeffs().allFinite() || !motion.v_N.allFinite() ||
      !motion.beta_a.allFinite() || !motion.beta_w.allFinite()) {
    throw InputError("pose graph: the first keyframe is not finite");
  }
  const Eigen::MatrixXd S = SqrtInformation(cov, options_.min_sigma);
  Node& n = AddNode(pose.t_ns, pose, motion);
  AddPrior(n, S, Eigen::VectorXd::Zero(15));
}

void PoseGraph::Append(TimeNs t_ns, const RelativePose& relative) {
  VIGIL_CHECK(!nodes_.empty(), "PoseGraph::Append: the graph has not started");
  Append(t_ns, relative, Compose(nodes_.back()->Pose(), relative, t_ns));
}

void PoseGraph::Append(TimeNs t_ns, const RelativePose& relative, const KeyframePose& initial) {
  VIGIL_CHECK(!nodes_.empty(), "PoseGraph::Append: the graph has not started");
  VIGIL_CHECK(t_ns > nodes_.back()->t_ns, "PoseGraph::Append: nodes must come in time order");
  if (!relative.dp_B.allFinite() || !relative.dq.coeffs().allFinite() ||
      !initial.p_NB.allFinite() || !initial.q_BN.coeffs().allFinite()) {
    throw InputError("pose graph: the link to t = " + std::to_string(t_ns) + " ns is not finite");
  }
  VIGIL_CHECK(!options_.motion, "PoseGraph::Append: a graph with motion appends a NodeMotion");
  const Matrix6d S = SqrtInformation(relative.cov, options_.min_sigma);  // throws first
  Node& prev = *nodes_.back();
  Node& n = AddNode(t_ns, initial, {});
  auto* f = new ceres::AutoDiffCostFunction<BetweenResidual, 6, 3, 4, 3, 4>(
      new BetweenResidual{relative.dp_B, relative.dq.normalized(), S});
  prev.link_to_next = problem_->AddResidualBlock(f, nullptr, prev.p, prev.q, n.p, n.q);
}

void PoseGraph::Append(TimeNs t_ns, const RelativePose& relative, const KeyframePose& initial,
                       const NodeMotion& motion, const ImuPreintegration* pre) {
  VIGIL_CHECK(!nodes_.empty(), "PoseGraph::Append: the graph has not started");
  VIGIL_CHECK(options_.motion, "PoseGraph::Append: a graph without motion appends a pose");
  VIGIL_CHECK(t_ns > nodes_.back()->t_ns, "PoseGraph::Append: nodes must come in time order");
  const std::string at = "pose graph: the link to t = " + std::to_string(t_ns) + " ns";
  if (!relative.dp_B.allFinite() || !relative.dq.coeffs().allFinite() ||
      !initial.p_NB.allFinite() || !initial.q_BN.coeffs().allFinite() || !motion.v_N.allFinite() ||
      !motion.beta_a.allFinite() || !motion.beta_w.allFinite()) {
    throw InputError(at + " is not finite");
  }
  if (pre && (pre->t_i_ns != nodes_.back()->t_ns || pre->t_j_ns != t_ns)) {
    throw InputError(at + ": the IMU was preintegrated over another interval");
  }
  const Matrix6d S = SqrtInformation(relative.cov, options_.min_sigma);  // throws first
  Eigen::Matrix<double, 9, 9> S_imu = Eigen::Matrix<double, 9, 9>::Zero();
  if (pre) S_imu = SqrtInformation(pre->cov, options_.min_sigma);
  Node& prev = *nodes_.back();
  Node& n = AddNode(t_ns, initial, motion);
  prev.link_to_next = problem_->AddResidualBlock(
      new ceres::AutoDiffCostFunction<BetweenResidual, 6, 3, 4, 3, 4>(
          new BetweenResidual{relative.dp_B, relative.dq.normalized(), S}),
      nullptr, prev.p, prev.q, n.p, n.q);
  if (pre) {
    prev.imu_to_next = problem_->AddResidualBlock(
        new ceres::AutoDiffCostFunction<PreintegratedImuResidual, 9, 3, 4, 3, 6, 3, 4, 3>(
            new PreintegratedImuResidual{*pre, options_.g_N, S_imu}),
        nullptr, prev.p, prev.q, prev.v, prev.b, n.p, n.q, n.v);
  } else {
    // No IMU between them: the velocity only weakly held where the filter had it.
    Eigen::Matrix<double, 15, 15> Sm = Eigen::Matrix<double, 15, 15>::Zero();
    Sm.block<3, 3>(6, 6) = Eigen::Matrix3d::Identity() / 100.0;
    n.motion_prior = problem_->AddResidualBlock(
        new ceres::AutoDiffCostFunction<StatePriorResidual, 15, 3, 4, 3, 6>(new StatePriorResidual{
            initial.p_NB, motion.v_N, initial.q_BN.normalized(),
            (Eigen::Matrix<double, 6, 1>() << motion.beta_a, motion.beta_w).finished(), Sm,
            Eigen::Matrix<double, 15, 1>::Zero()}),
        nullptr, n.p, n.q, n.v, n.b);
  }
  // The biases' random walk over the interval, floored so that a zero density stays solvable.
  const double dt = std::max(ToSeconds(t_ns - prev.t_ns), 1e-9);
  Eigen::Matrix<double, 6, 1> w;
  w << Eigen::Vector3d::Constant(
      1.0 / std::max(options_.imu_noise.accel_random_walk * std::sqrt(dt), options_.min_sigma)),
      Eigen::Vector3d::Constant(
          1.0 / std::max(options_.imu_noise.gyro_random_walk * std::sqrt(dt), options_.min_sigma));
  prev.walk_to_next = problem_->AddResidualBlock(
      new ceres::AutoDiffCostFunction<BiasWalkResidual, 6, 6, 6>(new BiasWalkResidual{w}), nullptr,
      prev.b, n.b);
}

void PoseGraph::AddPosition(int k, const PositionFix& fix) {
  VIGIL_CHECK(k >= 0 && k < size(), "PoseGraph::AddPosition: no such node");
  if (fix.dims != 2 && fix.dims != 3)
    throw InputError("pose graph: a position fix has 2 or 3 dims");
  if (!fix.z_N.allFinite() || !fix.offset_B.allFinite() || !fix.offset_N.allFinite()) {
    throw InputError("pose graph: position fix at t = " + std::to_string(fix.t_ns) +
                     " ns is not finite");
  }
  Node& n = *nodes_[k];
  const Eigen::MatrixXd S =
      SqrtInformation(fix.R.topLeftCorner(fix.dims, fix.dims), options_.min_sigma);
  ceres::LossFunction* loss =
      options_.loss_scale > 0.0 ? new ceres::CauchyLoss(options_.loss_scale) : nullptr;
  ceres::CostFunction* f = nullptr;
  if (fix.dims == 3) {
    f = new ceres::AutoDiffCostFunction<PositionResidual<3>, 3, 3, 4>(
        new PositionResidual<3>{fix.offset_B, fix.offset_N, fix.z_N, S});
  } else {
    f = new ceres::AutoDiffCostFunction<PositionResidual<2>, 2, 3, 4>(
        new PositionResidual<2>{fix.offset_B, fix.offset_N, fix.z_N, S});
  }
  n.positions.push_back(problem_->AddResidualBlock(f, loss, n.p, n.q));
  ++num_positions_;
}

SolveReport PoseGraph::Optimize() {
  SolveReport rep;
  if (nodes_.empty()) return rep;
  const auto t0 = std::chrono::steady_clock::now();
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  so.max_num_iterations = options_.max_iterations;
  so.function_tolerance = options_.function_tolerance;
  so.parameter_tolerance = options_.parameter_tolerance;
  so.gradient_tolerance = 1e-4 * options_.function_tolerance;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  so.num_threads = 1;
  std::string why;
  if (!so.IsValid(&why)) so.linear_solver_type = ceres::DENSE_QR;  // Ceres without sparse support
  ceres::Solver::Summary summary;
  ceres::Solve(so, problem_.get(), &summary);
  rep.iterations = static_cast<int>(summary.iterations.size());
  rep.cost_initial = summary.initial_cost;
  rep.cost_final = summary.final_cost;
  rep.usable = summary.IsSolutionUsable();
  rep.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  for (auto& n : nodes_) {
    Eigen::Map<Eigen::Quaterniond> q_BN(n->q);
    q_BN.normalize();
  }
  return rep;
}

KeyframePose PoseGraph::MarginalizeOldest() {
  VIGIL_CHECK(nodes_.size() >= 2, "PoseGraph::MarginalizeOldest: needs two nodes");
  Node& old = *nodes_[0];
  Node& next = *nodes_[1];
  std::vector<ceres::ResidualBlockId> blocks = old.positions;
  for (ceres::ResidualBlockId id :
       {old.prior, old.link_to_next, old.imu_to_next, old.walk_to_next, old.motion_prior}) {
    if (id) blocks.push_back(id);
  }
  std::vector<double*> params = Blocks(old);
  for (double* x : Blocks(next)) params.push_back(x);
  Eigen::MatrixXd J;
  Eigen::VectorXd r;
  EvaluateBlocks(*problem_, params, blocks, &J, &r);
  // H = JᵀJ, b = Jᵀr over [x_old, x_next]; eliminate x_old (its block is positive definite: it
  // had a prior and a link).
  const int d = node_dims();
  const Eigen::MatrixXd H = J.transpose() * J;
  const Eigen::VectorXd b = J.transpose() * r;
  const Eigen::MatrixXd H_mm = H.topLeftCorner(d, d);
  const Eigen::MatrixXd H_rm = H.bottomLeftCorner(d, d);
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(H_mm);
  const Eigen::MatrixXd H_p = H.bottomRightCorner(d, d) - H_rm * ldlt.solve(H_rm.transpose());
  const Eigen::VectorXd b_p = b.tail(d) - H_rm * ldlt.solve(b.head(d));
  // ½δᵀH_pδ + b_pᵀδ = ½|Sδ + e|² + const with SᵀS = H_p, Sᵀe = b_p.
  const Eigen::MatrixXd H_sym = 0.5 * (H_p + H_p.transpose());
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(H_sym);
  const double floor = 1.0 / (1e6 * 1e6);  // information of a σ of 10⁶ (m, rad): a gauge kept
  const Eigen::VectorXd lambda = es.eigenvalues().cwiseMax(floor);
  const Eigen::MatrixXd S = lambda.cwiseSqrt().asDiagonal() * es.eigenvectors().transpose();
  const Eigen::VectorXd e = S.transpose().fullPivLu().solve(b_p);
  const KeyframePose removed = old.Pose();
  for (double* x : Blocks(old)) problem_->RemoveParameterBlock(x);  // with their residuals
  nodes_.pop_front();
  Node& first = *nodes_.front();
  if (first.prior) {
    problem_->RemoveResidualBlock(first.prior);
    first.prior = nullptr;
  }
  AddPrior(first, S, e);
  return removed;
}

KeyframePose PoseGraph::node(int k) const {
  VIGIL_CHECK(k >= 0 && k < size(), "PoseGraph::node: no such node");
  return nodes_[k]->Pose();
}

int PoseGraph::Find(TimeNs t_ns) const {
  for (int k = size() - 1; k >= 0; --k) {
    if (nodes_[k]->t_ns == t_ns) return k;
    if (nodes_[k]->t_ns < t_ns) break;
  }
  return -1;
}

NodeMotion PoseGraph::motion(int k) const {
  VIGIL_CHECK(k >= 0 && k < size(), "PoseGraph::motion: no such node");
  return nodes_[k]->Motion();
}

void PoseGraph::SetEstimate(int k, const KeyframePose& pose) {
  VIGIL_CHECK(k >= 0 && k < size(), "PoseGraph::SetEstimate: no such node");
  nodes_[k]->Set(pose);
}

void PoseGraph::SetMotion(int k, const NodeMotion& motion) {
  VIGIL_CHECK(k >= 0 && k < size(), "PoseGraph::SetMotion: no such node");
  VIGIL_CHECK(options_.motion, "PoseGraph::SetMotion: the graph has no motion");
  nodes_[k]->SetMotion(motion);
}

void PoseGraph::Linearize(Eigen::MatrixXd* H, Eigen::VectorXd* b) const {
  std::vector<double*> params;
  std::vector<ceres::ResidualBlockId> blocks;
  for (const auto& node : nodes_) {
    const Node& n = *node;
    for (double* x : Blocks(n)) params.push_back(x);
    for (ceres::ResidualBlockId id :
         {n.prior, n.link_to_next, n.imu_to_next, n.walk_to_next, n.motion_prior}) {
      if (id) blocks.push_back(id);
    }
    for (ceres::ResidualBlockId id : n.positions) blocks.push_back(id);
  }
  Eigen::MatrixXd J;
  Eigen::VectorXd r;
  EvaluateBlocks(*problem_, params, blocks, &J, &r);
  *H = J.transpose() * J;
  *b = J.transpose() * r;
}

Eigen::MatrixXd PoseGraph::Covariance() const {
  Eigen::MatrixXd H;
  Eigen::VectorXd b;
  Linearize(&H, &b);
  return H.ldlt().solve(Eigen::MatrixXd::Identity(H.rows(), H.cols()));
}

}  // namespace vigil
