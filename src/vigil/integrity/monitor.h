// GPS integrity monitor (math.md §7.2): per fix, validation, T1 snapshot NIS and T2 increment
// test against a VIO-only monitor filter, T3 CUSUM on the GPS-aided filter's whitened innovations,
// and the decision state machine trusted → suspect → rejected → re-admitted after K passes.
// Every threshold follows from a configured false-alarm rate; every decision records its reason.
// BaselineGate is the comparison policy of common autopilots: a 5σ gate, reset to GPS after 5 s.
#pragma once

#include <Eigen/Core>
#include <deque>
#include <optional>
#include <string>
#include <vector>

#include "vigil/core/time.h"
#include "vigil/integrity/spoof_tests.h"
#include "vigil/sensors/types.h"

namespace vigil {

/// The baseline policy (scenarios.md §5, peers.md): each fix alone is gated at gate_sigma
/// (Mahalanobis distance of the aided filter's innovation), and after reset_after_s of
/// continuous rejections the next fix is fused as a reset to GPS.
struct BaselineGateOptions {
  double gate_sigma = 5.0;
  double reset_after_s = 5.0;

  template <class V>
  void Visit(V& v) {
    v("gate_sigma", gate_sigma, "per-fix gate on the aided innovation, σ (Mahalanobis distance)");
    v("reset_after_s", reset_after_s, "reset to GPS after this long of rejections, s");
  }
  void Validate(const std::string& where) const;
};

/// Options of IntegrityMonitor. Thresholds are derived, never set: T1 and T2 from χ² quantiles at
/// their α, T3's κ and h from ARL₀ and the design shift (Siegmund).
struct IntegrityOptions {
  bool horizontal_only = true;  ///< test the 2 components perpendicular to g_N (m = 2), else 3
  // Designed together for about one false alarm per 80 flight hours at 5 Hz (0.0122 / h: T1
  // 0.0036, T2 0.0036, T3 0.005), so that 10 clean flight hours expect 0.12 alarms. With T1 at
  // 1e-5, T2 at 1e-3 and T3 at 10 h the design was 0.28 / h, and 10 clean hours measured 3.
  double t1_alpha = 2e-7;       ///< T1 false-alarm probability per fix for declaring spoofing
  double t1_gate_alpha = 1e-3;  ///< T1 per-fix gate: above it the fix is not fused (suspect)
  double t2_alpha = 1e-5;       ///< T2 false-alarm probability per evaluation (one window)
  int t2_votes = 2;             ///< spoofing when t2_votes of the last t2_of evaluations fail
  int t2_of = 3;
  double window_s = 10.0;               ///< T2 window τ (math.md: 5-20 s)
  double gps_correlation_time_s = 0.0;  ///< 0: white GPS noise, R_Δ = 2 R_g; else Gauss–Markov τ_c
  double cusum_arl0_samples = 3.6e6;  ///< T3 in-control ARL in aided fixes (200 h at 5 Hz)
  double cusum_shift_sigma = 1.0;     ///< T3 design shift δ of the whitened innovation, σ
  int readmit_passes = 10;            ///< K consecutive passes of T1 and T2 before re-admission
  bool readmit_requires_t2 = true;    ///< the K passes must include at least one evaluated T2 pass
  double min_sigma_m = 1e-3;          ///< a fix stating σ below this is rejected as broken
  double max_sigma_m = 1e4;           ///< a fix stating σ above this is rejected as absurd
  BaselineGateOptions baseline;       ///< the comparison policy

