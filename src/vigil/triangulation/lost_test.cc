#include "vigil/triangulation/lost.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "vigil/core/error.h"
#include "vigil/core/projection.h"
#include "vigil/core/random.h"
#include "vigil/core/so3.h"
#include "vigil/core/units.h"

namespace vigil {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector2d;
using Eigen::Vector3d;

constexpr double kF = 400.0;      // px (scenarios.md §1)
constexpr double kSigmaPx = 0.7;  // px
constexpr double kSigmaN = kSigmaPx / kF;

// A view of p_NF from centre r_N with attitude R_CN; pixel noise when rng is given.
LostView MakeView(const Vector3d& r_N, const Matrix3d& R_CN, const Vector3d& p_NF,
                  Rng* rng = nullptr) {
  LostView v;
  v.r_N = r_N;
  v.R_CN = R_CN;
  const Vector3d p_C = R_CN * (p_NF - r_N);
  v.x_bar = p_C.head<2>() / p_C.z();
  if (rng) v.x_bar += kSigmaN * rng->NormalVector<2>();
  v.sigma_n = kSigmaN;
  return v;
}

// Attitude whose optical axis points from r_N to target, rolled by `roll` about that axis.
Matrix3d LookAt(const Vector3d& r_N, const Vector3d& target, double roll) {
  const Vector3d z = (target - r_N).normalized();
  Vector3d x = z.unitOrthogonal();
  x = Exp(roll * z) * x;
  const Vector3d y = z.cross(x);
  Matrix3d R_NC;
  R_NC << x, y, z;
  return R_NC.transpose();
}

struct Geometry {
  std::vector<Vector3d> r_N;
  std::vector<Matrix3d> R_CN;
  Vector3d p_NF;

