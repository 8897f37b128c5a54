// The streaming Navigator: the one way into the navigation filter for every caller (issue 11).
// Measurements are pushed in arrival order; the estimate comes out at IMU rate, with its marginal
// covariances and a status, through a sink. It knows nothing of ground truth, does no I/O, starts
// no thread and holds memory bounded by its delay window, not by the length of the flight.
//
// Delayed horizon (docs/architecture.md "Navigator"): the filter runs `delay_window_s` behind
// the newest IMU sample, from a reorder buffer ordered by time of validity, so that a measurement
// arriving up to that late is fused at its own time stamp. The output at the newest IMU sample is
// the filter state predicted forward through the buffered IMU samples (nominal state and core
// covariance), re-predicted after every update of the filter. Measurements older than the
// horizon, IMU stamps that do not increase, non-finite or absurd values are refused with a
// reason (sink OnRefusal; counted in stats()), never fused.
#pragma once

#include <cstdint>
#include <deque>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "vigil/core/enum_names.h"
#include "vigil/core/time.h"
#include "vigil/estimator/estimate.h"
#include "vigil/estimator/estimator.h"
#include "vigil/estimator/options.h"
#include "vigil/estimator/update.h"
#include "vigil/navigator/keyframes.h"
#include "vigil/navigator/mag_orientation.h"
#include "vigil/navigator/zupt_detector.h"
#include "vigil/sensors/camera.h"
#include "vigil/sensors/types.h"

