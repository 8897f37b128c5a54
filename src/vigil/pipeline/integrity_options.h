// The `integrity` section of the run configuration: which GPS gatekeeper a run uses (the monitor
// of math.md §7.2, the 5σ baseline, or none), the monitor's test options (integrity/monitor.h,
// flattened into this section), the re-seeding period of the VIO-only monitor filter and the
// ramp of R_g on re-admission (math.md §7.1). pipeline/integrity_gate.h implements them.
#pragma once

#include <string>

#include "vigil/core/enum_names.h"
#include "vigil/estimator/update.h"
#include "vigil/estimator/visual_options.h"
#include "vigil/integrity/monitor.h"

namespace vigil {

/// Which GPS gatekeeper a run uses (IntegrityRunOptions::mode).
enum class IntegrityMode { kAuto, kMonitor, kBaseline, kNone };
constexpr std::array<EnumName<IntegrityMode>, 4> EnumNames(IntegrityMode) {
  return {{{IntegrityMode::kAuto, "auto"},
           {IntegrityMode::kMonitor, "monitor"},
           {IntegrityMode::kBaseline, "baseline"},
           {IntegrityMode::kNone, "none"}}};
}

/// Where the monitor's VIO differs from the navigation filter's (estimator.max_clones and
/// estimator.visual). The monitor runs a second MSCKF over the same frames. Default: navigation's
/// keyframes, and also a clone 1 s after the last, so that a slow vehicle's monitor is not starved
/// of clones (drone path at half speed, tuning seeds 1-30: 7 false alarms and 0 restores against
/// 12 and 5; docs/benchmarks.md, session 2026-12-20 (c)); otherwise navigation's window and
/// landmarks. Cheaper monitors meet issue 17's cost (≤ 1.3× a run without it) but are weaker
/// references (docs/benchmarks.md, session 2026-12-23): without landmarks and with 10 clones
/// (max_slam_features 0, max_clones 10) it costs 1.23-1.26× instead of 1.65-1.75×, but its
/// position covariance grows so that T1 no longer sees a 2 m/s ramp on evaluation seed 110, which
/// then dragged navigation 120 m; a clone every 25 m (keyframe_distance_m 25) false-alarmed on
/// the drone path sped up ×2. Each field at its "same as navigation" value (0, or -1) leaves that
/// choice to estimator.*.
struct MonitorVioOptions {
  double keyframe_distance_m = 0.0;  ///< distance between the monitor's clones, m; 0: navigation's
  double keyframe_max_interval_s = 1.0;  ///< ... or this long after the last, s; -1: navigation's
  int max_clones = 0;                    ///< the monitor's clone window; 0: navigation's
  int max_slam_features = -1;            ///< landmarks in the monitor's state; -1: navigation's
  int update_every_keyframes = 0;        ///< the monitor's MSCKF update rate; 0: navigation's
  int max_features_per_update = 0;       ///< features the monitor stacks; 0: navigation's
  /// The monitor also fuses the baro, pitot and magnetometer samples navigation is given (with
  /// navigation's estimator.baro/airspeed/mag options): height, air-relative velocity and heading
  /// that no GPS fix has touched since the seed (the wind then moves only with the pitot and the
  /// camera).
  bool air_data = true;
  /// How the monitor's updates evaluate the covariance (estimator/update.h). The optimal-gain
  /// form is the same update to rounding at about half the cost of a keyframe update: the attack
  /// table of tuning seeds 1-10 came out identical to the Joseph form's, and a monitor-on run
  /// 4-6 % cheaper (docs/benchmarks.md, session 2026-12-24 (i)). Navigation keeps its own form.
  CovarianceForm covariance_form = CovarianceForm::kOptimalGain;
  /// After this long without a GPS fix the monitor stops, and the next fix re-seeds it from the
  /// navigation filter, s; 0: it runs on. Without fixes both filters fuse the same sensors and
  /// neither touches GPS, so the navigation filter at the returning fix is the GPS-free estimate
  /// the monitor would have been; its λ(τ) then counts from navigation's last absolute fix, as a
  /// monitor run through the gap would. It saves the monitor's cost through outages and denial
  /// (the paper's flights: 90 of their 120 s).
  double pause_without_fixes_s = 5.0;

