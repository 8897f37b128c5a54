// Decision logic of math.md §7.2 around the pure tests of spoof_tests.h (see monitor.h).
#include "vigil/integrity/monitor.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "vigil/core/error.h"
#include "vigil/core/validate.h"

namespace vigil {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void RequireProbability(double alpha, const std::string& where, const char* field) {
  RequirePositive(alpha, where, field);
  RequireInRange(alpha, 0.0, 0.5, where, field);
}

std::string Join(const std::vector<std::string>& tokens) {
  std::string out;
  for (const std::string& t : tokens) out += (out.empty() ? "" : "; ") + t;
  return out;
}

}  // namespace

void BaselineGateOptions::Validate(const std::string& where) const {
  RequirePositive(gate_sigma, where, "gate_sigma");
  RequireDuration(reset_after_s, where, "reset_after_s");
}

void IntegrityOptions::Validate(const std::string& where) const {
  RequireProbability(t1_alpha, where, "t1_alpha");
  RequireProbability(t1_gate_alpha, where, "t1_gate_alpha");
  if (t1_alpha > t1_gate_alpha) {
    std::ostringstream os;
    os << FieldName(where, "t1_alpha") << ": must not exceed t1_gate_alpha = " << t1_gate_alpha
       << " (the spoofing threshold lies above the fusion gate), got " << t1_alpha;
    throw InputError(os.str());
  }
  RequireProbability(t2_alpha, where, "t2_alpha");
  RequireInRange(t2_of, 1, 16, where, "t2_of");
  RequireInRange(t2_votes, 1, t2_of, where, "t2_votes");
  RequirePositiveDuration(window_s, where, "window_s");
  RequireDuration(gps_correlation_time_s, where, "gps_correlation_time_s");
  RequirePositive(cusum_shift_sigma, where, "cusum_shift_sigma");
  const double floor = SiegmundArl(0.0, 0.5 * cusum_shift_sigma, 0.0);
  if (!std::isfinite(cusum_arl0_samples) || cusum_arl0_samples <= floor) {
    std::ostringstream os;
    os << FieldName(where, "cusum_arl0_samples") << ": must be finite and > " << floor
       << " (the run length of h = 0 at this shift), got " << cusum_arl0_samples;
    throw InputError(os.str());
  }
  RequireInRange(readmit_passes, 1, 1e6, where, "readmit_passes");
  RequirePositive(min_sigma_m, where, "min_sigma_m");
  RequirePositive(max_sigma_m, where, "max_sigma_m");
  if (max_sigma_m <= min_sigma_m) {
    std::ostringstream os;
    os << FieldName(where, "max_sigma_m") << ": must exceed min_sigma_m = " << min_sigma_m
       << ", got " << max_sigma_m;
    throw InputError(os.str());
  }
  baseline.Validate(FieldName(where, "baseline"));
}

const char* ToString(IntegrityState state) {
  switch (state) {
    case IntegrityState::kTrusted:
      return "trusted";
    case IntegrityState::kSuspect:
      return "suspect";
    case IntegrityState::kRejected:
      return "rejected";
  }
  return "unknown";
}

namespace {
constexpr std::pair<IntegrityEvent, const char*> kEventNames[] = {
    {IntegrityEvent::kPass, "pass"},
    {IntegrityEvent::kInvalid, "invalid"},
    {IntegrityEvent::kNotTested, "not_tested"},
    {IntegrityEvent::kSuspect, "suspect"},
    {IntegrityEvent::kSpoofing, "spoofing"},
    {IntegrityEvent::kRejected, "rejected"},
    {IntegrityEvent::kReadmitted, "readmitted"},
    {IntegrityEvent::kGate, "gate"},
    {IntegrityEvent::kReset, "reset"},
    {IntegrityEvent::kMonitorDegraded, "monitor_degraded"},
};
}  // namespace

const char* ToString(IntegrityEvent event) {
  for (const auto& [e, name] : kEventNames) {
    if (e == event) return name;
  }
  return "unknown";
}