namespace vigil {

/// How the Navigator starts (NavInitOptions::mode).
enum class NavInitMode { kAuto, kGps, kStatic };
constexpr std::array<EnumName<NavInitMode>, 3> EnumNames(NavInitMode) {
  return {
      {{NavInitMode::kAuto, "auto"}, {NavInitMode::kGps, "gps"}, {NavInitMode::kStatic, "static"}}};
}

class MsckfUpdater;
class PaperUpdater;
struct VisualStats;

/// What the navigator can say about its estimate.
enum class NavStatus {
  kInitialising,    ///< no estimate yet (waiting for GPS motion or a stationary period), or
                    ///< starting again in flight (gps_reinit_after_s)
  kGpsAided,        ///< a GPS fix was fused within navigator.gps_timeout_s
  kVisualInertial,  ///< no recent GPS, a visual update within navigator.visual_timeout_s
  kDeadReckoning,   ///< inertial only
  kDiverged,        ///< the filter is no longer trusted (cause in diverged_cause()); it fuses
                    ///< nothing, and starts again from GPS + IMU once the gate passes GPS
                    ///< (gps_reinit_after_s > 0), else it stays diverged
};
/// Stable lower-case name: "initialising", "gps_aided", "visual_inertial", "dead_reckoning",
/// "diverged".
const char* ToString(NavStatus status);

/// How the filter was initialised: not yet, from GPS + IMU in motion, by static alignment, or
/// from a state given by the caller (evaluation studies only: Navigator::SetInitialState).
enum class InitSource { kNone, kGps, kStatic, kTruth };
/// "none", "gps", "static", "truth".
const char* ToString(InitSource source);

enum class SensorKind { kImu, kGps, kCamera, kBaro, kAirspeed, kMag, kMap };
/// "imu", "gps", "camera", "baro", "airspeed", "mag", "map"
const char* ToString(SensorKind kind);

/// Why a measurement was refused (Refusal::cause); the reason text gives the details.
enum class RefusalCause {
  kInvalid,         ///< non-finite or physically out of range
  kOutOfOrder,      ///< an IMU time stamp that does not increase
  kTooLate,         ///< older than the delay window, or after the last IMU sample at the end
  kAhead,           ///< ahead of the IMU by more than the window
  kImuGap,          ///< an IMU gap too long to integrate (the navigator restarts)
  kNotInitialised,  ///< a frame before the filter has started
  kNoCalibration,   ///< camera frames without a camera calibration
};
constexpr std::array<EnumName<RefusalCause>, 7> EnumNames(RefusalCause) {
  return {{{RefusalCause::kInvalid, "invalid"},
           {RefusalCause::kOutOfOrder, "out_of_order"},
           {RefusalCause::kTooLate, "too_late"},
           {RefusalCause::kAhead, "ahead"},
           {RefusalCause::kImuGap, "imu_gap"},
           {RefusalCause::kNotInitialised, "not_initialised"},
           {RefusalCause::kNoCalibration, "no_calibration"}}};
}

/// A measurement the navigator did not fuse because the input itself was unusable or too late.
struct Refusal {
  TimeNs t_ns = 0;  ///< the measurement's own time stamp
  SensorKind sensor = SensorKind::kImu;
  RefusalCause cause = RefusalCause::kInvalid;
  std::string reason;
};

/// Initialisation from the sensors (docs/estimator.md "Initialisation").
struct NavInitOptions {
  /// auto: GPS + IMU once the ground speed allows a heading, else static alignment when the IMU
  /// is stationary; gps / static: only that one.
  NavInitMode mode = NavInitMode::kAuto;
  double gps_window_s = 4.0;  ///< fixes fitted for position, velocity, acceleration, s
  /// The GPS + IMU start aligns over the window's IMU (in_flight_alignment.h) instead of taking
  /// the tilt from the fit's constant acceleration when the course turned by at least
  /// alignment_min_turn_deg over the window (a turn); false: the fit alone.
  bool in_flight_alignment = true;
  double alignment_min_turn_deg = 15.0;
  /// Heading from the GPS course above this speed, m/s, and once the course is known to
  /// max_course_sigma_deg (σ_course = σ_v⊥ / |v_h| of the fit): a taxiing aircraft at 1–2 m/s
  /// with good GPS velocities qualifies, a hovering one does not.
  double min_ground_speed_mps = 0.5;
  double max_course_sigma_deg = 10.0;
  double heading_sigma_deg = 2.0;  ///< floor on the heading σ (sideslip)
  /// σ of the crosswind a flying aircraft may crab into at the start, m/s: its heading differs
  /// from the GPS course by atan(w / ground speed), unknown until the wind is (the estimator's
  /// airspeed.wind_sigma0_mps prior). Not added while the pitot says the vehicle is not flying.
  double crab_wind_sigma_mps = 8.0;
  double accel_average_s = 0.5;        ///< specific force averaged over this long for roll/pitch
  double static_s = 1.0;               ///< stationary period for static alignment, s
  double static_accel_tol_mps2 = 0.3;  ///< max |mean f| − |g| and max std of f while stationary
  double static_gyro_tol_rps = 0.02;   ///< max std of ω while stationary, rad/s
  double static_yaw_sigma_deg = 10.0;  ///< yaw σ after static alignment (the gauge without GPS)
  double static_velocity_sigma_mps = 0.02;  ///< velocity σ of a vehicle at rest, m/s
  /// Velocity σ when the IMU is not at rest but not accelerating (vibrating, hovering), m/s.
  double moving_velocity_sigma_mps = 0.5;
  /// In flight with GPS: the gyro bias from the mean rate over the GPS window minus the flight
  /// path's rotation, when the rate stayed constant within its noise (else the prior).
  bool gyro_bias_from_window = true;
  /// The rate is constant when its sample variance over the window stays below this quantile
  /// of the variance of pure gyro noise (χ² with n−1 dof, per axis).
  double gyro_constant_probability = 0.999;