  std::vector<LostView> Views(Rng* rng = nullptr) const {
    std::vector<LostView> views;
    views.reserve(r_N.size());
    for (std::size_t i = 0; i < r_N.size(); ++i) {
      views.push_back(MakeView(r_N[i], R_CN[i], p_NF, rng));
    }
    return views;
  }
  double Depth(std::size_t i) const { return R_CN[i].row(2).dot(p_NF - r_N[i]); }
};

// scenarios.md §1: level nadir flight north at 150 m AGL, 25 m/s, R_CB = I so R_CN = I; five
// views one second apart span 100 m. Every depth is 150 m.
Geometry NadirFlight() {
  Geometry g;
  g.p_NF = Vector3d(40.0, 30.0, 0.0);
  for (int k = 0; k < 5; ++k) {
    g.r_N.emplace_back(25.0 * k, 0.0, -150.0);
    g.R_CN.push_back(Matrix3d::Identity());
  }
  return g;
}

// Descending nadir views whose depths run from 192 m to 64 m (math.md §5.2's comparison).
Geometry VaryingDepths() {
  Geometry g;
  g.p_NF = Vector3d(0.0, 10.0, 0.0);
  for (int k = 0; k < 5; ++k) {
    g.r_N.emplace_back(-40.0 + 20.0 * k, 0.0, -(192.0 - 32.0 * k));
    g.R_CN.push_back(Matrix3d::Identity());
  }
  return g;
}

// Cameras scattered around the point with arbitrary attitudes (the point off the optical axis).
Geometry Generic() {
  Rng rng(31337);
  Geometry g;
  g.p_NF = Vector3d(1234.5, -678.9, -12.3);
  for (int k = 0; k < 6; ++k) {
    const Vector3d r =
        g.p_NF + Vector3d(rng.Uniform(-120, 120), rng.Uniform(-120, 120), rng.Uniform(-200, -60));
    const Vector3d aim = g.p_NF + Vector3d(rng.Uniform(-20, 20), rng.Uniform(-20, 20), 0.0);
    g.r_N.push_back(r);
    g.R_CN.push_back(LookAt(r, aim, rng.Uniform(-3.0, 3.0)));
  }
  return g;
}

// Fisher information of the pixel model, Σ H_fᵀ H_f / σ² with H_f = J_π T (math.md §5.2).
Matrix3d Crlb(const Geometry& g) {
  Matrix3d F = Matrix3d::Zero();
  for (std::size_t i = 0; i < g.r_N.size(); ++i) {
    const Vector3d p_C = g.R_CN[i] * (g.p_NF - g.r_N[i]);
    const Eigen::Matrix<double, 2, 3> J_pi = NormalisedProjectionJacobian(p_C);
    const Eigen::Matrix<double, 2, 3> H = J_pi * g.R_CN[i];
    F += H.transpose() * H / (kSigmaN * kSigmaN);
  }
  return F.inverse();
}

// Sample mean and covariance of errors.
struct Moments {
  Vector3d mean = Vector3d::Zero();
  Matrix3d cov = Matrix3d::Zero();
};
Moments SampleMoments(const std::vector<Vector3d>& e) {
  Moments m;
  for (const Vector3d& x : e) m.mean += x;
  m.mean /= static_cast<double>(e.size());
  for (const Vector3d& x : e) m.cov += (x - m.mean) * (x - m.mean).transpose();
  m.cov /= static_cast<double>(e.size() - 1);
  return m;
}

bool AllFinite(const LostResult& r) {
  return r.p_N.allFinite() && r.P.allFinite() && r.Lambda.allFinite() && std::isfinite(r.chi2) &&
         !std::isnan(r.condition) && std::isfinite(r.max_parallax_deg);
}

// ---------------------------------------------------------------------------------------------

TEST(LostOptions, DefaultsAreValidAndBadFieldsAreNamed) {
  EXPECT_NO_THROW(LostOptions().Validate("lost"));
  LostOptions o;
  o = {};
  o.reprojection_probability = 1.5;
  EXPECT_THROW(o.Validate("lost"), InputError);
  o = {};
  o.min_parallax_deg = -1.0;
  EXPECT_THROW(RecursiveLost{o}, InputError);
}

TEST(Lost, LawOfSinesReproducesInverseDepth) {
  // math.md (5.2): ‖ℓ_i × ℓ_j‖ / ‖d_ij × ℓ_j‖ = 1 / z_i for every pair (noise-free).
  for (const Geometry& g : {NadirFlight(), VaryingDepths(), Generic()}) {
    const std::vector<LostView> views = g.Views();
    for (std::size_t i = 0; i < views.size(); ++i) {
      for (std::size_t j = 0; j < views.size(); ++j) {
        if (i == j) continue;
        const std::optional<double> inv_z = LawOfSinesInverseDepth(views[i], views[j]);
        ASSERT_TRUE(inv_z);
        EXPECT_NEAR(*inv_z * g.Depth(i), 1.0, 1e-14) << i << ", " << j;
      }
    }
    const std::vector<std::optional<double>> q = LostWeights(views);
    for (std::size_t i = 0; i < views.size(); ++i) {
      ASSERT_TRUE(q[i]);
      EXPECT_NEAR(*q[i] * kSigmaN * g.Depth(i), 1.0, 1e-14);
    }
  }
}

TEST(Lost, NoiseFreeIsExact) {
  for (const Geometry& g : {NadirFlight(), VaryingDepths(), Generic()}) {
    const std::vector<LostView> views = g.Views();
    const LostResult r = TriangulateLost(views);
    ASSERT_EQ(r.status, LostStatus::kOk) << ToString(r.status);
    EXPECT_LT((r.p_N - g.p_NF).norm(), 1e-9);
    EXPECT_EQ(r.num_views, static_cast<int>(views.size()));
    EXPECT_EQ(r.dof, 2 * r.num_views - 3);
    EXPECT_LT(r.chi2, 1e-12);
    // Λ⁻¹ is the CRLB of the pixel model (math.md §5.2).
    const Matrix3d crlb = Crlb(g);
    EXPECT_LT((r.P - crlb).norm() / crlb.norm(), 1e-10);
    EXPECT_LT((r.P * r.Lambda - Matrix3d::Identity()).norm(), 1e-9);
    const LostResult u = TriangulateUnweighted(views);
    ASSERT_EQ(u.status, LostStatus::kOk);
    EXPECT_LT((u.p_N - g.p_NF).norm(), 1e-9);
  }
}

TEST(Lost, NadirPairDepthPrecisionMatchesClosedForm) {
  // math.md §5.3's rule of thumb σ_z ≈ z² σ_n / b. For two nadir views b apart with the point
  // midway, each view's x-residual row is (1/z)[1, 0, ∓b/(2z)], so the depth information is
  // 2 (b/2z)² / (z σ_n)² and σ_z = √2 z² σ_n / b exactly (0.62 m at z = 150 m, b = 100 m).
  Geometry two;
  two.p_NF = Vector3d(50.0, 0.0, 0.0);
  two.r_N = {Vector3d(0.0, 0.0, -150.0), Vector3d(100.0, 0.0, -150.0)};
  two.R_CN = {Matrix3d::Identity(), Matrix3d::Identity()};
  const LostResult r = TriangulateLost(two.Views());
  ASSERT_TRUE(r.ok());
  const double sigma_z = std::sqrt(2.0) * 150.0 * 150.0 * kSigmaN / 100.0;
  EXPECT_NEAR(std::sqrt(r.P(2, 2)) / sigma_z, 1.0, 1e-12);
}

TEST(Lost, MonteCarloCovarianceMatchesInverseInformation) {
  // 4000 trials at 0.7 px: each sample variance has relative standard error √(2/N) ≈ 2.2 %;
  // accept within 4 of them. The mean error must be zero within 4 standard errors.
  constexpr int kTrials = 4000;
  const double tol = 4.0 * std::sqrt(2.0 / kTrials);
  LostOptions options;
  options.reprojection_probability = 1.0;  // keep every trial: this checks the covariance
  for (const Geometry& g : {VaryingDepths(), Generic()}) {
    Rng rng(20250101);
    std::vector<Vector3d> errors;
    Matrix3d mean_P = Matrix3d::Zero();
    for (int t = 0; t < kTrials; ++t) {
      const LostResult r = TriangulateLost(g.Views(&rng), options);
      ASSERT_TRUE(r.ok()) << ToString(r.status);
      errors.push_back(r.p_N - g.p_NF);
      mean_P += r.P / kTrials;
    }
    const Moments m = SampleMoments(errors);
    const Matrix3d crlb = Crlb(g);
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(m.cov(k, k) / crlb(k, k), 1.0, tol) << "axis " << k;
      EXPECT_LT(std::abs(m.mean(k)), 4.0 * std::sqrt(crlb(k, k) / kTrials)) << "axis " << k;
      // The per-trial Λ⁻¹ (from noisy weights and rays) is the same to first order.
      EXPECT_NEAR(mean_P(k, k) / crlb(k, k), 1.0, 0.01) << "axis " << k;
    }
    EXPECT_NEAR(m.cov.trace() / crlb.trace(), 1.0, tol);
  }
}

