#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "vigil/core/chi2.h"
#include "vigil/core/error.h"
#include "vigil/core/numerical_jacobian.h"
#include "vigil/core/projection.h"
#include "vigil/core/random.h"
#include "vigil/core/so3.h"
#include "vigil/core/stats.h"
#include "vigil/core/time.h"

namespace vigil {
namespace {

TEST(Time, SecondsRoundTripIsExactForSampleGrid) {
  for (int k = 0; k < 100000; k += 997) {
    const TimeNs t = static_cast<TimeNs>(k) * 5'000'000;  // 200 Hz grid
    EXPECT_EQ(FromSeconds(ToSeconds(t)), t);
  }
}

TEST(Time, FromSecondsRefusesNonFiniteAndHugeTimes) {
  // A config's duration_s of 1e300 made the int64 conversion undefined behaviour.
  EXPECT_THROW(FromSeconds(std::nan("")), InputError);
  EXPECT_THROW(FromSeconds(1e300), InputError);
  EXPECT_THROW(FromSeconds(-1e300), InputError);
  EXPECT_THROW(FromSeconds(HUGE_VAL), InputError);
  EXPECT_THROW(FromSeconds(kMaxSeconds * 1.001), InputError);
  EXPECT_EQ(FromSeconds(kMaxSeconds), static_cast<TimeNs>(kMaxSeconds) * kNsPerSecond);
  EXPECT_EQ(FromSeconds(-2.5), -2'500'000'000);
}

TEST(So3, ExpLogRoundTrip) {
  Rng rng(7);
  for (int i = 0; i < 200; ++i) {
    Vector3d phi = rng.NormalVector<3>();
    if (phi.norm() > 3.0) phi *= 3.0 / phi.norm();
    EXPECT_LT((Log(Exp(phi)) - phi).norm(), 1e-10);
  }
  const Vector3d tiny(1e-9, -2e-9, 3e-10);
  EXPECT_LT((Log(Exp(tiny)) - tiny).norm(), 1e-18);
}

TEST(So3, QuaternionExpMatchesMatrixExp) {
  Rng rng(11);
  for (int i = 0; i < 50; ++i) {
    const Vector3d phi = rng.NormalVector<3>();
    EXPECT_LT((ExpQ(phi).toRotationMatrix() - Exp(phi)).norm(), 1e-12);
  }
}

TEST(So3, PaperQuaternionKinematicsGiveMinusSkewOmegaR) {
  // math.md (1.1): q̇ = ½ [0; -ω] ⊗ q  ⇔  Ṙ = -[ω]_× R.
  const Quaterniond q = ExpQ(Vector3d(0.3, -0.2, 1.1));
  const Vector3d w(0.4, -0.7, 0.2);
  const double h = 1e-6;
  const Matrix3d R_next = (ExpQ(-w * h) * q).toRotationMatrix();
  const Matrix3d R_dot = (R_next - q.toRotationMatrix()) / h;
  EXPECT_LT((R_dot + Skew(w) * q.toRotationMatrix()).norm(), 1e-5);
}

TEST(So3, PureYawQuaternionIsConjugateOfBeardMcLain) {
  // math.md §1.2 example: yaw ψ gives q_BN = [cos ψ/2, 0, 0, -sin ψ/2].
  const double psi = 0.7;
  Matrix3d R_NB;
  R_NB << std::cos(psi), -std::sin(psi), 0, std::sin(psi), std::cos(psi), 0, 0, 0, 1;
  Quaterniond q_BN(R_NB.transpose());
  if (q_BN.w() < 0) q_BN.coeffs() *= -1;
  EXPECT_NEAR(q_BN.w(), std::cos(psi / 2), 1e-12);
  EXPECT_NEAR(q_BN.z(), -std::sin(psi / 2), 1e-12);
}

TEST(So3, RightJacobianMatchesNumeric) {
  const Vector3d phi(0.4, -0.3, 0.9);
  const Matrix3d Jr = RightJacobian(phi);
  // Exp(φ + δ) = Exp(φ) Exp(J_r(φ) δ) to first order.
  const Eigen::MatrixXd J_num = NumericalJacobian(
      [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
        return Log(Exp(phi).transpose() * Exp(phi + Vector3d(d)));
      },
      Eigen::VectorXd(Eigen::VectorXd::Zero(3)));
  EXPECT_LT((J_num - Jr).norm(), 1e-8);
}

TEST(Projection, NormalisedProjectionJacobianMatchesNumeric) {
  for (const Vector3d& p :
       {Vector3d(3.0, -2.0, 150.0), Vector3d(-40.0, 25.0, 60.0), Vector3d(0.5, 0.2, 1.5)}) {
    const NormalisedProjection pi = ProjectNormalised(p);
    EXPECT_NEAR(pi.xn.x(), p.x() / p.z(), 1e-15);
    EXPECT_NEAR(pi.xn.y(), p.y() / p.z(), 1e-15);
    const Eigen::MatrixXd J_num = NumericalJacobian(
        [](const Eigen::VectorXd& q) -> Eigen::VectorXd {
          return ProjectNormalised(Vector3d(q)).xn;
        },
        Eigen::VectorXd(p));
    EXPECT_LT((J_num - pi.J).norm(), 1e-8 * pi.J.norm()) << p.transpose();
  }
}

TEST(So3, AttitudeErrorIsLeftPerturbation) {
  const Quaterniond q_est = ExpQ(Vector3d(0.1, 0.2, -0.3));
  const Vector3d dtheta(0.01, -0.02, 0.005);
  const Quaterniond q_true = ExpQ(dtheta) * q_est;
  EXPECT_LT((AttitudeError(q_true, q_est) - dtheta).norm(), 1e-12);
}

TEST(ChiSquare, QuantilesMatchPublishedTables) {
  // Values quoted in math.md §7.2.
  EXPECT_NEAR(ChiSquareQuantile(1 - 1e-2, 2), 9.21, 0.01);
  EXPECT_NEAR(ChiSquareQuantile(1 - 1e-3, 2), 13.82, 0.01);
  EXPECT_NEAR(ChiSquareQuantile(1 - 1e-5, 2), 23.03, 0.01);
  EXPECT_NEAR(ChiSquareQuantile(1 - 1e-3, 3), 16.27, 0.01);
  EXPECT_NEAR(ChiSquareQuantile(0.95, 1), 3.841, 0.001);
  EXPECT_NEAR(ChiSquareQuantile(0.05, 10), 3.940, 0.001);
  EXPECT_NEAR(ChiSquareCdf(ChiSquareQuantile(0.3, 7.5), 7.5), 0.3, 1e-12);
  // Far tails and large dof (the Monte Carlo bounds use dof × runs): inverse and CDF agree.
  for (const double dof : {1.0, 2.0, 3.0, 60.0, 3000.0}) {
    for (const double p : {1e-7, 0.025, 0.5, 0.975, 1.0 - 1e-7}) {
      const double x = ChiSquareQuantile(p, dof);
      EXPECT_NEAR(ChiSquareCdf(x, dof), p, 1e-10 * std::max(1.0, p / (1.0 - p))) << dof << " " << p;
      EXPECT_EQ(ChiSquareQuantile(p, dof), x);  // the memoised answer is the same value
    }
  }
  // Wilson–Hilferty is within 0.1 % at dof 3000: an independent check of the large-dof branch.
  const double z975 = 1.959963984540054;
  const double k = 3000.0;
  const double wh = k * std::pow(1.0 - 2.0 / (9.0 * k) + z975 * std::sqrt(2.0 / (9.0 * k)), 3);
  EXPECT_NEAR(ChiSquareQuantile(0.975, k), wh, 1e-3 * wh);
}

TEST(ChiSquare, MonteCarloBoundsShrinkWithRuns) {
  const ChiSquareBounds b20 = MeanChiSquareBounds(3, 20);
  // χ²(60) quantiles 40.482 (2.5 %) and 83.298 (97.5 %), divided by 20 runs.
  EXPECT_NEAR(b20.lower, 40.482 / 20, 1e-3);
  EXPECT_NEAR(b20.upper, 83.298 / 20, 1e-3);
  const ChiSquareBounds b100 = MeanChiSquareBounds(3, 100);
  EXPECT_GT(b100.lower, b20.lower);
  EXPECT_LT(b100.upper, b20.upper);
}

}  // namespace
}  // namespace vigil

namespace vigil {
namespace {

TEST(TimingHistogram, MeanIsExactAndQuantilesAreWithinTheBinResolution) {
  TimingHistogram h;
  EXPECT_TRUE(std::isnan(h.Mean()));
  EXPECT_TRUE(std::isnan(h.Quantile(0.5)));
  std::vector<double> v;
  v.reserve(20000);
  Rng rng(7);
  for (int i = 0; i < 20000; ++i) {
    v.push_back(std::exp(rng.Uniform(std::log(0.05), std::log(80.0))));
  }
  double sum = 0.0;
  for (double x : v) {
    h.Add(x);
    sum += x;
  }
  EXPECT_EQ(h.count(), 20000);
  EXPECT_NEAR(h.Mean(), sum / v.size(), 1e-12 * sum);
  std::sort(v.begin(), v.end());
  for (double q : {0.0, 0.5, 0.9, 0.99, 1.0}) {
    const double exact = v[static_cast<std::size_t>(q * (v.size() - 1))];
    EXPECT_NEAR(h.Quantile(q) / exact, 1.0, 0.012) << q;
  }
  // Out-of-range and non-positive times land in the end bins, never out of bounds.
  h.Add(0.0);
  h.Add(-1.0);
  h.Add(1e12);
  EXPECT_TRUE(std::isfinite(h.Quantile(0.0)));
  EXPECT_TRUE(std::isfinite(h.Quantile(1.0)));
}

}  // namespace
}  // namespace vigil