  template <class V>
  void Visit(V& v) {
    v("mode", mode, "auto | gps | static: initialise from GPS + IMU, static alignment, or either");
    v("gps_window_s", gps_window_s, "GPS fixes fitted for p, v, a at initialisation, s");
    v("in_flight_alignment", in_flight_alignment,
      "align over the window's IMU in a turn; false: tilt from the fit's acceleration always");
    v("alignment_min_turn_deg", alignment_min_turn_deg,
      "course turn over the GPS window from which the alignment replaces the fit, deg");
    v("min_ground_speed_mps", min_ground_speed_mps, "heading from GPS course above this, m/s");
    v("max_course_sigma_deg", max_course_sigma_deg,
      "heading from GPS course once its σ (σ_v / speed) is below this, deg");
    v("heading_sigma_deg", heading_sigma_deg, "floor on the initial heading σ (sideslip), deg");
    v("crab_wind_sigma_mps", crab_wind_sigma_mps,
      "σ of the crosswind a flying aircraft crabs into at the start (heading ≠ course), m/s");
    v("accel_average_s", accel_average_s, "specific force averaged for roll/pitch, s");
    v("static_s", static_s, "stationary period for static alignment, s");
    v("static_accel_tol_mps2", static_accel_tol_mps2, "stationary: max |f|-g and std of f, m/s²");
    v("static_gyro_tol_rps", static_gyro_tol_rps, "stationary: max std of ω, rad/s");
    v("static_yaw_sigma_deg", static_yaw_sigma_deg, "yaw σ after static alignment, deg");
    v("static_velocity_sigma_mps", static_velocity_sigma_mps, "velocity σ at rest, m/s");
    v("moving_velocity_sigma_mps", moving_velocity_sigma_mps,
      "velocity σ of a static start that vibrates or hovers, m/s");
    v("gyro_bias_from_window", gyro_bias_from_window,
      "in flight: gyro bias = mean rate over the GPS window - flight-path rotation");
    v("gyro_constant_probability", gyro_constant_probability,
      "rate constant over the window: sample variance below this χ² quantile of gyro noise");
  }
  void Validate(const std::string& where) const;
};

/// Divergence detection (docs/estimator.md "Divergence").
struct DivergenceOptions {
  double window_s = 5.0;     ///< innovations judged over this long, s
  int min_innovations = 5;   ///< at least this many in the window
  double nis_ratio = 100.0;  ///< diverged when all are rejected and mean NIS/dof exceeds this
  double max_position_sigma_m = 1e6;  ///< a position σ above this is not a navigation solution

  template <class V>
  void Visit(V& v) {
    v("window_s", window_s, "innovations judged over this long, s");
    v("min_innovations", min_innovations, "at least this many innovations in the window");
    v("nis_ratio", nis_ratio, "diverged: all rejected and mean NIS/dof above this");
    v("max_position_sigma_m", max_position_sigma_m, "diverged: position σ above this, m");
  }
  void Validate(const std::string& where) const;
};

struct NavigatorOptions {
  double delay_window_s = 0.3;    ///< fusion horizon behind the newest IMU sample, s
  double max_imu_gap_s = 0.5;     ///< longer IMU gaps are refused and the navigator restarts, s
  double imu_max_step_s = 0.02;   ///< shorter gaps are integrated in steps of at most this, s
  double max_gyro_rps = 35.0;     ///< |ω| above this is refused as absurd, rad/s
  double max_accel_mps2 = 200.0;  ///< |f| above this is refused as absurd, m/s²
  double gps_timeout_s = 3.0;     ///< status gps_aided while a fix was fused this recently, s
  double visual_timeout_s = 2.0;  ///< status visual_inertial while a visual update is this recent
  /// A filter whose own χ² gate refuses every fix the integrity layer passes for this long is
  /// what is wrong, not the GPS: it starts again from GPS + IMU over the last init.gps_window_s
  /// (docs/estimator.md "Re-initialisation"), s; 0: never.
  double gps_reinit_after_s = 5.0;
  int gps_reinit_min_fixes = 5;  ///< ... and over at least this many refused fixes
  /// No second re-initialisation this soon after one; a filter that diverges this soon after
  /// one stays diverged (the sensors are at fault, not the start), s.
  double gps_reinit_min_interval_s = 20.0;
  /// A baro, airspeed or magnetometer reading that repeats exactly for longer than this is a
  /// stuck or frozen sensor: refused until it changes, s.
  double air_data_stuck_s = 3.0;
  /// The magnetometer's earth-field state enters (and the magnetometer is fused) only once the
  /// attitude σ is below this on every axis, deg: the field is learnt through the attitude, and
  /// one learnt from a start's crab-sized heading error keeps it (docs/estimator.md) ...
  double mag_start_max_attitude_sigma_deg = 5.0;
  /// ... or, mag_start_wait_s after the filter started, once roll and pitch are: without the
  /// camera a straight leg's heading σ stays above it, and the magnetometer is then the only
  /// heading there is, s.
  double mag_start_wait_s = 10.0;
  /// The output at a new IMU sample is handed out before the measurements reaching the horizon
  /// with it are fused: it then carries the fusion up to the previous sample (one IMU period
  /// older), and a consumer waiting for it (an autopilot, vigil live) does not wait for a camera
  /// update. false: after, as a batch run wants it.
  bool output_first = false;
  NavInitOptions init;
  DivergenceOptions divergence;
  ZuptOptions zupt;
  MagOrientationOptions mag_orientation;

