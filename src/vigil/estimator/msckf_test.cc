// MSCKF: the nullspace-projected feature Jacobian against numerical differentiation, and the
// degenerate inputs of the issue — none crashes, none corrupts the state.
#include "vigil/estimator/msckf.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>

#include "vigil/core/numerical_jacobian.h"
#include "vigil/core/random.h"
#include "vigil/core/so3.h"

namespace vigil {
namespace {

using Eigen::MatrixXd;
using Eigen::Vector2d;
using Eigen::Vector3d;
using Eigen::VectorXd;
using I = ErrorIndex;

/// An estimator with `n` clones along a straight nadir flight at 150 m, 25 m/s, every 0.3 s.
Estimator FlightWithClones(int n, const EstimatorOptions& o = {}) {
  NominalState x0;
  x0.p_NB = Vector3d(0, 0, -150);
  x0.v_B = Vector3d(25, 0, 0);
  Estimator est(o, ImuNoise{}, x0);
  TimeNs t = 0;
  const ImuSample level{0, Vector3d::Zero(), Vector3d(0, 0, -9.81)};
  ImuSample imu = level;
  est.Propagate(imu);
  for (int j = 0; j < n; ++j) {
    for (int s = 0; s < 60; ++s) {
      imu.t_ns = (t += 5'000'000);
      est.Propagate(imu);
    }
    est.AugmentClone();
  }
  return est;
}

std::vector<Vector2d> Observe(const Estimator& est, const Camera& cam, const std::vector<int>& idx,
                              const Vector3d& p_NF) {
  std::vector<Vector2d> xn;
  for (int j : idx) {
    const PoseClone& c = est.clones()[j];
    const Vector3d p_C = CameraFramePoint(cam, c.q_BN.toRotationMatrix(), c.p_NB, p_NF);
    xn.emplace_back(p_C.x() / p_C.z(), p_C.y() / p_C.z());
  }
  return xn;
}

TEST(Msckf, ProjectedJacobianMatchesNumericDifferentiation) {
  // Numeric H_x (clone errors) and H_f (feature) by central differences of the normalised
  // residual; the nullspace projection is basis dependent, so compare the basis-free Gram matrix
  // H_oᵀ H_o with H_xᵀ Π H_x, Π = I - H_f (H_fᵀ H_f)⁻¹ H_fᵀ.
  const Camera cam{CameraOptions{}};
  const Estimator est = FlightWithClones(6);
  const Vector3d p_NF(40.0, 12.0, 3.0);
  const std::vector<int> idx = {0, 1, 2, 3, 4, 5};
  std::vector<Vector2d> xn = Observe(est, cam, idx, p_NF);
  Rng rng(4);
  for (Vector2d& z : xn) z += 1e-3 * rng.NormalVector<2>();  // a non-zero residual
  const ProjectedFeature pf = ProjectFeature(est, cam, idx, xn, p_NF, 1e-3);
  const int M = static_cast<int>(idx.size());
  const int n = I::Size(est.num_clones());
  auto residual = [&](int which, const Vector3d& dp, const Vector3d& dtheta, const Vector3d& df) {
    VectorXd r(2 * M);
    for (int i = 0; i < M; ++i) {
      const PoseClone& c = est.clones()[idx[i]];
      Eigen::Matrix3d R = c.q_BN.toRotationMatrix();
      Vector3d p = c.p_NB;
      if (idx[i] == which) {
        R = Exp(dtheta) * R;
        p += dp;
      }
      const Vector3d p_C = CameraFramePoint(cam, R, p, p_NF + df);
      r.segment<2>(2 * i) = xn[i] - Vector2d(p_C.x() / p_C.z(), p_C.y() / p_C.z());
    }
    return r;
  };
  const double eps = 1e-6;
  MatrixXd H_x = MatrixXd::Zero(2 * M, n);
  MatrixXd H_f(2 * M, 3);
  const Vector3d z = Vector3d::Zero();
  for (int k = 0; k < 3; ++k) {
    const Vector3d e = eps * Vector3d::Unit(k);
    H_f.col(k) = (residual(-1, z, z, e) - residual(-1, z, z, -e)) / (-2 * eps);
    for (int i = 0; i < M; ++i) {
      const int o = I::Clone(idx[i]);
      H_x.col(o + I::kCloneP + k) =
          (residual(idx[i], e, z, z) - residual(idx[i], -e, z, z)) / (-2 * eps);
      H_x.col(o + I::kCloneTheta + k) =
          (residual(idx[i], z, e, z) - residual(idx[i], z, -e, z)) / (-2 * eps);
    }
  }
  // r ≈ -(H δx) convention: the filter's H maps errors to the predicted measurement, and the
  // residual is z - h, hence the minus signs above.
  const MatrixXd Pi =
      MatrixXd::Identity(2 * M, 2 * M) - H_f * (H_f.transpose() * H_f).inverse() * H_f.transpose();
  const MatrixXd gram_num = H_x.transpose() * Pi * H_x;
  const MatrixXd gram = pf.H_o.transpose() * pf.H_o;
  EXPECT_LT((gram - gram_num).norm(), 1e-5 * gram_num.norm());
  // The residual, too: ‖r_o‖ = ‖Π r‖.
  const VectorXd r = residual(-1, z, z, z);
  EXPECT_NEAR(pf.r_o.norm(), (Pi * r).norm(), 1e-8 * pf.r_o.norm());
  // Basis-free and sign-sensitive: H_oᵀ r_o = H_xᵀ Π r. The Gram matrix and the norms above
  // cannot see r_o or H_o with the wrong sign; this (the information vector of the update) can.
  const VectorXd info_num = H_x.transpose() * Pi * r;
  EXPECT_LT((pf.H_o.transpose() * pf.r_o - info_num).norm(), 1e-5 * info_num.norm());
  EXPECT_GT(info_num.norm(), 0.0);
}

TEST(Msckf, ProjectedCovarianceEqualsTheDenseProduct) {
  // From the block structure of H_x and the reflectors of H_f's QR: the gate's S must be
  // H_o P H_oᵀ and the new landmark's block H_xf P H_xfᵀ, without a ground row (the block path),
  // with one joined before the projection (dense over the columns) and, for S, with one
  // appended after it (AppendGroundRow).
  const Camera cam{CameraOptions{}};
  Estimator est = FlightWithClones(7);
  est.AddIndependentAux(AuxKind::kGroundHeight, VectorXd::Zero(1), MatrixXd::Constant(1, 1, 4.0),
                        0.0);
  const Vector3d p_NF(40.0, 12.0, 3.0);
  const std::vector<int> idx = {0, 2, 3, 5, 6};
  std::vector<Vector2d> xn = Observe(est, cam, idx, p_NF);
  Rng rng(6);
  for (Vector2d& z : xn) z += 1e-3 * rng.NormalVector<2>();
  MatrixXd L(est.ErrorSize(), est.ErrorSize());
  for (int i = 0; i < L.size(); ++i) L.data()[i] = rng.Normal();
  const MatrixXd P = L * L.transpose() + MatrixXd::Identity(L.rows(), L.rows());
  const GroundRow g{est.AuxIndex(AuxKind::kGroundHeight), 2.0, 1.5, Vector3d(0, 0, -1)};
  const ProjectedFeature plain = ProjectFeature(est, cam, idx, xn, p_NF, 1e-3);
  const ProjectedFeature joined = ProjectFeature(est, cam, idx, xn, p_NF, 1e-3, &g);
  ProjectedFeature appended = ProjectFeature(est, cam, idx, xn, p_NF, 1e-3);
  AppendGroundRow(appended, GroundRowInnovation(plain, g, p_NF, 1e-3, P), g, 1e-3);
  for (const ProjectedFeature* pf :
       std::vector<const ProjectedFeature*>{&plain, &joined, &appended}) {
    const MatrixXd S_dense = pf->H_o * P * pf->H_o.transpose();
    const MatrixXd C = ProjectedCovariance(*pf, P);
    ASSERT_EQ(C.rows(), 3 + pf->dof);
    EXPECT_LT((C.bottomRightCorner(pf->dof, pf->dof) - S_dense).norm(), 1e-12 * S_dense.norm())
        << "dof " << pf->dof;
    if (pf != &appended) {
      const MatrixXd C_f = pf->H_xf * P * pf->H_xf.transpose();
      EXPECT_LT((C.topLeftCorner<3, 3>() - C_f).norm(), 1e-12 * C_f.norm()) << "dof " << pf->dof;
    }
  }
  EXPECT_EQ(joined.dof, plain.dof + 1);
  EXPECT_EQ(appended.dof, plain.dof + 1);
}

TEST(Msckf, ProjectedJacobianIsZeroOutsideTheFeaturesClones) {
  // The update's gate forms H_o P H_oᵀ from the feature's own clone columns only; that is exact
  // because H_o has no other non-zero column (not the core, not the clones that did not see it).
  const Camera cam{CameraOptions{}};
  const Estimator est = FlightWithClones(6);
  const Vector3d p_NF(40.0, 12.0, 3.0);
  const std::vector<int> idx = {1, 3, 4};
  std::vector<Vector2d> xn = Observe(est, cam, idx, p_NF);
  Rng rng(5);
  for (Vector2d& z : xn) z += 1e-3 * rng.NormalVector<2>();
  const ProjectedFeature pf = ProjectFeature(est, cam, idx, xn, p_NF, 1e-3);
  ASSERT_EQ(pf.H_o.cols(), I::Size(est.num_clones()));
  MatrixXd outside = pf.H_o;
  for (const int j : idx) outside.middleCols<I::kCloneSize>(I::Clone(j)).setZero();
  EXPECT_EQ(outside.cwiseAbs().maxCoeff(), 0.0);
  for (const int j : idx) {
    EXPECT_GT(pf.H_o.middleCols<I::kCloneSize>(I::Clone(j)).norm(), 0.0) << "clone " << j;
  }
  // ... and `columns`, which the gate and the stacked update use, lists exactly those.
  std::vector<int> expected;
  for (const int j : idx) {
    for (int k = 0; k < I::kCloneSize; ++k) expected.push_back(I::Clone(j) + k);
  }
  EXPECT_EQ(pf.columns, expected);
}

TEST(Msckf, ProjectionRemovesTheFeatureError) {
  // Moving the feature changes r but not r_o to first order: H_o is orthogonal to H_f.
  const Camera cam{CameraOptions{}};
  Estimator est = FlightWithClones(5);
  const Vector3d p_NF(30.0, -20.0, 0.0);
  const std::vector<int> idx = {0, 1, 2, 3, 4};
  const std::vector<Vector2d> xn = Observe(est, cam, idx, p_NF);
  const Vector3d dp(0.05, -0.03, 0.08);
  const ProjectedFeature p = ProjectFeature(est, cam, idx, xn, p_NF + dp, 1e-3);
  EXPECT_LT(p.r_o.norm(), 1e-6);
}

struct MsckfHarness {
  Camera cam{CameraOptions{}};
  EstimatorOptions options;
  VisualOptions visual;
  MsckfHarness() { options.max_clones = 8; }
};

TEST(Msckf, DegenerateInputsNeitherCrashNorCorruptTheState) {
  MsckfHarness h;
  Estimator est = FlightWithClones(0, h.options);
  MsckfUpdater updater(h.visual, h.cam, 0.7);
  const Matrix15d P0 = est.CoreCovariance();
  const NominalState x0 = est.state();
  // An empty frame, a feature seen once, a point "behind the camera" (its ray points up), a
  // stationary camera (zero parallax), NaN measurements: nothing may be fused.
  CameraFrame empty;
  empty.t_ns = est.state().t_ns;
  EXPECT_TRUE(updater.ProcessFrame(est, empty).empty());
  CameraFrame once = empty;
  once.features.push_back({1, Vector2d(320, 240), Vector2d(0.0, 0.0)});
  updater.ProcessFrame(est, once);
  CameraFrame nan = empty;
  nan.features.push_back({2, Vector2d(320, 240), Vector2d(std::nan(""), 0.0)});
  updater.ProcessFrame(est, nan);
  // Zero parallax: a camera that does not move takes no further keyframe, so its tracks never
  // gather the clones a feature needs.
  for (int k = 0; k < 5; ++k) {
    CameraFrame still = empty;
    still.features.push_back({3, Vector2d(330, 250), Vector2d(0.025, 0.025)});
    still.features.push_back({4, Vector2d(300, 200), Vector2d(-0.05, -0.1)});
    updater.ProcessFrame(est, still);
  }
  CameraFrame gone = empty;  // all tracks end
  updater.ProcessFrame(est, gone);
  EXPECT_EQ(updater.stats().features_used, 0);
  EXPECT_EQ(est.num_clones(), 1);
  EXPECT_LT((est.state().p_NB - x0.p_NB).norm(), 1e-12);
  EXPECT_TRUE(est.CoreCovariance().allFinite());
  EXPECT_LE((est.CoreCovariance() - P0).norm(), 1e-9 * P0.norm());
}

TEST(Msckf, FrameWhoseTracksAreAllWrongIsGatedOut) {
  MsckfHarness h;
  Estimator est = FlightWithClones(0, h.options);
  MsckfUpdater updater(h.visual, h.cam, 0.7);
  Rng rng(12);
  TimeNs t = est.state().t_ns;
  ImuSample imu{t, Vector3d::Zero(), Vector3d(0, 0, -9.81)};
  // Tracks of random pixels, unrelated to any ground point, over several keyframes.
  for (int frame = 0; frame < 60; ++frame) {
    for (int s = 0; s < 10; ++s) {
      imu.t_ns = (t += 5'000'000);
      est.Propagate(imu);
    }
    CameraFrame f;
    f.t_ns = t;
    const int alive = frame < 50 ? 20 : 0;  // then every track ends
    for (int i = 0; i < alive; ++i) {
      const Vector2d xn = 0.5 * Vector2d(rng.Uniform(-1, 1), rng.Uniform(-1, 1));
      f.features.push_back({static_cast<std::uint64_t>(i), 400 * xn + Vector2d(320, 240), xn});
    }
    updater.ProcessFrame(est, f);
  }
  EXPECT_EQ(updater.stats().features_used, 0);
  EXPECT_GT(
      updater.stats().features_rejected_triangulation + updater.stats().features_rejected_gate, 0);
  EXPECT_TRUE(est.Covariance().allFinite());
  // Straight, level, unaided flight from the origin at 25 m/s: the state only propagated.
  EXPECT_NEAR(est.state().p_NB.x(), 25.0 * ToSeconds(t), 1e-6);
}

TEST(Msckf, LandmarkObservationJacobianMatchesNumericDifferentiation) {
  const Camera cam{CameraOptions{}};
  Estimator est = FlightWithClones(2);
  MatrixXd H_x = MatrixXd::Zero(3, est.ErrorSize());
  H_x.block<3, 3>(0, I::kP) = -Eigen::Matrix3d::Identity();
  const Vector3d p_NF(60.0, -25.0, 2.0);
  est.AugmentLandmark(5, p_NF, H_x, Eigen::Matrix3d::Identity(), Vector3d::Zero(),
                      Eigen::Matrix3d::Identity());
  const Vector2d xn(0.07, -0.11);
  const LandmarkObservation obs = ObserveLandmark(est, cam, 0, xn);
  const NominalState& x = est.state();
  auto residual = [&](const Vector3d& dp, const Vector3d& dtheta, const Vector3d& df) {
    const Vector3d p_C =
        CameraFramePoint(cam, Exp(dtheta) * x.R_BN(), x.p_NB + dp, est.landmarks()[0].p_N + df);
    return Vector2d(xn - Vector2d(p_C.x() / p_C.z(), p_C.y() / p_C.z()));
  };
  const Vector3d z = Vector3d::Zero();
  // H maps the error (δp, δθ, δp_F) to the predicted measurement: minus the residual's Jacobian.
  const MatrixXd J = NumericalJacobian(
      [&](const VectorXd& d) -> VectorXd {
        return -residual(d.segment<3>(0), d.segment<3>(3), d.segment<3>(6));
      },
      VectorXd(VectorXd::Zero(9)));
  const Eigen::Matrix<double, 2, 6> H_pose = J.leftCols<6>();
  const Eigen::Matrix<double, 2, 3> H_f = J.rightCols<3>();
  EXPECT_LT((obs.H_pose - H_pose).norm(), 1e-6 * H_pose.norm());
  EXPECT_LT((obs.H_f - H_f).norm(), 1e-6 * H_f.norm());
  EXPECT_LT((obs.r - residual(z, z, z)).norm(), 1e-15);
  EXPECT_GT(obs.depth_m, 100.0);
}

// First-estimate Jacobians (estimator.visual.slam_first_estimate_jacobians): after an update
// has moved the landmark, its observation is linearised at the estimate it entered the state
// with (the numerical Jacobian there), while the residual uses the current estimate.
TEST(Msckf, FirstEstimateLandmarkJacobianIsTakenAtTheFirstEstimate) {
  const Camera cam{CameraOptions{}};
  Estimator est = FlightWithClones(2);
  MatrixXd H_x = MatrixXd::Zero(3, est.ErrorSize());
  H_x.block<3, 3>(0, I::kP) = -Eigen::Matrix3d::Identity();
  est.AugmentLandmark(5, Vector3d(60.0, -25.0, 2.0), H_x, Eigen::Matrix3d::Identity(),
                      Vector3d::Zero(), Eigen::Matrix3d::Identity());
  const Vector3d p_first = est.landmarks()[0].p_N;
  MatrixXd H = MatrixXd::Zero(3, est.ErrorSize());
  H.block<3, 3>(0, est.LandmarkIndex(0)).setIdentity();
  const UpdateReport rep =
      est.Update(H, Vector3d(6.0, -4.0, 3.0), 1e-4 * MatrixXd::Identity(3, 3),
                 std::numeric_limits<double>::infinity(), MeasurementKind::kCamera);
  ASSERT_TRUE(rep.accepted);
  const Vector3d p_now = est.landmarks()[0].p_N;
  ASSERT_GT((p_now - p_first).norm(), 5.0);
  EXPECT_EQ(est.landmarks()[0].p_N_first, p_first);

  const Vector2d xn(0.07, -0.11);
  const LandmarkObservation fej = ObserveLandmark(est, cam, 0, xn, /*first_estimate=*/true);
  const LandmarkObservation cur = ObserveLandmark(est, cam, 0, xn, /*first_estimate=*/false);
  const NominalState& x = est.state();
  auto residual = [&](const Vector3d& p_F, const Vector3d& dp, const Vector3d& dtheta,
                      const Vector3d& df) {
    const Vector3d p_C = CameraFramePoint(cam, Exp(dtheta) * x.R_BN(), x.p_NB + dp, p_F + df);
    return Vector2d(xn - Vector2d(p_C.x() / p_C.z(), p_C.y() / p_C.z()));
  };
  const Vector3d z = Vector3d::Zero();
  // The numerical Jacobian at the first estimate p_first (minus the residual's, as above).
  const MatrixXd J = NumericalJacobian(
      [&](const VectorXd& d) -> VectorXd {
        return -residual(p_first, d.segment<3>(0), d.segment<3>(3), d.segment<3>(6));
      },
      VectorXd(VectorXd::Zero(9)));
  const Eigen::Matrix<double, 2, 6> H_pose = J.leftCols<6>();
  const Eigen::Matrix<double, 2, 3> H_f = J.rightCols<3>();
  EXPECT_LT((fej.H_pose - H_pose).norm(), 1e-6 * H_pose.norm());
  EXPECT_LT((fej.H_f - H_f).norm(), 1e-6 * H_f.norm());
  EXPECT_GT((cur.H_f - fej.H_f).norm(), 1e-3 * H_f.norm());  // not the current-point Jacobian
  EXPECT_LT((fej.r - residual(p_now, z, z, z)).norm(), 1e-15);
  EXPECT_EQ(fej.r, cur.r);
}

/// A straight level flight at 150 m, 25 m/s, flown by an estimator (8 clones) on exact IMU
/// data, with noise-free features of a 10 m ground grid at 20 frames per second.
struct PerfectFlight {
  Camera cam{CameraOptions{}};
  std::vector<Vector3d> ground;
  Estimator est;
  MsckfUpdater updater;
  ImuSample imu{0, Vector3d::Zero(), Vector3d(0, 0, -9.81)};
  TimeNs t = 0;