// First-order covariance of the unweighted solution at the true point (math.md §5.2).
Matrix3d UnweightedCovariance(const Geometry& g) {
  Matrix3d L = Matrix3d::Zero();
  Matrix3d C = Matrix3d::Zero();
  for (const LostView& v : g.Views()) {
    Eigen::Matrix<double, 2, 3> S;
    S << 0, -1, v.x_bar.y(), 1, 0, -v.x_bar.x();
    const Eigen::Matrix<double, 2, 3> B = S * v.R_CN;
    const double z = v.R_CN.row(2).dot(g.p_NF - v.r_N);
    L += B.transpose() * B;
    C += kSigmaN * kSigmaN * z * z * B.transpose() * B;
  }
  return L.inverse() * C * L.inverse();
}

TEST(Lost, BeatsUnweightedTriangulationOnlyWhenDepthsDiffer) {
  constexpr int kTrials = 4000;
  const double tol = 4.0 * std::sqrt(2.0 / kTrials);
  LostOptions options;
  options.reprojection_probability = 1.0;

  // Equal depths (level nadir flight): both estimators have the same first-order covariance.
  const Geometry level = NadirFlight();
  EXPECT_LT((UnweightedCovariance(level) - Crlb(level)).norm() / Crlb(level).norm(), 1e-9);
  EXPECT_LT((TriangulateUnweighted(level.Views()).P - Crlb(level)).norm() / Crlb(level).norm(),
            1e-9);

  // Depths 64–192 m: the unweighted solution is clearly worse.
  const Geometry g = VaryingDepths();
  const double gain = UnweightedCovariance(g).trace() / Crlb(g).trace();
  EXPECT_GT(gain, 1.1);
  Rng rng(99);
  std::vector<Vector3d> e_lost;
  std::vector<Vector3d> e_dlt;
  Matrix3d mean_P_dlt = Matrix3d::Zero();
  for (int t = 0; t < kTrials; ++t) {
    const std::vector<LostView> views = g.Views(&rng);
    const LostResult lost = TriangulateLost(views, options);
    const LostResult dlt = TriangulateUnweighted(views, options);
    ASSERT_TRUE(lost.ok());
    ASSERT_TRUE(dlt.ok());
    e_lost.push_back(lost.p_N - g.p_NF);
    e_dlt.push_back(dlt.p_N - g.p_NF);
    mean_P_dlt += dlt.P / kTrials;
  }
  const double tr_lost = SampleMoments(e_lost).cov.trace();
  const double tr_dlt = SampleMoments(e_dlt).cov.trace();
  EXPECT_NEAR(tr_lost / Crlb(g).trace(), 1.0, tol);
  EXPECT_NEAR(tr_dlt / UnweightedCovariance(g).trace(), 1.0, tol);
  EXPECT_GT(tr_dlt / tr_lost, 1.0 + 0.5 * (gain - 1.0));
  // The covariance reported for the unweighted solution is that of the unweighted estimator.
  EXPECT_NEAR(mean_P_dlt.trace() / UnweightedCovariance(g).trace(), 1.0, 0.01);
}