  template <class V>
  void Visit(V& v) {
    v("delay_window_s", delay_window_s, "late measurements fused up to this late, s");
    v("max_imu_gap_s", max_imu_gap_s, "IMU gap above this is refused (restart), s");
    v("imu_max_step_s", imu_max_step_s, "IMU gaps integrated in steps of at most this, s");
    v("max_gyro_rps", max_gyro_rps, "angular rate above this is refused, rad/s");
    v("max_accel_mps2", max_accel_mps2, "specific force above this is refused, m/s²");
    v("gps_timeout_s", gps_timeout_s,
      "status gps_aided while the last fused fix is this recent, s");
    v("visual_timeout_s", visual_timeout_s,
      "status visual_inertial while a visual update is this recent, s");
    v("gps_reinit_after_s", gps_reinit_after_s,
      "start again from GPS + IMU when the filter's gate refuses every passed fix this long, s; 0 "
      "= never");
    v("gps_reinit_min_fixes", gps_reinit_min_fixes, "... and at least this many refused fixes");
    v("gps_reinit_min_interval_s", gps_reinit_min_interval_s,
      "no re-initialisation this soon after one; diverging this soon after one is final, s");
    v("air_data_stuck_s", air_data_stuck_s,
      "baro / airspeed / mag reading unchanged this long: refused as a stuck sensor, s");
    v("mag_start_max_attitude_sigma_deg", mag_start_max_attitude_sigma_deg,
      "the magnetometer's field enters once the attitude σ is below this on every axis, deg");
    v("mag_start_wait_s", mag_start_wait_s,
      "... or this long after the filter started, with roll and pitch below it, s");
    v("output_first", output_first,
      "hand out the output at each IMU sample before fusing at the horizon (lower latency; "
      "vigil live sets it)");
    v("init", init, "initialisation from the sensors");
    v("divergence", divergence, "divergence detection");
    v("zupt", zupt, "zero-velocity update of a vehicle at rest");
    v("mag_orientation", mag_orientation, "the magnetometer's axes found in flight");
  }
  void Validate(const std::string& where) const;
};

/// The navigation output at one IMU sample.
struct NavOutput {
  EstimateSample estimate;  ///< predicted to the newest IMU sample
  NavStatus status = NavStatus::kInitialising;
  TimeNs filter_t_ns = 0;  ///< time of the filter state behind it (the delayed horizon)
  /// The newest keyframe of the chain (SetKeyframeSink) as the filter estimates it now: the
  /// node frame a back end relates the output to (navigator/keyframes.h).
  std::optional<KeyframePose> keyframe;
};

/// Receives the navigator's outputs, synchronously, from inside Push/Flush. Constant memory:
/// the navigator keeps none of what it hands out.
class NavigatorSink {
 public:
  virtual ~NavigatorSink() = default;
  /// Once per IMU sample once initialised (and once more per sample re-emitted by Flush).
  virtual void OnEstimate(const NavOutput& out) { (void)out; }
  /// Every update the filter attempted (accepted or gated), at its measurement time.
  virtual void OnUpdate(const UpdateReport& report) { (void)report; }
  virtual void OnRefusal(const Refusal& refusal) { (void)refusal; }
  /// Status changes (at filter time); `cause` is set for kDiverged and for the kInitialising of
  /// an in-flight re-initialisation.
  virtual void OnStatus(NavStatus status, TimeNs t_ns, const std::string& cause) {
    (void)status, (void)t_ns, (void)cause;
  }
};

/// Decides, fix by fix, whether the filter may fuse GPS. It sees every sample in time-of-validity
/// order at the filter horizon, before the filter does (pipeline/run.h GpsGatekeeper extends it).
class GpsGate {
 public:
  virtual ~GpsGate() = default;
  virtual void OnImu(const ImuSample& imu) { (void)imu; }
  virtual void OnFrame(const CameraFrame& frame) { (void)frame; }
  /// Called for each fix with the filter propagated to the fix time; returns whether to fuse.
  virtual bool ShouldFuse(const GpsFix& fix, Estimator& nav) = 0;
  /// The last ShouldFuse returned false because the gate fused the fix into `nav` itself (e.g.
  /// with an inflated covariance after a gap) and the filter accepted it: a fix fused all the
  /// same, for whatever else takes the fixes the filter fused (a back end).
  virtual bool FusedItself() const { return false; }
  /// The navigator has started a new filter `nav` in flight (re-initialisation from GPS + IMU,
  /// Navigator::gps_reinit_after_s): whatever the gate derived from the old one is void.
  virtual void OnReinitialise(const Estimator& nav) { (void)nav; }
  /// A map fix the navigation filter has just processed, with its verdict: a third source,
  /// independent of GPS, that the gate may fuse into filters of its own (issue 13).
  virtual void OnMapFix(const MapFix& fix, const UpdateReport& navigation) {
    (void)fix, (void)navigation;
  }
  /// Air data and magnetometer samples the navigation filter has just been given, after the
  /// navigator's checks (stuck, out of range, decimation): GPS-independent references of height,
  /// air-relative velocity and heading the gate may fuse into filters of its own (issue 12).
  /// `pressure_altitude_m` is the last baro sample the navigation filter accepted (the air
  /// density of the true airspeed). The magnetometer is in the body axes the navigator decided;
  /// `axes_changed` says they have just changed, voiding what was learnt of the field.
  /// `sideslip`: navigation fused the zero-sideslip pseudo-measurement at this sample.
  virtual void OnBaro(const BaroSample& baro) { (void)baro; }
  virtual void OnAirspeed(const AirspeedSample& airspeed, double pressure_altitude_m,
                          bool sideslip) {
    (void)airspeed, (void)pressure_altitude_m, (void)sideslip;
  }
  virtual void OnMag(const MagSample& mag_B, bool axes_changed) { (void)mag_B, (void)axes_changed; }
};

/// Counters of what the navigator received and did.
struct NavigatorStats {
  std::int64_t imu_pushed = 0, gps_pushed = 0, frames_pushed = 0;
  std::int64_t imu_refused = 0, gps_refused = 0, frames_refused = 0;
  std::int64_t late_fused = 0;        ///< measurements older than the newest IMU sample, fused
  std::int64_t imu_gaps_bridged = 0;  ///< gaps integrated in bounded steps
  std::int64_t restarts = 0;          ///< IMU gaps too long: initialised again
  /// In-flight re-initialisations from GPS + IMU: the filter refused the GPS the integrity layer
  /// passed for gps_reinit_after_s.
  std::int64_t gps_reinits = 0;
  std::int64_t camera_frames = 0;  ///< frames the visual update processed
  std::int64_t zupt_updates = 0;   ///< zero-velocity updates fused
  /// Air data and magnetometer (issue 12): what each sensor's samples became besides the updates
  /// the filter reported (accepted or rejected, with reasons, through the sink).
  struct AirSensor {
    std::int64_t pushed = 0;
    std::int64_t refused = 0;       ///< non-finite, absurd, stuck, late: Refusal with a reason
    std::int64_t decimated = 0;     ///< not fused: within 1/max_rate_hz of the last fused one
    std::int64_t before_start = 0;  ///< not fused: before the filter started, or while diverged
    std::int64_t below_range = 0;   ///< airspeed below the pitot's range with the aircraft slow
    /// magnetometer: not fused, its axes not stated and not yet found (navigator.mag_orientation)
    std::int64_t awaiting_orientation = 0;
    /// magnetometer: not fused, the attitude not yet known to mag_start_max_attitude_sigma_deg
    std::int64_t awaiting_attitude = 0;
  };
  AirSensor baro, airspeed, mag;
  /// The magnetometer's axes in use, relative to the data's (navigator.mag_orientation): "x,y,z"
  /// unless the flight showed others; and when that was decided (-1: not decided).
  std::string mag_axes = "x,y,z";
  TimeNs mag_axes_decided_ns = -1;
  /// Map-matched fixes (Push(const MapFix&)): pushed, refused as input (late, invalid), and not
  /// fused because the filter had not started, was diverged or estimator.map is off.
  std::int64_t map_pushed = 0, map_refused = 0, map_not_fused = 0;
};

class Navigator {
 public:
  /// `camera` is the calibration of the frames (none: frames are refused); `sink` and `gate`
  /// may be null and must outlive the navigator. estimator.g_N is the world's gravity.
  Navigator(const NavigatorOptions& options, const EstimatorOptions& estimator,
            const ImuNoise& imu_noise, const std::optional<CameraOptions>& camera,
            double pixel_sigma_px, NavigatorSink* sink = nullptr, GpsGate* gate = nullptr);
  ~Navigator();
  Navigator(const Navigator&) = delete;
  Navigator& operator=(const Navigator&) = delete;

