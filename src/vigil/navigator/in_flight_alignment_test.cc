// AlignInFlight on exact and noisy synthetic windows: a straight climb and a steady turn.
#include "vigil/navigator/in_flight_alignment.h"

#include <gtest/gtest.h>

#include <cmath>
#include <deque>

#include "vigil/core/random.h"
#include "vigil/core/so3.h"
#include "vigil/core/time.h"

namespace vigil {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

/// A coordinated constant-rate turn (yaw rate w_z about the down axis, bank from the turn) or a
/// straight climb (w_z = 0): the body x axis along the velocity, z down in level flight.
struct Flight {
  double speed = 25.0, w_z = 0.0, climb = 1.0;
  double sideslip = 0.0;  ///< body x axis off the velocity about body z, rad
  Vector3d g{0.0, 0.0, 9.80665};
  Vector3d Velocity(double t) const {
    const double psi = w_z * t;
    return {speed * std::cos(psi), speed * std::sin(psi), -climb};
  }
  Vector3d Position(double t) const {
    if (w_z == 0.0) return Velocity(0.0) * t;
    return {speed / w_z * std::sin(w_z * t), speed / w_z * (1.0 - std::cos(w_z * t)), -climb * t};
  }
  Vector3d Acceleration(double t) const { return Vector3d(0.0, 0.0, w_z).cross(Velocity(t)); }
  Matrix3d R_NB(double t) const {
    // x along the velocity, z along the specific force's negative (a - g points "up" in body -z).
    const Vector3d x = Velocity(t).normalized();
    const Vector3d down = -(Acceleration(t) - g).normalized();
    const Vector3d y = down.cross(x).normalized();
    const Vector3d z = x.cross(y);
    Matrix3d R;
    R << x, y, z;
    return R * Exp(Vector3d(0.0, 0.0, sideslip));
  }
};

struct Window {
  std::deque<GpsFix> fixes;
  std::deque<ImuSample> imu;
};

/// Biases drawn by the caller are added to the IMU samples (the alignment estimates them).
Window Make(const Flight& f, double sigma_p, std::uint64_t seed,
            const Vector3d& b_a = Vector3d::Zero(), const Vector3d& b_w = Vector3d::Zero()) {
  Window w;
  Rng rng(seed);
  const double dt = 0.005;
  for (int k = 0; k <= 800; ++k) {  // 4 s at 200 Hz
    const double t = k * dt;
    ImuSample s;
    s.t_ns = FromSeconds(t);
    // Body rate from the attitude's derivative (central difference), specific force exact.
    const Matrix3d dR = f.R_NB(t).transpose() * f.R_NB(t + 1e-4);
    s.w_B = Log(dR) / 1e-4 + b_w;
    s.a_B = f.R_NB(t).transpose() * (f.Acceleration(t) - f.g) + b_a;
    w.imu.push_back(s);
    if (k % 40 == 0) {
      GpsFix fix;
      fix.t_ns = s.t_ns;
      fix.p_N = f.Position(t) + sigma_p * rng.NormalVector<3>();
      fix.R_p = Matrix3d::Identity() * std::max(sigma_p * sigma_p, 1e-6);
      w.fixes.push_back(fix);
    }
  }
  return w;
}

InFlightAlignmentInputs Inputs(const Flight& f, const Vector3d& guess_error) {
  InFlightAlignmentInputs in;
  in.g_N = f.g;
  in.R_BN_guess = Exp(guess_error) * f.R_NB(4.0).transpose();
  in.sigma_heading_rad = 0.5;
  return in;
}

TEST(InFlightAlignment, ExactStraightClimbIsRecovered) {
  Flight f;
  const Window w = Make(f, 0.0, 1);
  const auto a = AlignInFlight(w.fixes, w.imu, Inputs(f, Vector3d(0.05, -0.05, 0.02)));
  ASSERT_TRUE(a.has_value());
  EXPECT_LT((a->x.p_NB - f.Position(4.0)).norm(), 1e-3);
  EXPECT_LT((a->v_N - f.Velocity(4.0)).norm(), 1e-3);
  EXPECT_LT(Log(a->x.q_BN.toRotationMatrix() * f.R_NB(4.0)).norm(), 1e-3);
}

TEST(InFlightAlignment, ExactTurnIsRecovered) {
  Flight f;
  f.w_z = 0.25;  // a thermalling glider: ~1 rad in the window
  const Window w = Make(f, 0.0, 1);
  const auto a = AlignInFlight(w.fixes, w.imu, Inputs(f, Vector3d(0.2, -0.2, 0.3)));
  ASSERT_TRUE(a.has_value());
  EXPECT_LT((a->x.p_NB - f.Position(4.0)).norm(), 1e-3);
  EXPECT_LT((a->v_N - f.Velocity(4.0)).norm(), 1e-3);
  EXPECT_LT(Log(a->x.q_BN.toRotationMatrix() * f.R_NB(4.0)).norm(), 1e-3);
}

/// Monte Carlo NEES of the start's [δθ, δv] (6 dof) over 100 noisy windows: GPS σ 1.5 m, the
/// biases and the sideslip drawn from the priors the alignment is given, a guess 0.1 rad off.
/// The mean NEES of
/// a consistent start lies in χ²_600 / 100 at 99 %: [4.99, 7.10].
double MeanNees(Flight f) {
  double sum = 0.0;
  const int n = 100;
  for (int k = 0; k < n; ++k) {
    Rng rng(1000 + static_cast<std::uint64_t>(k));
    f.sideslip = 0.035 * rng.Normal();  // the heading prior's σ is the truth's spread
    InFlightAlignmentInputs in = Inputs(f, 0.1 * rng.NormalVector<3>());
    in.sigma_heading_rad = 0.035;
    in.sigma_beta_a_mps2 = 0.1;
    in.P_beta_w = Matrix3d::Identity() * 0.01 * 0.01;
    const Vector3d b_a = in.sigma_beta_a_mps2 * rng.NormalVector<3>();
    const Vector3d b_w = 0.01 * rng.NormalVector<3>();
    const Window w = Make(f, 1.5, 2000 + static_cast<std::uint64_t>(k), b_a, b_w);
    const auto a = AlignInFlight(w.fixes, w.imu, in);
    EXPECT_TRUE(a.has_value());
    if (!a) continue;
    Eigen::Matrix<double, 6, 1> e;
    e << Log(f.R_NB(4.0).transpose() * a->x.q_BN.toRotationMatrix().transpose()),
        f.Velocity(4.0) - a->v_N;
    Eigen::Matrix<double, 6, 6> P;
    P << a->P.block<3, 3>(3, 3), a->P.block<3, 3>(3, 6), a->P.block<3, 3>(6, 3),
        a->P.block<3, 3>(6, 6);
    sum += e.dot(P.ldlt().solve(e));
  }
  return sum / n;
}

TEST(InFlightAlignment, NoisyStraightClimbIsConsistent) {
  Flight f;
  const double nees = MeanNees(f);
  EXPECT_GT(nees, 4.99);
  EXPECT_LT(nees, 7.10);
}

TEST(InFlightAlignment, NoisyTurnIsConsistent) {
  Flight f;
  f.w_z = 0.25;
  const double nees = MeanNees(f);
  EXPECT_GT(nees, 4.99);
  EXPECT_LT(nees, 7.10);
}

}  // namespace
}  // namespace vigil
