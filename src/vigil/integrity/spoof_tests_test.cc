#include "vigil/integrity/spoof_tests.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <limits>

#include "vigil/core/chi2.h"
#include "vigil/core/random.h"

namespace vigil {
namespace {

Eigen::Vector3d GravityNed() { return {0.0, 0.0, 9.81}; }

// A fixed, well-conditioned covariance with cross terms: A Aᵀ + d I.
Eigen::Matrix3d Covariance(Rng& rng, double scale) {
  Eigen::Matrix3d A;
  for (int i = 0; i < 3; ++i) A.row(i) = rng.NormalVector<3>().transpose();
  return scale * scale * (A * A.transpose() / 3.0 + 0.2 * Eigen::Matrix3d::Identity());
}

Eigen::Vector3d Draw(const Eigen::Matrix3d& P, Rng& rng) {
  return Eigen::LLT<Eigen::Matrix3d>(P).matrixL() * rng.NormalVector<3>();
}

// Binomial tolerance: 4 standard errors of a proportion p estimated from n trials (a
// deterministic seed; 4σ keeps a correct implementation far from the edge).
double FourSigma(double p, double n) { return 4.0 * std::sqrt(p * (1.0 - p) / n); }

TEST(SpoofTests, ThresholdsAreChiSquareQuantilesAndMatchTheSpecTable) {
  const double alphas[] = {1e-2, 1e-3, 1e-4, 1e-5};
  const double table2[] = {9.21, 13.82, 18.42, 23.03};  // math.md §7.2
  const double table3[] = {11.34, 16.27, 21.11, 25.90};
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(ChiSquareThreshold(alphas[i], 2), ChiSquareQuantile(1.0 - alphas[i], 2));
    EXPECT_NEAR(ChiSquareThreshold(alphas[i], 2), table2[i], 0.005) << alphas[i];
    EXPECT_NEAR(ChiSquareThreshold(alphas[i], 3), table3[i], 0.005) << alphas[i];
    EXPECT_NEAR(1.0 - ChiSquareCdf(ChiSquareThreshold(alphas[i], 2), 2), alphas[i],
                1e-9 * alphas[i]);
  }
}

TEST(SpoofTests, TestedSubspaceIsOrthonormalAndPerpendicularToGravity) {
  const Eigen::MatrixXd E = TestedSubspace(GravityNed(), true);
  ASSERT_EQ(E.rows(), 2);
  EXPECT_LT((E.row(0) - Eigen::RowVector3d(1, 0, 0)).norm(), 1e-15);  // north
  EXPECT_LT((E.row(1) - Eigen::RowVector3d(0, 1, 0)).norm(), 1e-15);  // east
  const Eigen::Vector3d g_tilted(1.0, -2.0, 9.5);
  const Eigen::MatrixXd T = TestedSubspace(g_tilted, true);
  EXPECT_LT((T * T.transpose() - Eigen::Matrix2d::Identity()).norm(), 1e-14);
  EXPECT_LT((T * g_tilted).norm(), 1e-12);
  EXPECT_EQ(TestedSubspace(GravityNed(), false), Eigen::MatrixXd(Eigen::Matrix3d::Identity()));
}

TEST(SpoofTests, SnapshotFalseAlarmRateUnderH0MatchesAlpha) {
  // H0: z = p + n_g, p̂ = p - δp with δp ~ N(0, P), n_g ~ N(0, R): T1 ~ χ²_m.
  Rng rng(101);
  const Eigen::Matrix3d P = Covariance(rng, 8.0), R = Covariance(rng, 1.5);
  const int n = 100000;
  for (const bool horizontal : {true, false}) {
    const Eigen::MatrixXd E = TestedSubspace(GravityNed(), horizontal);
    const int m = static_cast<int>(E.rows());
    const double alphas[] = {1e-2, 1e-3};
    int alarms[2] = {0, 0};
    const Eigen::Vector3d p(100.0, -20.0, -150.0);
    for (int k = 0; k < n; ++k) {
      const Eigen::Vector3d z = p + Draw(R, rng);
      const Eigen::Vector3d p_hat = p - Draw(P, rng);
      const std::optional<Nis> t = SnapshotNis(z, R, p_hat, P, E);
      ASSERT_TRUE(t.has_value());
      for (int i = 0; i < 2; ++i) alarms[i] += t->T > ChiSquareThreshold(alphas[i], m);
    }
    for (int i = 0; i < 2; ++i) {
      EXPECT_NEAR(alarms[i] / static_cast<double>(n), alphas[i], FourSigma(alphas[i], n))
          << "m=" << m << " alpha=" << alphas[i];
    }
  }
}

TEST(SpoofTests, SnapshotDetectsA5SigmaJumpAtTheNoncentralChiSquareProbability) {
  // The math.md §7.2 detection table: ‖b‖/σ for P_D = 0.5 / 0.9 / 0.99, 2 dof.
  const double t3 = ChiSquareThreshold(1e-3, 2), t5 = ChiSquareThreshold(1e-5, 2);
  const double ratios3[] = {3.58, 4.88, 5.94}, ratios5[] = {4.69, 5.99, 7.04};
  const double pd[] = {0.5, 0.9, 0.99};
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(NoncentralChiSquareSf(t3, 2, ratios3[i] * ratios3[i]), pd[i], 0.006) << i;
    EXPECT_NEAR(NoncentralChiSquareSf(t5, 2, ratios5[i] * ratios5[i]), pd[i], 0.006) << i;
  }
  EXPECT_NEAR(NoncentralChiSquareSf(t3, 2, 0.0), 1e-3, 1e-12);  // λ = 0: the false-alarm rate

