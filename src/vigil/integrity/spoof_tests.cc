// The test statistics of math.md §7.2 (see spoof_tests.h).
#include "vigil/integrity/spoof_tests.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <sstream>

#include "vigil/core/chi2.h"
#include "vigil/core/error.h"

namespace vigil {
namespace {

// The Siegmund correction of the threshold for a normal CUSUM: b = h + 2·0.583.
constexpr double kSiegmundOffset = 1.166;

}  // namespace

Eigen::MatrixXd TestedSubspace(const Eigen::Vector3d& g_N, bool horizontal_only) {
  if (!horizontal_only) return Eigen::Matrix3d::Identity();
  VIGIL_CHECK(g_N.allFinite() && g_N.norm() > 0.0, "gravity must be finite and non-zero");
  const Eigen::Vector3d down = g_N.normalized();
  // North: the world x axis projected on the horizontal plane (y if x is vertical).
  Eigen::Vector3d north = Eigen::Vector3d::UnitX() - down.x() * down;
  if (north.norm() < 1e-9) north = Eigen::Vector3d::UnitY() - down.y() * down;
  north.normalize();
  const Eigen::Vector3d east = down.cross(north);
  Eigen::MatrixXd E(2, 3);
  E.row(0) = north.transpose();
  E.row(1) = east.transpose();
  return E;
}

double ChiSquareThreshold(double alpha, int dof) {
  VIGIL_CHECK(alpha > 0.0 && alpha < 1.0 && dof > 0, "a χ² threshold needs 0 < α < 1, dof > 0");
  return ChiSquareQuantile(1.0 - alpha, dof);
}

std::optional<Nis> ProjectedNis(const Eigen::Vector3d& nu, const Eigen::Matrix3d& S,
                                const Eigen::MatrixXd& E) {
  if (!nu.allFinite() || !S.allFinite()) return std::nullopt;
  Nis out;
  out.nu = E * nu;
  out.S = E * S * E.transpose();
  out.S = 0.5 * (out.S + out.S.transpose());
  const Eigen::LLT<Eigen::MatrixXd> llt(out.S);
  if (llt.info() != Eigen::Success) return std::nullopt;
  out.T = out.nu.dot(llt.solve(out.nu));
  if (!std::isfinite(out.T)) return std::nullopt;
  return out;
}

std::optional<Nis> SnapshotNis(const Eigen::Vector3d& z_N, const Eigen::Matrix3d& R_g,
                               const Eigen::Vector3d& p_hat_N, const Eigen::Matrix3d& P_pp,
                               const Eigen::MatrixXd& E) {
  // math.md §7.2, T1.
  return ProjectedNis(z_N - p_hat_N, P_pp + R_g, E);
}

Eigen::Matrix3d GpsIncrementCovariance(const Eigen::Matrix3d& R_k, const Eigen::Matrix3d& R_km,
                                       double tau_s, double tau_c_s) {
  Eigen::Matrix3d white = R_k + R_km;
  if (tau_c_s <= 0.0) return white;
  return white * (1.0 - std::exp(-tau_s / tau_c_s));
}

Eigen::Matrix3d IncrementCovariance(const Eigen::Matrix3d& P_kk, const Eigen::Matrix3d& P_km_km,
                                    const Eigen::Matrix3d& P_k_km, const Eigen::Matrix3d& R_delta) {
  // math.md §7.2, S_Δ.
  return P_kk + P_km_km - P_k_km - P_k_km.transpose() + R_delta;
}

std::optional<Nis> IncrementNis(const IncrementInputs& in, const Eigen::MatrixXd& E,
                                double tau_c_s) {
  const Eigen::Vector3d nu = (in.z_k - in.z_km) - (in.p_k - in.p_km);
  const Eigen::Matrix3d R_delta = GpsIncrementCovariance(in.R_k, in.R_km, in.tau_s, tau_c_s);
  return ProjectedNis(nu, IncrementCovariance(in.P_kk, in.P_km_km, in.P_k_km, R_delta), E);
}

std::optional<Eigen::VectorXd> Whiten(const Eigen::VectorXd& nu, const Eigen::MatrixXd& S) {
  if (!nu.allFinite() || !S.allFinite() || S.rows() != nu.size()) return std::nullopt;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(0.5 * (S + S.transpose()));
  if (eig.info() != Eigen::Success || eig.eigenvalues().minCoeff() <= 0.0) return std::nullopt;
  const Eigen::VectorXd inv_sqrt = eig.eigenvalues().array().rsqrt();
  const Eigen::MatrixXd& V = eig.eigenvectors();
  return (V * inv_sqrt.asDiagonal() * V.transpose() * nu).eval();
}

double SiegmundArl(double mu, double kappa, double h) {
  const double delta = mu - kappa;
  const double b = h + kSiegmundOffset;
  if (std::abs(delta) < 1e-9) return b * b;
  const double x = 2.0 * delta * b;
  return (std::expm1(-x) + x) / (2.0 * delta * delta);  // expm1: no cancellation near Δ = 0
}

CusumDesign DesignCusum(double arl0_samples, double shift_sigma) {
  VIGIL_CHECK(shift_sigma > 0.0, "the CUSUM design shift must be positive");
  CusumDesign d;
  d.kappa = 0.5 * shift_sigma;
  VIGIL_CHECK(arl0_samples > SiegmundArl(0.0, d.kappa, 0.0),
              "the CUSUM ARL0 must exceed the run length of h = 0");
  // ARL₀(h) increases monotonically: bracket, then bisect.
  double lo = 0.0, hi = 1.0;
  while (SiegmundArl(0.0, d.kappa, hi) < arl0_samples) hi *= 2.0;
  for (int i = 0; i < 200 && hi - lo > 1e-13 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (SiegmundArl(0.0, d.kappa, mid) < arl0_samples ? lo : hi) = mid;
  }
  d.h = 0.5 * (lo + hi);
  return d;
}

double NoncentralChiSquareSf(double x, double dof, double lambda) {
  VIGIL_CHECK(dof > 0.0 && lambda >= 0.0, "non-central χ² needs dof > 0 and λ >= 0");
  if (x <= 0.0) return 1.0;
  const double half = 0.5 * lambda;
  double sum = 0.0, mass = 0.0;
  for (int j = 0; j < 100000; ++j) {
    const double log_w = -half + (j > 0 ? j * std::log(half) : 0.0) - std::lgamma(j + 1.0);
    const double w = half > 0.0 || j == 0 ? std::exp(log_w) : 0.0;
    sum += w * (1.0 - ChiSquareCdf(x, dof + 2.0 * j));
    mass += w;
    if (j > half && 1.0 - mass < 1e-15) break;
  }
  return sum;
}

std::optional<std::string> FixProblem(const GpsFix& fix, std::optional<TimeNs> previous_t_ns,
                                      const FixLimits& limits) {
  if (!fix.p_N.allFinite()) return "non-finite position";
  if (!fix.R_p.allFinite()) return "non-finite covariance";
  if (fix.R_p.isZero(0.0)) return "zero covariance";
  const double scale = fix.R_p.cwiseAbs().maxCoeff();
  if ((fix.R_p - fix.R_p.transpose()).cwiseAbs().maxCoeff() > 1e-9 * scale) {
    return "covariance not symmetric";
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(fix.R_p);
  const double lo = eig.eigenvalues().minCoeff(), hi = eig.eigenvalues().maxCoeff();
  if (lo <= 0.0) return "covariance not positive definite";
  std::ostringstream os;
  if (std::sqrt(lo) < limits.min_sigma_m) {
    os << "covariance too small (sigma " << std::sqrt(lo) << " m < " << limits.min_sigma_m << " m)";
    return os.str();
  }
  if (std::sqrt(hi) > limits.max_sigma_m) {
    os << "covariance absurd (sigma " << std::sqrt(hi) << " m > " << limits.max_sigma_m << " m)";
    return os.str();
  }
  if (previous_t_ns && fix.t_ns == *previous_t_ns) return "duplicate timestamp";
  if (previous_t_ns && fix.t_ns < *previous_t_ns) return "timestamp out of order";
  return std::nullopt;
}

}  // namespace vigil
