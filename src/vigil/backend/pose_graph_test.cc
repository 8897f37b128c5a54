// The pose graph: each factor's autodiff Jacobian against numerical differentiation on the
// manifold (and the relative pose's against the analytic form the navigator uses for its
// covariance), a noise-free chain recovered exactly, marginalisation equal to the dense Schur
// complement, and a wrong fix down-weighted.
#include "vigil/backend/pose_graph.h"

#include <gtest/gtest.h>

#include <ceres/autodiff_cost_function.h>
#include <ceres/autodiff_manifold.h>
#include <cmath>

#include "vigil/backend/factors.h"
#include "vigil/core/chi2.h"
#include "vigil/core/random.h"
#include "vigil/core/so3.h"
#include "vigil/pipeline/config.h"
#include "vigil/sim/simulator.h"

namespace vigil {
namespace {

using backend_detail::BetweenResidual;
using backend_detail::LeftQuaternionPlus;
using backend_detail::PositionResidual;
using backend_detail::PriorResidual;

KeyframePose RandomPose(Rng& rng, TimeNs t_ns, double spread_m) {
  KeyframePose k;
  k.t_ns = t_ns;
  k.p_NB = spread_m * rng.NormalVector<3>();
  k.q_BN = ExpQ(rng.NormalVector<3>());
  return k;
}

/// pose ⊕ δ in the filter's convention: p + δp, Exp(δθ) R.
KeyframePose Perturbed(const KeyframePose& k, const Eigen::Matrix<double, 6, 1>& d) {
  KeyframePose o = k;
  o.p_NB += d.head<3>();
  o.q_BN = (ExpQ(d.tail<3>()) * k.q_BN).normalized();
  return o;
}

/// The residual of `f` over the poses `poses` (p, q of each) and its Jacobian over their
/// tangent spaces ([δp, δθ] of each): autodiff through the manifold, and central differences.
template <class Functor, int kRes, int... kBlocks>
void CheckJacobian(Functor* functor, const std::vector<KeyframePose>& poses) {
  ceres::AutoDiffCostFunction<Functor, kRes, kBlocks...> cost(functor);
  const ceres::AutoDiffManifold<LeftQuaternionPlus, 4, 3> manifold;
  const int n = static_cast<int>(poses.size());
  auto evaluate = [&](const std::vector<KeyframePose>& ps, Eigen::VectorXd* r,
                      Eigen::MatrixXd* J_tangent) {
    std::vector<Eigen::Vector3d> p(n);
    std::vector<Eigen::Vector4d> q(n);
    std::vector<const double*> params;
    for (int i = 0; i < n; ++i) {
      p[i] = ps[i].p_NB;
      q[i] = ps[i].q_BN.coeffs();
      params.push_back(p[i].data());
      params.push_back(q[i].data());
    }
    r->resize(kRes);
    std::vector<Eigen::Matrix<double, kRes, 4, Eigen::RowMajor>> Jq(n);
    std::vector<Eigen::Matrix<double, kRes, 3, Eigen::RowMajor>> Jp(n);
    std::vector<double*> jac;
    for (int i = 0; i < n; ++i) {
      jac.push_back(Jp[i].data());
      jac.push_back(Jq[i].data());
    }
    ASSERT_TRUE(cost.Evaluate(params.data(), r->data(), J_tangent ? jac.data() : nullptr));
    if (!J_tangent) return;
    J_tangent->resize(kRes, 6 * n);
    for (int i = 0; i < n; ++i) {
      Eigen::Matrix<double, 4, 3, Eigen::RowMajor> plus;
      ASSERT_TRUE(manifold.PlusJacobian(q[i].data(), plus.data()));
      J_tangent->block(0, 6 * i, kRes, 3) = Jp[i];
      J_tangent->block(0, 6 * i + 3, kRes, 3) = Jq[i] * plus;
    }
  };
  Eigen::VectorXd r0;
  Eigen::MatrixXd J;
  evaluate(poses, &r0, &J);
  const double h = 1e-6;
  for (int c = 0; c < 6 * n; ++c) {
    Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
    d(c % 6) = h;
    std::vector<KeyframePose> plus = poses, minus = poses;
    plus[c / 6] = Perturbed(poses[c / 6], d);
    minus[c / 6] = Perturbed(poses[c / 6], -d);
    Eigen::VectorXd rp, rm;
    evaluate(plus, &rp, nullptr);
    evaluate(minus, &rm, nullptr);
    const Eigen::VectorXd numeric = (rp - rm) / (2.0 * h);
    EXPECT_LT((J.col(c) - numeric).norm(), 1e-6 * std::max(1.0, numeric.norm()))
        << "column " << c << ": autodiff " << J.col(c).transpose() << ", numeric "
        << numeric.transpose();
  }
}

Matrix6d RandomCovariance(Rng& rng, double scale) {
  Eigen::Matrix<double, 6, 6> A;
  for (int i = 0; i < 36; ++i) A(i / 6, i % 6) = rng.Normal();
  return scale * (A * A.transpose() + Matrix6d::Identity());
}

TEST(PoseGraphFactors, JacobiansMatchNumericalDifferentiation) {
  Rng rng(11);
  for (int trial = 0; trial < 5; ++trial) {
    const KeyframePose a = RandomPose(rng, 0, 50.0), b = RandomPose(rng, 1, 50.0);
    const KeyframePose lin = Perturbed(a, 0.1 * RandomCovariance(rng, 1.0).col(0));
    const Matrix6d S = SqrtInformation(RandomCovariance(rng, 0.5), 1e-9);
    Eigen::Matrix<double, 6, 1> e = rng.NormalVector<6>();
    CheckJacobian<PriorResidual, 6, 3, 4>(new PriorResidual{lin.p_NB, lin.q_BN, S, e}, {a});
    RelativePose rel = Between(a, b);
    rel = Between(a, Perturbed(b, 0.05 * rng.NormalVector<6>()));  // a residual away from zero
    CheckJacobian<BetweenResidual, 6, 3, 4, 3, 4>(new BetweenResidual{rel.dp_B, rel.dq, S}, {a, b});
    const Eigen::Vector3d offset = 3.0 * rng.NormalVector<3>();
    const Eigen::Vector3d offset_N = 40.0 * rng.NormalVector<3>();
    const Eigen::Vector3d z = a.p_NB + offset_N + 2.0 * rng.NormalVector<3>();
    CheckJacobian<PositionResidual<3>, 3, 3, 4>(
        new PositionResidual<3>{offset, offset_N, z, 0.5 * Eigen::Matrix3d::Identity()}, {a});
    CheckJacobian<PositionResidual<2>, 2, 3, 4>(
        new PositionResidual<2>{offset, offset_N, z, 0.5 * Eigen::Matrix2d::Identity()}, {a});
  }
}

TEST(PoseGraphFactors, BetweenJacobianIsTheAnalyticFormOfTheNavigator) {
  // At a zero residual the between factor's Jacobian is S ∂[δΔp, ε]/∂[δx_i, δx_j]: the form
  // navigator/keyframes.h propagates the clones' covariance through.
  Rng rng(12);
  for (int trial = 0; trial < 5; ++trial) {
    const KeyframePose a = RandomPose(rng, 0, 80.0), b = RandomPose(rng, 1, 80.0);
    const RelativePose rel = Between(a, b);
    const Eigen::Matrix<double, 6, 12> J_analytic = BetweenJacobian(a, b);
    const double h = 1e-6;
    for (int c = 0; c < 12; ++c) {
      Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
      d(c % 6) = h;
      auto residual = [&](double sign) {
        const KeyframePose ai = c < 6 ? Perturbed(a, sign * d) : a;
        const KeyframePose bj = c < 6 ? b : Perturbed(b, sign * d);
        const RelativePose r = Between(ai, bj);
        Eigen::Matrix<double, 6, 1> out;
        out.head<3>() = r.dp_B - rel.dp_B;
        out.tail<3>() = AttitudeError(r.dq, rel.dq);
        return out;
      };
      const Eigen::Matrix<double, 6, 1> numeric = (residual(1.0) - residual(-1.0)) / (2.0 * h);
      EXPECT_LT((J_analytic.col(c) - numeric).norm(), 1e-5 * std::max(1.0, numeric.norm()))
          << "column " << c;
    }
  }
}

/// A curved flight of n keyframes 100 m apart, yawing and climbing gently.
std::vector<KeyframePose> Flight(int n) {
  std::vector<KeyframePose> k;
  for (int i = 0; i < n; ++i) {
    KeyframePose p;
    p.t_ns = FromSeconds(4.0 * i);
    const double yaw = 0.05 * i, s = 100.0 * i;
    p.p_NB = Eigen::Vector3d(800.0 * std::sin(s / 800.0), 800.0 * (1.0 - std::cos(s / 800.0)),
                             -150.0 - 0.2 * i);
    p.q_BN = ExpQ(Eigen::Vector3d(0.02 * std::sin(0.3 * i), 0.01, -yaw));
    k.push_back(p);
  }
  return k;
}

Matrix6d RelativeCov() {
  Matrix6d c = Matrix6d::Zero();
  c.diagonal() << 0.05, 0.05, 0.05, 1e-6, 1e-6, 4e-6;  // 0.22 m, 1 mrad, 2 mrad per link
  return c;
}

TEST(PoseGraph, RecoversANoiseFreeChainExactly) {
  const std::vector<KeyframePose> truth = Flight(30);
  PoseGraphOptions o;
  o.function_tolerance = o.parameter_tolerance = 1e-14;  // to the last digits
  PoseGraph g(o);
  Matrix6d P0 = Matrix6d::Identity();
  g.Start(truth[0], P0);
  for (std::size_t i = 1; i < truth.size(); ++i) {
    RelativePose rel = Between(truth[i - 1], truth[i]);
    rel.cov = RelativeCov();
    g.Append(truth[i].t_ns, rel);
  }
  for (int i = 0; i < g.size(); i += 3) {
    PositionFix f;
    f.offset_B = Eigen::Vector3d(0.3, -0.1, -0.2);
    f.z_N = truth[i].p_NB + truth[i].q_BN.conjugate() * f.offset_B;
    f.R = 4.0 * Eigen::Matrix3d::Identity();
    g.AddPosition(i, f);
  }
  Rng rng(13);
  for (int i = 0; i < g.size(); ++i) {
    Eigen::Matrix<double, 6, 1> d;
    d << 20.0 * rng.NormalVector<3>(), 0.05 * rng.NormalVector<3>();
    g.SetEstimate(i, Perturbed(truth[i], d));
  }
  const SolveReport rep = g.Optimize();
  EXPECT_TRUE(rep.usable);
  for (int i = 0; i < g.size(); ++i) {
    EXPECT_LT((g.node(i).p_NB - truth[i].p_NB).norm(), 1e-6) << "node " << i;
    EXPECT_LT(AttitudeError(truth[i].q_BN, g.node(i).q_BN).norm(), 1e-8) << "node " << i;
  }
}

/// Marginalising the oldest node of `g` leaves the system the dense Schur complement of the one
/// before: node 0's node_dims() columns eliminated from JᵀJ and Jᵀr.
void ExpectMarginalisationIsTheDenseSchurComplement(PoseGraph& g) {
  Eigen::MatrixXd H;
  Eigen::VectorXd b;
  g.Linearize(&H, &b);
  ASSERT_EQ(H.rows(), g.node_dims() * g.size());
  const int m = g.node_dims(), r = static_cast<int>(H.rows()) - m;
  const Eigen::MatrixXd H_mm_inv = H.topLeftCorner(m, m).inverse();
  const Eigen::MatrixXd H_schur =
      H.bottomRightCorner(r, r) - H.bottomLeftCorner(r, m) * H_mm_inv * H.topRightCorner(m, r);
  const Eigen::VectorXd b_schur = b.tail(r) - H.bottomLeftCorner(r, m) * H_mm_inv * b.head(m);
  g.MarginalizeOldest();
  Eigen::MatrixXd H2;
  Eigen::VectorXd b2;
  g.Linearize(&H2, &b2);
  ASSERT_EQ(H2.rows(), r);
  EXPECT_LT((H2 - H_schur).norm(), 1e-6 * H_schur.norm()) << H2 - H_schur;
  EXPECT_LT((b2 - b_schur).norm(), 1e-6 * std::max(1.0, b_schur.norm()));
}

TEST(PoseGraph, MarginalisationPriorEqualsTheDenseSchurComplement) {
  Rng rng(14);
  const std::vector<KeyframePose> truth = Flight(5);
  PoseGraph g;
  g.Start(truth[0], RandomCovariance(rng, 0.2));
  for (std::size_t i = 1; i < truth.size(); ++i) {
    RelativePose rel = Between(truth[i - 1], Perturbed(truth[i], 0.1 * rng.NormalVector<6>()));
    rel.cov = RandomCovariance(rng, 0.01);
    g.Append(truth[i].t_ns, rel);
  }
  for (int i : {0, 0, 1, 3}) {
    PositionFix f;
    f.offset_B = rng.NormalVector<3>();
    f.z_N = truth[i].p_NB + 2.0 * rng.NormalVector<3>();  // 2-σ-ish: robust weights below 1
    f.R = 1.5 * Eigen::Matrix3d::Identity();
    g.AddPosition(i, f);
  }
  g.Optimize();
  ExpectMarginalisationIsTheDenseSchurComplement(g);
}

TEST(PoseGraph, AWrongFixMovesThePathLessThanItsSigma) {
  // A 500 m jump that a wrong gate admitted, among fixes of σ 2 m on a chain of 50 keyframes.
  const std::vector<KeyframePose> truth = Flight(50);
  auto solve = [&](bool with_outlier, double loss_scale) {
    Rng rng(15);  // the same noise in every variant
    PoseGraphOptions o;
    o.loss_scale = loss_scale;
    PoseGraph g(o);
    g.Start(truth[0], Matrix6d::Identity());
    for (std::size_t i = 1; i < truth.size(); ++i) {
      const Matrix6d C = RelativeCov();
      Eigen::Matrix<double, 6, 1> n;
      for (int j = 0; j < 6; ++j) n(j) = std::sqrt(C(j, j)) * rng.Normal();
      RelativePose rel = Between(truth[i - 1], truth[i]);
      rel.dp_B += n.head<3>();
      rel.dq = (ExpQ(n.tail<3>()) * rel.dq).normalized();
      rel.cov = C;
      g.Append(truth[i].t_ns, rel);
    }
    for (int i = 0; i < g.size(); ++i) {
      PositionFix f;
      f.z_N = truth[i].p_NB + 2.0 * rng.NormalVector<3>();
      f.R = 4.0 * Eigen::Matrix3d::Identity();
      if (with_outlier && i == 25) f.z_N += Eigen::Vector3d(500.0, 0.0, 0.0);
      g.AddPosition(i, f);
    }
    g.Optimize();
    std::vector<Eigen::Vector3d> p;
    for (int i = 0; i < g.size(); ++i) p.push_back(g.node(i).p_NB);
    return std::make_pair(p, g.Covariance());
  };
  const auto [clean, P] = solve(false, 3.0);
  const auto [robust, P_unused] = solve(true, 3.0);
  const auto [plain, P_unused2] = solve(true, 0.0);
  double moved = 0.0, moved_plain = 0.0;
  for (std::size_t i = 0; i < clean.size(); ++i) {
    moved = std::max(moved, (robust[i] - clean[i]).norm());
    moved_plain = std::max(moved_plain, (plain[i] - clean[i]).norm());
  }
  const double sigma_25 = std::sqrt(P.block<3, 3>(6 * 25, 6 * 25).diagonal().minCoeff());
  EXPECT_LT(moved, sigma_25) << "σ " << sigma_25 << " m";
  EXPECT_GT(moved_plain, 10.0 * sigma_25);  // without the robust loss it would drag the path
}

TEST(PoseGraph, CovarianceTellsTheTruth) {
  // Links and fixes drawn from their stated covariances: the solved nodes' errors, whitened by
  // the graph's own covariance (H⁻¹ of the 6 errors of each node), have χ²₆ statistics. Mean
  // NEES over 20 chains × 3 nodes (start, middle, end) inside the two-sided 99 % bounds.
  const std::vector<KeyframePose> truth = Flight(40);
  const Matrix6d C = RelativeCov();
  double sum = 0.0;
  int n = 0;
  for (int trial = 0; trial < 20; ++trial) {
    Rng rng(1000 + trial);
    PoseGraphOptions o;
    o.loss_scale = 0.0;  // the Gaussian estimator: a robust loss discounts inliers too
    PoseGraph g(o);
    g.Start(truth[0], Matrix6d::Identity());
    for (std::size_t i = 1; i < truth.size(); ++i) {
      Eigen::Matrix<double, 6, 1> e;
      for (int j = 0; j < 6; ++j) e(j) = std::sqrt(C(j, j)) * rng.Normal();
      RelativePose rel = Between(truth[i - 1], truth[i]);
      rel.dp_B += e.head<3>();
      rel.dq = (ExpQ(e.tail<3>()) * rel.dq).normalized();
      rel.cov = C;
      g.Append(truth[i].t_ns, rel);
    }
    for (int i = 0; i < g.size(); i += 5) {  // a fix every 500 m, σ 2 m
      PositionFix f;
      f.z_N = truth[i].p_NB + 2.0 * rng.NormalVector<3>();
      f.R = 4.0 * Eigen::Matrix3d::Identity();
      g.AddPosition(i, f);
    }
    g.Optimize();
    const Eigen::MatrixXd P = g.Covariance();
    for (const int i : {0, 20, 39}) {
      Eigen::Matrix<double, 6, 1> e;
      e.head<3>() = truth[i].p_NB - g.node(i).p_NB;
      e.tail<3>() = AttitudeError(truth[i].q_BN, g.node(i).q_BN);
      sum += e.dot(P.block<6, 6>(6 * i, 6 * i).ldlt().solve(e));
      ++n;
    }
  }
  const ChiSquareBounds b = MeanChiSquareBounds(6, n, 0.01);
  EXPECT_GT(sum / n, b.lower);
  EXPECT_LT(sum / n, b.upper);
}

// ---- nodes with velocity and biases, linked by the IMU too (PoseGraphOptions::motion) --------

KeyframePose PoseAt(const TruthSample& t) { return {t.t_ns, t.p_NB, t.q_BN}; }
NodeMotion MotionAt(const TruthSample& t) { return {t.v_N, t.beta_a, t.beta_w}; }

/// A graph with motion over a simulated zigzag flight (noise-free IMU unless `noise`): a node
/// every 4 s, linked by the relative pose of the truth (with noise of `link_sigma` if > 0) and
/// by the IMU preintegrated at the truth's biases; a fix every third node.
struct MotionChain {
  Dataset data;
  std::vector<TruthSample> truth;
  std::unique_ptr<PoseGraph> graph;
};

MotionChain MakeMotionChain(int nodes, bool noise, double link_sigma, std::uint64_t seed,
                            const PoseGraphOptions& base = {}) {
  MotionChain c;
  Config config;
  config.sim.scenario = "zigzag_level";
  config.sim.trajectory.duration_s = 4.0 * nodes + 2.0;
  if (!noise) config.sim.imu.noise = ImuNoise{0.0, 0.0, 0.0, 0.0};
  c.data = Simulate(config.sim, seed);
  PoseGraphOptions o = base;
  o.motion = true;
  o.imu_noise = config.estimator.imu_noise;
  o.g_N = c.data.g_N;
  c.graph = std::make_unique<PoseGraph>(o);
  Rng rng(seed + 1000);
  for (int i = 0; i < nodes; ++i) c.truth.push_back(c.data.truth[200 + 800 * i]);
  Matrix15d P0 = Matrix15d::Identity() * 0.01;
  P0.block<6, 6>(9, 9) *= 1e-2;
  // With noise, the prior's mean is drawn from the prior too (a graph that starts at the truth
  // would be closer to it than its covariance says).
  KeyframePose start = PoseAt(c.truth[0]);
  NodeMotion start_motion = MotionAt(c.truth[0]);
  if (noise) {
    Eigen::Matrix<double, 6, 1> d;
    d << 0.1 * rng.NormalVector<3>(), 0.1 * rng.NormalVector<3>();
    start = Perturbed(start, d);
    start_motion.v_N += 0.1 * rng.NormalVector<3>();
    start_motion.beta_a += 0.01 * rng.NormalVector<3>();
    start_motion.beta_w += 0.01 * rng.NormalVector<3>();
  }
  c.graph->Start(start, start_motion, P0);
  for (int i = 1; i < nodes; ++i) {
    const TruthSample &a = c.truth[i - 1], &b = c.truth[i];
    Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
    if (link_sigma > 0.0) d << link_sigma * rng.NormalVector<3>(), 1e-3 * rng.NormalVector<3>();
    RelativePose rel = Between(PoseAt(a), Perturbed(PoseAt(b), d));
    rel.cov = Matrix6d::Identity() * std::max(link_sigma * link_sigma, 1e-4);
    rel.cov.bottomRightCorner<3, 3>() = Eigen::Matrix3d::Identity() * 1e-6;
    const ImuPreintegration pre =
        Preintegrate(c.data.imu, a.t_ns, b.t_ns, a.beta_a, a.beta_w, o.imu_noise);
    c.graph->Append(b.t_ns, rel, PoseAt(b), MotionAt(b), &pre);
  }
  for (int i = 0; i < nodes; i += 3) {
    PositionFix f;
    f.offset_B = Eigen::Vector3d(0.3, -0.1, -0.2);
    f.z_N = c.truth[i].p_NB + c.truth[i].q_BN.conjugate() * f.offset_B;
    if (noise) f.z_N += 1.5 * rng.NormalVector<3>();
    f.R = 2.25 * Eigen::Matrix3d::Identity();
    c.graph->AddPosition(i, f);
  }
  return c;
}

TEST(PoseGraphWithMotion, RecoversANoiseFreeFlight) {
  PoseGraphOptions o;
  o.function_tolerance = o.parameter_tolerance = 1e-14;
  o.max_iterations = 50;
  MotionChain c = MakeMotionChain(12, false, 0.0, 21, o);
  PoseGraph& g = *c.graph;
  Rng rng(22);
  for (int i = 0; i < g.size(); ++i) {
    Eigen::Matrix<double, 6, 1> d;
    d << 20.0 * rng.NormalVector<3>(), 0.02 * rng.NormalVector<3>();
    g.SetEstimate(i, Perturbed(PoseAt(c.truth[i]), d));
    NodeMotion m = MotionAt(c.truth[i]);
    m.v_N += rng.NormalVector<3>();
    m.beta_a += 0.05 * rng.NormalVector<3>();
    m.beta_w += 1e-3 * rng.NormalVector<3>();
    g.SetMotion(i, m);
  }
  const SolveReport rep = g.Optimize();
  EXPECT_TRUE(rep.usable);
  // What is left is the nominal steps' discretisation of the simulator's motion (millimetres
  // over 4 s, Preintegration.NoiseFreeTruthHasASmallResidual).
  for (int i = 0; i < g.size(); ++i) {
    EXPECT_LT((g.node(i).p_NB - c.truth[i].p_NB).norm(), 0.01) << "node " << i;
    EXPECT_LT(AttitudeError(c.truth[i].q_BN, g.node(i).q_BN).norm(), 1e-4) << "node " << i;
    EXPECT_LT((g.motion(i).v_N - c.truth[i].v_N).norm(), 5e-3) << "node " << i;
    EXPECT_LT((g.motion(i).beta_a - c.truth[i].beta_a).norm(), 5e-3) << "node " << i;
  }
}

TEST(PoseGraphWithMotion, MarginalisationPriorEqualsTheDenseSchurComplement) {
  MotionChain c = MakeMotionChain(6, true, 0.5, 23);
  PoseGraph& g = *c.graph;
  ASSERT_EQ(g.node_dims(), 15);
  g.Optimize();
  ExpectMarginalisationIsTheDenseSchurComplement(g);
  if (HasFatalFailure()) return;
  // And the solution does not move when it is solved again: the prior keeps what node 0 knew.
  const KeyframePose before = g.node(2);
  g.Optimize();
  EXPECT_LT((g.node(2).p_NB - before.p_NB).norm(), 1e-4);
}

TEST(PoseGraphWithMotion, CovarianceTellsTheTruth) {
  // Simulated IMU noise, links and fixes noisy by their covariance, the prior's mean drawn from
  // it, least squares: the middle node's error [δp, δθ, δv] against the truth fills the graph's
  // marginal covariance. One node per flight, so the flights' NEES are independent and their
  // sum is χ² with 9 per flight.
  PoseGraphOptions o;
  o.loss_scale = 0.0;
  double nees = 0.0;
  int dof = 0;
  for (std::uint64_t seed = 31; seed < 51; ++seed) {
    MotionChain c = MakeMotionChain(8, true, 0.5, seed, o);
    PoseGraph& g = *c.graph;
    g.Optimize();
    const Eigen::MatrixXd P = g.Covariance();
    const int i = g.size() / 2;
    Eigen::Matrix<double, 9, 1> e;
    e << c.truth[i].p_NB - g.node(i).p_NB, AttitudeError(c.truth[i].q_BN, g.node(i).q_BN),
        c.truth[i].v_N - g.motion(i).v_N;
    const Eigen::Matrix<double, 9, 9> Pi = P.block<9, 9>(15 * i, 15 * i);
    nees += e.dot(Pi.ldlt().solve(e));
    dof += 9;
  }
  RecordProperty("nees_sum", std::to_string(nees));
  EXPECT_GT(nees, ChiSquareQuantile(0.005, dof)) << nees << " of " << dof;
  EXPECT_LT(nees, ChiSquareQuantile(0.995, dof)) << nees << " of " << dof;
}

TEST(PoseGraphWithMotion, RefusesBadInput) {
  PoseGraphOptions o;
  o.motion = true;
  PoseGraph g(o);
  NodeMotion m;
  m.v_N.x() = std::nan("");
  EXPECT_THROW(g.Start(KeyframePose{}, m, Matrix15d::Identity()), InputError);
  g.Start(KeyframePose{}, NodeMotion{}, Matrix15d::Identity());
  ImuPreintegration pre;
  pre.t_i_ns = 5;  // not the newest node's time
  pre.t_j_ns = 10;
  KeyframePose at10;  // (Eigen's own default constructors leave the values unset: not {})
  at10.t_ns = 10;
  EXPECT_THROW(g.Append(10, RelativePose{}, at10, NodeMotion{}, &pre), InputError);
  // Without the IMU the node is still solvable (a weak prior on its velocity).
  g.Append(10, RelativePose{}, at10, NodeMotion{}, nullptr);
  EXPECT_TRUE(g.Optimize().usable);
}

TEST(PoseGraph, RefusesBadInput) {
  PoseGraphOptions o;
  o.max_nodes = 1;
  EXPECT_THROW(PoseGraph{o}, InputError);
  PoseGraph g;
  g.Start(KeyframePose{}, Matrix6d::Identity());
  PositionFix f;
  f.z_N.x() = std::nan("");
  EXPECT_THROW(g.AddPosition(0, f), InputError);
  f.z_N.setZero();
  f.dims = 4;
  EXPECT_THROW(g.AddPosition(0, f), InputError);
  RelativePose rel;
  rel.cov(0, 0) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(g.Append(1, rel), InputError);
}

}  // namespace
}  // namespace vigil