TEST(Lost, GaussNewtonRefinementDoesNotDegradeAGoodSolution) {
  LostOptions refine;
  refine.refine_iterations = 2;
  refine.reprojection_probability = 1.0;
  LostOptions plain = refine;
  plain.refine_iterations = 0;

  // Noise-free: stays exact.
  const Geometry g = VaryingDepths();
  const LostResult exact = TriangulateLost(g.Views(), refine);
  ASSERT_TRUE(exact.ok());
  EXPECT_LT((exact.p_N - g.p_NF).norm(), 1e-9);

  // With noise: the reprojection cost never rises, and the squared error does not grow: the
  // mean paired difference |e_refined|² - |e_lost|² stays below 4 of its standard errors.
  constexpr int kTrials = 2000;
  Rng rng(12345);
  std::vector<double> diff;
  int refined_steps = 0;
  for (int t = 0; t < kTrials; ++t) {
    const std::vector<LostView> views = g.Views(&rng);
    const LostResult a = TriangulateLost(views, plain);
    const LostResult b = TriangulateLost(views, refine);
    ASSERT_TRUE(a.ok());
    ASSERT_TRUE(b.ok());
    EXPECT_LE(b.chi2, a.chi2 * (1.0 + 1e-12));
    refined_steps += b.refine_iterations;
    diff.push_back((b.p_N - g.p_NF).squaredNorm() - (a.p_N - g.p_NF).squaredNorm());
  }
  EXPECT_GT(refined_steps, 0);
  double mean = 0.0;
  for (double d : diff) mean += d / kTrials;
  double var = 0.0;
  for (double d : diff) var += (d - mean) * (d - mean) / (kTrials - 1);
  EXPECT_LT(mean, 4.0 * std::sqrt(var / kTrials));
}

TEST(Lost, ReprojectionTestRejectsAnOutlier) {
  const Geometry g = Generic();
  std::vector<LostView> views = g.Views();
  views[2].x_bar.x() += 20.0 / kF;  // a 20 px outlier
  LostOptions on;
  on.reprojection_probability = 0.999;
  const LostResult r = TriangulateLost(views, on);
  EXPECT_EQ(r.status, LostStatus::kReprojection);
  EXPECT_TRUE(AllFinite(r));
  EXPECT_EQ(TriangulateLost(views).status, LostStatus::kOk);  // the test is off by default
}

TEST(Lost, LowParallaxIsRejectedUnlessWellConditioned) {
  // Two views 5 cm apart at 150 m: parallax 0.02°, κ(Λ) ~ 1e7 -> rejected.
  Geometry g = NadirFlight();
  g.r_N = {Vector3d(0.0, 0.0, -150.0), Vector3d(0.05, 0.0, -150.0)};
  g.R_CN = {Matrix3d::Identity(), Matrix3d::Identity()};
  const LostResult r = TriangulateLost(g.Views());
  EXPECT_EQ(r.status, LostStatus::kLowParallax) << r.condition;
  EXPECT_TRUE(AllFinite(r));

  // 1° of parallax: below the 2° default; κ decides.
  g.r_N[1] = Vector3d(150.0 * std::tan(1.0 * kDegToRad), 0.0, -150.0);
  g.p_NF = Vector3d(0.0, 0.0, 0.0);
  LostOptions parallax_only;
  parallax_only.max_condition = 0.0;
  const LostResult low = TriangulateLost(g.Views(), parallax_only);
  EXPECT_EQ(low.status, LostStatus::kLowParallax);
  EXPECT_NEAR(low.max_parallax_deg, 1.0, 1e-9);
  parallax_only.min_parallax_deg = 0.5;
  EXPECT_EQ(TriangulateLost(g.Views(), parallax_only).status, LostStatus::kOk);
}