  /// Starts from a state given by the caller, with P0 from estimator.initial (init_source truth:
  /// for evaluation studies; never the default). Call before the first Push; the filter starts
  /// at the first IMU sample at or after x0.t_ns.
  void SetInitialState(const NominalState& x0);
  /// The caller knows that GPS fixes will come (a log or a receiver that has them): under
  /// init.mode auto the navigator then waits for the GPS + IMU start instead of aligning
  /// statically with a guessed heading before the first fix. Call before the first Push.
  void ExpectGps() { gps_expected_ = true; }

  void Push(const ImuSample& imu);
  /// A fix in the local frame N. Geodetic fixes are converted by the caller (geo: local NED
  /// anchored at the first fix) before this push; a Push(const GeodeticFix&) belongs here.
  void Push(const GpsFix& fix);
  void Push(const CameraFrame& frame);
  /// Air data and magnetometer (estimator.baro, .airspeed, .mag): fused at most at each sensor's
  /// max_rate_hz once the filter runs; a sample repeating the same value for longer than
  /// air_data_stuck_s is refused as a stuck sensor, an airspeed below the pitot's range while the
  /// filter flies faster than it as a blocked (iced) pitot.
  void Push(const BaroSample& baro);
  void Push(const AirspeedSample& airspeed);
  void Push(const MagSample& mag);
  /// A map-matched position fix (estimator/map_update.h), fused at its own time with the χ² gate
  /// of estimator.map; an accepted one counts as a visual update for the status.
  void Push(const MapFix& fix);
  /// End of data: fuses everything buffered (the horizon moves to the newest IMU sample) and
  /// emits the final output at the newest IMU sample.
  void Flush();