  // Monte Carlo: a horizontal jump b with bᵀ S⁻¹ b = 25 (5σ) in a correlated S.
  Rng rng(202);
  const Eigen::Matrix3d P = Covariance(rng, 10.0), R = Covariance(rng, 1.5);
  const Eigen::MatrixXd E = TestedSubspace(GravityNed(), true);
  const Eigen::Matrix2d S = E * (P + R) * E.transpose();
  Eigen::Vector3d b(std::cos(0.7), std::sin(0.7), 0.0);
  b *= 5.0 / std::sqrt((E * b).dot(S.inverse() * (E * b)));
  for (const double alpha : {1e-3, 1e-5}) {
    const double threshold = ChiSquareThreshold(alpha, 2);
    const double expected = NoncentralChiSquareSf(threshold, 2, 25.0);
    const int n = 100000;
    int detected = 0;
    const Eigen::Vector3d p(0.0, 0.0, -150.0);
    for (int k = 0; k < n; ++k) {
      const Eigen::Vector3d z = p + b + Draw(R, rng);
      const Eigen::Vector3d p_hat = p - Draw(P, rng);
      detected += SnapshotNis(z, R, p_hat, P, E)->T > threshold;
    }
    EXPECT_NEAR(detected / static_cast<double>(n), expected, FourSigma(expected, n)) << alpha;
  }
}

// A VIO-like error: position and velocity error with white acceleration and velocity noise,
// x = [δp, δv], propagated with F = [[I, dt I], [0, I]]. The clone of δp at the window start
// carries the cross-covariance P_{k,k-m}, exactly as the monitor filter provides it.
struct RandomWalkModel {
  double dt = 0.2;
  double q_p = 0.05;  // m²/s, position random walk
  double q_v = 0.01;  // m²/s³, velocity random walk
  Eigen::Matrix<double, 6, 6> F() const {
    Eigen::Matrix<double, 6, 6> F = Eigen::Matrix<double, 6, 6>::Identity();
    F.block<3, 3>(0, 3) = dt * Eigen::Matrix3d::Identity();
    return F;
  }
  Eigen::Matrix<double, 6, 6> Q() const {
    Eigen::Matrix<double, 6, 6> Q = Eigen::Matrix<double, 6, 6>::Zero();
    Q.block<3, 3>(0, 0) = q_p * dt * Eigen::Matrix3d::Identity();
    Q.block<3, 3>(3, 3) = q_v * dt * Eigen::Matrix3d::Identity();
    return Q;
  }
};

struct WindowCovariances {
  Eigen::Matrix3d P_kk, P_km_km, P_k_km;
};