  template <class V>
  void Visit(V& v) {
    v("horizontal_only", horizontal_only, "test only the components perpendicular to g_N");
    v("t1_alpha", t1_alpha, "T1 false-alarm probability per fix for a spoofing declaration");
    v("t1_gate_alpha", t1_gate_alpha, "T1 false-alarm probability per fix of the fusion gate");
    v("t2_alpha", t2_alpha, "T2 false-alarm probability per window evaluation");
    v("t2_votes", t2_votes, "T2 failures needed among the last t2_of evaluations");
    v("t2_of", t2_of, "T2 evaluations in the voting window");
    v("window_s", window_s, "T2 increment window τ, s");
    v("gps_correlation_time_s", gps_correlation_time_s,
      "GPS error correlation time, s; 0 = white noise");
    v("cusum_arl0_samples", cusum_arl0_samples, "T3 in-control average run length, aided fixes");
    v("cusum_shift_sigma", cusum_shift_sigma, "T3 design shift of the whitened innovation, σ");
    v("readmit_passes", readmit_passes, "consecutive passes of T1 and T2 before re-admission");
    v("readmit_requires_t2", readmit_requires_t2, "re-admission needs an evaluated T2 pass");
    v("min_sigma_m", min_sigma_m, "smallest plausible stated GPS σ, m");
    v("max_sigma_m", max_sigma_m, "largest plausible stated GPS σ, m");
    v("baseline", baseline, "baseline policy for comparison (5σ gate, reset to GPS)");
  }
  /// Throws InputError naming "<where>.<field>".
  void Validate(const std::string& where) const;
};

enum class IntegrityState { kTrusted, kSuspect, kRejected };

/// Stable lower-case name: "trusted", "suspect", "rejected".
const char* ToString(IntegrityState state);

/// What one record decided, so that alarms and re-admissions are counted without parsing the
/// reason text (issue 15). Jamming is a separate flag: it is declared on top of any event.
enum class IntegrityEvent {
  kPass,             ///< tested and fused as trusted
  kInvalid,          ///< invalid fix (FixProblem): never fused, changes nothing else
  kNotTested,        ///< the monitor's estimate was unusable
  kSuspect,          ///< a test failed below its declaration level: not fused
  kSpoofing,         ///< spoofing declared at this fix: an alarm
  kRejected,         ///< after a declaration, not yet re-admitted
  kReadmitted,       ///< re-admitted at this fix
  kGate,             ///< baseline: refused by the per-fix gate
  kReset,            ///< baseline: fused as a reset to GPS after rejections
  kMonitorDegraded,  ///< the monitor is not healthy: the per-fix gate alone decided the fix
};

/// Stable lower-case name: "pass", "invalid", "not_tested", "suspect", "spoofing", "rejected",
/// "readmitted", "gate", "reset", "monitor_degraded".
const char* ToString(IntegrityEvent event);
/// The inverse of ToString; nullopt for an unknown name.
std::optional<IntegrityEvent> ParseIntegrityEvent(const std::string& name);

/// The T2 window start, from the monitor filter's clone of its position at the fix time t_{k-m}.
struct IncrementWindow {
  TimeNs t_km_ns = 0;                                     ///< a fix time already Check()ed
  Eigen::Vector3d p_km_N = Eigen::Vector3d::Zero();       ///< p̂^V_{k-m} (the clone), m
  Eigen::Matrix3d P_km_km = Eigen::Matrix3d::Identity();  ///< its covariance, m²
  Eigen::Matrix3d P_k_km = Eigen::Matrix3d::Zero();       ///< E[δp_k δp_{k-m}ᵀ], m²
};

/// The VIO-only monitor filter at the fix time: antenna position and its covariance, and the T2
/// window when one is due (see IntegrityMonitor::WindowComplete).
struct MonitorInputs {
  Eigen::Vector3d p_N = Eigen::Vector3d::Zero();       ///< p̂^V_k, m
  Eigen::Matrix3d P_pp = Eigen::Matrix3d::Identity();  ///< P^V_kk, m²
  std::optional<IncrementWindow> window;
};

/// The GPS-aided filter's innovation for this fix (before fusing it): ν = z - h(x̂),
/// S = H P Hᵀ + R.
struct Innovation {
  Eigen::Vector3d nu = Eigen::Vector3d::Zero();
  Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
};

/// What was decided for one fix. Statistics that were not evaluated are NaN.
struct IntegrityRecord {
  TimeNs t_ns = 0;
  double t1 = 0.0;            ///< T1 (baseline: the aided NIS)
  double t1_gate = 0.0;       ///< T1 fusion gate
  double t1_threshold = 0.0;  ///< T1 spoofing threshold
  double t2 = 0.0;            ///< T2, NaN when no window was evaluated at this fix
  double t2_threshold = 0.0;
  double t3 = 0.0;            ///< T3: max over axes and signs of the CUSUMs, NaN without input
  double t3_threshold = 0.0;  ///< h
  IntegrityState state = IntegrityState::kTrusted;  ///< state after this fix
  bool fuse = false;                                ///< the navigation filter may fuse this fix
  bool reset_to_gps = false;  ///< baseline only: fuse as a reset of the position to GPS
  std::string reason;         ///< why (no commas: safe in a CSV cell)
  IntegrityEvent event = IntegrityEvent::kPass;  ///< what was decided (counted by metrics)
  bool jamming = false;  ///< jamming declared at this fix (an alarm, whatever the event)

  /// CSV columns, one per field above, in this order: t_ns, t1, t1_gate, t1_threshold, t2,
  /// t2_threshold, t3, t3_threshold, state (ToString), fuse (0/1), reset_to_gps (0/1), reason,
  /// event (ToString), jamming (0/1).
  static std::vector<std::string> ColumnNames();
};

/// Design false-alarm rates under H0 (consistent P^V, white GPS noise, independent evaluations).
struct DesignFalseAlarmRates {
  double t1_per_fix = 0.0;  ///< = t1_alpha
  double t2_per_evaluation =
      0.0;                        ///< = t2_alpha: a T2 declaration needs the current window to fail
  double t3_per_aided_fix = 0.0;  ///< = 1 / cusum_arl0_samples
  double window_s = 0.0;          ///< one T2 evaluation per window (non-overlapping windows)