TEST(Lost, DegenerateInputsGiveAStatusNeverNaN) {
  const Geometry g = NadirFlight();
  const std::vector<LostView> views = g.Views();

  const LostResult none = TriangulateLost(std::span<const LostView>());
  EXPECT_EQ(none.status, LostStatus::kTooFewViews);
  const LostResult one = TriangulateLost(std::span<const LostView>(views.data(), 1));
  EXPECT_EQ(one.status, LostStatus::kTooFewViews);

  // Two identical centres: zero baseline and zero parallax.
  const std::vector<LostView> same = {views[0], views[0]};
  const LostResult zero = TriangulateLost(same);
  EXPECT_EQ(zero.status, LostStatus::kLowParallax);
  EXPECT_EQ(TriangulateUnweighted(same).status, LostStatus::kLowParallax);

  // A point behind the cameras: its rays still intersect, but at negative depth.
  Geometry behind = g;
  behind.p_NF = Vector3d(40.0, 30.0, -300.0);  // 150 m above the cameras that look down
  const LostResult back = TriangulateLost(behind.Views());
  EXPECT_EQ(back.status, LostStatus::kBehindCamera);
  EXPECT_LT((back.p_N - behind.p_NF).norm(), 1e-9);  // the rejected estimate is reported

  // A NaN measurement.
  std::vector<LostView> nan_views = views;
  nan_views[3].x_bar.y() = std::nan("");
  const LostResult bad = TriangulateLost(nan_views);
  EXPECT_EQ(bad.status, LostStatus::kInvalidInput);
  std::vector<LostView> bad_sigma = views;
  bad_sigma[1].sigma_n = 0.0;
  EXPECT_EQ(TriangulateLost(bad_sigma).status, LostStatus::kInvalidInput);

  for (const LostResult& r : {none, one, zero, back, bad}) {
    EXPECT_TRUE(AllFinite(r)) << ToString(r.status);
    EXPECT_FALSE(r.ok());
  }
}

// ---------------------------------------------------------------------------------------------

LostOptions WithStrategy(LostWeightStrategy strategy) {
  LostOptions o;
  o.recursive_weights = strategy;
  return o;
}

TEST(RecursiveLost, EqualsBatchNoiseFreeForEveryStrategy) {
  for (const Geometry& g : {NadirFlight(), VaryingDepths(), Generic()}) {
    const std::vector<LostView> views = g.Views();
    const LostResult batch = TriangulateLost(views);
    ASSERT_TRUE(batch.ok());
    for (const LostWeightStrategy s :
         {LostWeightStrategy::kFrozen, LostWeightStrategy::kEstimate, LostWeightStrategy::kStats}) {
      RecursiveLost rec(WithStrategy(s));
      for (const LostView& v : views) ASSERT_TRUE(rec.AddView(v)) << ToString(s);
      const LostResult r = rec.Estimate();
      ASSERT_EQ(r.status, LostStatus::kOk) << ToString(s) << ": " << ToString(r.status);
      EXPECT_EQ(r.num_views, batch.num_views) << ToString(s);
      EXPECT_LT((r.p_N - g.p_NF).norm(), 1e-9) << ToString(s);
      // Noise-free weights are exactly 1/(σ z), so Λ is the same as the batch one.
      EXPECT_LT((r.Lambda - batch.Lambda).norm() / batch.Lambda.norm(), 1e-10) << ToString(s);
      EXPECT_LT((r.P - batch.P).norm() / batch.P.norm(), 1e-8) << ToString(s);
      EXPECT_LT(r.chi2, 1e-12) << ToString(s);
    }
  }
}

TEST(RecursiveLost, IsUsableAfterTwoViews) {
  // The estimate exists from the second view on (the anchor enters with it).
  const Geometry g = Generic();
  const std::vector<LostView> views = g.Views();
  for (const LostWeightStrategy s :
       {LostWeightStrategy::kFrozen, LostWeightStrategy::kEstimate, LostWeightStrategy::kStats}) {
    RecursiveLost rec(WithStrategy(s));
    ASSERT_TRUE(rec.AddView(views[0]));
    EXPECT_EQ(rec.Estimate().status, LostStatus::kTooFewViews) << ToString(s);
    ASSERT_TRUE(rec.AddView(views[1]));
    const LostResult r = rec.Estimate();
    ASSERT_TRUE(r.ok()) << ToString(s) << ": " << ToString(r.status);
    EXPECT_LT((r.p_N - g.p_NF).norm(), 1e-9) << ToString(s);
    EXPECT_EQ(r.dof, 1);
  }
}