  NavStatus status() const { return status_; }
  InitSource init_source() const { return init_source_; }
  /// Why the status became diverged ("" otherwise), and when (filter time; -1 if not).
  const std::string& diverged_cause() const { return diverged_cause_; }
  TimeNs diverged_at_ns() const { return diverged_at_ns_; }
  /// Time of the first filter state (-1 before initialisation).
  TimeNs start_ns() const { return start_ns_; }
  const NavigatorStats& stats() const { return stats_; }
  /// The visual update's counters (null without a camera or visual.mode none).
  const VisualStats* visual_stats() const;
  /// The filter at the delayed horizon (null before initialisation).
  const Estimator* estimator() const { return est_.get(); }
  /// Whether the magnetometer's axes are stated (StreamInfo::mag_axes_stated; default true).
  /// When not, and navigator.mag_orientation is on, the magnetometer is not fused until the
  /// flight has shown its axes: an uncalibrated compass is not used, as on an autopilot.
  void SetMagAxesStated(bool stated) { mag_axes_stated_ = stated; }
  /// Emits the keyframe chain (navigator/keyframes.h) to `sink`: every `every`-th MSCKF pose
  /// clone (1 <= every < estimator.max_clones), the links between them and the GPS fixes fused,
  /// tied to them; the outputs then carry their keyframe (NavOutput::keyframe). Only with the
  /// MSCKF visual update (the keyframes are its clones). Call before the first Push; throws
  /// InputError for an `every` out of range.
  void SetKeyframeSink(KeyframeSink* sink, int every);
  const NavigatorOptions& options() const { return options_; }

