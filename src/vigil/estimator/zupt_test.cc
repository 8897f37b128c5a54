// Numerical twins of the zero-velocity update's Jacobians (style.md §5): h(x ⊕ δx) by central
// differences against the analytic H, for both velocity-error frames.
#include "vigil/estimator/zupt.h"

#include <gtest/gtest.h>

#include "vigil/core/numerical_jacobian.h"
#include "vigil/core/so3.h"

namespace vigil {
namespace {

using Eigen::Vector3d;
using Eigen::VectorXd;
using I = ErrorIndex;

NominalState MovingState() {
  NominalState x;
  x.p_NB = Vector3d(3.0, -2.0, 1.0);
  x.q_BN = ExpQ(Vector3d(0.3, -0.2, 1.1));
  x.v_B = Vector3d(0.4, -0.1, 0.2);  // not at rest: the body-frame Jacobian has a θ block
  x.beta_a = Vector3d(0.05, -0.02, 0.01);
  x.beta_w = Vector3d(0.002, -0.003, 0.001);
  return x;
}

// x ⊕ δx (math.md §3.1): left attitude error, velocity error in N or in B.
NominalState Perturb(const NominalState& x, const VectorXd& dx, VelocityErrorFrame frame) {
  NominalState t = x;
  t.p_NB += dx.segment<3>(I::kP);
  t.q_BN = (ExpQ(dx.segment<3>(I::kTheta)) * x.q_BN).normalized();
  if (frame == VelocityErrorFrame::kWorld) {
    t.v_B = t.R_BN() * (x.v_N() + dx.segment<3>(I::kV));
  } else {
    t.v_B += dx.segment<3>(I::kV);
  }
  t.beta_a += dx.segment<3>(I::kBetaA);
  t.beta_w += dx.segment<3>(I::kBetaW);
  return t;
}

TEST(Zupt, ZeroVelocityJacobianMatchesNumeric) {
  const NominalState x = MovingState();
  for (const VelocityErrorFrame frame : {VelocityErrorFrame::kWorld, VelocityErrorFrame::kBody}) {
    // r = z − h(x) with z = 0: h(x) = −r.
    auto h = [&](const NominalState& s) -> VectorXd {
      return -ZeroVelocityMeasurement(s, frame, 15).r;
    };
    auto perturb = [&](const NominalState& s, const VectorXd& d) { return Perturb(s, d, frame); };
    const Eigen::MatrixXd H_num = NumericalJacobian(h, x, perturb, 15);
    const LinearMeasurement m = ZeroVelocityMeasurement(x, frame, 15);
    EXPECT_LT((m.H - H_num).norm(), 1e-7) << "frame " << static_cast<int>(frame);
    EXPECT_LT((m.r + x.v_N()).norm(), 1e-12);
  }
}

TEST(Zupt, ZeroRateJacobianMatchesNumeric) {
  const NominalState x = MovingState();
  const Vector3d w_mean(0.0021, -0.0028, 0.0012);
  auto h = [&](const NominalState& s) -> VectorXd {
    return w_mean - ZeroRateMeasurement(s, w_mean, 15).r;  // h(x) = β_ω
  };
  auto perturb = [](const NominalState& s, const VectorXd& d) {
    return Perturb(s, d, VelocityErrorFrame::kWorld);
  };
  const Eigen::MatrixXd H_num = NumericalJacobian(h, x, perturb, 15);
  EXPECT_LT((ZeroRateMeasurement(x, w_mean, 15).H - H_num).norm(), 1e-8);
}

TEST(Zupt, JacobianCoversTheWholeErrorStateWithZerosBeyondTheCore) {
  const LinearMeasurement m =
      ZeroVelocityMeasurement(MovingState(), VelocityErrorFrame::kWorld, 27);
  ASSERT_EQ(m.H.cols(), 27);
  EXPECT_EQ(m.H.rightCols(12).norm(), 0.0);
}

}  // namespace
}  // namespace vigil