  template <class V>
  void Visit(V& v) {
    v("keyframe_distance_m", keyframe_distance_m,
      "distance between the monitor's pose clones, m; 0: estimator.visual's");
    v("keyframe_max_interval_s", keyframe_max_interval_s,
      "the monitor also takes a clone this long after the last, s; 0: off; -1: estimator.visual's");
    v("max_clones", max_clones, "the monitor's clone window; 0: estimator.max_clones");
    v("max_slam_features", max_slam_features,
      "landmarks in the monitor's state; -1: estimator.visual.max_slam_features");
    v("update_every_keyframes", update_every_keyframes,
      "the monitor's MSCKF updates at every n-th keyframe; 0: estimator.visual's");
    v("max_features_per_update", max_features_per_update,
      "features the monitor's MSCKF stacks into one update; 0: estimator.visual's");
    v("air_data", air_data,
      "the monitor fuses the baro, airspeed and magnetometer samples navigation is given");
    v("covariance_form", covariance_form,
      "the monitor's covariance update: joseph | optimal_gain (estimator.covariance_form)");
    v("pause_without_fixes_s", pause_without_fixes_s,
      "the monitor stops after this long without a GPS fix and is re-seeded from navigation at "
      "the next, s; 0: never");
  }
  /// Throws InputError naming "<where>.<field>".
  void Validate(const std::string& where) const;
  /// The monitor's visual options: navigation's with the fields above applied.
  VisualOptions Visual(const VisualOptions& navigation) const;
  /// The monitor's clone window, given navigation's.
  int MaxClones(int navigation) const { return max_clones > 0 ? max_clones : navigation; }
};

struct IntegrityRunOptions {
  /// auto: monitor when the estimator has a visual update and the data has camera frames (a VIO
  /// monitor worth trusting), else none; monitor | baseline | none force the choice.
  IntegrityMode mode = IntegrityMode::kAuto;
  /// W of math.md §7.2: the monitor filter is re-seeded from the navigation filter (state and
  /// covariance copied) when this long has passed since the last seed and every fix since was
  /// fused as trusted. Re-seeding happens at a T2 window boundary, so W is rounded up to whole
  /// windows. 0: never re-seed.
  double reseed_period_s = 30.0;
  /// During this long after the first fix the monitor is re-seeded at every T2 window boundary
  /// instead (while the tests pass): the filter starts with unknown biases, and a monitor seeded
  /// before the navigation filter has calibrated them drifts fast.
  double reseed_warmup_s = 60.0;
  /// A fix fused after this long without a fused fix (an outage, or a rejection period ending in
  /// re-admission) starts the R_g ramp below.
  double ramp_after_gap_s = 2.0;
  /// The first re-admitted fix is fused with R_g × ramp_initial_factor; the factor decays
  /// geometrically to 1 over ramp_fixes fixes: f_i = F^(1 - i/N), i = 0..N-1.
  double ramp_initial_factor = 100.0;
  int ramp_fixes = 10;
  /// A stated horizontal σ above this multiple of the σ of the last trusted fixes declares jamming
  /// (the fix is still tested and may be fused: a jammed receiver that states its noise honestly
  /// is still usable until it stops).
  double jamming_sigma_factor = 3.0;
  /// On a spoofing declaration, when the navigation filter's position has been pulled away from
  /// the monitor's (their difference fails the T1 fusion gate), the monitor is healthy (passed
  /// its last health window) and the monitor is the better estimate (its inflated horizontal σ
  /// below the pull), the navigation filter is restored
  /// from the monitor (state, covariance and clones), which never saw the fixes fused before the
  /// alarm: what the spoofer injected is undone, up to what a re-seed inside the attack let in.
  bool restore_on_alarm = true;
  /// ... and only when navigation's own innovations say it was pulled: a drag-off leaves the
  /// fused fixes ahead of the filter along the pull (the filter lags the spoofed track), a
  /// monitor that drifted leaves them white. The mean of the last restore_evidence_fixes fused
  /// innovations projected on the pull direction, in units of its σ under white innovations,
  /// must exceed the one-sided normal quantile at restore_evidence_alpha (docs/benchmarks.md:
  /// the drone's false alarm restored navigation 20 m off from a drifted monitor).
  int restore_evidence_fixes = 10;
  double restore_evidence_alpha = 0.01;
  /// The VIO covariance grows too slowly over long stretches without GPS (straight flight: the
  /// scale drifts; docs/benchmarks.md, re-acquisition). Monte Carlo NEES per dof of the VIO-only
  /// horizontal position after τ s without GPS is modelled as λ(τ) = 1 + (τ/τ₀)², τ₀ this
  /// option (calibrated on straight_level, 20 seeds). The monitor's P^V is multiplied by λ(τ),
  /// τ the time since it was seeded, in T1 and T2; when GPS is fused again after a gap, the
  /// navigation filter's position and velocity covariance is inflated by λ(gap) first.
  /// 0: no inflation.
  double vio_inflation_time_s = 80.0;
  /// After the first fix, and after GPS is fused again following a gap (re-acquisition or
  /// re-admission), T3 is held for this long: the navigation filter's innovations are not white
  /// while it converges onto GPS (its initial or accumulated errors are still being corrected)
  /// and the CUSUM would read that as a drag-off. T1 and T2 still test every fix.
  double t3_settle_s = 30.0;
  /// Monitor health (issue 17): the VIO-only monitor can diverge (slow, aggressive motion, a
  /// bad seed, a lost camera), and a diverged monitor reads genuine GPS as spoofed. Over each
  /// health window the monitor's innovations against the fixes that agree with the navigation
  /// filter (aided NIS within the T1 gate) are averaged: ν̄ = Σν/n, S̄ = ΣS/n, and
  /// T = ν̄ᵀ S̄⁻¹ ν̄ (horizontal) above χ²_m(1 - health_alpha) marks the monitor degraded. The
  /// monitor's error is a slowly varying process, so its T1s are serially correlated and
  /// Σ T1 is far wider than χ²_{m n} (docs/statistics.md "Monitor health"); Cov ν̄ lies between
  /// S̄/n (independent) and S̄ (fully correlated), so the test holds its α whatever the
  /// correlation and catches what matters: a monitor whose error is many of its σ. A degraded
  /// monitor, and one seeded since its last passed window (unproven), cannot declare spoofing or
  /// refuse a fix: the navigation filter's own per-fix χ² gate decides alone, as with mode none. A
  /// degraded monitor is re-seeded from the navigation filter at once.
  double health_window_s = 10.0;
  double health_alpha = 1e-4;
  /// A health window is conclusive only with at least this many fixes that agree with the
  /// navigation filter, and at least half of its fixes: otherwise the monitor keeps its health
  /// (an unproven one stays unproven).
  int health_min_fixes = 10;
  /// An unproven or degraded monitor is proven only at a fix whose T1 is below the χ²_m
  /// quantile at this probability (4.6 for m = 2): a consistent monitor is there 90 % of the
  /// time, one proven just inside the T1 gate (13.8) was not. Tuning seeds 1-30 of the slow drone
  /// path: 6 of 16 false alarms came 3-9 s after proving at T1 4.4-13.3.
  double health_prove_probability = 0.9;
  /// Proving also needs the navigation filter, which seeds the monitor, to be consistent with
  /// GPS over the window: the sum of its horizontal NIS over the fused fixes below the
  /// χ²_{m n}(1 − health_alpha) quantile (its innovations are white when it is consistent). A
  /// navigation filter overconfident after a start from large attitude errors (drone path ×2,
  /// tuning seeds: attitude NEES 30-80 for seconds, its GPS NIS 5-7) hands the monitor a
  /// covariance its drift soon leaves, and that monitor declared spoofing on genuine GPS 6 s after
  /// it was proven. It does not degrade a healthy monitor: under a drag-off the navigation filter's
  /// innovations are biased too. false: the monitor's own test alone.
  bool health_prove_needs_consistent_navigation = true;
  /// The monitor is degraded when its visual update has fused nothing for this long and over
  /// health_blind_keyframes keyframes or more (camera cut, frames it cannot match, a state so wrong
  /// that every feature fails its gate), s.
  double health_max_blind_s = 3.0;
  int health_blind_keyframes = 6;
  /// While GPS is rejected: fixes consistent with the navigation filter (aided NIS within the T1
  /// gate, its covariance inflated by λ(gap)) for this long re-admit GPS even when the monitor
  /// disagrees; the monitor is then found degraded (it disagrees with both) and re-seeded, s.
  /// After a declaration by T2 or T3 while T1 passed its gate, this is the only way back: the
  /// monitor agreed with the fixes it refused, so its K passes are no evidence.
  double readmit_window_s = 20.0;
  /// After a declaration by T2 or T3 while T1 passed its gate, let the monitor's K passes re-admit
  /// GPS anyway (the behaviour before session 2026-12-24 (i)): back within seconds after a T3
  /// false alarm, but a 1 m/s tracking attack was re-admitted that way and dragged navigation
  /// 50 m (tuning seed 6; docs/benchmarks.md).
  bool readmit_blind_alarm_by_passes = false;
  /// The monitor's own, cheaper VIO (issue 17: the monitor at most 1.3× a run without it).
  MonitorVioOptions monitor_vio;
  IntegrityOptions tests;  ///< T1/T2/T3, decision logic and the baseline gate (flattened)