 private:
  struct Item;  // one buffered measurement
  void Enqueue(Item item);
  void Refuse(TimeNs t_ns, SensorKind sensor, RefusalCause cause, const std::string& reason);
  /// Processes buffered measurements with time <= t_ns in time order at the horizon.
  void AdvanceHorizon(TimeNs t_ns);
  void ProcessImu(const ImuSample& imu);
  void ProcessGps(const GpsFix& fix);
  void ProcessFrame(const CameraFrame& frame);
  void ProcessBaro(const BaroSample& baro);
  void ProcessAirspeed(const AirspeedSample& airspeed);
  void ProcessMag(const MagSample& mag);
  void ProcessMapFix(const MapFix& fix);
  /// Common gate of the air-data pushes: time window; false after a refusal.
  bool AcceptAirSample(TimeNs t_ns, SensorKind sensor, NavigatorStats::AirSensor& counters);
  /// Whether a sensor's reading has repeated exactly for longer than air_data_stuck_s (stuck or
  /// frozen): remembers it.
  struct StuckWatch {
    Eigen::Vector3d value = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
    TimeNs since_ns = -1;
  };
  bool Stuck(StuckWatch& w, const Eigen::Vector3d& value, TimeNs t_ns) const;
  /// Reports an air-data update; marks the output stale when accepted.
  void ReportAir(const UpdateReport& report);
  void TryInitialise();
  /// Keeps the recent IMU samples the GPS + IMU start needs (bounded by the init windows).
  void KeepForInitialisation(const ImuSample& imu);
  /// Starts at the first sample from the look-ahead of the delay window (no GPS in sight).
  bool StartFromLookAhead(const ImuSample& first);
  void StartStatic(const ImuSample& at, const Eigen::Vector3d& f_B, const Eigen::Vector3d& w_B,
                   const Eigen::Vector3d& f_std, double span_s, int n, bool at_rest);
  /// P0 of an alignment R_BN f = u (docs/estimator.md "Initialisation").
  Matrix15d InitialCovariance(const Eigen::Vector3d& f_B, const Eigen::Matrix3d& R_BN,
                              const Eigen::Matrix3d& S_u, double sigma_f, double sigma_yaw,
                              const Eigen::Matrix3d& P_p, const Eigen::Matrix3d& P_v_N,
                              const Eigen::Matrix3d& P_bw) const;
  /// In flight: the gyro bias as the mean rate over the GPS window minus the rotation of the
  /// flight path, v × a / |v|² (docs/estimator.md "Initialisation"). Leaves the prior when the
  /// rate varied over the window by more than the gyro noise explains.
  /// σ of "body x along the GPS course" at the start: the floor, and the crab while flying.
  double StartHeadingSigmaRad(double ground_speed_mps) const;
  void GyroBiasInFlight(const Eigen::Vector3d& v_N, const Eigen::Vector3d& a_N,
                        const Eigen::Matrix3d& P_a, const Eigen::Matrix3d& R_BN,
                        Eigen::Vector3d* beta_w, Eigen::Matrix3d* P_bw) const;
  void StartFilter(const NominalState& x0, const Eigen::Matrix<double, 15, 15>* P0,
                   InitSource source);
  void Report(const UpdateReport& report);
  void CheckHealth();
  void SetStatus(NavStatus status, const std::string& cause = "");
  void UpdateStatus();
  /// Re-predicts the output from the filter state through the buffered IMU samples.
  void RepredictOutput();
  void StepOutput(const ImuSample& imu);
  void EmitOutput();
  void Restart(const std::string& reason);
  /// Counts the fixes the filter's gate refused in a row (of those the gate passed) and starts
  /// again from GPS + IMU once they span gps_reinit_after_s.
  /// Keeps `fix` in the GPS window the GPS + IMU start is fitted to (init.gps_window_s).
  void KeepFixForInitialisation(const GpsFix& fix);
  /// Bookkeeping after a re-initialisation started a new filter; tells the gate.
  void Reinitialised();
  /// Diverged: starts again from GPS + IMU on the fixes the gate passes (gps_reinit_after_s > 0).
  void RecoverFromDivergence(const GpsFix& fix);
  void CheckGpsRefusals(const GpsFix& fix, bool fused, bool accepted, bool refused, bool jumped);
  /// Whether the GPS track jumped at `fix`: its speed changed from the previous fix interval by
  /// more than the accelerometer allows (at estimator.gps.gate_probability). Remembers `fix`.
  bool GpsJumped(const GpsFix& fix);
  /// The zero-velocity update at filter time t_ns, when the detector says the vehicle is at rest
  /// (docs/estimator.md "Zero-velocity update").
  void MaybeZupt(TimeNs t_ns);

