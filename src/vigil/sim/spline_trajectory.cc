// from_file trajectory: a least-squares smoothing cubic B-spline through timed poses.
//
// Time: t = (t_file - t_first) / file_speed_scale, so the flight starts at 0. Knots are uniform
// with spacing Δ = file_smoothing_knot_s / file_speed_scale (the spacing is given in file time,
// so a speed-up does not change the fitted shape), covering [0, nΔ] ⊇ [0, T].
//
// Position: p(t) = Σ_j B_j(u) c_{i+j} (uniform cubic B-spline, C2, so a_N is continuous), with
// v and a from the analytic basis derivatives. Attitude: the unit quaternion q_NB of each pose,
// made sign-continuous (q and -q are one rotation), is fitted component-wise by the same spline,
// s(t) in R⁴, and normalised, q(t) = s(t)/|s(t)|: a C2 rotation curve that smooths the samples
// in the chordal sense. The body rate is analytic: with q̇ = (ṡ - q (q·ṡ))/|s| and
// q̇_NB = ½ q_NB ⊗ [0; ω_B] (Ṙ_NB = R_NB [ω_B]_×), ω_B = 2 vec(q̄ ⊗ q̇).
//
// The fit minimises Σ_n |S(t_n) - y_n|² + λ Σ_k |c_k - 2c_{k+1} + c_{k+2}|², λ = 1e-6·N/M: the
// tiny second-difference term only makes knot spans without samples (gaps, unequal sampling)
// well posed; elsewhere its effect is negligible. The normal equations are banded and solved
// with a sparse Cholesky factorisation (one factorisation for all seven columns).
#include <Eigen/Geometry>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>
#include <utility>
#include <vector>

#include "vigil/core/error.h"
#include "vigil/core/units.h"
#include "vigil/sim/trajectory.h"

namespace vigil {
namespace {

constexpr int kMinPoses = 8;
constexpr int kMinKnotIntervals = 4;
constexpr double kSmoothingWeight = 1e-6;

/// Uniform cubic B-spline basis at u in [0, 1] and its first two derivatives in u.
struct Basis {
  explicit Basis(double u) {
    const double u2 = u * u, u3 = u2 * u, w = 1.0 - u;
    B = {w * w * w / 6.0, (3.0 * u3 - 6.0 * u2 + 4.0) / 6.0,
         (-3.0 * u3 + 3.0 * u2 + 3.0 * u + 1.0) / 6.0, u3 / 6.0};
    dB = {-0.5 * w * w, 0.5 * (3.0 * u2 - 4.0 * u), 0.5 * (-3.0 * u2 + 2.0 * u + 1.0), 0.5 * u2};
    ddB = {w, 3.0 * u - 2.0, 1.0 - 3.0 * u, u};
  }
  std::array<double, 4> B{}, dB{}, ddB{};
};

class SplineTrajectory final : public Trajectory {
 public:
  // control: M x 7, columns p_N (3) and s = (w, x, y, z) of q_NB (4).
  SplineTrajectory(double knot_s, int segments, Eigen::MatrixXd control, double duration_s)
      : knot_s_(knot_s),
        segments_(segments),
        control_(std::move(control)),
        duration_s_(duration_s) {}

  double duration_s() const override { return duration_s_; }

  KinematicState At(double t_s) const override {
    const double x = t_s / knot_s_;
    const int i = std::clamp(static_cast<int>(std::floor(x)), 0, segments_ - 1);
    const Basis b(x - i);
    Eigen::Matrix<double, 1, 7> S = Eigen::Matrix<double, 1, 7>::Zero();
    Eigen::Matrix<double, 1, 7> dS = S, ddS = S;
    for (int j = 0; j < 4; ++j) {
      S += b.B[j] * control_.row(i + j);
      dS += b.dB[j] * control_.row(i + j);
      ddS += b.ddB[j] * control_.row(i + j);
    }
    dS /= knot_s_;
    ddS /= knot_s_ * knot_s_;

    KinematicState k;
    k.p_N = S.head<3>().transpose();
    k.v_N = dS.head<3>().transpose();
    k.a_N = ddS.head<3>().transpose();

    const Eigen::Vector4d s = S.tail<4>().transpose(), ds = dS.tail<4>().transpose();
    const double norm = s.norm();
    VIGIL_CHECK(norm > 1e-3, "fitted attitude quaternion collapsed");
    const Eigen::Vector4d q = s / norm;
    const Eigen::Vector4d dq = (ds - q * q.dot(ds)) / norm;
    const Eigen::Quaterniond q_NB(q[0], q[1], q[2], q[3]);
    const Eigen::Quaterniond dq_NB(dq[0], dq[1], dq[2], dq[3]);
    k.R_NB = q_NB.toRotationMatrix();
    k.w_B = 2.0 * (q_NB.conjugate() * dq_NB).vec();
    return k;
  }