// Augmented [δp, δv, δp_clone] covariance propagated over m steps from P0.
WindowCovariances PropagateWithClone(const RandomWalkModel& model,
                                     const Eigen::Matrix<double, 6, 6>& P0, int m) {
  Eigen::Matrix<double, 9, 9> A = Eigen::Matrix<double, 9, 9>::Zero();
  A.block<6, 6>(0, 0) = P0;
  A.block<3, 6>(6, 0) = P0.block<3, 6>(0, 0);
  A.block<6, 3>(0, 6) = P0.block<6, 3>(0, 0);
  A.block<3, 3>(6, 6) = P0.block<3, 3>(0, 0);
  Eigen::Matrix<double, 9, 9> F = Eigen::Matrix<double, 9, 9>::Identity();
  F.block<6, 6>(0, 0) = model.F();
  Eigen::Matrix<double, 9, 9> Q = Eigen::Matrix<double, 9, 9>::Zero();
  Q.block<6, 6>(0, 0) = model.Q();
  for (int j = 0; j < m; ++j) A = F * A * F.transpose() + Q;
  return {A.block<3, 3>(0, 0), A.block<3, 3>(6, 6), A.block<3, 3>(0, 6)};
}

TEST(SpoofTests, IncrementCovarianceWithCrossTermsEqualsMonteCarloOfTheIncrement) {
  const RandomWalkModel model;
  const int m = 50;  // τ = 10 s at 5 Hz
  Eigen::Matrix<double, 6, 6> P0 = Eigen::Matrix<double, 6, 6>::Zero();
  P0.block<3, 3>(0, 0) = Eigen::Vector3d(64.0, 49.0, 100.0).asDiagonal();
  P0.block<3, 3>(3, 3) = 0.04 * Eigen::Matrix3d::Identity();
  P0.block<3, 3>(0, 3) = P0.block<3, 3>(3, 0) = 0.5 * Eigen::Matrix3d::Identity();
  const WindowCovariances w = PropagateWithClone(model, P0, m);
  const Eigen::Matrix3d R_g = Eigen::Vector3d(2.25, 2.25, 9.0).asDiagonal();
  const Eigen::Matrix3d S =
      IncrementCovariance(w.P_kk, w.P_km_km, w.P_k_km, GpsIncrementCovariance(R_g, R_g, 10.0, 0));
  EXPECT_LT((GpsIncrementCovariance(R_g, R_g, 10.0, 0.0) - 2.0 * R_g).norm(), 1e-15);

  Rng rng(303);
  const Eigen::LLT<Eigen::Matrix<double, 6, 6>> L0(P0), LQ(model.Q());
  const int n = 20000;
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  for (int k = 0; k < n; ++k) {
    Eigen::Matrix<double, 6, 1> x = L0.matrixL() * rng.NormalVector<6>();
    const Eigen::Vector3d dp_km = x.head<3>();
    for (int j = 0; j < m; ++j) x = model.F() * x + LQ.matrixL() * rng.NormalVector<6>();
    // ν_Δ = (n_k - n_{k-m}) + (δp_k - δp_{k-m}) with δp = p - p̂.
    const Eigen::Vector3d nu = Draw(R_g, rng) - Draw(R_g, rng) + (x.head<3>() - dp_km);
    sum += nu * nu.transpose();
  }
  const Eigen::Matrix3d mc = sum / n;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      // Standard error of a sample covariance element: √((S_ii S_jj + S_ij²) / n).
      const double se = std::sqrt((S(i, i) * S(j, j) + S(i, j) * S(i, j)) / n);
      EXPECT_NEAR(mc(i, j), S(i, j), 4.0 * se) << i << "," << j;
    }
  }
  // Dropping the cross terms would be grossly wrong: the window start error cancels.
  const Eigen::Matrix3d no_cross = w.P_kk + w.P_km_km + 2.0 * R_g;
  EXPECT_GT(no_cross(0, 0), 5.0 * S(0, 0));
}

