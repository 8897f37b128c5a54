#include "vigil/link/clock_sync.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace vigil {

const char* ToString(ClockSource source) {
  switch (source) {
    case ClockSource::kNone:
      return "none";
    case ClockSource::kFixed:
      return "fixed";
    case ClockSource::kTimesync:
      return "timesync";
    case ClockSource::kArrival:
      return "arrival";
  }
  return "none";
}

ClockSync::ClockSync(std::optional<TimeNs> fixed_offset_ns) {
  if (fixed_offset_ns) {
    source_ = ClockSource::kFixed;
    a_ns_ = static_cast<double>(*fixed_offset_ns);
  }
}

void ClockSync::OnAnswer(TimeNs ts1_ns, TimeNs tc1_ns, TimeNs now_ns) {
  if (source_ == ClockSource::kFixed) return;
  const TimeNs rtt = now_ns - ts1_ns;
  if (rtt < 0 || rtt > kMaxRttNs) return;  // not ours, or too stale to say anything
  pairs_.push_back({ts1_ns + rtt / 2, tc1_ns, rtt});
  if (pairs_.size() > kWindow) pairs_.pop_front();
  ++answers_;
  Fit();
}

void ClockSync::OnArrival(TimeNs autopilot_ns, TimeNs now_ns) {
  if (source_ == ClockSource::kFixed || source_ == ClockSource::kTimesync) return;
  const TimeNs d = autopilot_ns - now_ns;
  if (!arrival_offset_ns_ || d > *arrival_offset_ns_) arrival_offset_ns_ = d;
  source_ = ClockSource::kArrival;
  ref_ns_ = 0;
  a_ns_ = static_cast<double>(*arrival_offset_ns_);
  b_ = 1.0;
}

void ClockSync::Fit() {
  // The faster half of the window: their midpoints sit closest to the true instants.
  std::vector<Pair> best(pairs_.begin(), pairs_.end());
  std::sort(best.begin(), best.end(),
            [](const Pair& x, const Pair& y) { return x.rtt_ns < y.rtt_ns; });
  best.resize(std::max<std::size_t>(1, (best.size() + 1) / 2));
  best_rtt_ns_ = best.front().rtt_ns;
  ref_ns_ = best.front().companion_ns;
  TimeNs lo = best.front().companion_ns, hi = lo;
  for (const Pair& p : best) lo = std::min(lo, p.companion_ns), hi = std::max(hi, p.companion_ns);
  if (best.size() >= 2 && hi - lo >= kMinSpanNs) {
    // Least squares of the autopilot's time on the companion's, both relative to the reference.
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    const double n = static_cast<double>(best.size());
    for (const Pair& p : best) {
      const double x = static_cast<double>(p.companion_ns - ref_ns_);
      const double y = static_cast<double>(p.autopilot_ns - ref_ns_);
      sx += x, sy += y, sxx += x * x, sxy += x * y;
    }
    const double den = n * sxx - sx * sx;
    b_ = (n * sxy - sx * sy) / den;
    a_ns_ = (sy - b_ * sx) / n + static_cast<double>(ref_ns_);
  } else {
    // One offset: the fastest answer's.
    b_ = pairs_.size() >= 2 ? b_ : 1.0;
    a_ns_ = static_cast<double>(best.front().autopilot_ns);
  }
  source_ = ClockSource::kTimesync;
}

TimeNs ClockSync::ToAutopilot(TimeNs companion_ns) const {
  return static_cast<TimeNs>(
      std::llround(a_ns_ + b_ * static_cast<double>(companion_ns - ref_ns_)));
}

TimeNs ClockSync::ToCompanion(TimeNs autopilot_ns) const {
  return ref_ns_ +
         static_cast<TimeNs>(std::llround((static_cast<double>(autopilot_ns) - a_ns_) / b_));
}

}  // namespace vigil
