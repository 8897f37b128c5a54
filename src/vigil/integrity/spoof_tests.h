// The statistical tests of GPS spoofing detection, math.md §7.2, as pure functions: T1 snapshot
// NIS against a VIO-only estimate, T2 increment (velocity-consistency) test with the clone cross-
// covariance, T3 CUSUM design (Siegmund's approximation) and step, the non-central χ² detection
// probability, and the validation of a fix before any test. Eigen only; IntegrityMonitor
// (integrity/monitor.h) sequences them.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>

#include "vigil/core/time.h"
#include "vigil/sensors/types.h"

namespace vigil {

/// Rows span the tested subspace: an orthonormal basis (2×3) of the plane perpendicular to g_N
/// when horizontal_only (north, east for NED), else I₃. Innovations are tested as E ν, E S Eᵀ.
Eigen::MatrixXd TestedSubspace(const Eigen::Vector3d& g_N, bool horizontal_only);

/// χ² threshold for a false-alarm probability alpha: ChiSquareQuantile(1 - alpha, dof).
double ChiSquareThreshold(double alpha, int dof);

/// A projected innovation: ν_E = E ν, S_E = E S Eᵀ, and T = ν_Eᵀ S_E⁻¹ ν_E.
struct Nis {
  Eigen::VectorXd nu;
  Eigen::MatrixXd S;
  double T = 0.0;
};

/// ν_E, S_E and T for an innovation ν with covariance S projected by E. nullopt when S_E is not
/// positive definite or anything is non-finite (the test cannot be evaluated).
std::optional<Nis> ProjectedNis(const Eigen::Vector3d& nu, const Eigen::Matrix3d& S,
                                const Eigen::MatrixXd& E);

/// T1, math.md §7.2: ν = z_g - p̂^V, S = P^V_pp + R_g (GPS and VIO errors independent),
/// T = νᵀ S⁻¹ ν ~ χ²_m under H0 (m = rows of E).
std::optional<Nis> SnapshotNis(const Eigen::Vector3d& z_N, const Eigen::Matrix3d& R_g,
                               const Eigen::Vector3d& p_hat_N, const Eigen::Matrix3d& P_pp,
                               const Eigen::MatrixXd& E);

/// R_Δ, the covariance of the GPS error increment e_k - e_{k-m} over τ = t_k - t_{k-m}:
/// R_k + R_{k-m} for white GPS noise (tau_c_s = 0; 2 R_g for a constant R_g), or
/// (R_k + R_{k-m})(1 - exp(-τ/τ_c)) for Gauss–Markov noise of correlation time τ_c.
Eigen::Matrix3d GpsIncrementCovariance(const Eigen::Matrix3d& R_k, const Eigen::Matrix3d& R_km,
                                       double tau_s, double tau_c_s);

/// S_Δ = P_kk + P_{k-m,k-m} - P_{k,k-m} - P_{k-m,k} + R_Δ, math.md §7.2, with
/// P_{k,k-m} = E[δp_k δp_{k-m}ᵀ] (from the monitor's clone) and P_{k-m,k} = P_{k,k-m}ᵀ.
Eigen::Matrix3d IncrementCovariance(const Eigen::Matrix3d& P_kk, const Eigen::Matrix3d& P_km_km,
                                    const Eigen::Matrix3d& P_k_km, const Eigen::Matrix3d& R_delta);

/// The two ends of a T2 window: GPS fixes and VIO estimates at t_{k-m} and t_k.
struct IncrementInputs {
  Eigen::Vector3d z_k = Eigen::Vector3d::Zero();      ///< GPS at t_k, m
  Eigen::Matrix3d R_k = Eigen::Matrix3d::Identity();  ///< its covariance, m²
  Eigen::Vector3d z_km = Eigen::Vector3d::Zero();     ///< GPS at t_{k-m}
  Eigen::Matrix3d R_km = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p_k = Eigen::Vector3d::Zero();  ///< p̂^V_k
  Eigen::Matrix3d P_kk = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p_km = Eigen::Vector3d::Zero();  ///< p̂^V_{k-m} (the clone)
  Eigen::Matrix3d P_km_km = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d P_k_km = Eigen::Matrix3d::Zero();  ///< E[δp_k δp_{k-m}ᵀ]
  double tau_s = 0.0;                                ///< t_k - t_{k-m}
};

/// T2, math.md §7.2: ν_Δ = (z_k - z_{k-m}) - (p̂_k - p̂_{k-m}), S_Δ as above with
/// R_Δ = GpsIncrementCovariance(R_k, R_km, tau_s, tau_c_s); T ~ χ²_m under H0.
std::optional<Nis> IncrementNis(const IncrementInputs& in, const Eigen::MatrixXd& E,
                                double tau_c_s = 0.0);

/// S^{-1/2} ν with the symmetric inverse square root: components are N(0, 1) and independent
/// under H0 and stay aligned with the axes of ν. nullopt when S is not positive definite.
std::optional<Eigen::VectorXd> Whiten(const Eigen::VectorXd& nu, const Eigen::MatrixXd& S);

/// Average run length of a one-sided CUSUM g_k = max(0, g_{k-1} + x_k - κ), alarm g_k > h, for
/// x_k ~ N(μ, 1) i.i.d., by Siegmund's approximation: with Δ = μ - κ and b = h + 1.166,
/// ARL = (exp(-2Δb) + 2Δb - 1) / (2Δ²), and b² for Δ = 0.
double SiegmundArl(double mu, double kappa, double h);

/// κ and h of a one-sided CUSUM designed for a shift of `shift_sigma` σ: κ = shift/2 and h such
/// that SiegmundArl(0, κ, h) = arl0_samples (in-control average run length, in samples).
struct CusumDesign {
  double kappa = 0.0;
  double h = 0.0;
};
CusumDesign DesignCusum(double arl0_samples, double shift_sigma);

/// One CUSUM step, math.md §7.2: max(0, g + x - κ).
inline double CusumStep(double g, double x, double kappa) {
  const double next = g + x - kappa;
  return next > 0.0 ? next : 0.0;
}

/// P(X > x) for X ~ χ'²(dof, λ), non-central χ² with non-centrality λ = bᵀ S⁻¹ b: the
/// detection probability of a χ² test of threshold x against an offset b (Poisson mixture of
/// central χ² tails, summed until the remaining Poisson mass is below 1e-15).
double NoncentralChiSquareSf(double x, double dof, double lambda);

/// Limits of a plausible stated covariance.
struct FixLimits {
  double min_sigma_m = 1e-3;  ///< σ below this (any direction) is a broken covariance
  double max_sigma_m = 1e4;   ///< σ above this is absurd
};

/// Why a fix must not be tested or fused, or nullopt when it is usable: non-finite position or
/// covariance, non-symmetric or non-positive-definite R_p, σ outside `limits` (from the extreme
/// eigenvalues of R_p), or a timestamp not after `previous_t_ns` (the last usable fix):
/// "duplicate timestamp" or "timestamp out of order".
std::optional<std::string> FixProblem(const GpsFix& fix, std::optional<TimeNs> previous_t_ns,
                                      const FixLimits& limits);

}  // namespace vigil