 private:
  double knot_s_;
  int segments_;
  Eigen::MatrixXd control_;
  double duration_s_;
};

}  // namespace

std::unique_ptr<Trajectory> MakeSplineTrajectory(const TrajectoryOptions& options,
                                                 const std::vector<PoseSample>& poses,
                                                 const Eigen::Vector3d& g_N) {
  const auto Fail = [&](const std::string& what) {
    throw InputError("from_file" + (options.file.empty() ? "" : " '" + options.file + "'") + ": " +
                     what);
  };
  const int N = static_cast<int>(poses.size());
  if (N < kMinPoses) {
    std::ostringstream os;
    os << "the trajectory has " << N << " poses; at least " << kMinPoses
       << " are needed to fit a smooth curve"
       << (N == 0 ? " (were the poses of trajectory.file loaded?)" : "");
    Fail(os.str());
  }
  for (int n = 1; n < N; ++n) {
    if (poses[n].t_ns <= poses[n - 1].t_ns) {
      std::ostringstream os;
      os << "pose " << n << " has time " << poses[n].t_ns << " ns, not after pose " << n - 1
         << " at " << poses[n - 1].t_ns << " ns (times must increase strictly)";
      Fail(os.str());
    }
  }
  const double file_span_s = ToSeconds(poses.back().t_ns - poses.front().t_ns);
  if (file_span_s < kMinKnotIntervals * options.file_smoothing_knot_s) {
    std::ostringstream os;
    os << "the trajectory lasts " << file_span_s << " s, too short for "
       << "trajectory.file_smoothing_knot_s = " << options.file_smoothing_knot_s
       << " s (needs at least " << kMinKnotIntervals << " knot intervals)";
    Fail(os.str());
  }
  const double scale = options.file_speed_scale;
  const double knot_s = options.file_smoothing_knot_s / scale;
  const double span_s = file_span_s / scale;
  const int segments = std::max(1, static_cast<int>(std::ceil(span_s / knot_s - 1e-9)));
  const int M = segments + 3;
  if (N < M) {
    std::ostringstream os;
    os << "the trajectory has " << N << " poses, fewer than the " << M
       << " spline control points of trajectory.file_smoothing_knot_s = "
       << options.file_smoothing_knot_s << " s; increase the knot spacing";
    Fail(os.str());
  }
  double duration_s = span_s;
  if (options.duration_s > 0.0) {
    if (options.duration_s > span_s * (1.0 + 1e-12)) {
      std::ostringstream os;
      os << "trajectory.duration_s = " << options.duration_s << " s exceeds the file's " << span_s
         << " s (after file_speed_scale)";
      Fail(os.str());
    }
    duration_s = options.duration_s;
  }

  // The file's conventions (TrajectoryOptions::frame): an ENU world with an FLU body becomes
  // NED with FRD, p_N = R_NE p_E and R_NB = R_NE R_EB R_LR (R_NE swaps x, y and flips z;
  // R_LR = diag(1, -1, -1) takes FRD to FLU); then the IMU body's rotation from the file's body.
  Eigen::Matrix3d R_NE = Eigen::Matrix3d::Identity(), R_LR = Eigen::Matrix3d::Identity();
  if (options.frame == TrajectoryFrame::kEnu) {
    R_NE << 0, 1, 0, 1, 0, 0, 0, 0, -1;
    R_LR = Eigen::Vector3d(1, -1, -1).asDiagonal();
  }
  const Eigen::Vector3d rpy = options.file_body_rpy_deg * kDegToRad;
  const Eigen::Matrix3d R_file_imu = (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
                                      Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
                                      Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
                                         .toRotationMatrix();
  const Eigen::Matrix3d R_body = R_LR * R_file_imu;

  // Samples: lifted positions and sign-continuous q_NB.
  const Eigen::Vector3d up_N = -g_N.normalized();
  Eigen::MatrixXd Y(N, 7);
  Eigen::Vector4d previous = Eigen::Vector4d::Zero();
  for (int n = 0; n < N; ++n) {
    const PoseSample& pose = poses[n];
    const double qn = pose.q_BN.norm();
    if (!pose.p_NB.allFinite() || !pose.q_BN.coeffs().allFinite() || qn < 1e-6) {
      std::ostringstream os;
      os << "pose " << n << " has a non-finite position or an invalid quaternion";
      Fail(os.str());
    }
    const Eigen::Quaterniond q_NB(
        R_NE *
        (pose.q_BN.conjugate().normalized() * Eigen::Quaterniond(R_body)).toRotationMatrix());
    Eigen::Vector4d q(q_NB.w(), q_NB.x(), q_NB.y(), q_NB.z());
    q.normalize();
    if (q.dot(previous) < 0.0) q = -q;
    previous = q;
    Y.block<1, 3>(n, 0) = (R_NE * pose.p_NB + options.file_lift_m * up_N).transpose();
    Y.block<1, 4>(n, 3) = q.transpose();
  }

  // Normal equations (AᵀA + λ DᵀD) C = AᵀY.
  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(16 * N + 9 * M);
  Eigen::MatrixXd AtY = Eigen::MatrixXd::Zero(M, 7);
  for (int n = 0; n < N; ++n) {
    const double x = ToSeconds(poses[n].t_ns - poses.front().t_ns) / scale / knot_s;
    const int i = std::clamp(static_cast<int>(std::floor(x)), 0, segments - 1);
    const Basis b(x - i);
    for (int r = 0; r < 4; ++r) {
      AtY.row(i + r) += b.B[r] * Y.row(n);
      for (int c = 0; c < 4; ++c) triplets.emplace_back(i + r, i + c, b.B[r] * b.B[c]);
    }
  }
  const double lambda = kSmoothingWeight * static_cast<double>(N) / M;
  const std::array<double, 3> d2 = {1.0, -2.0, 1.0};
  for (int k = 0; k + 2 < M; ++k) {
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) triplets.emplace_back(k + r, k + c, lambda * d2[r] * d2[c]);
    }
  }
  Eigen::SparseMatrix<double> AtA(M, M);
  AtA.setFromTriplets(triplets.begin(), triplets.end());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(AtA);
  VIGIL_CHECK(solver.info() == Eigen::Success, "spline normal equations are not positive definite");
  Eigen::MatrixXd control = solver.solve(AtY);
  VIGIL_CHECK(solver.info() == Eigen::Success && control.allFinite(), "spline solve failed");

  return std::make_unique<SplineTrajectory>(knot_s, segments, std::move(control), duration_s);
}

}  // namespace vigil