  /// λ(τ) above for τ s without GPS (1 when vio_inflation_time_s is 0).
  double VioInflation(double tau_s) const {
    if (vio_inflation_time_s <= 0.0 || tau_s <= 0.0) return 1.0;
    const double r = tau_s / vio_inflation_time_s;
    return 1.0 + r * r;
  }

  template <class V>
  void Visit(V& v) {
    v("mode", mode, "auto | monitor | baseline | none (auto: monitor with a visual update)");
    v("reseed_period_s", reseed_period_s,
      "re-seed the VIO monitor from the navigation filter after this long of passes, s; 0: never");
    v("reseed_warmup_s", reseed_warmup_s,
      "after the first fix, re-seed at every T2 window for this long, s");
    v("ramp_after_gap_s", ramp_after_gap_s,
      "a fix fused after this long without one starts the R_g ramp, s");
    v("ramp_initial_factor", ramp_initial_factor, "R_g multiplier of the first re-admitted fix");
    v("ramp_fixes", ramp_fixes, "fixes over which the R_g multiplier decays to 1");
    v("jamming_sigma_factor", jamming_sigma_factor,
      "stated σ above this multiple of the recent trusted σ declares jamming");
    v("vio_inflation_time_s", vio_inflation_time_s,
      "τ₀ of the VIO covariance inflation 1 + (τ/τ₀)² after τ s without GPS, s; 0: off");
    v("t3_settle_s", t3_settle_s,
      "T3 held for this long after the first fix and after GPS is fused again after a gap, s");
    v("restore_on_alarm", restore_on_alarm,
      "restore the navigation filter from the monitor when spoofing is declared");
    v("restore_evidence_fixes", restore_evidence_fixes,
      "restore only if navigation's last this many fused innovations lead along the pull");
    v("restore_evidence_alpha", restore_evidence_alpha,
      "false-restore probability of that test (one-sided normal quantile)");
    v("health_window_s", health_window_s, "monitor health window, s");
    v("health_alpha", health_alpha, "false 'monitor degraded' probability per health window");
    v("health_min_fixes", health_min_fixes,
      "fixes agreeing with navigation a health window needs to judge the monitor");
    v("health_prove_probability", health_prove_probability,
      "an unproven or degraded monitor is proven only at a fix with T1 below this χ² quantile");
    v("health_prove_needs_consistent_navigation", health_prove_needs_consistent_navigation,
      "proving the monitor also needs navigation's GPS NIS over the window to pass χ² at "
      "health_alpha");
    v("health_max_blind_s", health_max_blind_s,
      "monitor degraded after this long without a fused visual update, s");
    v("health_blind_keyframes", health_blind_keyframes,
      "... and over at least this many keyframes");
    v("readmit_window_s", readmit_window_s,
      "rejected GPS consistent with navigation this long is re-admitted, s");
    v("readmit_blind_alarm_by_passes", readmit_blind_alarm_by_passes,
      "after a T2/T3 declaration while T1 passed, the monitor's passes may re-admit GPS");
    v("monitor_vio", monitor_vio, "the monitor's VIO where it differs from navigation's");
    tests.Visit(v);
  }
  /// Throws InputError naming "<where>.<field>".
  void Validate(const std::string& where) const;
};

}  // namespace vigil
