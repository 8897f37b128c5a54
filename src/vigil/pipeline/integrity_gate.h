// The GPS gatekeepers of a run (math.md §7.2 architecture): IntegrityGate in mode "monitor" runs a
// VIO-only monitor filter beside the navigation filter (its own MSCKF over the same frames, never
// fed GPS, re-seeded from the navigation filter every W s while the tests pass) and asks
// IntegrityMonitor (T1, T2 with a position clone, T3 on the navigation filter's innovation)
// whether to fuse each fix, fusing re-admitted fixes with R_g ramped down (math.md §7.1). Mode
// "baseline" is the 5σ gate with reset to GPS; mode "none" fuses everything. All modes record the
// integrity metrics of the run (detection, delay, error during the attack, false alarms).
#pragma once

#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "vigil/estimator/estimator.h"
#include "vigil/estimator/msckf.h"
#include "vigil/eval/run_record.h"
#include "vigil/integrity/monitor.h"
#include "vigil/pipeline/config.h"
#include "vigil/pipeline/run.h"
#include "vigil/sensors/types.h"

namespace vigil {

/// The mode `options.mode` resolves to for a run on `data` with estimator options `eo`:
/// "auto" becomes "monitor" when eo.visual.mode is not "none" and the data has camera frames with
/// a calibration, else "none"; the other modes are returned unchanged.
IntegrityMode ResolveIntegrityMode(const IntegrityRunOptions& options, const EstimatorOptions& eo,
                                   const Dataset& data);

/// The gatekeeper of config.integrity for `data` (never null: mode "none" gives a gate that fuses
/// every fix and only computes the integrity metrics). In mode "baseline" it also switches the
/// navigation filter's own χ² gate off (config->estimator.gps.gate_probability = 1): the
/// baseline decides alone. `data` must outlive the gate.
std::unique_ptr<GpsGatekeeper> MakeIntegrityGate(const Dataset& data, Config* config);

/// A declaration: the fix where the gate raised an alarm. Monitor: "spoofing declared" or
/// "jamming declared" records. Baseline: the first gated fix after a fused one (the start of a
/// rejection streak).
bool IsAlarm(const IntegrityRecord& record, const IntegrityRecord* previous);

/// Integrity figures of a run into `metrics`, from the records, the fix stream with its
/// evaluation labels (`attacked` parallel to `gps`; empty: no labels) and the error samples.
/// The attack spans the first to the last attacked fix (plus one fix interval):
///   gps_attack_detected      1 when an alarm was raised at an attacked fix, else 0;
///   gps_detect_delay_s       first such alarm time - attack start, NaN if none or no attack;
///   e2d_max_during_attack_m  largest horizontal error of the output inside the attack, NaN
///                            without an attack;
///   gps_false_alarms         alarms at fixes not attacked.
void ComputeIntegrityMetrics(const std::vector<IntegrityRecord>& records,
                             const std::vector<GpsFix>& gps, const std::vector<bool>& attacked,
                             const std::vector<ErrorSample>& errors, Metrics& metrics);

/// Health of the VIO-only monitor filter (integrity_options.h, health_*): unproven after the first
/// seed until a health window passes, healthy, or degraded after a failed health test until a
/// window passes again. Only a healthy monitor declares spoofing or refuses a fix.
enum class MonitorHealth { kUnproven, kHealthy, kDegraded };

/// "unproven", "healthy", "degraded".
const char* ToString(MonitorHealth health);

/// See the header comment. Usage: RunFilter(data, config, progress, &gate); RunFilter builds one
/// from config.integrity itself when it is given none (MakeIntegrityGate).
class IntegrityGate : public GpsGatekeeper {
 public:
  /// mode: "monitor", "baseline" or "none" (resolved). Throws InputError for invalid options;
  /// the tests are built at the first fix (after the runner has checked the data).
  IntegrityGate(const IntegrityRunOptions& options, IntegrityMode mode, const Dataset& data);