std::optional<IntegrityEvent> ParseIntegrityEvent(const std::string& name) {
  for (const auto& [e, n] : kEventNames) {
    if (name == n) return e;
  }
  return std::nullopt;
}

std::vector<std::string> IntegrityRecord::ColumnNames() {
  return {"t_ns",         "t1",    "t1_gate", "t1_threshold", "t2",     "t2_threshold", "t3",
          "t3_threshold", "state", "fuse",    "reset_to_gps", "reason", "event",        "jamming"};
}

double DesignFalseAlarmRates::PerHour(double fix_rate_hz) const {
  const double t2_per_s = window_s > 0.0 ? t2_per_evaluation / window_s : 0.0;
  return 3600.0 * (fix_rate_hz * (t1_per_fix + t3_per_aided_fix) + t2_per_s);
}

IntegrityMonitor::IntegrityMonitor(const IntegrityOptions& options, const Eigen::Vector3d& g_N)
    : options_(options) {
  options_.Validate("integrity");
  RequireFinite(g_N, "integrity", "g_N");
  if (g_N.norm() <= 0.0) throw InputError("integrity.g_N: must not be zero");
  E_ = TestedSubspace(g_N, options_.horizontal_only);
  const int m = dof();
  t1_gate_ = ChiSquareThreshold(options_.t1_gate_alpha, m);
  t1_threshold_ = ChiSquareThreshold(options_.t1_alpha, m);
  t2_threshold_ = ChiSquareThreshold(options_.t2_alpha, m);
  cusum_ = DesignCusum(options_.cusum_arl0_samples * 2.0 * m, options_.cusum_shift_sigma);
  window_ns_ = FromSeconds(options_.window_s);
  ResetCusum();
}

void IntegrityMonitor::Reset() {
  state_ = IntegrityState::kTrusted;
  t2_failed_.clear();
  passes_ = 0;
  t2_passed_in_streak_ = false;
  ResetCusum();
}

void IntegrityMonitor::HoldRejected() {
  state_ = IntegrityState::kRejected;
  passes_ = 0;
  t2_passed_in_streak_ = false;
}

void IntegrityMonitor::ResetCusum() {
  g_plus_ = Eigen::VectorXd::Zero(dof());
  g_minus_ = Eigen::VectorXd::Zero(dof());
}

DesignFalseAlarmRates IntegrityMonitor::design_rates() const {
  DesignFalseAlarmRates d;
  d.t1_per_fix = options_.t1_alpha;
  // A T2 declaration needs the current evaluation to fail, so α bounds its rate whatever the
  // correlation between windows. The binomial rate of independent windows (3α² for 2 of 3) is
  // not a bound: a monitor seeded with a velocity error fails consecutive windows together, and
  // 10 clean flight hours designed that way (α = 1e-3) raised an alarm the binomial put at 1e-3.
  d.t2_per_evaluation = options_.t2_votes >= 1 ? options_.t2_alpha : 0.0;
  d.t3_per_aided_fix = 1.0 / options_.cusum_arl0_samples;
  d.window_s = options_.window_s;
  return d;
}