TEST(SpoofTests, IncrementFalseAlarmRateUnderH0MatchesAlpha) {
  const RandomWalkModel model;
  const int m = 50;
  Eigen::Matrix<double, 6, 6> P0 = Eigen::Matrix<double, 6, 6>::Zero();
  P0.block<3, 3>(0, 0) = 25.0 * Eigen::Matrix3d::Identity();
  P0.block<3, 3>(3, 3) = 0.04 * Eigen::Matrix3d::Identity();
  const WindowCovariances w = PropagateWithClone(model, P0, m);
  // The same joint law drawn directly: [δp_k; δp_{k-m}] ~ N(0, [[P_kk, P_k,km], [., P_km,km]]).
  Eigen::Matrix<double, 6, 6> J;
  J << w.P_kk, w.P_k_km, w.P_k_km.transpose(), w.P_km_km;
  const Eigen::LLT<Eigen::Matrix<double, 6, 6>> LJ(J);
  ASSERT_EQ(LJ.info(), Eigen::Success);
  Rng rng(404);
  const Eigen::Matrix3d R_k = Covariance(rng, 1.5), R_km = Covariance(rng, 1.5);
  const Eigen::MatrixXd E = TestedSubspace(GravityNed(), true);
  const double alphas[] = {1e-2, 1e-3};
  int alarms[2] = {0, 0};
  const int n = 100000;
  for (int k = 0; k < n; ++k) {
    const Eigen::Matrix<double, 6, 1> e = LJ.matrixL() * rng.NormalVector<6>();
    IncrementInputs in;
    const Eigen::Vector3d p_km(0.0, 0.0, -150.0), p_k(250.0, 0.0, -150.0);
    in.z_k = p_k + Draw(R_k, rng);
    in.z_km = p_km + Draw(R_km, rng);
    in.R_k = R_k;
    in.R_km = R_km;
    in.p_k = p_k - e.head<3>();
    in.p_km = p_km - e.tail<3>();
    in.P_kk = w.P_kk;
    in.P_km_km = w.P_km_km;
    in.P_k_km = w.P_k_km;
    in.tau_s = 10.0;
    const std::optional<Nis> t = IncrementNis(in, E);
    ASSERT_TRUE(t.has_value());
    for (int i = 0; i < 2; ++i) alarms[i] += t->T > ChiSquareThreshold(alphas[i], 2);
  }
  for (int i = 0; i < 2; ++i) {
    EXPECT_NEAR(alarms[i] / static_cast<double>(n), alphas[i], FourSigma(alphas[i], n))
        << alphas[i];
  }
}

TEST(SpoofTests, IncrementSensitivityMatchesTheSpecExample) {
  // math.md §7.2: σ_v = 0.2 m/s over τ = 10 s (a 2 m VIO increment σ) and σ_g = 1.5 m give
  // σ_Δ ≈ 2.9 m, and drag-off faster than ≈ 1.4 m/s is detected in one window with P_D = 0.9
  // at α = 1e-3 (2 dof).
  const double sigma_delta = std::sqrt(2.0 * 2.0 + 2.0 * 1.5 * 1.5);
  EXPECT_NEAR(sigma_delta, 2.9, 0.05);
  const double ratio = 1.4 * 10.0 / sigma_delta;
  EXPECT_NEAR(NoncentralChiSquareSf(ChiSquareThreshold(1e-3, 2), 2, ratio * ratio), 0.9, 0.03);
}

TEST(SpoofTests, GaussMarkovGpsIncrementShrinksWithTheCorrelation) {
  const Eigen::Matrix3d R = 2.25 * Eigen::Matrix3d::Identity();
  const Eigen::Matrix3d GM = GpsIncrementCovariance(R, R, 10.0, 20.0);
  EXPECT_LT((GM - 2.0 * R * (1.0 - std::exp(-0.5))).norm(), 1e-12);
}