  explicit PerfectFlight(int max_slam_features, int update_every_keyframes = 1)
      : est(Options(), ImuNoise{}, Start()),
        updater(Visual(max_slam_features, update_every_keyframes), cam, 0.7) {
    for (int i = -20; i < 400; ++i) {
      for (int j = -8; j <= 8; ++j) ground.emplace_back(10.0 * i + 3.0, 10.0 * j + 1.0, 0.0);
    }
    est.Propagate(imu);
  }
  static EstimatorOptions Options() {
    EstimatorOptions o;
    o.max_clones = 8;
    return o;
  }
  static VisualOptions Visual(int max_slam_features, int update_every_keyframes) {
    VisualOptions v;
    v.max_slam_features = max_slam_features;
    v.update_every_keyframes = update_every_keyframes;
    return v;
  }
  static NominalState Start() {
    NominalState x0;
    x0.p_NB = Vector3d(0, 0, -150);
    x0.v_B = Vector3d(25, 0, 0);
    return x0;
  }
  Vector3d TruePosition() const { return Vector3d(25.0 * ToSeconds(t), 0, -150); }
  /// Propagates 50 ms and returns the true frame there.
  CameraFrame Next() {
    for (int s = 0; s < 10; ++s) {
      imu.t_ns = (t += 5'000'000);
      est.Propagate(imu);
    }
    CameraFrame f;
    f.t_ns = t;
    for (std::size_t i = 0; i < ground.size(); ++i) {
      const Vector3d p_C =
          CameraFramePoint(cam, Eigen::Matrix3d::Identity(), TruePosition(), ground[i]);
      const Vector2d xn(p_C.x() / p_C.z(), p_C.y() / p_C.z());
      const Vector2d uv(400 * xn.x() + 319.5, 400 * xn.y() + 239.5);
      if (uv.x() < 0 || uv.x() > 639 || uv.y() < 0 || uv.y() > 479) continue;
      f.features.push_back({i, uv, xn});
    }
    return f;
  }
};

TEST(Msckf, SlamFeaturesAreInitialisedUpdatedAndMarginalisedOnAPerfectFlight) {
  PerfectFlight h(10);
  int most_landmarks = 0;
  for (int frame = 0; frame < 20 * 40; ++frame) {
    h.updater.ProcessFrame(h.est, h.Next());
    most_landmarks = std::max(most_landmarks, h.est.num_landmarks());
    for (const StateLandmark& l : h.est.landmarks()) {
      ASSERT_LT((l.p_N - h.ground[l.id]).norm(), 1e-3) << "landmark " << l.id;
    }
  }
  const VisualStats& st = h.updater.stats();
  EXPECT_GT(st.slam_initialized, 10);
  EXPECT_GT(st.slam_updates, 5 * st.slam_initialized);  // each kept for several keyframes
  EXPECT_GT(st.slam_marginalized, 0);
  EXPECT_EQ(st.slam_rejected_gate, 0);
  EXPECT_EQ(most_landmarks, 10);
  // The ground under the camera entered the state (visual.ground) and is the plane z = 0.
  ASSERT_GE(h.est.AuxIndex(AuxKind::kGroundHeight), 0);
  EXPECT_NEAR((*h.est.Aux(AuxKind::kGroundHeight))(0), 0.0, 1e-3);
  EXPECT_GT(st.ground_rows, st.features_used / 2);
  EXPECT_EQ(h.est.ErrorSize(), I::Size(h.est.num_clones(), h.est.num_landmarks()) + 1);
  // Exact data: the estimate stays on the truth, the covariance finite and symmetric.
  EXPECT_LT((h.est.state().p_NB - h.TruePosition()).norm(), 1e-3);
  const MatrixXd P = h.est.Covariance();
  EXPECT_TRUE(P.allFinite());
  EXPECT_LT((P - P.transpose()).norm(), 1e-12 * P.norm());
}

TEST(Msckf, UpdatingAtEverySecondKeyframeUsesTheFeaturesOfBothAndKeepsTheWindow) {
  // The integrity monitor's cheaper MSCKF: one update per two keyframes, the window one clone
  // longer in between, and (almost) every feature of the every-keyframe filter still used.
  PerfectFlight every(10), second(10, 2);
  int longest = 0;
  for (int frame = 0; frame < 20 * 40; ++frame) {
    const CameraFrame f = every.Next();
    second.Next();
    every.updater.ProcessFrame(every.est, f);
    const int updates = second.updater.stats().updates;
    second.updater.ProcessFrame(second.est, f);
    longest = std::max(longest, second.est.num_clones());
    if (second.updater.stats().updates > updates) {
      ASSERT_LE(second.est.num_clones(), PerfectFlight::Options().max_clones);
    }
  }
  const VisualStats& a = every.updater.stats();
  const VisualStats& b = second.updater.stats();
  EXPECT_EQ(longest, PerfectFlight::Options().max_clones + 1);
  // Keyframes by distance on each filter's own estimate: the two may differ by a frame here and
  // there (a distance of 12.4999... m waits one frame more).
  EXPECT_NEAR(b.keyframes, a.keyframes, 0.1 * a.keyframes);
  // One update per two keyframes; the first slot or two have no track long enough yet (no
  // update), and an odd keyframe count leaves half a slot.
  EXPECT_NEAR(b.updates, b.keyframes / 2.0, 2.0);
  EXPECT_GE(a.updates, a.keyframes - 3);
  // Per keyframe, since the keyframe counts differ: (almost) every feature is still used (0.87
  // of the every-keyframe filter's on this flight, with the ground rows or without).
  EXPECT_GE(b.features_used / static_cast<double>(b.keyframes),
            0.85 * a.features_used / static_cast<double>(a.keyframes));
  EXPECT_GT(b.slam_updates, 0);
  EXPECT_LT((every.est.state().p_NB - every.TruePosition()).norm(), 1e-3);
  EXPECT_LT((second.est.state().p_NB - second.TruePosition()).norm(), 1e-3);
}

TEST(Msckf, SlamLandmarkWhoseTrackGoesWrongLeavesTheState) {
  // The same flight, then every track's pixels jump to random places: each landmark's next
  // observations are refused by its gate, it leaves the state, and no wrong pixel reaches a
  // landmark. (A wrong MSCKF track can still pass its 95 % gate by chance; that is the MSCKF's
  // own behaviour, bounded here by the 10 cm the state may move in the 5 s after the jump.)
  PerfectFlight h(10);
  Rng rng(3);
  constexpr int kJump = 20 * 15;
  int landmarks_at_jump = 0;
  int slam_updates_at_jump = 0;
  for (int frame = 0; frame < 20 * 20; ++frame) {
    CameraFrame f = h.Next();
    if (frame == kJump) {
      landmarks_at_jump = h.est.num_landmarks();
      slam_updates_at_jump = h.updater.stats().slam_updates;
    }
    if (frame >= kJump) {
      for (FeatureObservation& o : f.features) {
        o.xn = 0.5 * Vector2d(rng.Uniform(-1, 1), rng.Uniform(-1, 1));
      }
    }
    h.updater.ProcessFrame(h.est, f);
  }
  ASSERT_GT(landmarks_at_jump, 0);
  EXPECT_EQ(h.est.num_landmarks(), 0);
  EXPECT_GE(h.updater.stats().slam_rejected_gate, landmarks_at_jump);
  EXPECT_EQ(h.updater.stats().slam_updates, slam_updates_at_jump);
  EXPECT_LT((h.est.state().p_NB - h.TruePosition()).norm(), 0.1);
}

}  // namespace
}  // namespace vigil