IntegrityRecord IntegrityMonitor::Check(const GpsFix& fix, const MonitorInputs& vio,
                                        const std::optional<Innovation>& aided) {
  IntegrityRecord r;
  r.t_ns = fix.t_ns;
  r.t1 = r.t2 = r.t3 = kNaN;
  r.t1_gate = t1_gate_;
  r.t1_threshold = t1_threshold_;
  r.t2_threshold = t2_threshold_;
  r.t3_threshold = cusum_.h;
  r.state = state_;
  r.fuse = false;

  const FixLimits limits{options_.min_sigma_m, options_.max_sigma_m};
  if (const std::optional<std::string> problem = FixProblem(fix, last_t_ns_, limits)) {
    r.reason = "invalid fix: " + *problem;
    r.event = IntegrityEvent::kInvalid;
    return r;
  }
  last_t_ns_ = fix.t_ns;

  // T2 needs the fix at the window start, which history_ holds (before this fix joins it).
  std::vector<std::string> notes;
  std::optional<Nis> t2;
  if (vio.window) {
    const auto start = std::find_if(history_.begin(), history_.end(),
                                    [&](const GpsFix& f) { return f.t_ns == vio.window->t_km_ns; });
    if (start == history_.end()) {
      notes.push_back("T2 skipped: no usable fix at the window start");
    } else {
      IncrementInputs in;
      in.z_k = fix.p_N;
      in.R_k = fix.R_p;
      in.z_km = start->p_N;
      in.R_km = start->R_p;
      in.p_k = vio.p_N;
      in.P_kk = vio.P_pp;
      in.p_km = vio.window->p_km_N;
      in.P_km_km = vio.window->P_km_km;
      in.P_k_km = vio.window->P_k_km;
      in.tau_s = ToSeconds(fix.t_ns - start->t_ns);
      t2 = IncrementNis(in, E_, options_.gps_correlation_time_s);
      if (!t2) notes.push_back("T2 skipped: increment covariance not positive definite");
    }
  }
  history_.push_back(fix);
  const TimeNs horizon_ns = 3 * window_ns_;
  while (!history_.empty() && fix.t_ns - history_.front().t_ns > horizon_ns) history_.pop_front();

  const std::optional<Nis> t1 = SnapshotNis(fix.p_N, fix.R_p, vio.p_N, vio.P_pp, E_);
  if (!t1) {
    r.reason = "not tested: monitor estimate unusable";
    r.event = IntegrityEvent::kNotTested;
    passes_ = 0;
    t2_passed_in_streak_ = false;
    return r;
  }
  r.t1 = t1->T;

  if (t2) {
    r.t2 = t2->T;
    t2_failed_.push_back(r.t2 > t2_threshold_);
    while (static_cast<int>(t2_failed_.size()) > options_.t2_of) t2_failed_.pop_front();
  }

  // T3 (math.md §7.2): two-sided per-axis CUSUM of the whitened aided innovation.
  if (aided && state_ != IntegrityState::kRejected) {
    const std::optional<Nis> projected = ProjectedNis(aided->nu, aided->S, E_);
    const std::optional<Eigen::VectorXd> w =
        projected ? Whiten(projected->nu, projected->S) : std::nullopt;
    if (w) {
      for (int i = 0; i < dof(); ++i) {
        g_plus_[i] = CusumStep(g_plus_[i], (*w)[i], cusum_.kappa);
        g_minus_[i] = CusumStep(g_minus_[i], -(*w)[i], cusum_.kappa);
      }
      r.t3 = std::max(g_plus_.maxCoeff(), g_minus_.maxCoeff());
    } else {
      notes.push_back("T3 skipped: aided innovation unusable");
    }
  }

  const bool t1_spoof = r.t1 > t1_threshold_;
  const bool t1_gated = r.t1 > t1_gate_;
  const int t2_fails = static_cast<int>(std::count(t2_failed_.begin(), t2_failed_.end(), true));
  const bool t2_spoof = t2 && t2_failed_.back() && t2_fails >= options_.t2_votes;
  const bool t2_latest_failed = !t2_failed_.empty() && t2_failed_.back();
  const bool t3_alarm = r.t3 > cusum_.h;  // false for NaN

  std::vector<std::string> why;
  if (t1_spoof) {
    why.push_back("T1 above spoofing threshold");
  } else if (t1_gated) {
    why.push_back("T1 above gate");
  }
  if (t2_spoof) {
    why.push_back("T2 failed " + std::to_string(t2_fails) + " of last " +
                  std::to_string(t2_failed_.size()));
  } else if (t2_latest_failed) {
    why.push_back(t2 ? "T2 failed" : "latest T2 failed");
  }
  if (t3_alarm) why.push_back("T3 CUSUM alarm");
  const bool spoof = t1_spoof || t2_spoof || t3_alarm;
  const bool pass = !t1_gated && !t2_latest_failed && !t3_alarm;

  if (state_ != IntegrityState::kRejected) {
    if (spoof) {
      state_ = IntegrityState::kRejected;
      passes_ = 0;
      t2_passed_in_streak_ = false;
      ResetCusum();
      r.reason = "spoofing declared: " + Join(why);
      r.event = IntegrityEvent::kSpoofing;
    } else if (!pass) {
      state_ = IntegrityState::kSuspect;
      r.reason = "suspect: " + Join(why);
      r.event = IntegrityEvent::kSuspect;
    } else {
      state_ = IntegrityState::kTrusted;
      r.fuse = true;
      r.reason = "pass";
    }
  } else if (!pass || spoof) {
    passes_ = 0;
    t2_passed_in_streak_ = false;
    r.reason = "rejected: " + Join(why);
    r.event = IntegrityEvent::kRejected;
  } else {
    ++passes_;
    if (t2 && !t2_failed_.back()) t2_passed_in_streak_ = true;
    const bool t2_ok = !options_.readmit_requires_t2 || t2_passed_in_streak_;
    if (passes_ >= options_.readmit_passes && t2_ok) {
      state_ = IntegrityState::kTrusted;
      r.fuse = true;
      r.reason = "re-admitted after " + std::to_string(passes_) + " consecutive passes";
      r.event = IntegrityEvent::kReadmitted;
      passes_ = 0;
      t2_passed_in_streak_ = false;
      t2_failed_.clear();
      ResetCusum();
    } else {
      r.event = IntegrityEvent::kRejected;
      r.reason = "rejected: pass " + std::to_string(passes_) + " of " +
                 std::to_string(options_.readmit_passes);
      if (!t2_ok) r.reason += " (waiting for a T2 pass)";
    }
  }
  r.state = state_;
  if (!notes.empty()) r.reason += "; " + Join(notes);
  return r;
}