  NavigatorOptions options_;
  EstimatorOptions est_options_;
  ImuNoise imu_noise_;
  std::optional<CameraOptions> camera_;
  double pixel_sigma_px_;
  NavigatorSink* sink_;
  GpsGate* gate_;

  std::unique_ptr<Estimator> est_;
  std::unique_ptr<MsckfUpdater> msckf_;
  std::unique_ptr<KeyframeChain> keyframes_;  ///< SetKeyframeSink
  std::unique_ptr<PaperUpdater> paper_;
  std::unique_ptr<ZuptDetector> zupt_;
  TimeNs zupt_armed_start_ns_ = -1;  ///< the start the zero-velocity state below belongs to
  TimeNs zupt_last_ns_ = -1;
  bool zupt_moved_ = false;  ///< static_start: motion seen since the start
  std::optional<NominalState> given_x0_;

  // Reorder buffer, ordered by (time of validity, IMU < GPS < camera, arrival).
  std::deque<std::unique_ptr<Item>> buffer_;
  std::uint64_t arrivals_ = 0;
  std::optional<ImuSample> newest_imu_;  ///< last accepted IMU sample (arrival side)
  TimeNs horizon_ns_ = -1;               ///< everything up to here has been processed
  std::deque<ImuSample> pending_imu_;    ///< IMU samples after the horizon (for the output)

  // Initialisation buffers (bounded by the init windows).
  std::deque<ImuSample> init_imu_;
  std::deque<GpsFix> init_gps_;
  /// A static start under init.mode auto: its heading is a guess until GPS motion gives one.
  bool heading_from_gps_pending_ = false;
  bool gps_expected_ = false;  ///< ExpectGps()

  // Output predictor: the filter state carried forward to the newest IMU sample.
  NominalState x_out_;
  Eigen::Matrix<double, 15, 15> P_out_;
  std::optional<ImuSample> out_last_imu_;
  bool out_stale_ = true;

  // Divergence: recent innovations (time, NIS/dof, accepted).
  struct Innovation {
    TimeNs t_ns;
    double nis_per_dof;
    bool accepted;
  };
  std::deque<Innovation> innovations_;
  int health_counter_ = 0;

  NavStatus status_ = NavStatus::kInitialising;
  InitSource init_source_ = InitSource::kNone;
  std::string diverged_cause_;
  TimeNs diverged_at_ns_ = -1;
  TimeNs start_ns_ = -1;
  TimeNs last_gps_fused_ns_ = -1;
  TimeNs last_visual_fused_ns_ = -1;
  TimeNs gps_refused_since_ns_ = -1;  ///< first of the fixes the filter refused in a row
  int gps_refused_run_ = 0;           ///< how many
  std::string reinit_cause_;          ///< set while a re-initialisation is being attempted
  bool gps_run_jumped_ = false;       ///< the fixes jumped during the current refusal run
  std::deque<GpsFix> passed_fixes_;   ///< the last three fixes passed to the filter (GpsJumped)
  TimeNs last_reinit_ns_ = -1;        ///< start of the last re-initialised filter
  NavigatorStats stats_;
  // Air data: last fused times (rate), the last accepted pressure altitude (air density), stuck
  // watches.
  TimeNs baro_fused_ns_ = -1, airspeed_fused_ns_ = -1, mag_fused_ns_ = -1;
  TimeNs sideslip_fused_ns_ = -1;
  AirspeedSample last_pitot_{-1, 0.0};  ///< the latest pitot sample (StartHeadingSigmaRad)
  bool mag_axes_changed_ = false;       ///< not yet told to the gate (GpsGate::OnMag)
  double pressure_altitude_m_ = std::numeric_limits<double>::quiet_NaN();
  StuckWatch baro_stuck_, airspeed_stuck_, mag_stuck_;
  // navigator.mag_orientation: pairs while undecided, and the rotation applied to the samples.
  std::optional<MagOrientationFit> mag_fit_;
  Eigen::Matrix3d mag_R_ = Eigen::Matrix3d::Identity();
  TimeNs mag_pair_ns_ = -1;
  bool mag_axes_stated_ = true;
};

}  // namespace vigil
