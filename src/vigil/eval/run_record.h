// What one run leaves behind, in memory: truth, estimate with its covariance, every update
// report, the metrics. io/run_io.h writes and reads it as the files of a run folder; the metrics
// and the report are computed from it.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <limits>
#include <string>
#include <vector>

#include "vigil/core/time.h"
#include "vigil/estimator/estimate.h"
#include "vigil/estimator/update.h"
#include "vigil/eval/outage_metrics.h"
#include "vigil/integrity/monitor.h"
#include "vigil/sensors/types.h"

namespace vigil {

/// The headline figures of a run (scenarios.md §3). NaN where a figure does not apply (e.g.
/// drift from GPS loss in a flight that never loses GPS); written as null in JSON.
struct Metrics {
  double flight_s = 0.0;
  double distance_m = 0.0;               ///< horizontal path length of the truth
  double gps_loss_t_s = 0.0;             ///< NaN when GPS is never lost
  double drift_pct_final = 0.0;          ///< 100 e2d(T) / d(T)
  double drift_pct_from_gps_loss = 0.0;  ///< 100 e2d(T) / (d(T) - d(t_loss))
  double e2d_final_m = 0.0;
  double e2d_max_m = 0.0;
  double e3d_final_m = 0.0;
  double ate_m = 0.0;          ///< position RMSE, no alignment
  double rpe_100m_m = 0.0;     ///< mean horizontal error growth per 100 m of path
  double nees_pos_mean = 0.0;  ///< time average of the 3-dof position NEES
  double nees_att_mean = 0.0;  ///< time average of the 3-dof attitude NEES
  double nis_gps_mean = 0.0;   ///< mean NIS of the GPS position updates (dof 3)
  int gps_fixes_accepted = 0;
  int gps_fixes_rejected = 0;
  double wall_s = 0.0;
  double realtime_factor = 0.0;               ///< flight_s / wall_s
  double nees_pos_mean_after_gps_loss = 0.0;  ///< NEES means over t > gps_loss_t_s (NaN if none)
  double nees_att_mean_after_gps_loss = 0.0;
  /// RMS of the horizontal error over t > gps_loss_t_s, m (NaN if GPS is never lost).
  double e2d_rms_after_gps_loss_m = std::numeric_limits<double>::quiet_NaN();
  int camera_frames = 0;       ///< frames the visual update processed
  double frame_ms_mean = 0.0;  ///< visual update wall time per frame (NaN without camera)
  double frame_ms_p99 = 0.0;
  double triangulation_ms_per_frame = 0.0;  ///< LOST + Jacobians + projection, mean per frame
  double update_ms_per_frame = 0.0;         ///< stacked EKF update, mean per frame
  int visual_features_used = 0;
  int visual_features_rejected_triangulation = 0;  ///< LOST refused the feature (any status)
  int visual_features_rejected_gate = 0;           ///< the per-feature χ² gate refused it
  int visual_slam_initialized = 0;                 ///< tracks that became state landmarks (MSCKF)
  int visual_slam_updates = 0;                     ///< landmark observations fused
  int visual_slam_rejected_gate = 0;               ///< landmark observations refused by their gate
  int visual_slam_rejected_init = 0;  ///< tracks not kept: behind the camera or too vague
  /// Features given the ground row (estimator.visual.ground), gated out, or not given one
  /// because the learnt relief was too rough.
  int visual_ground_rows = 0, visual_ground_rows_rejected = 0, visual_ground_rows_rough = 0;
  // GPS integrity (pipeline/integrity_gate.h ComputeIntegrityMetrics), from the attack labels.
  int gps_attack_detected = 0;  ///< 1: an alarm was raised at an attacked fix
  double gps_detect_delay_s = std::numeric_limits<double>::quiet_NaN();  ///< first alarm - start
  double e2d_max_during_attack_m = std::numeric_limits<double>::quiet_NaN();  ///< output error, m
  int gps_false_alarms = 0;         ///< alarms at fixes outside any attack
  double monitor_degraded_s = 0.0;  ///< time the integrity monitor spent unhealthy, s
  double gps_refused_s = 0.0;       ///< time GPS (genuine or spoofed) was not fused, s
  int integrity_restores = 0;       ///< navigation restored from the monitor
  int gps_readmissions = 0;         ///< GPS re-admitted after a declaration
  // Navigator (navigator/navigator.h): how the run started and ended.
  std::string init_source = "none";     ///< gps | static | truth (none: never initialised)
  std::string eval_alignment = "none";  ///< none | posyaw (estimate in its own gauge, eval/align.h)
  std::string status_final = "ok";      ///< ok | diverged | initialising (never initialised)
  double diverged_at_s = std::numeric_limits<double>::quiet_NaN();  ///< from the run's start
  std::string diverged_cause;                                       ///< empty unless diverged
  int nav_reinits = 0;     ///< in-flight re-initialisations from GPS + IMU
  int gps_fixes_late = 0;  ///< fixes fused that arrived after newer IMU samples
  int imu_refused = 0;     ///< IMU samples refused (non-finite, absurd, not increasing)
  int zupt_updates = 0;    ///< zero-velocity updates fused (navigator.zupt)
  // Air data and magnetometer (issue 12): measurement updates fused (accepted, an innovation of
  // dof > 0) and not fused (gated, refused with a reason).
  int baro_updates_accepted = 0, baro_updates_rejected = 0;
  int airspeed_updates_accepted = 0, airspeed_updates_rejected = 0;
  int mag_updates_accepted = 0, mag_updates_rejected = 0;
  int sideslip_updates_accepted = 0, sideslip_updates_rejected = 0;
  // Map-matched fixes (issue 13): fused, not fused (gated, refused), and the mean NIS (dof 2) of
  // those fused (NaN when none).
  int map_fixes_accepted = 0, map_fixes_rejected = 0;
  double map_nis_mean = std::numeric_limits<double>::quiet_NaN();
  // The global back end (issue 14, backend/backend.h): RMS of the 3-D position error of the
  // written trajectory (the back end's when on) and of the filter's live output, over the run
  // and over its GPS outages (gaps between fused fixes longer than backend.outage_min_s; NaN
  // without one, or without a truth).
  std::string backend = "off";  ///< "pose_graph", or "off" with the reason
  double backend_ate_m = std::numeric_limits<double>::quiet_NaN();
  double filter_ate_m = std::numeric_limits<double>::quiet_NaN();
  double backend_ate_outage_m = std::numeric_limits<double>::quiet_NaN();
  double filter_ate_outage_m = std::numeric_limits<double>::quiet_NaN();
  /// Largest jump of the live output (LiveOutput) and of the filter's own output: the position
  /// change between two outputs beyond what the velocity explains, m (NaN: back end off).
  double live_step_max_m = std::numeric_limits<double>::quiet_NaN();
  double filter_step_max_m = std::numeric_limits<double>::quiet_NaN();
  int backend_resets = 0;      ///< corrections of the live output above backend.reset_threshold_m
  int backend_keyframes = 0;   ///< keyframes that entered the pose graph
  int backend_fixes = 0;       ///< fixes in the pose graph
  int backend_window_max = 0;  ///< most keyframes held at once
  /// Links whose IMU samples did not cover them (the nodes then have no IMU factor between
  /// them, only the filter's relative pose): 0 unless the IMU stream broke.
  int backend_imu_links_missing = 0;
  double backend_solve_ms_mean = std::numeric_limits<double>::quiet_NaN();  ///< per solve
  double backend_solve_ms_p99 = std::numeric_limits<double>::quiet_NaN();
  /// All the graph's work (links, fixes, solves, marginalisation) per keyframe, ms.
  double backend_ms_per_keyframe = std::numeric_limits<double>::quiet_NaN();
};

/// Counts u into the per-sensor air-data counters of m (baro, airspeed, mag) and the map-fix
/// counters (map_fixes_*, map_nis_mean as a running mean).
void CountAirDataUpdate(const UpdateReport& u, Metrics& m);

/// Per-sample errors for plots, at the estimate's timestamps.
struct ErrorSample {
  TimeNs t_ns = 0;
  double d_m = 0.0;  ///< horizontal distance flown since the start
  double e2d_m = 0.0;
  double drift_pct = 0.0;                                 ///< NaN while d = 0
  Eigen::Vector3d err_p_N = Eigen::Vector3d::Zero();      ///< estimate - truth, m
  Eigen::Vector3d err_v_N = Eigen::Vector3d::Zero();      ///< m/s
  Eigen::Vector3d err_theta_B = Eigen::Vector3d::Zero();  ///< δθ with R_true = Exp(δθ) R̂, rad
  Eigen::Vector3d sigma_p_N = Eigen::Vector3d::Zero();
  Eigen::Vector3d sigma_v_N = Eigen::Vector3d::Zero();
  Eigen::Vector3d sigma_theta_B = Eigen::Vector3d::Zero();
  double nees_pos = 0.0;
  double nees_att = 0.0;
};

/// The final estimate of one auxiliary state of the filter (estimator/state.h AuxKind: the
/// sensors' calibration and the environment), with its marginal σ per component, in the
/// state's own units and frame (the wind in N; the magnetometer's in its sensor units).
struct AuxEstimate {
  std::string name;  ///< AuxKind's name: baro_offset, baro_scale, wind, gust, mag_field, ...
  std::vector<double> value, sigma;
};

struct RunRecord {
  std::string label;  ///< e.g. the scenario and mode, shown in reports
  std::string scenario;
  std::uint64_t seed = 0;
  std::string resolved_config_yaml;  ///< the full configuration, as written
  Eigen::Vector3d g_N =
      Eigen::Vector3d(0.0, 0.0, 9.81);  ///< gravity in N (sets "horizontal"), m/s²
  std::vector<TruthSample> truth;
  std::vector<EstimateSample> estimate;
  /// The back end's written trajectory (trajectory.tum) when the run had one (pipeline/
  /// smoother.h); empty: the estimate is the written trajectory.
  std::vector<PoseSample> written;
  std::vector<UpdateReport> updates;
  std::vector<ErrorSample> errors;
  std::vector<IntegrityRecord> integrity;  ///< one per GPS fix the integrity gate saw
  Metrics metrics;
  /// GPS outages asked for with run.gps_outages (eval/outage_metrics.h); empty without.
  OutageMetrics outage;
  /// Against the dataset's recorded onboard solution, GPS-aided samples only (samples = 0: none).
  OnboardComparison onboard;
  /// Geodetic origin of N, when N is a local NED frame with one (geodetic output is possible).
  std::optional<GeodeticPoint> geo_origin;
  int imu_repeats_dropped = 0;         ///< repeated IMU samples the dataset reader dropped
  std::vector<AuxEstimate> aux_final;  ///< the filter's auxiliary states at the end of the run
  /// The magnetometer's axes the run used, relative to the data's (navigator.mag_orientation),
  /// and when the flight decided them (NaN: not decided, e.g. no turn with GPS); empty without
  /// a magnetometer.
  std::string mag_axes;
  double mag_axes_decided_s = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::string> warnings;  ///< the data's warnings (Dataset::warnings), written as-is
};

}  // namespace vigil
