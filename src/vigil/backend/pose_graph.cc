#include "vigil/backend/pose_graph.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <ceres/autodiff_cost_function.h>
#include <ceres/autodiff_manifold.h>
#include <ceres/crs_matrix.h>
#include <ceres/loss_function.h>
#include <ceres/problem.h>
#include <ceres/solver.h>
#include <chrono>
#include <cmath>

#include "vigil/backend/factors.h"
#include "vigil/core/error.h"

namespace vigil {
namespace {

using backend_detail::BetweenResidual;
using backend_detail::LeftQuaternionPlus;
using backend_detail::PositionResidual;
using backend_detail::PriorResidual;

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
  double q[4] = {0.0, 0.0, 0.0, 1.0};  ///< q_BN, Eigen's (x, y, z, w)
  ceres::ResidualBlockId prior = nullptr;
  ceres::ResidualBlockId link_to_next = nullptr;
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

void PoseGraph::AddPrior(Node& node, const Matrix6d& S, const Eigen::Matrix<double, 6, 1>& e) {
  auto* f = new ceres::AutoDiffCostFunction<PriorResidual, 6, 3, 4>(
      new PriorResidual{Eigen::Map<const Eigen::Vector3d>(node.p),
                        Eigen::Map<const Eigen::Quaterniond>(node.q), S, e});
  node.prior = problem_->AddResidualBlock(f, nullptr, node.p, node.q);
}

void PoseGraph::Start(const KeyframePose& pose, const Matrix6d& cov) {
  VIGIL_CHECK(nodes_.empty(), "PoseGraph::Start: the graph has started");
  if (!pose.p_NB.allFinite() || !pose.q_BN.coeffs().allFinite()) {
    throw InputError("pose graph: the first keyframe is not finite");
  }
  const Matrix6d S = SqrtInformation(cov, options_.min_sigma);
  Node& n = *nodes_.emplace_back(std::make_unique<Node>());
  n.t_ns = pose.t_ns;
  n.Set(pose);
  problem_->AddParameterBlock(n.p, 3);
  problem_->AddParameterBlock(n.q, 4, quaternion_manifold_.get());
  AddPrior(n, S, Eigen::Matrix<double, 6, 1>::Zero());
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
  const Matrix6d S = SqrtInformation(relative.cov, options_.min_sigma);  // throws first
  Node& prev = *nodes_.back();
  Node& n = *nodes_.emplace_back(std::make_unique<Node>());
  n.t_ns = t_ns;
  n.Set(initial);
  problem_->AddParameterBlock(n.p, 3);
  problem_->AddParameterBlock(n.q, 4, quaternion_manifold_.get());
  auto* f = new ceres::AutoDiffCostFunction<BetweenResidual, 6, 3, 4, 3, 4>(
      new BetweenResidual{relative.dp_B, relative.dq.normalized(), S});
  prev.link_to_next = problem_->AddResidualBlock(f, nullptr, prev.p, prev.q, n.p, n.q);
}

void PoseGraph::AddPosition(int k, const PositionFix& fix) {
  VIGIL_CHECK(k >= 0 && k < size(), "PoseGraph::AddPosition: no such node");
  if (fix.dims != 2 && fix.dims != 3)
    throw InputError("pose graph: a position fix has 2 or 3 dims");
  if (!fix.z_N.allFinite() || !fix.offset_B.allFinite()) {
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
        new PositionResidual<3>{fix.offset_B, fix.z_N, S});
  } else {
    f = new ceres::AutoDiffCostFunction<PositionResidual<2>, 2, 3, 4>(
        new PositionResidual<2>{fix.offset_B, fix.z_N, S});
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
  if (old.prior) blocks.push_back(old.prior);
  blocks.push_back(old.link_to_next);
  Eigen::MatrixXd J;
  Eigen::VectorXd r;
  EvaluateBlocks(*problem_, {old.p, old.q, next.p, next.q}, blocks, &J, &r);
  // H = JᵀJ, b = Jᵀr over [x_old, x_next]; eliminate x_old (its block is positive definite: it
  // had a prior and a link).
  const Eigen::MatrixXd H = J.transpose() * J;
  const Eigen::VectorXd b = J.transpose() * r;
  const Matrix6d H_mm = H.topLeftCorner<6, 6>();
  const Matrix6d H_rm = H.bottomLeftCorner<6, 6>();
  const Eigen::LDLT<Matrix6d> ldlt(H_mm);
  const Matrix6d H_p = H.bottomRightCorner<6, 6>() - H_rm * ldlt.solve(H_rm.transpose());
  const Eigen::Matrix<double, 6, 1> b_p = b.tail<6>() - H_rm * ldlt.solve(b.head<6>());
  // ½δᵀH_pδ + b_pᵀδ = ½|Sδ + e|² + const with SᵀS = H_p, Sᵀe = b_p.
  const Matrix6d H_sym = 0.5 * (H_p + H_p.transpose());
  const Eigen::SelfAdjointEigenSolver<Matrix6d> es(H_sym);
  const double floor = 1.0 / (1e6 * 1e6);  // information of a σ of 10⁶ (m, rad): a gauge kept
  const Eigen::Matrix<double, 6, 1> lambda = es.eigenvalues().cwiseMax(floor);
  const Matrix6d S = lambda.cwiseSqrt().asDiagonal() * es.eigenvectors().transpose();
  const Eigen::Matrix<double, 6, 1> e = S.transpose().fullPivLu().solve(b_p);
  const KeyframePose removed = old.Pose();
  problem_->RemoveParameterBlock(old.p);  // with every residual that depends on it
  problem_->RemoveParameterBlock(old.q);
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

void PoseGraph::SetEstimate(int k, const KeyframePose& pose) {
  VIGIL_CHECK(k >= 0 && k < size(), "PoseGraph::SetEstimate: no such node");
  nodes_[k]->Set(pose);
}

void PoseGraph::Linearize(Eigen::MatrixXd* H, Eigen::VectorXd* b) const {
  std::vector<double*> params;
  std::vector<ceres::ResidualBlockId> blocks;
  for (const auto& node : nodes_) {
    const Node& n = *node;
    params.push_back(const_cast<double*>(n.p));
    params.push_back(const_cast<double*>(n.q));
    if (n.prior) blocks.push_back(n.prior);
    if (n.link_to_next) blocks.push_back(n.link_to_next);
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
