// The figures of eval/metrics.h computed while a run goes, in memory that does not grow with the
// flight: ErrorStream pairs each estimate with the truth interpolated at its time as the truth
// samples arrive; MetricsAccumulator folds the truth, the error samples, the update reports and
// the GPS fix times into the Metrics that ComputeMetrics (plus the runner's NEES after GPS loss)
// gives on the whole run. PosYawAlignment accumulates the sums of the position + yaw alignment of
// a trajectory in its own gauge (no GPS), in constant memory.
#pragma once

#include <Eigen/Core>
#include <deque>
#include <optional>
#include <vector>

#include "vigil/eval/run_record.h"

namespace vigil {

/// Errors of ComputeErrors, one estimate at a time. Truth and estimates each arrive in time order
/// (interleaved as they come); an estimate is paired as soon as the truth brackets it, so the
/// held estimates are those newer than the latest truth sample. Estimates outside the truth's
/// span are dropped, as ComputeErrors skips them.
class ErrorStream {
 public:
  /// An estimate, its truth (InterpolateTruth at its time) and its ErrorSample.
  struct Paired {
    EstimateSample estimate;
    TruthSample truth;
    ErrorSample error;
  };

  /// Throws InputError when g_N is zero.
  explicit ErrorStream(const Eigen::Vector3d& g_N);

  /// Throws InputError when the truth is not time-ordered. Returns the estimates it pairs.
  std::vector<Paired> AddTruth(const TruthSample& truth);
  std::vector<Paired> AddEstimate(const EstimateSample& estimate);
  /// No more truth: the held estimates at the last truth sample's time are paired, later ones
  /// dropped.
  std::vector<Paired> Finish();

  /// Horizontal path length of the truth so far, m.
  double path_m() const { return D_; }
  std::size_t held() const { return pending_.size(); }
  const std::optional<TruthSample>& first_truth() const { return first_; }
  const std::optional<TruthSample>& last_truth() const { return last_; }

 private:
  /// The estimate against truth `a` (path length D_a there), interpolated towards `c` if given.
  Paired Pair(const EstimateSample& e, const TruthSample& a, double D_a,
              const TruthSample* c) const;
  void Drain(std::vector<Paired>& out);

  Eigen::Vector3d g_hat_;
  std::optional<TruthSample> first_, prev_, last_;
  double prev_D_ = 0.0;  ///< path length at prev_
  double D_ = 0.0;       ///< path length at last_
  std::deque<EstimateSample> pending_;
};

/// Metrics of a run from its streams: ComputeMetrics(truth, estimate, updates, g_N, loss) with
/// loss = GpsLossTime of the fixes given to OnGpsFix, and nees_*_mean_after_gps_loss as RunFilter
/// computes them. Holds the error samples of the last 100 m of path (RPE) and nothing else that
/// grows.
class MetricsAccumulator {
 public:
  /// `t_data_start_ns`: the first IMU sample of the data (GpsLossTime's origin);
  /// `t_run_start_ns`: the run's first sample (the NEES-after-loss origin).
  MetricsAccumulator(const Eigen::Vector3d& g_N, TimeNs t_data_start_ns, TimeNs t_run_start_ns);

  void OnTruth(const TruthSample& truth);  ///< every truth sample the metrics use, in order
  void OnEstimateTime(TimeNs t_ns);        ///< every estimate (flight_s without truth)
  void OnError(const ErrorSample& error);  ///< in time order
  void OnUpdate(const UpdateReport& report);
  void OnGpsFix(TimeNs t_ns);  ///< every fix of the data, fused or not, in order
  /// `t_end_ns`: last IMU sample; `fuse_gps`: the run fuses GPS (else the loss time is 0).
  /// Fills every field ComputeMetrics fills plus the NEES means after GPS loss.
  Metrics Finish(TimeNs t_end_ns, bool fuse_gps);

  std::size_t held() const { return rpe_.size(); }

 private:
  struct Bucket {
    double sp = 0.0, sa = 0.0, se = 0.0;  // NEES sums and the sum of e2d²
    int np = 0, na = 0, ne = 0;
    void Add(const ErrorSample& e);
  };
  void ResolvePathTarget();

  Eigen::Vector3d g_hat_;
  TimeNs t_data_start_ns_, t_run_start_ns_;
  std::optional<TruthSample> truth_first_, truth_prev_, truth_last_;
  std::optional<TimeNs> estimate_first_ns_;
  TimeNs estimate_last_ns_ = 0;
  double D_prev_ = 0.0, D_last_ = 0.0;
  // Errors.
  std::size_t n_errors_ = 0;
  std::optional<ErrorSample> last_error_;
  double e2d_max_ = 0.0, sum_sq_ = 0.0;
  double nees_pos_sum_ = 0.0, nees_att_sum_ = 0.0;
  int nees_pos_n_ = 0, nees_att_n_ = 0;
  struct RpePoint {
    double d_m;
    Eigen::Vector3d err_p_N;
  };
  std::deque<RpePoint> rpe_;  ///< samples still waiting for their partner 100 m further
  double rpe_sum_ = 0.0;
  int rpe_n_ = 0;
  // GPS.
  int fixes_ = 0;
  TimeNs fix_first_ns_ = 0, fix_last_ns_ = 0;
  Bucket after_last_fix_, after_start_;
  std::optional<TimeNs> path_target_ns_;  ///< where the path at the last fix is wanted
  std::optional<double> path_at_target_m_;
  double nis_sum_ = 0.0;
  int nis_n_ = 0, accepted_ = 0, rejected_ = 0, zupt_ = 0;
  Metrics air_;  ///< only the air-data counters (CountAirDataUpdate)
};

/// The position + yaw (about g_N) alignment that minimises Σ‖R_ψ p̂_i + t − p_i‖² over pairs of
/// estimated and true positions (Umeyama restricted to yaw, as evo / ov_eval "posyaw"), from
/// running sums: constant memory.
class PosYawAlignment {
 public:
  explicit PosYawAlignment(const Eigen::Vector3d& g_N);
  void Add(const Eigen::Vector3d& p_est, const Eigen::Vector3d& p_true);
  std::size_t count() const { return n_; }
  /// R (a rotation about g_N) and t; identity and zero with fewer than two pairs.
  Eigen::Matrix3d R() const;
  Eigen::Vector3d t() const;

 private:
  Eigen::Vector3d g_hat_;
  std::size_t n_ = 0;
  Eigen::Vector3d sum_est_ = Eigen::Vector3d::Zero(), sum_true_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d sum_cross_ = Eigen::Matrix3d::Zero();  ///< Σ p_true p_estᵀ
};

/// `e` with its pose, velocity and covariances moved by (R, t): p ← R p + t, R_NB ← R R_NB.
EstimateSample AlignEstimate(const EstimateSample& e, const Eigen::Matrix3d& R,
                             const Eigen::Vector3d& t);

}  // namespace vigil