  /// Expected spoofing declarations per flight hour at `fix_rate_hz` fixes (all tested and with an
  /// aided innovation), one T2 evaluation per window_s.
  double PerHour(double fix_rate_hz) const;
};

/// The stateful monitor. Intended use by the navigation pipeline, for each GPS fix in time order:
///
///     IntegrityMonitor monitor(options.integrity, g_N);
///     // at each fix: the VIO-only filter's p̂, P; a clone of its position taken at an earlier
///     // fix time t0, passed when monitor.WindowComplete(t0, fix.t_ns), then re-cloned here.
///     IntegrityRecord r = monitor.Check(fix, vio, aided_innovation);
///     if (r.fuse) navigation.FuseGps(fix);
///
/// Declares spoofing on T1 > χ²_m(1 - t1_alpha) OR t2_votes of t2_of T2 > χ²_m(1 - t2_alpha) OR
/// T3 > h. Each of the 2m one-sided CUSUMs (m axes, both signs) is designed for ARL₀ · 2m, so the
/// union raises about one false alarm per cusum_arl0_samples aided fixes. While rejected, T3 is
/// not updated (the aided filter no longer sees GPS) and nothing is fused; after readmit_passes
/// consecutive passes (T1 within its gate and the latest T2 evaluation passing) the state returns
/// to trusted with fresh T2 votes and CUSUMs. A fix failing the T1 gate or following a failed T2
/// evaluation is suspect and not fused. Invalid fixes (FixProblem) are never fused and change
/// nothing else.
class IntegrityMonitor {
 public:
  /// Throws InputError for invalid options ("integrity.<field>").
  explicit IntegrityMonitor(const IntegrityOptions& options,
                            const Eigen::Vector3d& g_N = Eigen::Vector3d(0.0, 0.0, 9.81));

  IntegrityRecord Check(const GpsFix& fix, const MonitorInputs& vio,
                        const std::optional<Innovation>& aided);

  /// True when a window cloned at the fix time t_km_ns is complete at t_ns (t - t_km >= τ).
  bool WindowComplete(TimeNs t_km_ns, TimeNs t_ns) const { return t_ns - t_km_ns >= window_ns_; }

  /// Back to trusted with fresh T2 votes, CUSUMs and pass counts (the fix history is kept): the
  /// gate calls it when the monitor filter is re-seeded after being found unhealthy, so that
  /// verdicts of the diverged filter do not outlive it.
  void Reset();
  /// Back to rejected with no passes counted: the gate calls it when it refuses the monitor's
  /// re-admission (a declaration the monitor's T1 did not share; pipeline/integrity_gate.h).
  void HoldRejected();

  IntegrityState state() const { return state_; }
  int dof() const { return static_cast<int>(E_.rows()); }
  double t1_gate() const { return t1_gate_; }
  double t1_threshold() const { return t1_threshold_; }
  double t2_threshold() const { return t2_threshold_; }
  /// Design of each one-sided CUSUM (ARL₀ · 2m per chart).
  const CusumDesign& cusum() const { return cusum_; }
  DesignFalseAlarmRates design_rates() const;
  const IntegrityOptions& options() const { return options_; }

 private:
  void ResetCusum();

  IntegrityOptions options_;
  Eigen::MatrixXd E_;
  double t1_gate_ = 0.0, t1_threshold_ = 0.0, t2_threshold_ = 0.0;
  CusumDesign cusum_;
  TimeNs window_ns_ = 0;

  IntegrityState state_ = IntegrityState::kTrusted;
  std::optional<TimeNs> last_t_ns_;
  std::deque<GpsFix> history_;        ///< usable fixes of the last 3 τ: the z_{k-m} of T2
  std::deque<bool> t2_failed_;        ///< outcomes of the last t2_of T2 evaluations, newest last
  Eigen::VectorXd g_plus_, g_minus_;  ///< per-axis CUSUMs of +ν̃ and -ν̃
  int passes_ = 0;
  bool t2_passed_in_streak_ = false;
};

/// The baseline policy of BaselineGateOptions, with the same record type (t1 = aided NIS,
/// t1_gate = t1_threshold = gate_sigma²; t2, t3 NaN). state: trusted when fused, suspect when
/// gated. Invalid fixes are never fused.
class BaselineGate {
 public:
  BaselineGate(const BaselineGateOptions& options, const Eigen::Vector3d& g_N,
               bool horizontal_only = true, const FixLimits& limits = FixLimits{});

  IntegrityRecord Check(const GpsFix& fix, const Innovation& aided);

 private:
  BaselineGateOptions options_;
  Eigen::MatrixXd E_;
  FixLimits limits_;
  std::optional<TimeNs> last_t_ns_;
  std::optional<TimeNs> rejecting_since_ns_;
};

}  // namespace vigil