  void OnImu(const ImuSample& imu) override;
  void OnFrame(const CameraFrame& frame) override;
  /// Monitor: the new filter re-seeds the monitor, which is unproven again (its health was
  /// judged against the filter that was lost).
  void OnReinitialise(const Estimator& nav) override;
  /// Monitor: tests the fix; re-admitted fixes after a gap are fused here with ramped R_g (then
  /// false is returned and the report kept for Finish); rejected fixes leave a rejected report.
  bool ShouldFuse(const GpsFix& fix, Estimator& nav) override;
  bool FusedItself() const override { return fused_itself_; }
  /// Monitor: the map fix is fused into the monitor filter too, so that GPS after a long denial
  /// is checked against the map, not only against dead reckoning; the drift inflation λ of both
  /// filters then runs from the last map fix each accepted, not from the last GPS fix.
  void OnMapFix(const MapFix& fix, const UpdateReport& navigation) override;
  /// Monitor with monitor_vio.air_data: fused into the monitor filter with its own χ² gates
  /// (the verdicts are the monitor's, not recorded in the run's updates).
  void OnBaro(const BaroSample& baro) override;
  void OnAirspeed(const AirspeedSample& airspeed, double pressure_altitude_m,
                  bool sideslip) override;
  void OnMag(const MagSample& mag_B, bool axes_changed) override;
  /// Adds the records, merges the gate's update reports by time, recomputes the metrics from the
  /// data's full-rate truth and adds the integrity metrics.
  void Finish(RunRecord& record) override;

  const std::vector<IntegrityRecord>& records() const { return records_; }
  IntegrityMode mode() const { return mode_; }
  /// Times at which the monitor filter was (re-)seeded from the navigation filter.
  const std::vector<TimeNs>& seed_times() const { return seed_times_; }
  /// Times at which the navigation filter was restored from the monitor (restore_on_alarm).
  const std::vector<TimeNs>& restore_times() const { return restore_times_; }
  /// Times at which the monitor was found degraded (and re-seeded).
  const std::vector<TimeNs>& degraded_times() const { return degraded_times_; }
  MonitorHealth health() const { return health_; }
  /// The monitor filter (null before the first fix and in the other modes).
  const Estimator* monitor_filter() const { return vio_ ? &*vio_ : nullptr; }
  /// Air-data and magnetometer updates the monitor filter accepted and rejected
  /// (monitor_vio.air_data).
  struct AirDataCounts {
    long accepted = 0, rejected = 0;
  };
  const AirDataCounts& monitor_air_data() const { return air_data_counts_; }

 private:
  void Initialize();
  /// The monitor filter, when it runs and takes air data at t_ns (not before its own time).
  Estimator* AirDataMonitor(TimeNs t_ns);
  void Count(const UpdateReport& report);
  void Seed(const Estimator& nav, TimeNs t_ns);
  void TakeClone(TimeNs t_ns);
  std::optional<IncrementWindow> Window(TimeNs t_ns);
  Innovation AidedInnovation(const GpsFix& fix, const Estimator& nav) const;
  void RecordRejected(const GpsFix& fix, const Innovation& aided, const std::string& reason);
  void CheckJamming(const GpsFix& fix, IntegrityRecord& r);
  void RestoreIfDragged(Estimator& nav, IntegrityRecord& r);
  /// Marks the monitor degraded at t_ns, re-seeds it from `nav` (unless blind: a new seed would
  /// only restart its tracks) and resets the tests' verdicts.
  void Degrade(const Estimator& nav, TimeNs t_ns, const std::string& why, bool reseed = true);
  /// Starts a new, empty health window at start_ns (none: at the next tested fix).
  void ClearHealthWindow(std::optional<TimeNs> start_ns);
  /// Health bookkeeping of one tested fix (see integrity_options.h); may call Degrade.
  /// `monitor` is the monitor's innovation against the fix (ν = z - p̂^V, S = P^V_pp + R).
  /// `nav_nis` is the navigation filter's horizontal NIS of the fix before fusion.
  void UpdateHealth(const Estimator& nav, const IntegrityRecord& r, const Innovation& monitor,
                    std::optional<double> nav_nis, bool gps_trusted, bool nav_consistent);

  IntegrityRunOptions options_;
  IntegrityMode mode_;
  const Dataset& data_;
  bool initialized_ = false;
  std::optional<IntegrityMonitor> monitor_;
  std::optional<BaselineGate> baseline_;
  Eigen::MatrixXd E_;  ///< tested subspace (horizontal)

