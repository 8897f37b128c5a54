// The RMS position error of a trajectory, over the whole run and over its GPS outages (issue 14:
// filter_ate_m, backend_ate_m and their _outage_m twins). An outage is a gap longer than
// min_gap_s between the fixes the filter was given (or between the run's start or end and the
// nearest fix). Samples come in time order and may lag far behind the fixes (a back end writes
// late); only the fixes newer than the newest sample are held, and the samples since the last
// fix before them are summed, not kept.
#pragma once

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>

#include "vigil/core/time.h"

namespace vigil {

class OutageRms {
 public:
  OutageRms(double min_gap_s, TimeNs t_start_ns)
      : min_gap_ns_(FromSeconds(min_gap_s)), previous_fix_ns_(t_start_ns) {}
  /// A fix time, in time order.
  void AddFix(TimeNs t_ns) { fixes_.push_back(t_ns); }
  /// A sample's squared position error, in time order.
  void AddSample(TimeNs t_ns, double e2) {
    CloseUpTo(t_ns);
    sum_ += e2;
    ++n_;
    group_sum_ += e2;
    ++group_n_;
  }
  /// The run ended at t_end_ns: the samples after the last fix are classified.
  void Finish(TimeNs t_end_ns) {
    CloseUpTo(std::numeric_limits<TimeNs>::max());
    Close(t_end_ns);
  }
  /// NaN without samples.
  double rms() const { return n_ > 0 ? std::sqrt(sum_ / n_) : kNaN; }
  /// NaN without a sample in an outage.
  double outage_rms() const { return outage_n_ > 0 ? std::sqrt(outage_sum_ / outage_n_) : kNaN; }
  long long samples() const { return n_; }
  long long outage_samples() const { return outage_n_; }
  std::size_t held() const { return fixes_.size(); }

 private:
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  void CloseUpTo(TimeNs t_ns) {
    while (!fixes_.empty() && fixes_.front() <= t_ns) {
      Close(fixes_.front());
      fixes_.pop_front();
    }
  }
  /// The samples since the previous fix end at a fix (or the run's end) at t_ns.
  void Close(TimeNs t_ns) {
    if (group_n_ > 0 && t_ns - previous_fix_ns_ > min_gap_ns_) {
      outage_sum_ += group_sum_;
      outage_n_ += group_n_;
    }
    group_sum_ = 0.0;
    group_n_ = 0;
    previous_fix_ns_ = std::max(previous_fix_ns_, t_ns);
  }

  TimeNs min_gap_ns_;
  TimeNs previous_fix_ns_;
  std::deque<TimeNs> fixes_;
  double sum_ = 0.0, group_sum_ = 0.0, outage_sum_ = 0.0;
  long long n_ = 0, group_n_ = 0, outage_n_ = 0;
};

}  // namespace vigil