TEST(RecursiveLost, ReweightedStatsEqualBatchWithNoise) {
  // With noise the stats strategy re-weights with q_k = 1/(σ_n z_k(p̂)) where batch LOST uses the
  // law-of-sines weights. Those differ relatively by δq/q ≈ σ_n (2/sin parallax + 1/sin∠(d, ℓ))
  // ≈ 1 % here (partner parallax ≈ 30°), and a weight change moves p̂ only through the O(σ)
  // residuals, so the estimates differ at second order: ≈ √n δq/q ≈ 0.02 in Mahalanobis units
  // √(Δpᵀ Λ Δp). Accept 2.5× that on average and 10× in any single trial.
  for (const Geometry& g : {VaryingDepths(), Generic(), NadirFlight()}) {
    Rng rng(777);
    constexpr int kTrials = 200;
    double mean_distance = 0.0;
    for (int t = 0; t < kTrials; ++t) {
      const std::vector<LostView> views = g.Views(&rng);
      const LostResult batch = TriangulateLost(views);
      RecursiveLost rec(WithStrategy(LostWeightStrategy::kStats));
      for (const LostView& v : views) rec.AddView(v);
      const LostResult r = rec.Estimate();
      ASSERT_EQ(r.status, batch.status);
      if (!batch.ok()) continue;
      const Vector3d d = r.p_N - batch.p_N;
      const double distance = std::sqrt(d.dot(batch.Lambda * d));
      mean_distance += distance / kTrials;
      EXPECT_LT(distance, 0.2) << t;
      EXPECT_LT((r.P - batch.P).norm() / batch.P.norm(), 0.05) << t;  // 2 δq/q at most
    }
    EXPECT_LT(mean_distance, 0.05);
  }
}

TEST(RecursiveLost, DowndateEqualsBatchWithoutThatView) {
  const Geometry g = VaryingDepths();
  // Noise-free: exact.
  {
    const std::vector<LostView> views = g.Views();
    RecursiveLost rec(WithStrategy(LostWeightStrategy::kStats));
    std::vector<int> ids;
    ids.reserve(views.size());
    for (const LostView& v : views) ids.push_back(*rec.AddView(v));
    ASSERT_TRUE(rec.RemoveView(ids[2]));
    EXPECT_FALSE(rec.RemoveView(ids[2]));  // already gone
    std::vector<LostView> rest = views;
    rest.erase(rest.begin() + 2);
    const LostResult batch = TriangulateLost(rest);
    const LostResult r = rec.Estimate();
    ASSERT_TRUE(r.ok());
    EXPECT_EQ(r.num_views, 4);
    EXPECT_LT((r.p_N - g.p_NF).norm(), 1e-9);
    EXPECT_LT((r.P - batch.P).norm() / batch.P.norm(), 1e-8);
  }
  // With noise: removing a view gives exactly what the remaining views give from scratch, and
  // matches the batch without it as in ReweightedStatsEqualBatchWithNoise.
  Rng rng(4711);
  for (int t = 0; t < 50; ++t) {
    const std::vector<LostView> views = g.Views(&rng);
    RecursiveLost rec(WithStrategy(LostWeightStrategy::kStats));
    for (const LostView& v : views) rec.AddView(v);
    ASSERT_TRUE(rec.RemoveView(0));  // the first view, whose centre is the reference
    RecursiveLost fresh(WithStrategy(LostWeightStrategy::kStats));
    for (std::size_t i = 1; i < views.size(); ++i) fresh.AddView(views[i]);
    const LostResult a = rec.Estimate();
    const LostResult b = fresh.Estimate();
    ASSERT_TRUE(a.ok());
    ASSERT_TRUE(b.ok());
    EXPECT_LT((a.p_N - b.p_N).norm(), 1e-9);
    EXPECT_LT((a.P - b.P).norm() / b.P.norm(), 1e-9);
    const LostResult batch =
        TriangulateLost(std::span<const LostView>(views.data() + 1, views.size() - 1));
    ASSERT_TRUE(batch.ok());
    const Vector3d d = a.p_N - batch.p_N;
    EXPECT_LT(std::sqrt(d.dot(batch.Lambda * d)), 0.2);  // as in ReweightedStatsEqualBatchWithNoise
  }
}

