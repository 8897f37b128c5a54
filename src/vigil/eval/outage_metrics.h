// GPS outages asked for on any dataset (run.gps_outages = "START_S:LENGTH_S[,START_S:LENGTH_S...]",
// seconds from the first IMU sample): the fixes inside a window are not fused but kept as the
// reference the estimate is measured against, and the comparison with a recorded onboard
// solution (Dataset.onboard). Everything here is streaming: the run loop (pipeline/run.h
// RunFilter, or a loop over the Navigator) asks GpsOutageMask for each fix, hands masked fixes and
// estimate samples to OutageEvaluator / OnboardComparison in time order, and reads the result at
// the end; memory is bounded by the number of outages and one pending fix interval.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "vigil/core/time.h"
#include "vigil/sensors/types.h"

namespace vigil {

struct GpsOutage {
  double start_s = 0.0;   ///< from the first IMU sample, s
  double length_s = 0.0;  ///< s, > 0
};

/// Parses "START_S:LENGTH_S[,START_S:LENGTH_S...]" ("" = none). Throws InputError naming `key`
/// for a malformed item, a negative start, a non-positive length, or windows that overlap or are
/// not in increasing order.
std::vector<GpsOutage> ParseGpsOutages(const std::string& spec, const std::string& key);

/// The windows [t0 + start, t0 + start + length) on the data's clock.
class GpsOutageMask {
 public:
  GpsOutageMask() = default;
  GpsOutageMask(const std::vector<GpsOutage>& outages, TimeNs t0_ns);
  /// Index of the outage whose window holds t_ns, or -1 (GPS available).
  int OutageAt(TimeNs t_ns) const;
  std::size_t size() const { return begin_ns_.size(); }
  bool empty() const { return begin_ns_.empty(); }
  const std::vector<GpsOutage>& outages() const { return outages_; }
  TimeNs begin_ns(std::size_t i) const { return begin_ns_[i]; }
  TimeNs end_ns(std::size_t i) const { return end_ns_[i]; }

 private:
  std::vector<GpsOutage> outages_;
  std::vector<TimeNs> begin_ns_, end_ns_;
};

/// Per outage: the horizontal error of the estimate against the masked fixes (the estimate
/// interpolated linearly to each fix's time; horizontal = perpendicular to g_N). NaN where an
/// outage had no fix to compare with (e.g. it lies after the end of the run).
struct OutageMetrics {
  std::vector<double> start_s, length_s;
  std::vector<int> fixes_masked;    ///< fixes inside the window (not fused)
  std::vector<int> fixes_compared;  ///< of those, compared with the estimate
  std::vector<double> e2d_max_m;    ///< e2d_max_during_outage_m: largest error, m
  std::vector<double> e2d_end_m;    ///< e2d_end_of_outage_m: error at the last fix, m
  bool empty() const { return start_s.empty(); }
};

class OutageEvaluator {
 public:
  OutageEvaluator() = default;
  OutageEvaluator(const GpsOutageMask& mask, const Eigen::Vector3d& g_N);
  /// A fix the mask withheld (outage index from GpsOutageMask::OutageAt), in time order.
  void AddMaskedFix(int outage, const GpsFix& fix);
  /// The estimate's position at t_ns, in time order (every output sample of the run).
  void AddEstimate(TimeNs t_ns, const Eigen::Vector3d& p_N);
  OutageMetrics Result() const;

 private:
  struct Pending {
    int outage = 0;
    TimeNs t_ns = 0;
    Eigen::Vector3d p_N = Eigen::Vector3d::Zero();
  };
  void Compare(const Pending& fix, const Eigen::Vector3d& p_est);
  Eigen::Vector3d g_N_ = Eigen::Vector3d::UnitZ();
  OutageMetrics m_;
  std::vector<Pending> pending_;  ///< masked fixes newer than the last estimate sample
  bool have_last_ = false;
  TimeNs last_t_ns_ = 0;
  Eigen::Vector3d last_p_N_ = Eigen::Vector3d::Zero();
};

/// RMS difference between the estimate and a recorded solution (the aircraft's own EKF), over the
/// estimate samples the caller includes (GPS-aided ones: outside the outage windows) that lie
/// inside the solution's time span; the solution is interpolated linearly to each sample's time.
struct OnboardComparison {
  int samples = 0;
  double rms_h_m = 0.0;  ///< horizontal (perpendicular to g_N), m; NaN without samples
  double rms_v_m = 0.0;  ///< along g_N, m; NaN without samples
  /// Heading (the body x axis about g_N) of the estimate minus the solution's, deg: RMS and
  /// mean (a mean is a calibration difference: declination, the magnetometer's). NaN without
  /// samples, or for samples compared by position only.
  double rms_yaw_deg = 0.0, mean_yaw_deg = 0.0;
};

class OnboardComparator {
 public:
  /// `solution` must be time-ordered and outlive the comparator.
  OnboardComparator(const std::vector<TruthSample>& solution, const Eigen::Vector3d& g_N);
  /// In time order; with the attitude, the heading is compared too.
  void AddEstimate(TimeNs t_ns, const Eigen::Vector3d& p_N);
  void AddEstimate(TimeNs t_ns, const Eigen::Vector3d& p_N, const Eigen::Quaterniond& q_BN);
  OnboardComparison Result() const;

 private:
  const std::vector<TruthSample>* solution_;
  Eigen::Vector3d down_;
  std::size_t next_ = 0;
  int n_ = 0, n_yaw_ = 0;
  double sum_h2_ = 0.0, sum_v2_ = 0.0, sum_yaw_ = 0.0, sum_yaw2_ = 0.0;
  /// The position comparison; the index of the solution sample before t_ns and the fraction
  /// towards the next, or false when t_ns is outside the solution.
  bool Compare(TimeNs t_ns, const Eigen::Vector3d& p_N, std::size_t* a, double* u);
};

}  // namespace vigil