BaselineGate::BaselineGate(const BaselineGateOptions& options, const Eigen::Vector3d& g_N,
                           bool horizontal_only, const FixLimits& limits)
    : options_(options), limits_(limits) {
  options_.Validate("integrity.baseline");
  E_ = TestedSubspace(g_N, horizontal_only);
}

IntegrityRecord BaselineGate::Check(const GpsFix& fix, const Innovation& aided) {
  IntegrityRecord r;
  r.t_ns = fix.t_ns;
  r.t1 = r.t2 = r.t3 = kNaN;
  r.t1_gate = r.t1_threshold = options_.gate_sigma * options_.gate_sigma;
  r.t2_threshold = r.t3_threshold = kNaN;
  r.state = IntegrityState::kSuspect;
  if (const std::optional<std::string> problem = FixProblem(fix, last_t_ns_, limits_)) {
    r.reason = "invalid fix: " + *problem;
    r.event = IntegrityEvent::kInvalid;
    return r;
  }
  last_t_ns_ = fix.t_ns;
  const std::optional<Nis> nis = ProjectedNis(aided.nu, aided.S, E_);
  if (!nis) {
    r.reason = "not tested: aided innovation unusable";
    r.event = IntegrityEvent::kNotTested;
    return r;
  }
  r.t1 = nis->T;
  if (r.t1 <= r.t1_gate) {
    rejecting_since_ns_.reset();
    r.state = IntegrityState::kTrusted;
    r.fuse = true;
    r.reason = "pass";
    return r;
  }
  if (!rejecting_since_ns_) rejecting_since_ns_ = fix.t_ns;
  if (ToSeconds(fix.t_ns - *rejecting_since_ns_) >= options_.reset_after_s) {
    rejecting_since_ns_.reset();
    r.state = IntegrityState::kTrusted;
    r.fuse = true;
    r.reset_to_gps = true;
    r.reason = "reset to GPS after rejections";
    r.event = IntegrityEvent::kReset;
    return r;
  }
  r.reason = "gate";
  r.event = IntegrityEvent::kGate;
  return r;
}

}  // namespace vigil