TEST(RecursiveLost, OnlyStatsCanDowndate) {
  const std::vector<LostView> views = Generic().Views();
  for (const LostWeightStrategy s : {LostWeightStrategy::kFrozen, LostWeightStrategy::kEstimate}) {
    RecursiveLost rec(WithStrategy(s));
    for (const LostView& v : views) rec.AddView(v);
    EXPECT_FALSE(rec.RemoveView(1)) << ToString(s);
    EXPECT_EQ(rec.num_views(), static_cast<int>(views.size()));
  }
  RecursiveLost stats(WithStrategy(LostWeightStrategy::kStats));
  EXPECT_FALSE(stats.RemoveView(0));  // unknown id
}

TEST(RecursiveLost, FrozenAndEstimateWeightsAreConsistentWithNoise) {
  // Frozen weights (anchor partner) and estimate-based weights are first-order optimal too: the
  // Monte Carlo covariance matches the CRLB within 4 standard errors of a variance estimate.
  constexpr int kTrials = 2000;
  const double tol = 4.0 * std::sqrt(2.0 / kTrials);
  const Geometry g = VaryingDepths();
  const Matrix3d crlb = Crlb(g);
  for (const LostWeightStrategy s : {LostWeightStrategy::kFrozen, LostWeightStrategy::kEstimate}) {
    LostOptions o = WithStrategy(s);
    o.reprojection_probability = 1.0;
    Rng rng(2024);
    std::vector<Vector3d> errors;
    for (int t = 0; t < kTrials; ++t) {
      RecursiveLost rec(o);
      for (const LostView& v : g.Views(&rng)) ASSERT_TRUE(rec.AddView(v));
      const LostResult r = rec.Estimate();
      ASSERT_TRUE(r.ok()) << ToString(s);
      errors.push_back(r.p_N - g.p_NF);
    }
    EXPECT_NEAR(SampleMoments(errors).cov.trace() / crlb.trace(), 1.0, tol) << ToString(s);
  }
}

TEST(RecursiveLost, DegenerateViewsGiveAStatusNeverNaN) {
  const Geometry g = NadirFlight();
  const std::vector<LostView> views = g.Views();
  for (const LostWeightStrategy s :
       {LostWeightStrategy::kFrozen, LostWeightStrategy::kEstimate, LostWeightStrategy::kStats}) {
    // NaN measurement: rejected at AddView.
    RecursiveLost rec(WithStrategy(s));
    LostView nan_view = views[1];
    nan_view.x_bar.x() = std::nan("");
    EXPECT_FALSE(rec.AddView(nan_view)) << ToString(s);
    EXPECT_EQ(rec.Estimate().status, LostStatus::kTooFewViews);

    // The same view twice: zero baseline, zero parallax.
    RecursiveLost same(WithStrategy(s));
    same.AddView(views[0]);
    const std::optional<int> id = same.AddView(views[0]);
    const LostResult r = same.Estimate();
    if (id) {
      EXPECT_EQ(r.status, LostStatus::kLowParallax) << ToString(s);  // stats keeps it, then rejects
    } else {
      EXPECT_EQ(r.status, LostStatus::kTooFewViews) << ToString(s);  // no weight against the anchor
    }
    EXPECT_TRUE(AllFinite(r)) << ToString(s);
    // A later good view still gives a solution.
    ASSERT_TRUE(same.AddView(views[4])) << ToString(s);
    const LostResult good = same.Estimate();
    EXPECT_TRUE(good.ok()) << ToString(s) << ": " << ToString(good.status);
    EXPECT_LT((good.p_N - g.p_NF).norm(), 1e-9) << ToString(s);

    // A point behind the cameras.
    Geometry behind = g;
    behind.p_NF = Vector3d(40.0, 30.0, -300.0);
    RecursiveLost back(WithStrategy(s));
    for (const LostView& v : behind.Views()) back.AddView(v);
    const LostResult rb = back.Estimate();
    EXPECT_EQ(rb.status, LostStatus::kBehindCamera) << ToString(s);
    EXPECT_TRUE(AllFinite(rb)) << ToString(s);
  }
}

}  // namespace
}  // namespace vigil