  std::optional<Estimator> vio_;       ///< the VIO-only monitor filter
  std::optional<MsckfUpdater> msckf_;  ///< its visual update
  std::optional<Camera> camera_;
  std::optional<TimeNs> clone_t_ns_;  ///< time of the T2 position clone (the last clone)
  std::optional<TimeNs> last_seed_ns_;
  std::optional<TimeNs> last_map_vio_ns_;  ///< last map fix the monitor filter accepted
  std::optional<TimeNs> last_map_nav_ns_;  ///< last map fix the navigation filter accepted
  /// λ(τ) of the monitor: τ since its seed or the last map fix it accepted, whichever is later
  /// (after a resume, since navigation's last absolute fix, less what navigation already has).
  double MonitorInflation(TimeNs t_ns) const;
  /// monitor_vio.pause_without_fixes_s: stops the monitor after that long without a valid fix.
  void PauseIfNoFixes(TimeNs t_ns);
  /// Re-seeds a paused monitor from the navigation filter at the fix at t_ns; returns the note
  /// for that fix's record.
  std::string Resume(const Estimator& nav, TimeNs t_ns);
  std::optional<TimeNs> paused_since_ns_;      ///< paused: the last valid fix before the pause
  std::optional<TimeNs> inflation_origin_ns_;  ///< τ = 0 of the monitor's λ (seed, or resume)
  double seed_inflation_ = 1.0;                ///< λ already in the seed's covariance
  bool passed_since_seed_ = true;
  std::vector<TimeNs> seed_times_;
  std::vector<TimeNs> restore_times_;
  std::deque<Innovation> fused_innovations_;  ///< navigation's last fused (restore evidence)

  std::optional<TimeNs> last_fused_ns_;
  double nav_inflation_ = 1.0;               ///< λ applied to the navigation filter in this gap
  std::optional<TimeNs> t3_settle_from_ns_;  ///< first fix, or first fused after a gap: T3 held
  int ramp_index_ = 0;                       ///< fixes fused since the ramp started
  std::optional<double> sigma_ref_m_;        ///< stated horizontal σ of recent trusted fixes
  bool jammed_ = false;

  MonitorHealth health_ = MonitorHealth::kUnproven;
  std::string health_note_;                                  ///< why the monitor is not healthy
  std::optional<TimeNs> health_start_ns_;                    ///< start of the current health window
  Eigen::Vector3d health_nu_sum_ = Eigen::Vector3d::Zero();  ///< Σ ν over the window's fixes
  Eigen::Matrix3d health_S_sum_ = Eigen::Matrix3d::Zero();   ///< Σ S over the same fixes
  int health_n_ = 0;                      ///< fixes in ν̄ (agreeing with navigation)
  int health_fixes_ = 0;                  ///< valid fixes in the window
  double health_nav_nis_sum_ = 0.0;       ///< Σ navigation NIS over the window's trusted fixes
  int health_nav_n_ = 0;                  ///< fixes in that sum
  std::optional<TimeNs> last_visual_ns_;  ///< last frame at which the monitor fused features
  long visual_fused_ = 0;                 ///< features + landmark observations fused so far
  int keyframes_at_visual_ = 0;           ///< monitor keyframes at the last fused update
  bool blind_ = false;                    ///< degraded for want of visual updates
  bool fused_itself_ = false;             ///< the last fix was fused here (FusedItself)
  std::optional<TimeNs> nav_consistent_since_ns_;  ///< rejected: start of the agreement streak
  std::optional<TimeNs> last_fix_ns_;              ///< last valid fix (time accounting)
  bool previous_t1_passed_ = false;                ///< the last valid fix passed the T1 gate
  /// Spoofing was declared by T2 or T3 while T1 passed its gate: until navigation vouches for
  /// GPS, the monitor's passes do not re-admit it.
  bool t1_blind_alarm_ = false;
  double monitor_degraded_s_ = 0.0;
  std::vector<TimeNs> degraded_times_;

  AirDataCounts air_data_counts_;

  std::vector<IntegrityRecord> records_;
  std::vector<UpdateReport> reports_;  ///< fused here or rejected, merged in Finish
};

}  // namespace vigil