TEST(SpoofTests, WhitenedInnovationsHaveUnitCovariance) {
  Rng rng(505);
  const Eigen::Matrix3d S = Covariance(rng, 3.0);
  const int n = 50000;
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  for (int k = 0; k < n; ++k) {
    const Eigen::VectorXd w = *Whiten(Draw(S, rng), S);
    sum += w * w.transpose();
  }
  // Unit-variance elements: standard error √(2/n) on the diagonal, √(1/n) off it.
  EXPECT_LT((sum / n - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(),
            4.0 * std::sqrt(2.0 / n));
  EXPECT_FALSE(Whiten(Eigen::Vector3d::Ones(), Eigen::Matrix3d::Zero()).has_value());
}

TEST(SpoofTests, CusumDesignReproducesTheSpecTable) {
  // math.md §7.2, ARL₀ = 36 000 samples: shift → κ, h, ARL₁ (quoted to the digits shown).
  struct Row {
    double shift, kappa, h, arl1;
  };
  const Row rows[] = {{0.5, 0.25, 15.7, 59.0}, {1.0, 0.5, 8.6, 18.0}, {2.0, 1.0, 4.4, 5.0}};
  for (const Row& row : rows) {
    const CusumDesign d = DesignCusum(36000.0, row.shift);
    EXPECT_DOUBLE_EQ(d.kappa, row.kappa);
    EXPECT_NEAR(d.h, row.h, 0.05) << row.shift;
    EXPECT_NEAR(SiegmundArl(0.0, d.kappa, d.h), 36000.0, 1e-6 * 36000.0);
    EXPECT_NEAR(SiegmundArl(row.shift, d.kappa, d.h), row.arl1, 0.5) << row.shift;
  }
  // The Δ = 0 limit b² is continuous: a central difference around it cancels the slope.
  const double left = SiegmundArl(0.5 - 1e-5, 0.5, 3.0), right = SiegmundArl(0.5 + 1e-5, 0.5, 3.0);
  EXPECT_NEAR(0.5 * (left + right), SiegmundArl(0.5, 0.5, 3.0), 1e-6);
}

TEST(SpoofTests, CusumEmpiricalInControlRunLengthMatchesTheDesign) {
  // One-sided CUSUM on N(0, 1) with a modest ARL₀ for speed. Run lengths are roughly geometric
  // (standard deviation ≈ mean), so the mean of n runs has a standard error ≈ ARL₀/√n.
  // Siegmund's approximation itself is good to about 1 % here (one-sided κ = 0.5, h = 4: 338
  // against the exact 336), so the allowance is 4 standard errors plus 2 % of the design.
  const double arl0 = 500.0;
  const CusumDesign d = DesignCusum(arl0, 1.0);
  Rng rng(606);
  const int runs = 4000;
  double total = 0.0;
  for (int r = 0; r < runs; ++r) {
    double g = 0.0;
    int k = 0;
    do {
      g = CusumStep(g, rng.Normal(), d.kappa);
      ++k;
    } while (g <= d.h);
    total += k;
  }
  const double mean = total / runs;
  RecordProperty("empirical_arl0", std::to_string(mean));
  EXPECT_NEAR(mean, arl0, 4.0 * arl0 / std::sqrt(runs) + 0.02 * arl0) << "h=" << d.h;
}

TEST(SpoofTests, FixProblemNamesEachDefect) {
  GpsFix good;
  good.t_ns = 1000;
  good.R_p = Eigen::Vector3d(0.09, 0.09, 0.25).asDiagonal();
  const FixLimits limits;
  EXPECT_FALSE(FixProblem(good, std::nullopt, limits).has_value());
  EXPECT_FALSE(FixProblem(good, TimeNs{999}, limits).has_value());
  const auto problem = [&](auto mutate, std::optional<TimeNs> previous = std::nullopt) {
    GpsFix f = good;
    mutate(f);
    return FixProblem(f, previous, limits).value_or("");
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(problem([&](GpsFix& f) { f.p_N.y() = nan; }), "non-finite position");
  EXPECT_EQ(problem([&](GpsFix& f) { f.p_N.x() = inf; }), "non-finite position");
  EXPECT_EQ(problem([&](GpsFix& f) { f.R_p(1, 1) = nan; }), "non-finite covariance");
  EXPECT_EQ(problem([](GpsFix& f) { f.R_p.setZero(); }), "zero covariance");
  EXPECT_EQ(problem([](GpsFix& f) { f.R_p(0, 1) = 0.05; }), "covariance not symmetric");
  EXPECT_EQ(problem([](GpsFix& f) { f.R_p(2, 2) = -1.0; }), "covariance not positive definite");
  EXPECT_EQ(problem([](GpsFix& f) { f.R_p(2, 2) = 1e-8; }).rfind("covariance too small", 0), 0u);
  EXPECT_EQ(problem([](GpsFix& f) { f.R_p(0, 0) = 1e9; }).rfind("covariance absurd", 0), 0u);
  EXPECT_EQ(problem([](GpsFix&) {}, TimeNs{1000}), "duplicate timestamp");
  EXPECT_EQ(problem([](GpsFix&) {}, TimeNs{2000}), "timestamp out of order");
}

}  // namespace
}  // namespace vigil
