// Accuracy and consistency figures of a run (scenarios.md §3, math.md §8.3): per-sample errors of
// the estimate against the interpolated truth, the headline Metrics, and the Monte Carlo helpers
// of the benchmark tables (drift summary over seeds, per-epoch mean NEES with χ² bounds).
// "Horizontal" always means perpendicular to gravity g_N, so NED (g down) and z-up worlds agree.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "vigil/eval/run_record.h"

namespace vigil {

/// Unit "down" direction of gravity; throws InputError for a zero or non-finite g_N.
Eigen::Vector3d GravityDirection(const Eigen::Vector3d& g_N);
/// The part of v perpendicular to the unit vector g_hat.
Eigen::Vector3d Horizontal(const Eigen::Vector3d& v, const Eigen::Vector3d& g_hat);
/// eᵀ P⁻¹ e (3 dof), NaN when P is not positive definite to working precision.
double Nees(const Eigen::Vector3d& e, const Eigen::Matrix3d& P);
/// √diag(P), negative entries clamped to 0.
Eigen::Vector3d SqrtDiagonal(const Eigen::Matrix3d& P);
/// The error sample of `est` against the truth (p_NB, v_N, q_BN) at its time, with the
/// horizontal path length d flown so far and the unit gravity direction g_hat (ComputeErrors).
ErrorSample ErrorAt(const EstimateSample& est, const Eigen::Vector3d& p_NB,
                    const Eigen::Vector3d& v_N, const Eigen::Quaterniond& q_BN, double d,
                    const Eigen::Vector3d& g_hat);

/// The part of v perpendicular to g_N (the horizontal part). g_N must be non-zero.
Eigen::Vector3d HorizontalPart(const Eigen::Vector3d& v, const Eigen::Vector3d& g_N);

/// Errors at every estimate sample whose time lies inside the truth's time span [t_0, t_end]
/// (others are skipped). The truth is interpolated at the estimate's timestamp: linearly for
/// position and velocity, by slerp for attitude. Per sample:
///   err_p_N = p̂ - p,  err_v_N = v̂ - v,  err_theta_B = δθ with R_true = Exp(δθ) R̂ (left, body);
///   sigma_* = √diag of the estimate's covariances;
///   nees_pos = err_pᵀ P_p⁻¹ err_p,  nees_att = δθᵀ P_θ⁻¹ δθ  (NaN when the estimate has no
///   covariance or the block is numerically singular; sigmas are NaN without covariance);
///   d_m = horizontal path length of the truth from its first sample to t (summed over truth
///   samples, interpolated inside the last interval); e2d_m = ‖horizontal part of err_p_N‖;
///   drift_pct = 100 e2d / d, NaN while d < 1e-9 m.
/// Throws InputError when g_N is zero or the truth is not time-ordered.
std::vector<ErrorSample> ComputeErrors(const std::vector<TruthSample>& truth,
                                       const std::vector<EstimateSample>& estimate,
                                       const Eigen::Vector3d& g_N);

/// Every Metrics field except wall_s and realtime_factor (timing belongs to the caller; they keep
/// their defaults). `gps_loss_t_s` is the time of GPS loss in seconds since the truth's first
/// sample, NaN when GPS is never lost. Definitions:
///   flight_s      span of the truth (of the estimate when there is no truth), s;
///   distance_m    horizontal path length of the whole truth, m;
///   drift_pct_final, e2d_final_m, e3d_final_m  at the last error sample T;
///   drift_pct_from_gps_loss = 100 e2d(T) / (d(T) - d(t_loss)), NaN when never lost, when the
///                 loss is at or after T, or when no path was flown since the loss;
///   e2d_max_m     maximum of e2d over the error samples;
///   ate_m         √(mean ‖err_p_N‖²) over all error samples, no alignment;
///   rpe_100m_m    for every error sample i, take the first later sample j whose path length is
///                 at least 100 m further (d_j - d_i >= 100 m); the pair's value is the horizontal
///                 norm of (p̂_j - p̂_i) - (p_j - p_i) = err_p(j) - err_p(i). rpe_100m_m is the
///                 mean over all such pairs (NaN when the flight is shorter than 100 m). The
///                 pairs overshoot 100 m by at most one sample spacing; no rescaling is applied;
///   nees_pos_mean, nees_att_mean  time means over the samples with finite NEES (NaN if none);
///   nis_gps_mean  mean NIS over the accepted kGpsPosition reports (NaN if none);
///   gps_fixes_accepted / _rejected  counts of kGpsPosition reports.
/// Accuracy figures are NaN when there is no error sample (e.g. no truth).
Metrics ComputeMetrics(const std::vector<TruthSample>& truth,
                       const std::vector<EstimateSample>& estimate,
                       const std::vector<UpdateReport>& updates, const Eigen::Vector3d& g_N,
                       double gps_loss_t_s);

/// Summary of the final drift over Monte Carlo seeds (scenarios.md §3: mean, median, worst).
/// Non-finite values are excluded from mean/median/worst and counted in `non_finite`, so that a
/// run without a figure is visible instead of silently poisoning (or vanishing from) the table.
struct DriftSummary {
  double mean = 0.0;    ///< %, NaN when no finite value
  double median = 0.0;  ///< %, NaN when no finite value
  double worst = 0.0;   ///< largest value, %, NaN when no finite value
  int runs = 0;         ///< number of input values, finite or not
  int non_finite = 0;   ///< how many of them were NaN or infinite
};
DriftSummary SummarizeDrift(const std::vector<double>& drift_pct);

/// Per-epoch Monte Carlo NEES (Bar-Shalom): at each sample index k of the common prefix of the
/// runs, the mean over runs of the 3-dof position and attitude NEES. An epoch's mean is NaN unless
/// every run has a finite NEES there (the bounds hold for exactly `runs` terms). t_s is the time
/// of run 0's sample k in seconds since run 0's first error sample.
struct McNees {
  std::vector<double> t_s;
  std::vector<double> nees_pos_mean;
  std::vector<double> nees_att_mean;
  double lower = 0.0;  ///< MeanChiSquareBounds(3, runs).lower (95 %), NaN without runs
  double upper = 0.0;  ///< MeanChiSquareBounds(3, runs).upper
  double fraction_pos_inside = 0.0;  ///< share of finite epochs with lower <= mean <= upper
  double fraction_att_inside = 0.0;
  double grand_mean_pos = 0.0;  ///< mean of the finite per-epoch means
  double grand_mean_att = 0.0;
};
McNees MonteCarloNees(const std::vector<std::vector<ErrorSample>>& runs);

/// The truth at t_ns: linear in position, velocity and biases, slerp in attitude between the
/// bracketing samples. The truth must be time-ordered; InputError outside its span.
TruthSample InterpolateTruth(const std::vector<TruthSample>& truth, TimeNs t_ns);

}  // namespace vigil
