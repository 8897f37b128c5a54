#include "vigil/navigator/navigator.h"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <utility>

#include "vigil/core/chi2.h"
#include "vigil/core/error.h"
#include "vigil/core/so3.h"
#include "vigil/core/units.h"
#include "vigil/core/validate.h"
#include "vigil/estimator/air_data.h"
#include "vigil/estimator/map_update.h"
#include "vigil/estimator/msckf.h"
#include "vigil/estimator/paper_update.h"
#include "vigil/estimator/propagation.h"
#include "vigil/estimator/zupt.h"
#include "vigil/navigator/in_flight_alignment.h"

namespace vigil {

using Eigen::Matrix3d;
using Eigen::Vector3d;
using I = ErrorIndex;

const char* ToString(NavStatus status) {
  switch (status) {
    case NavStatus::kInitialising:
      return "initialising";
    case NavStatus::kGpsAided:
      return "gps_aided";
    case NavStatus::kVisualInertial:
      return "visual_inertial";
    case NavStatus::kDeadReckoning:
      return "dead_reckoning";
    case NavStatus::kDiverged:
      return "diverged";
  }
  return "?";
}

const char* ToString(InitSource source) {
  switch (source) {
    case InitSource::kNone:
      return "none";
    case InitSource::kGps:
      return "gps";
    case InitSource::kStatic:
      return "static";
    case InitSource::kTruth:
      return "truth";
  }
  return "?";
}

const char* ToString(SensorKind kind) {
  switch (kind) {
    case SensorKind::kImu:
      return "imu";
    case SensorKind::kGps:
      return "gps";
    case SensorKind::kCamera:
      return "camera";
    case SensorKind::kBaro:
      return "baro";
    case SensorKind::kAirspeed:
      return "airspeed";
    case SensorKind::kMag:
      return "mag";
    case SensorKind::kMap:
      return "map";
  }
  return "?";
}

namespace {

// A measurement may arrive before the IMU sample of its own instant (the runner pushes them
// so): allow one IMU gap beyond the window, which may be 0.
TimeNs AheadTolerance(const NavigatorOptions& o) {
  return FromSeconds(std::max(o.delay_window_s, o.max_imu_gap_s));
}

std::string Fmt(double v) {
  std::ostringstream s;
  s.precision(4);
  s << v;
  return s.str();
}

// TRIAD: the rotation R_BN with R_BN u_N = f_B exactly (primary pair) and the body vector s_B
// turned towards the world vector s_N about it (secondary pair).
Matrix3d Triad(const Vector3d& f_B, const Vector3d& u_N, const Vector3d& s_B, const Vector3d& s_N) {
  const Vector3d t1 = u_N.normalized();
  const Vector3d t2 = t1.cross(s_N).normalized();
  const Vector3d t3 = t1.cross(t2);
  const Vector3d b1 = f_B.normalized();
  const Vector3d b2 = b1.cross(s_B).normalized();
  const Vector3d b3 = b1.cross(b2);
  Matrix3d T, B;
  T << t1, t2, t3;
  B << b1, b2, b3;
  return B * T.transpose();
}

}  // namespace

void NavInitOptions::Validate(const std::string& where) const {
  RequirePositiveDuration(gps_window_s, where, "gps_window_s");
  if (!(alignment_min_turn_deg >= 0.0 && alignment_min_turn_deg <= 180.0)) {
    throw InputError(where + ".alignment_min_turn_deg must be in [0, 180], got " +
                     std::to_string(alignment_min_turn_deg));
  }
  RequirePositive(min_ground_speed_mps, where, "min_ground_speed_mps");
  RequirePositive(max_course_sigma_deg, where, "max_course_sigma_deg");
  RequirePositive(heading_sigma_deg, where, "heading_sigma_deg");
  RequireNonNegative(crab_wind_sigma_mps, where, "crab_wind_sigma_mps");
  RequirePositiveDuration(accel_average_s, where, "accel_average_s");
  RequirePositiveDuration(static_s, where, "static_s");
  RequirePositive(static_accel_tol_mps2, where, "static_accel_tol_mps2");
  RequirePositive(static_gyro_tol_rps, where, "static_gyro_tol_rps");
  RequirePositive(static_yaw_sigma_deg, where, "static_yaw_sigma_deg");
  RequirePositive(static_velocity_sigma_mps, where, "static_velocity_sigma_mps");
  RequirePositive(moving_velocity_sigma_mps, where, "moving_velocity_sigma_mps");
  if (!(gyro_constant_probability > 0.0 && gyro_constant_probability < 1.0)) {
    throw InputError(where + ".gyro_constant_probability must be in (0, 1), got " +
                     std::to_string(gyro_constant_probability));
  }
}

void DivergenceOptions::Validate(const std::string& where) const {
  RequirePositiveDuration(window_s, where, "window_s");
  if (min_innovations < 1) {
    throw InputError(where + ".min_innovations must be >= 1, got " +
                     std::to_string(min_innovations));
  }
  RequirePositive(nis_ratio, where, "nis_ratio");
  RequirePositive(max_position_sigma_m, where, "max_position_sigma_m");
}

void NavigatorOptions::Validate(const std::string& where) const {
  if (!std::isfinite(delay_window_s) || delay_window_s < 0.0 || delay_window_s > 10.0) {
    throw InputError(where + ".delay_window_s must be in [0, 10] s, got " +
                     std::to_string(delay_window_s));
  }
  RequirePositiveDuration(max_imu_gap_s, where, "max_imu_gap_s");
  RequirePositiveDuration(imu_max_step_s, where, "imu_max_step_s");
  RequirePositive(max_gyro_rps, where, "max_gyro_rps");
  RequirePositive(max_accel_mps2, where, "max_accel_mps2");
  RequirePositiveDuration(gps_timeout_s, where, "gps_timeout_s");
  RequirePositiveDuration(visual_timeout_s, where, "visual_timeout_s");
  RequirePositiveDuration(air_data_stuck_s, where, "air_data_stuck_s");
  RequireNonNegative(mag_start_wait_s, where, "mag_start_wait_s");
  RequireInRange(mag_start_max_attitude_sigma_deg, 0.01, 180.0, where,
                 "mag_start_max_attitude_sigma_deg");
  if (!std::isfinite(gps_reinit_after_s) || gps_reinit_after_s < 0.0 || gps_reinit_after_s > 1e6) {
    throw InputError(where + ".gps_reinit_after_s must be in [0, 1e6] s, got " +
                     std::to_string(gps_reinit_after_s));
  }
  RequireDuration(gps_reinit_min_interval_s, where, "gps_reinit_min_interval_s");
  if (gps_reinit_min_fixes < 1) {
    throw InputError(where + ".gps_reinit_min_fixes must be at least 1, got " +
                     std::to_string(gps_reinit_min_fixes));
  }
  init.Validate(where + ".init");
  divergence.Validate(where + ".divergence");
  zupt.Validate(where + ".zupt");
  mag_orientation.Validate(where + ".mag_orientation");
}

struct Navigator::Item {
  TimeNs t_ns = 0;
  int rank = 0;  // at equal time: IMU, then GPS, then camera (the order of the batch runner)
  std::uint64_t seq = 0;
  std::variant<ImuSample, GpsFix, CameraFrame, BaroSample, AirspeedSample, MagSample, MapFix> m;
  bool Before(const Item& o) const {
    if (t_ns != o.t_ns) return t_ns < o.t_ns;
    if (rank != o.rank) return rank < o.rank;
    return seq < o.seq;
  }
};

Navigator::Navigator(const NavigatorOptions& options, const EstimatorOptions& estimator,
                     const ImuNoise& imu_noise, const std::optional<CameraOptions>& camera,
                     double pixel_sigma_px, NavigatorSink* sink, GpsGate* gate)
    : options_(options),
      est_options_(estimator),
      imu_noise_(imu_noise),
      camera_(camera),
      pixel_sigma_px_(pixel_sigma_px),
      sink_(sink),
      gate_(gate) {
  options_.Validate("navigator");
  est_options_.Validate("estimator");
  imu_noise_.Validate("estimator.imu_noise");
  P_out_.setZero();
  if (options_.zupt.mode != ZuptMode::kOff) {
    std::optional<double> focal;
    if (camera_) focal = camera_->fx;
    zupt_ = std::make_unique<ZuptDetector>(options_.zupt, imu_noise_.accel_noise_density,
                                           imu_noise_.gyro_noise_density, focal, pixel_sigma_px_,
                                           options_.gps_timeout_s);
  }
}

Navigator::~Navigator() = default;

const VisualStats* Navigator::visual_stats() const {
  if (msckf_) return &msckf_->stats();
  if (paper_) return &paper_->stats();
  return nullptr;
}

void Navigator::SetKeyframeSink(KeyframeSink* sink, int every) {
  if (every < 1 || every >= est_options_.max_clones) {
    throw InputError("navigator keyframes: every " + std::to_string(every) +
                     " must be in [1, estimator.max_clones - 1 = " +
                     std::to_string(est_options_.max_clones - 1) + "]");
  }
  keyframes_ = sink ? std::make_unique<KeyframeChain>(every, sink) : nullptr;
}

void Navigator::SetInitialState(const NominalState& x0) {
  VIGIL_CHECK(!newest_imu_ && !est_, "Navigator::SetInitialState after the first Push");
  given_x0_ = x0;
}

void Navigator::Refuse(TimeNs t_ns, SensorKind sensor, RefusalCause cause,
                       const std::string& reason) {
  switch (sensor) {
    case SensorKind::kImu:
      ++stats_.imu_refused;
      break;
    case SensorKind::kGps:
      ++stats_.gps_refused;
      break;
    case SensorKind::kCamera:
      ++stats_.frames_refused;
      break;
    case SensorKind::kBaro:
      ++stats_.baro.refused;
      break;
    case SensorKind::kAirspeed:
      ++stats_.airspeed.refused;
      break;
    case SensorKind::kMag:
      ++stats_.mag.refused;
      break;
    case SensorKind::kMap:
      ++stats_.map_refused;
      break;
  }
  if (sink_) sink_->OnRefusal(Refusal{t_ns, sensor, cause, reason});
}

void Navigator::Enqueue(Item item) {
  item.seq = arrivals_++;
  auto p = std::make_unique<Item>(std::move(item));
  // Mostly in order: search from the back.
  auto it = buffer_.end();
  while (it != buffer_.begin() && p->Before(**std::prev(it))) --it;
  buffer_.insert(it, std::move(p));
}

void Navigator::Push(const ImuSample& imu) {
  ++stats_.imu_pushed;
  if (!imu.w_B.allFinite() || !imu.a_B.allFinite()) {
    Refuse(imu.t_ns, SensorKind::kImu, RefusalCause::kInvalid, "non-finite IMU sample");
    return;
  }
  if (imu.w_B.norm() > options_.max_gyro_rps) {
    Refuse(imu.t_ns, SensorKind::kImu, RefusalCause::kInvalid,
           "angular rate " + Fmt(imu.w_B.norm()) + " rad/s above navigator.max_gyro_rps");
    return;
  }
  if (imu.a_B.norm() > options_.max_accel_mps2) {
    Refuse(imu.t_ns, SensorKind::kImu, RefusalCause::kInvalid,
           "specific force " + Fmt(imu.a_B.norm()) + " m/s² above navigator.max_accel_mps2");
    return;
  }
  if (newest_imu_ && imu.t_ns <= newest_imu_->t_ns) {
    Refuse(imu.t_ns, SensorKind::kImu, RefusalCause::kOutOfOrder, "IMU time stamp not increasing");
    return;
  }
  if (newest_imu_) {
    const double gap_s = ToSeconds(imu.t_ns - newest_imu_->t_ns);
    if (gap_s > options_.max_imu_gap_s) {
      // Too long to integrate: the inertial solution is lost over the gap. Fuse what is
      // buffered, then start again from the sensors with this sample.
      Refuse(imu.t_ns, SensorKind::kImu, RefusalCause::kImuGap,
             "IMU gap of " + Fmt(gap_s) + " s above navigator.max_imu_gap_s: restart");
      Restart("IMU gap");
    } else if (gap_s > options_.imu_max_step_s) {
      // Bridged in steps of at most imu_max_step_s with the input interpolated linearly.
      ++stats_.imu_gaps_bridged;
      const ImuSample a = *newest_imu_;
      const int n = static_cast<int>(std::ceil(gap_s / options_.imu_max_step_s));
      for (int i = 1; i < n; ++i) {
        const ImuSample s = InterpolateImu(a, imu, static_cast<double>(i) / n);
        if (s.t_ns <= newest_imu_->t_ns) continue;
        Item item;
        item.t_ns = s.t_ns;
        item.rank = 0;
        item.m = s;
        Enqueue(std::move(item));
        pending_imu_.push_back(s);
        newest_imu_ = s;
        if (est_ && !out_stale_) StepOutput(s);
      }
    }
  }
  Item item;
  item.t_ns = imu.t_ns;
  item.rank = 0;
  item.m = imu;
  Enqueue(std::move(item));
  pending_imu_.push_back(imu);
  newest_imu_ = imu;
  if (est_ && !out_stale_) StepOutput(imu);
  // output_first: the prediction through this sample goes out now; what the horizon fuses
  // below reaches the output at the next sample.
  const bool emitted = options_.output_first && est_ && !out_stale_;
  if (emitted) EmitOutput();
  AdvanceHorizon(imu.t_ns - FromSeconds(options_.delay_window_s));
  if (est_) {
    if (out_stale_) RepredictOutput();
    if (!emitted) EmitOutput();
  }
}

void Navigator::Push(const GpsFix& fix) {
  ++stats_.gps_pushed;
  if (!fix.p_N.allFinite() || !fix.R_p.allFinite()) {
    Refuse(fix.t_ns, SensorKind::kGps, RefusalCause::kInvalid,
           "non-finite GPS position or covariance");
    return;
  }
  if (fix.v_N && (!fix.v_N->allFinite() || !fix.R_v.allFinite())) {
    Refuse(fix.t_ns, SensorKind::kGps, RefusalCause::kInvalid,
           "non-finite GPS velocity or covariance");
    return;
  }
  if (horizon_ns_ >= 0 && fix.t_ns <= horizon_ns_) {
    Refuse(fix.t_ns, SensorKind::kGps, RefusalCause::kTooLate,
           "fix " + Fmt(ToSeconds(newest_imu_->t_ns - fix.t_ns)) +
               " s old, beyond navigator.delay_window_s");
    return;
  }
  if (newest_imu_ && fix.t_ns > newest_imu_->t_ns + AheadTolerance(options_)) {
    Refuse(fix.t_ns, SensorKind::kGps, RefusalCause::kAhead,
           "fix time stamp ahead of the IMU by more than the window");
    return;
  }
  if (newest_imu_ && fix.t_ns < newest_imu_->t_ns) ++stats_.late_fused;
  Item item;
  item.t_ns = fix.t_ns;
  item.rank = 1;
  item.m = fix;
  Enqueue(std::move(item));
}

void Navigator::Push(const CameraFrame& frame) {
  ++stats_.frames_pushed;
  for (const FeatureObservation& o : frame.features) {
    if (!o.uv.allFinite() || !o.xn.allFinite()) {
      Refuse(frame.t_ns, SensorKind::kCamera, RefusalCause::kInvalid,
             "non-finite feature coordinates");
      return;
    }
  }
  if (horizon_ns_ >= 0 && frame.t_ns <= horizon_ns_) {
    Refuse(frame.t_ns, SensorKind::kCamera, RefusalCause::kTooLate,
           "frame older than navigator.delay_window_s");
    return;
  }
  if (newest_imu_ && frame.t_ns > newest_imu_->t_ns + AheadTolerance(options_)) {
    Refuse(frame.t_ns, SensorKind::kCamera, RefusalCause::kAhead,
           "frame time stamp ahead of the IMU by more than the window");
    return;
  }
  if (newest_imu_ && frame.t_ns < newest_imu_->t_ns) ++stats_.late_fused;
  Item item;
  item.t_ns = frame.t_ns;
  item.rank = 2;
  item.m = frame;
  Enqueue(std::move(item));
}

void Navigator::Push(const MapFix& fix) {
  ++stats_.map_pushed;
  if (const std::string why = ValidateMapFix(fix); !why.empty()) {
    Refuse(fix.t_ns, SensorKind::kMap, RefusalCause::kInvalid, why);
    return;
  }
  if (horizon_ns_ >= 0 && fix.t_ns <= horizon_ns_) {
    Refuse(fix.t_ns, SensorKind::kMap, RefusalCause::kTooLate,
           "map fix older than navigator.delay_window_s");
    return;
  }
  if (newest_imu_ && fix.t_ns > newest_imu_->t_ns + AheadTolerance(options_)) {
    Refuse(fix.t_ns, SensorKind::kMap, RefusalCause::kAhead,
           "map fix time stamp ahead of the IMU by more than the window");
    return;
  }
  Item item;
  item.t_ns = fix.t_ns;
  item.rank = 6;
  item.m = fix;
  Enqueue(std::move(item));
}

bool Navigator::AcceptAirSample(TimeNs t_ns, SensorKind sensor,
                                NavigatorStats::AirSensor& counters) {
  ++counters.pushed;
  if (horizon_ns_ >= 0 && t_ns <= horizon_ns_) {
    Refuse(t_ns, sensor, RefusalCause::kTooLate, "sample older than navigator.delay_window_s");
    return false;
  }
  if (newest_imu_ && t_ns > newest_imu_->t_ns + AheadTolerance(options_)) {
    Refuse(t_ns, sensor, RefusalCause::kAhead,
           "sample time stamp ahead of the IMU by more than the window");
    return false;
  }
  return true;
}

void Navigator::Push(const BaroSample& baro) {
  if (!AcceptAirSample(baro.t_ns, SensorKind::kBaro, stats_.baro)) return;
  if (!std::isfinite(baro.pressure_altitude_m)) {
    Refuse(baro.t_ns, SensorKind::kBaro, RefusalCause::kInvalid, "non-finite pressure altitude");
    return;
  }
  const BaroUpdateOptions& b = est_options_.baro;
  if (baro.pressure_altitude_m < b.min_altitude_m || baro.pressure_altitude_m > b.max_altitude_m) {
    Refuse(baro.t_ns, SensorKind::kBaro, RefusalCause::kInvalid,
           "pressure altitude " + Fmt(baro.pressure_altitude_m) +
               " m outside [estimator.baro.min_altitude_m, max_altitude_m]");
    return;
  }
  Item item;
  item.t_ns = baro.t_ns;
  item.rank = 3;
  item.m = baro;
  Enqueue(std::move(item));
}

void Navigator::Push(const AirspeedSample& airspeed) {
  if (!AcceptAirSample(airspeed.t_ns, SensorKind::kAirspeed, stats_.airspeed)) return;
  if (!std::isfinite(airspeed.indicated_mps)) {
    Refuse(airspeed.t_ns, SensorKind::kAirspeed, RefusalCause::kInvalid, "non-finite airspeed");
    return;
  }
  if (airspeed.indicated_mps > est_options_.airspeed.max_mps) {
    Refuse(airspeed.t_ns, SensorKind::kAirspeed, RefusalCause::kInvalid,
           "airspeed " + Fmt(airspeed.indicated_mps) + " m/s above estimator.airspeed.max_mps");
    return;
  }
  Item item;
  item.t_ns = airspeed.t_ns;
  item.rank = 4;
  item.m = airspeed;
  Enqueue(std::move(item));
}

void Navigator::Push(const MagSample& mag) {
  if (!AcceptAirSample(mag.t_ns, SensorKind::kMag, stats_.mag)) return;
  if (!mag.m_B.allFinite()) {
    Refuse(mag.t_ns, SensorKind::kMag, RefusalCause::kInvalid, "non-finite magnetometer sample");
    return;
  }
  Item item;
  item.t_ns = mag.t_ns;
  item.rank = 5;
  item.m = mag;
  Enqueue(std::move(item));
}

bool Navigator::Stuck(StuckWatch& w, const Vector3d& value, TimeNs t_ns) const {
  if (value != w.value || w.since_ns < 0) {
    w.value = value;
    w.since_ns = t_ns;
    return false;
  }
  return ToSeconds(t_ns - w.since_ns) > options_.air_data_stuck_s;
}

void Navigator::ReportAir(const UpdateReport& report) {
  if (report.accepted) out_stale_ = true;
  // Air data do not enter the divergence test of Report: a filter whose position has gone can
  // still agree with a barometer and a magnetometer.
  if (sink_) sink_->OnUpdate(report);
}

void Navigator::ProcessBaro(const BaroSample& baro) {
  if (Stuck(baro_stuck_, Vector3d::Constant(baro.pressure_altitude_m), baro.t_ns)) {
    Refuse(baro.t_ns, SensorKind::kBaro, RefusalCause::kInvalid,
           "baro reading unchanged for more than navigator.air_data_stuck_s: stuck sensor");
    return;
  }
  if (!est_ || status_ == NavStatus::kDiverged || !est_options_.baro.enabled) {
    if (est_options_.baro.enabled) ++stats_.baro.before_start;
    return;
  }
  if (baro_fused_ns_ >= 0 &&
      ToSeconds(baro.t_ns - baro_fused_ns_) < 1.0 / est_options_.baro.max_rate_hz) {
    ++stats_.baro.decimated;
    return;
  }
  baro_fused_ns_ = baro.t_ns;
  const UpdateReport rep = est_->UpdateBaro(baro);
  if (rep.accepted) pressure_altitude_m_ = baro.pressure_altitude_m;
  ReportAir(rep);
  if (gate_) gate_->OnBaro(baro);
}

void Navigator::ProcessAirspeed(const AirspeedSample& airspeed) {
  if (Stuck(airspeed_stuck_, Vector3d::Constant(airspeed.indicated_mps), airspeed.t_ns)) {
    Refuse(airspeed.t_ns, SensorKind::kAirspeed, RefusalCause::kInvalid,
           "airspeed unchanged for more than navigator.air_data_stuck_s: stuck sensor");
    return;
  }
  last_pitot_ = airspeed;
  const AirspeedUpdateOptions& o = est_options_.airspeed;
  if (!est_ || status_ == NavStatus::kDiverged || !o.enabled) {
    if (o.enabled) ++stats_.airspeed.before_start;
    return;
  }
  if (airspeed_fused_ns_ >= 0 &&
      ToSeconds(airspeed.t_ns - airspeed_fused_ns_) < 1.0 / o.max_rate_hz) {
    ++stats_.airspeed.decimated;
    return;
  }
  airspeed_fused_ns_ = airspeed.t_ns;
  if (airspeed.indicated_mps < o.min_mps) {
    // Blind below its range: normal when slow (on the ground), a fault when the filter flies
    // well above it (a blocked or iced pitot reads zero in flight).
    est_->PropagateTo(airspeed.t_ns);
    const Eigen::VectorXd* w = est_->Aux(AuxKind::kWind);
    const Eigen::Vector2d wind = w ? Eigen::Vector2d(*w) : Eigen::Vector2d::Zero();
    const double tas =
        PredictAirspeed(est_->state(), wind, est_options_.velocity_error_frame()).tas_mps;
    const double sigma_w = w ? std::sqrt(est_->AuxCovariance(AuxKind::kWind).trace())
                             : o.wind_sigma0_mps * std::sqrt(2.0);
    if (tas - 3.0 * (sigma_w + o.sigma_mps) > o.min_mps) {
      Refuse(airspeed.t_ns, SensorKind::kAirspeed, RefusalCause::kInvalid,
             "pitot reads " + Fmt(airspeed.indicated_mps) +
                 " m/s while the estimated airspeed is " + Fmt(tas) + " m/s: blocked or iced");
    } else {
      ++stats_.airspeed.below_range;
    }
    return;
  }
  ReportAir(est_->UpdateAirspeed(airspeed, pressure_altitude_m_));
  // Flying (the pitot in its range): a fixed-wing's air-relative velocity is along its body.
  // auto is resolved by the data's statement (RunStream); unresolved, it is off.
  const bool sideslip = o.sideslip == SideslipMode::kOn &&
                        (sideslip_fused_ns_ < 0 || ToSeconds(airspeed.t_ns - sideslip_fused_ns_) >=
                                                       1.0 / o.sideslip_max_rate_hz);
  if (sideslip) {
    sideslip_fused_ns_ = airspeed.t_ns;
    ReportAir(est_->UpdateSideslip(airspeed.t_ns));
  }
  if (gate_) gate_->OnAirspeed(airspeed, pressure_altitude_m_, sideslip);
}

void Navigator::ProcessMag(const MagSample& raw) {
  if (Stuck(mag_stuck_, raw.m_B, raw.t_ns)) {
    Refuse(raw.t_ns, SensorKind::kMag, RefusalCause::kInvalid,
           "magnetometer unchanged for more than navigator.air_data_stuck_s: stuck sensor");
    return;
  }
  if (!est_ || status_ == NavStatus::kDiverged || !est_options_.mag.enabled) {
    if (est_options_.mag.enabled) ++stats_.mag.before_start;
    return;
  }
  MagSample mag = raw;
  mag.m_B = mag_R_ * raw.m_B;
  const MagOrientationOptions& mo = options_.mag_orientation;
  if (mo.enabled && stats_.mag_axes_decided_ns < 0 && status_ == NavStatus::kGpsAided &&
      (mag_pair_ns_ < 0 || ToSeconds(mag.t_ns - mag_pair_ns_) >= mo.pair_interval_s)) {
    if (!mag_fit_) mag_fit_.emplace(mo);
    est_->PropagateTo(mag.t_ns);
    mag_fit_->Add(est_->state().R_BN(), mag.m_B);
    mag_pair_ns_ = mag.t_ns;
    if (mag_fit_->Ready()) {
      // Decided once per flight: the axes that fit the GPS-held attitude clearly best. A
      // change voids what the filter learnt of the field and the hard iron with the old ones.
      const MagOrientationFit::Result fit = mag_fit_->Fit();
      if (!fit.R.isIdentity() && fit.rms < mo.max_residual_ratio * fit.rms_identity) {
        mag_R_ = fit.R * mag_R_;
        stats_.mag_axes = SignedAxesName(mag_R_);
        est_->RemoveAux(AuxKind::kMagField);
        est_->RemoveAux(AuxKind::kMagBias);
        mag.m_B = mag_R_ * raw.m_B;
        mag_fused_ns_ = -1;
        mag_axes_changed_ = true;
      }
      stats_.mag_axes_decided_ns = mag.t_ns;
      mag_fit_.reset();
    }
  }
  if (mo.enabled && !mag_axes_stated_ && stats_.mag_axes_decided_ns < 0) {
    ++stats_.mag.awaiting_orientation;
    return;
  }
  if (est_->AuxIndex(AuxKind::kMagField) < 0) {
    // The earth field enters from a sample through the attitude (R̂ᵀ(z − b)): an attitude error
    // then becomes the field's, and the magnetometer holds it there. Wait until it is known.
    est_->PropagateTo(mag.t_ns);
    // Without the camera a straight leg's heading σ stays large, and the magnetometer is then
    // the heading: after mag_start_wait_s it enters with the tilt known alone.
    const Vector3d var = est_->CoreCovariance().block<3, 3>(I::kTheta, I::kTheta).diagonal();
    const double limit = std::pow(options_.mag_start_max_attitude_sigma_deg * kDegToRad, 2);
    const bool waited = ToSeconds(mag.t_ns - start_ns_) >= options_.mag_start_wait_s;
    if (var.head<2>().maxCoeff() > limit || (var(2) > limit && !waited)) {
      ++stats_.mag.awaiting_attitude;
      return;
    }
  }
  if (mag_fused_ns_ >= 0 &&
      ToSeconds(mag.t_ns - mag_fused_ns_) < 1.0 / est_options_.mag.max_rate_hz) {
    ++stats_.mag.decimated;
    return;
  }
  mag_fused_ns_ = mag.t_ns;
  for (const UpdateReport& r : est_->UpdateMag(mag)) ReportAir(r);
  if (gate_) gate_->OnMag(mag, std::exchange(mag_axes_changed_, false));
}

void Navigator::ProcessMapFix(const MapFix& fix) {
  if (!est_ || status_ == NavStatus::kDiverged || !est_options_.map.enabled) {
    ++stats_.map_not_fused;
    return;
  }
  const UpdateReport rep = UpdateMapFix(*est_, fix);
  if (rep.accepted) {
    last_visual_fused_ns_ = fix.t_ns;
    out_stale_ = true;
    if (keyframes_) {
      // For the back end, as a 2-D fix of the body: the matched ground point less the filter's
      // own body-to-ground offset along the line of sight (the attitude's part of the fix is
      // left to the filter), with the map's georeferencing error as noise.
      const NominalState& x = est_->state();
      if (const std::optional<MapFixPrediction> pred = PredictMapFix(x, fix)) {
        Vector3d z = x.p_NB;
        z.head<2>() = fix.ground_N.head<2>() - (pred->g_xy - x.p_NB.head<2>());
        Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
        R.topLeftCorner<2, 2>() = fix.R_xy + fix.georeference_sigma_m * fix.georeference_sigma_m *
                                                 Eigen::Matrix2d::Identity();
        keyframes_->OnFixFused(*est_, fix.t_ns, MeasurementKind::kMapPosition, 2, Vector3d::Zero(),
                               z, R);
      }
    }
  }
  if (gate_) gate_->OnMapFix(fix, rep);
  Report(rep);
  CheckHealth();
}

void Navigator::Flush() {
  if (!newest_imu_) return;
  AdvanceHorizon(newest_imu_->t_ns);
  // Whatever is left is after the last IMU sample: it cannot be propagated to.
  while (!buffer_.empty()) {
    const Item& it = *buffer_.front();
    constexpr SensorKind kByRank[] = {SensorKind::kImu,  SensorKind::kGps,      SensorKind::kCamera,
                                      SensorKind::kBaro, SensorKind::kAirspeed, SensorKind::kMag,
                                      SensorKind::kMap};
    Refuse(it.t_ns, kByRank[it.rank], RefusalCause::kTooLate, "after the last IMU sample");
    buffer_.pop_front();
  }
  if (est_) {
    RepredictOutput();
    EmitOutput();
    if (keyframes_ && status_ != NavStatus::kDiverged) keyframes_->Flush(*est_);
  }
}

void Navigator::AdvanceHorizon(TimeNs t_ns) {
  while (!buffer_.empty() && buffer_.front()->t_ns <= t_ns) {
    std::unique_ptr<Item> item = std::move(buffer_.front());
    buffer_.pop_front();
    horizon_ns_ = std::max(horizon_ns_, item->t_ns);
    if (const auto* imu = std::get_if<ImuSample>(&item->m)) {
      if (!pending_imu_.empty() && pending_imu_.front().t_ns == imu->t_ns) pending_imu_.pop_front();
      ProcessImu(*imu);
    } else if (const auto* fix = std::get_if<GpsFix>(&item->m)) {
      ProcessGps(*fix);
    } else if (const auto* frame = std::get_if<CameraFrame>(&item->m)) {
      ProcessFrame(*frame);
    } else if (const auto* baro = std::get_if<BaroSample>(&item->m)) {
      ProcessBaro(*baro);
    } else if (const auto* air = std::get_if<AirspeedSample>(&item->m)) {
      ProcessAirspeed(*air);
    } else if (const auto* mag = std::get_if<MagSample>(&item->m)) {
      ProcessMag(*mag);
    } else if (const auto* map = std::get_if<MapFix>(&item->m)) {
      ProcessMapFix(*map);
    }
  }
  horizon_ns_ = std::max(horizon_ns_, t_ns);
}

void Navigator::ProcessImu(const ImuSample& imu) {
  if (zupt_) zupt_->OnImu(imu);
  // Every sample, also those the filter starts from: the first keyframe may be at the start.
  if (keyframes_) keyframes_->OnImu(imu);
  if (!est_) {
    if (given_x0_) {
      if (imu.t_ns < given_x0_->t_ns) return;
      NominalState x0 = *given_x0_;
      x0.t_ns = imu.t_ns;
      StartFilter(x0, nullptr, InitSource::kTruth);
      if (gate_) gate_->OnImu(imu);
      est_->Propagate(imu);
      return;
    }
    if (init_imu_.empty() && StartFromLookAhead(imu)) return;
    KeepForInitialisation(imu);
    TryInitialise();
    return;
  }
  if (gate_) gate_->OnImu(imu);
  est_->Propagate(imu);
  if (heading_from_gps_pending_ || options_.gps_reinit_after_s > 0.0) KeepForInitialisation(imu);
  MaybeZupt(imu.t_ns);
  CheckHealth();
  UpdateStatus();
}

void Navigator::KeepForInitialisation(const ImuSample& imu) {
  init_imu_.push_back(imu);
  const double keep_s = std::max({options_.init.static_s, options_.init.accel_average_s,
                                  options_.init.gps_window_s}) +
                        0.5;
  while (!init_imu_.empty() && ToSeconds(imu.t_ns - init_imu_.front().t_ns) > keep_s) {
    init_imu_.pop_front();
  }
}

void Navigator::ProcessGps(const GpsFix& fix) {
  if (zupt_) zupt_->OnGps(fix);
  if (!est_) {
    KeepFixForInitialisation(fix);
    TryInitialise();
    return;
  }
  if (!est_options_.gps.enabled) return;
  if (status_ == NavStatus::kDiverged) {
    RecoverFromDivergence(fix);
    return;
  }
  if (heading_from_gps_pending_) {
    // Started static with a guessed heading: once the GPS course gives the heading, start again
    // from GPS + IMU (the fixes before fuse as positions into the static start).
    KeepFixForInitialisation(fix);
    TryInitialise();
    if (init_source_ == InitSource::kGps) {
      heading_from_gps_pending_ = false;
      return;
    }
  }
  bool fuse = true;
  if (gate_) {
    est_->PropagateTo(fix.t_ns);
    fuse = gate_->ShouldFuse(fix, *est_);
    // The gate may change the filter itself (covariance inflation, ramped re-admission).
    out_stale_ = true;
  }
  if (!fuse) {
    if (keyframes_ && gate_->FusedItself()) {  // fused by the gate, with the fix's own R here
      keyframes_->OnFixFused(*est_, fix.t_ns, MeasurementKind::kGpsPosition, 3,
                             est_options_.gps.lever_arm_B, fix.p_N, fix.R_p);
    }
    CheckGpsRefusals(fix, /*fused=*/false, false, false, false);
    return;
  }
  if (options_.gps_reinit_after_s > 0.0 && !heading_from_gps_pending_) {
    KeepFixForInitialisation(fix);  // the window a re-initialisation starts from
  }
  const bool jumped = GpsJumped(fix);
  if (jumped) gps_run_jumped_ = true;  // until a fix is accepted (CheckGpsRefusals)
  bool accepted = false, refused = false;
  for (const UpdateReport& r : est_->UpdateGps(fix)) {
    if (r.accepted) {
      accepted = true;
      last_gps_fused_ns_ = fix.t_ns;
      out_stale_ = true;
      if (keyframes_ && r.kind == MeasurementKind::kGpsPosition) {
        keyframes_->OnFixFused(*est_, fix.t_ns, r.kind, 3, est_options_.gps.lever_arm_B, fix.p_N,
                               fix.R_p);
      }
    } else {
      refused = true;
    }
    Report(r);
  }
  CheckHealth();
  UpdateStatus();
  CheckGpsRefusals(fix, /*fused=*/true, accepted, refused, jumped);
}

bool Navigator::GpsJumped(const GpsFix& fix) {
  // The GPS track against itself: the speed over this fix interval against the speed over the
  // one before. No motion changes it by more than the accelerometer allows, |a_N| ≤ |f_B| + |g|
  // whatever the attitude, so the excess is tested with the fixes' stated σ at the filter's GPS
  // gate (χ²₁). Neither the filter's velocity nor its attitude enters: the filter may be what is
  // wrong (a start with the heading off, a broken IMU), and then the fixes did not jump.
  std::deque<GpsFix>& h = passed_fixes_;
  h.push_back(fix);
  while (h.size() > 3) h.pop_front();
  const double p = est_options_.gps.gate_probability;
  if (h.size() < 3 || p >= 1.0 || init_imu_.empty()) return false;
  const GpsFix &a = h[0], &b = h[1], &c = h[2];
  const double dt1 = ToSeconds(b.t_ns - a.t_ns), dt2 = ToSeconds(c.t_ns - b.t_ns);
  if (!(dt1 > 0.0) || !(dt2 > 0.0) || dt1 + dt2 > options_.init.gps_window_s) return false;
  const Vector3d d1 = b.p_N - a.p_N, d2 = c.p_N - b.p_N;
  const auto along = [](const Vector3d& d) -> Vector3d {
    if (d.norm() > 1e-9) return d.normalized();
    return Vector3d::UnitX();
  };
  const Vector3d u1 = along(d1), u2 = along(d2);
  const double sd1 = std::sqrt(u1.dot((a.R_p + b.R_p) * u1)) / dt1;
  const double sd2 = std::sqrt(u2.dot((b.R_p + c.R_p) * u2)) / dt2;
  const double a_max = init_imu_.back().a_B.norm() + est_options_.g_N.norm();
  const double excess = std::abs(d2.norm() / dt2 - d1.norm() / dt1) - a_max * 0.5 * (dt1 + dt2);
  if (excess <= 0.0) return false;
  const double sd = sd1 + sd2;  // the shared fix b counted in both, conservatively
  return excess * excess > ChiSquareQuantile(p, 1) * sd * sd;
}

void Navigator::KeepFixForInitialisation(const GpsFix& fix) {
  init_gps_.push_back(fix);
  while (!init_gps_.empty() &&
         ToSeconds(fix.t_ns - init_gps_.front().t_ns) > options_.init.gps_window_s) {
    init_gps_.pop_front();
  }
}

void Navigator::Reinitialised() {
  ++stats_.gps_reinits;
  last_reinit_ns_ = est_->state().t_ns;
  gps_refused_since_ns_ = -1;
  gps_refused_run_ = 0;
  gps_run_jumped_ = false;
  passed_fixes_.clear();
  if (gate_) gate_->OnReinitialise(*est_);
}

void Navigator::RecoverFromDivergence(const GpsFix& fix) {
  // A diverged filter fuses nothing; GPS that the integrity layer would pass starts it again
  // from GPS + IMU, as at the flight's start (where no gate is asked either). The gate is asked
  // while the state is still finite, so that a healthy monitor that is refusing the GPS as
  // spoofed keeps it from being the start.
  if (options_.gps_reinit_after_s <= 0.0) return;
  // A filter that diverges again soon after starting again is not a bad start: the sensors
  // are (a broken IMU diverges every filter). It stays diverged.
  if (last_reinit_ns_ >= 0 &&
      ToSeconds(diverged_at_ns_ - last_reinit_ns_) < options_.gps_reinit_min_interval_s) {
    return;
  }
  const NominalState& x = est_->state();
  const bool finite = x.p_NB.allFinite() && x.v_B.allFinite() && x.q_BN.coeffs().allFinite() &&
                      est_->CoreCovariance().allFinite();
  if (gate_ && finite) {
    est_->PropagateTo(fix.t_ns);
    if (!gate_->ShouldFuse(fix, *est_)) return;
  }
  KeepFixForInitialisation(fix);
  reinit_cause_ = "re-initialised from GPS + IMU after diverging (" + diverged_cause_ + ")";
  TryInitialise();
  if (!reinit_cause_.empty()) {
    reinit_cause_.clear();
    return;
  }
  Reinitialised();
}

void Navigator::CheckGpsRefusals(const GpsFix& fix, bool fused, bool accepted, bool refused,
                                 bool jumped) {
  // Only fixes the integrity layer passed count, and only an unbroken run of them: a fix it
  // withheld says nothing about the filter, one the filter accepted says it is not lost.
  if (!fused) passed_fixes_.clear();
  if (!fused || accepted || !refused) {
    gps_refused_since_ns_ = -1;
    gps_refused_run_ = 0;
    gps_run_jumped_ = false;
    return;
  }
  if (options_.gps_reinit_after_s <= 0.0 || heading_from_gps_pending_ ||
      status_ == NavStatus::kDiverged) {
    return;
  }
  if (gps_refused_since_ns_ < 0) gps_refused_since_ns_ = fix.t_ns;
  ++gps_refused_run_;
  // A run of refusals that a jump of the fixes began (or that holds one) is the GPS's doing: a
  // jumped or spoofed track must not become the start. The filter flies on without it, as it
  // would without this rule, until a fix is accepted again.
  if (jumped) gps_run_jumped_ = true;
  if (gps_run_jumped_) return;
  const double span_s = ToSeconds(fix.t_ns - gps_refused_since_ns_);
  if (gps_refused_run_ < options_.gps_reinit_min_fixes || span_s < options_.gps_reinit_after_s) {
    return;
  }
  if (last_reinit_ns_ >= 0 &&
      ToSeconds(fix.t_ns - last_reinit_ns_) < options_.gps_reinit_min_interval_s) {
    // Lost again this soon after starting again: not the start, the sensors.
    SetStatus(NavStatus::kDiverged, "the filter refused " + std::to_string(gps_refused_run_) +
                                        " fixes over " + Fmt(span_s) + " s, " +
                                        Fmt(ToSeconds(fix.t_ns - last_reinit_ns_)) +
                                        " s after it was re-initialised");
    return;
  }
  // The filter has refused every fix for gps_reinit_after_s while nothing says the GPS is wrong:
  // its own state is (an attitude that the start got wrong, an overconfident covariance after a
  // restore). Start again from GPS + IMU over the last init.gps_window_s; when that cannot start
  // yet (too slow for a course), the next refused fix tries again.
  reinit_cause_ = "re-initialised from GPS + IMU: the filter refused " +
                  std::to_string(gps_refused_run_) + " fixes over " + Fmt(span_s) + " s";
  TryInitialise();  // StartFilter takes reinit_cause_ into the status stream
  if (!reinit_cause_.empty()) {
    reinit_cause_.clear();
    return;
  }
  Reinitialised();
}

void Navigator::ProcessFrame(const CameraFrame& frame) {
  if (zupt_) zupt_->OnFrame(frame);
  if (!est_) {
    Refuse(frame.t_ns, SensorKind::kCamera, RefusalCause::kNotInitialised,
           "navigator still initialising");
    return;
  }
  if (!msckf_ && !paper_) {
    if (est_options_.visual.mode != VisualMode::kNone && !camera_) {
      Refuse(frame.t_ns, SensorKind::kCamera, RefusalCause::kNoCalibration,
             "camera frames without a calibration");
    }
    return;
  }
  if (status_ == NavStatus::kDiverged) return;
  est_->PropagateTo(frame.t_ns);
  if (gate_) gate_->OnFrame(frame);
  std::vector<UpdateReport> reports =
      msckf_ ? msckf_->ProcessFrame(*est_, frame) : paper_->ProcessFrame(*est_, frame);
  if (keyframes_ && msckf_) keyframes_->AfterFrame(*est_);
  ++stats_.camera_frames;
  for (const UpdateReport& r : reports) {
    if (r.accepted) {
      last_visual_fused_ns_ = frame.t_ns;
      out_stale_ = true;
    }
    Report(r);
  }
  CheckHealth();
  UpdateStatus();
}

void Navigator::Report(const UpdateReport& report) {
  if (sink_) sink_->OnUpdate(report);
  // Fixes refused since they jumped are no evidence against the filter (GpsJumped).
  const bool jumped_gps = gps_run_jumped_ && (report.kind == MeasurementKind::kGpsPosition ||
                                              report.kind == MeasurementKind::kGpsVelocity);
  if (report.dof > 0 && std::isfinite(report.nis) && !jumped_gps) {
    innovations_.push_back({report.t_ns, report.nis / report.dof, report.accepted});
  }
  const TimeNs window = FromSeconds(options_.divergence.window_s);
  while (!innovations_.empty() && report.t_ns - innovations_.front().t_ns > window) {
    innovations_.pop_front();
  }
  const int n = static_cast<int>(innovations_.size());
  if (n < options_.divergence.min_innovations || status_ == NavStatus::kDiverged) return;
  // A static start meeting the first GPS of a take-off rejects fixes until the ground speed
  // gives the course and the GPS + IMU start replaces it: the start's end, not a divergence.
  if (heading_from_gps_pending_) return;
  double sum = 0.0;
  for (const Innovation& in : innovations_) {
    if (in.accepted) return;
    sum += in.nis_per_dof;
  }
  if (sum / n > options_.divergence.nis_ratio) {
    SetStatus(NavStatus::kDiverged,
              "innovations: all " + std::to_string(n) + " updates of the last " +
                  Fmt(options_.divergence.window_s) + " s rejected, mean NIS/dof " + Fmt(sum / n));
  }
}

void Navigator::CheckHealth() {
  if (status_ == NavStatus::kDiverged) return;
  const NominalState& x = est_->state();
  const Matrix15d& P = est_->CoreCovariance();
  if (!x.p_NB.allFinite() || !x.v_B.allFinite() || !x.q_BN.coeffs().allFinite() ||
      !x.beta_a.allFinite() || !x.beta_w.allFinite()) {
    SetStatus(NavStatus::kDiverged, "non-finite state");
    return;
  }
  if (!P.allFinite()) {
    SetStatus(NavStatus::kDiverged, "non-finite covariance");
    return;
  }
  if (P.diagonal().minCoeff() <= 0.0) {
    SetStatus(NavStatus::kDiverged, "covariance not positive definite (diagonal)");
    return;
  }
  const double var_p = P.block<3, 3>(I::kP, I::kP).diagonal().maxCoeff();
  if (var_p > options_.divergence.max_position_sigma_m * options_.divergence.max_position_sigma_m) {
    SetStatus(NavStatus::kDiverged, "position σ above navigator.divergence.max_position_sigma_m");
    return;
  }
  // The full positive-definiteness test every few samples (it costs about a propagation step).
  if (++health_counter_ % 16 == 0) {
    const Eigen::LLT<Matrix15d> llt(P);
    if (llt.info() != Eigen::Success) {
      SetStatus(NavStatus::kDiverged, "covariance not positive definite");
    }
  }
}

void Navigator::SetStatus(NavStatus status, const std::string& cause) {
  if (status == status_) return;
  status_ = status;
  const TimeNs t = est_ ? est_->state().t_ns : horizon_ns_;
  if (status == NavStatus::kDiverged) {
    diverged_cause_ = cause;
    diverged_at_ns_ = t;
  }
  if (sink_) sink_->OnStatus(status, t, cause);
}

void Navigator::UpdateStatus() {
  if (status_ == NavStatus::kDiverged || !est_) return;
  const TimeNs t = est_->state().t_ns;
  if (last_gps_fused_ns_ >= 0 && t - last_gps_fused_ns_ <= FromSeconds(options_.gps_timeout_s)) {
    SetStatus(NavStatus::kGpsAided);
  } else if (last_visual_fused_ns_ >= 0 &&
             t - last_visual_fused_ns_ <= FromSeconds(options_.visual_timeout_s)) {
    SetStatus(NavStatus::kVisualInertial);
  } else {
    SetStatus(NavStatus::kDeadReckoning);
  }
}

void Navigator::StartFilter(const NominalState& x0, const Matrix15d* P0, InitSource source) {
  est_ = P0 ? std::make_unique<Estimator>(est_options_, imu_noise_, x0, *P0)
            : std::make_unique<Estimator>(est_options_, imu_noise_, x0);
  msckf_.reset();
  paper_.reset();
  if (camera_ && est_options_.visual.mode != VisualMode::kNone) {
    const Camera camera(*camera_);
    if (est_options_.visual.mode == VisualMode::kMsckf) {
      msckf_ = std::make_unique<MsckfUpdater>(est_options_.visual, camera, pixel_sigma_px_);
      if (keyframes_) {
        keyframes_->Reset();  // a new filter: a new chain
        msckf_->SetCloneLeavingHook(
            [this](const Estimator& est, int j) { keyframes_->OnCloneLeaving(est, j); });
      }
    } else if (est_options_.visual.mode == VisualMode::kPaper) {
      paper_ = std::make_unique<PaperUpdater>(est_options_.visual, camera, pixel_sigma_px_);
    }
  }
  if (!reinit_cause_.empty()) {
    SetStatus(NavStatus::kInitialising, reinit_cause_);
    reinit_cause_.clear();
  }
  init_source_ = source;
  start_ns_ = x0.t_ns;
  init_imu_.clear();
  init_gps_.clear();
  innovations_.clear();
  out_stale_ = true;
  SetStatus(NavStatus::kDeadReckoning);
}

void Navigator::Restart(const std::string& reason) {
  (void)reason;
  if (newest_imu_) AdvanceHorizon(newest_imu_->t_ns);
  buffer_.clear();
  pending_imu_.clear();
  est_.reset();
  msckf_.reset();
  paper_.reset();
  if (keyframes_) keyframes_->Reset();
  given_x0_.reset();  // a given state is a start, not a state to return to
  init_imu_.clear();
  init_gps_.clear();
  innovations_.clear();
  newest_imu_.reset();
  horizon_ns_ = -1;
  last_gps_fused_ns_ = last_visual_fused_ns_ = -1;
  baro_fused_ns_ = airspeed_fused_ns_ = mag_fused_ns_ = sideslip_fused_ns_ = -1;
  if (zupt_) zupt_->Reset();
  ++stats_.restarts;
  if (status_ != NavStatus::kDiverged) SetStatus(NavStatus::kInitialising);
}

// The tilt error of an alignment R̂ u_N = f_B: δθ = J (δβ_a + n_f + R̂ δu), J = −[f]×/|f|²
// (left attitude error in B, math.md §3.1), so the tilt is correlated with the accelerometer
// bias exactly as the filter will need to separate them.
Matrix15d Navigator::InitialCovariance(const Vector3d& f_B, const Matrix3d& R_BN,
                                       const Matrix3d& S_u, double sigma_f, double sigma_yaw,
                                       const Matrix3d& P_p, const Matrix3d& P_v_N,
                                       const Matrix3d& P_bw) const {
  const InitialSigmas& s0 = est_options_.initial;
  const Vector3d g_N = est_options_.g_N;
  Matrix15d P = Matrix15d::Zero();
  const Matrix3d J = -Skew(f_B) / f_B.squaredNorm();
  const Matrix3d P_ba = Matrix3d::Identity() * s0.beta_a_mps2 * s0.beta_a_mps2;
  const Matrix3d S_w =
      P_ba + Matrix3d::Identity() * sigma_f * sigma_f + R_BN * S_u * R_BN.transpose();
  const Vector3d yaw_axis = (R_BN * (-g_N)).normalized();
  P.block<3, 3>(I::kP, I::kP) = P_p;
  P.block<3, 3>(I::kTheta, I::kTheta) =
      J * S_w * J.transpose() + sigma_yaw * sigma_yaw * yaw_axis * yaw_axis.transpose();
  P.block<3, 3>(I::kTheta, I::kBetaA) = J * P_ba;
  P.block<3, 3>(I::kBetaA, I::kTheta) = (J * P_ba).transpose();
  P.block<3, 3>(I::kBetaA, I::kBetaA) = P_ba;
  P.block<3, 3>(I::kBetaW, I::kBetaW) = P_bw;
  if (est_options_.velocity_error_frame() == VelocityErrorFrame::kWorld) {
    P.block<3, 3>(I::kV, I::kV) = P_v_N;
  } else {
    P.block<3, 3>(I::kV, I::kV) = R_BN * P_v_N * R_BN.transpose();  // attitude coupling dropped
  }
  // A tiny floor keeps P positive definite where a direction has no uncertainty by
  // construction (e.g. tilt about f).
  P.diagonal().array() += 1e-12;
  return Matrix15d(0.5 * (P + P.transpose()));
}

double Navigator::StartHeadingSigmaRad(double ground_speed_mps) const {
  const NavInitOptions& o = options_.init;
  double var = std::pow(o.heading_sigma_deg * kDegToRad, 2);
  // The latest pitot sample read below its range: on the ground (taxiing), no crab.
  const bool not_flying =
      last_pitot_.t_ns >= 0 && last_pitot_.indicated_mps < est_options_.airspeed.min_mps;
  if (!not_flying && o.crab_wind_sigma_mps > 0.0) {
    var += std::pow(std::atan2(o.crab_wind_sigma_mps, std::max(ground_speed_mps, 1e-3)), 2);
  }
  return std::sqrt(var);
}

void Navigator::GyroBiasInFlight(const Vector3d& v_N, const Vector3d& a_N, const Matrix3d& P_a,
                                 const Matrix3d& R_BN, Vector3d* beta_w, Matrix3d* P_bw) const {
  // Under the assumptions the GPS start already makes (constant acceleration over the window,
  // coordinated flight), the body turns with its flight path: ω_N = v × a / |v|², constant. The
  // gyro then measures ω_B = R_BN ω_N plus its bias and white noise over the whole GPS window.
  // Whether the rate was constant is tested per axis: the sample variance of ω_m over n samples
  // against χ²_{n−1} of pure gyro noise. If it was not (a roll-in, turbulence, vibration), or
  // the implied bias is implausible under its prior, the prior stays.
  const NavInitOptions& o = options_.init;
  const InitialSigmas& s0 = est_options_.initial;
  if (init_gps_.empty() || init_imu_.size() < 3) return;
  const TimeNs t_first = init_gps_.front().t_ns;
  Vector3d sum = Vector3d::Zero(), sum2 = Vector3d::Zero();
  int n = 0;
  TimeNs t_lo = -1, t_hi = -1;
  for (const ImuSample& s : init_imu_) {
    if (s.t_ns < t_first) continue;
    sum += s.w_B;
    sum2 += s.w_B.cwiseProduct(s.w_B);
    if (t_lo < 0) t_lo = s.t_ns;
    t_hi = s.t_ns;
    ++n;
  }
  if (n < 3 || t_hi <= t_lo) return;
  const double span_s = ToSeconds(t_hi - t_lo);
  const double dt_s = span_s / (n - 1);
  const Vector3d mean = sum / n;
  const Vector3d var =
      ((sum2 - n * mean.cwiseProduct(mean)) / (n - 1)).cwiseMax(0.0);  // sample variance
  const double ng = imu_noise_.gyro_noise_density;
  const double noise_var = ng * ng / dt_s;  // per-sample variance of the white rate noise
  const double limit = ChiSquareQuantile(o.gyro_constant_probability, n - 1) / (n - 1);
  if ((var / noise_var).maxCoeff() > limit) return;

  const double v2 = v_N.squaredNorm();
  const Vector3d w_N = v_N.cross(a_N) / v2;
  const Matrix3d Sv = Skew(v_N) / v2;
  const Matrix3d P_wN = Sv * P_a * Sv.transpose();
  constexpr double kEarthRate = 7.292115e-5;  // rad/s, not modelled by the filter
  const Vector3d b = mean - R_BN * w_N;       // = mean - w_B
  // R_BN is itself uncertain (tilt from the accelerometer with its bias prior, heading σ):
  // δ(R_BN ω_N) = [R_BN ω_N]× δθ, with an isotropic bound on the attitude variance.
  const Vector3d w_B = R_BN * w_N;
  const double g = est_options_.g_N.norm();
  const double att_var = (s0.beta_a_mps2 * s0.beta_a_mps2 + P_a.trace() / 3.0) / (g * g) +
                         std::pow(StartHeadingSigmaRad(std::sqrt(v2)), 2);
  const Matrix3d P = R_BN * P_wN * R_BN.transpose() + att_var * Skew(w_B) * Skew(w_B).transpose() +
                     Matrix3d::Identity() * (ng * ng / span_s + kEarthRate * kEarthRate);
  const double prior_var = s0.beta_w_rps * s0.beta_w_rps;
  if (b.squaredNorm() / prior_var > ChiSquareQuantile(o.gyro_constant_probability, 3)) return;
  *beta_w = b;
  *P_bw = 0.5 * (P + P.transpose());
}

void Navigator::TryInitialise() {
  const NavInitOptions& o = options_.init;
  const Vector3d g_N = est_options_.g_N;
  const double g = g_N.norm();
  if (init_imu_.empty()) return;
  const ImuSample last_imu = init_imu_.back();
  const TimeNs t_k = last_imu.t_ns;
  const InitialSigmas& s0 = est_options_.initial;
  const double na = imu_noise_.accel_noise_density;

  // Mean specific force over the last `avg_s`, rotated into the body frame of the last sample
  // with the gyro (R_B(k+1)B(k) = Exp(-ω dt)), and the mean rate.
  auto mean_imu = [&](double avg_s, Vector3d* f_B, Vector3d* w_B, Vector3d* f_std, Vector3d* w_std,
                      double* span_s) {
    Matrix3d M = Matrix3d::Identity();
    Vector3d sf = Vector3d::Zero(), sw = Vector3d::Zero();
    Vector3d sf2 = Vector3d::Zero(), sw2 = Vector3d::Zero();
    int n = 0;
    TimeNs t_first = t_k;
    for (auto it = init_imu_.rbegin(); it != init_imu_.rend(); ++it) {
      if (ToSeconds(t_k - it->t_ns) > avg_s) break;
      if (it != init_imu_.rbegin()) {
        const auto next = std::prev(it);  // the later sample
        M = M * Exp(-it->w_B * ToSeconds(next->t_ns - it->t_ns));
      }
      const Vector3d f = M * it->a_B;
      sf += f;
      sf2 += f.cwiseProduct(f);
      sw += it->w_B;
      sw2 += it->w_B.cwiseProduct(it->w_B);
      t_first = it->t_ns;
      ++n;
    }
    *f_B = sf / n;
    *w_B = sw / n;
    *f_std = (sf2 / n - f_B->cwiseProduct(*f_B)).cwiseMax(0.0).cwiseSqrt();
    *w_std = (sw2 / n - w_B->cwiseProduct(*w_B)).cwiseMax(0.0).cwiseSqrt();
    *span_s = ToSeconds(t_k - t_first);
    return n;
  };

  // In flight with GPS: quadratic fit p(τ) = p + v τ + ½ a τ² (τ = t − t_last) per axis over the
  // window's fixes (their velocity too, when they carry one).
  if ((o.mode == NavInitMode::kAuto || o.mode == NavInitMode::kGps) && init_gps_.size() >= 3 &&
      ToSeconds(init_gps_.back().t_ns - init_gps_.front().t_ns) >= 0.75 * o.gps_window_s) {
    const GpsFix& last = init_gps_.back();
    Vector3d p, v, a;
    Matrix3d P_p = Matrix3d::Zero(), P_v = Matrix3d::Zero(), P_a = Matrix3d::Zero();
    bool ok = true;
    for (int axis = 0; axis < 3 && ok; ++axis) {
      Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
      Vector3d b = Vector3d::Zero();
      for (const GpsFix& f : init_gps_) {
        const double tau = ToSeconds(f.t_ns - last.t_ns);
        const double w = 1.0 / f.R_p(axis, axis);
        const Vector3d h(1.0, tau, 0.5 * tau * tau);
        A += w * h * h.transpose();
        b += w * h * f.p_N[axis];
        if (f.v_N && est_options_.gps.use_velocity) {
          const double wv = 1.0 / f.R_v(axis, axis);
          const Vector3d hv(0.0, 1.0, tau);
          A += wv * hv * hv.transpose();
          b += wv * hv * (*f.v_N)[axis];
        }
      }
      const Eigen::FullPivLU<Matrix3d> lu(A);
      if (!lu.isInvertible()) {
        ok = false;
        break;
      }
      const Matrix3d C = lu.inverse();
      const Vector3d x = C * b;
      p[axis] = x[0];
      v[axis] = x[1];
      a[axis] = x[2];
      P_p(axis, axis) = C(0, 0);
      P_v(axis, axis) = C(1, 1);
      P_a(axis, axis) = C(2, 2);
    }
    const Vector3d up = -g_N / g;
    const Vector3d v_h = v - v.dot(up) * up;
    Vector3d f_B, w_B, f_std, w_std;
    double span_s = 0.0;
    const int n = mean_imu(o.accel_average_s, &f_B, &w_B, &f_std, &w_std, &span_s);
    const double course_sigma_rad =
        std::sqrt((P_v(0, 0) + P_v(1, 1) + P_v(2, 2)) / 3.0) / std::max(v_h.norm(), 1e-9);
    if (ok && v_h.norm() >= o.min_ground_speed_mps &&
        course_sigma_rad <= o.max_course_sigma_deg * kDegToRad && n >= 2 &&
        span_s >= 0.5 * o.accel_average_s) {
      const double dt_s = ToSeconds(t_k - last.t_ns);  // ≤ 0: the IMU sample at or before it
      const Vector3d u_N = a - g_N;
      const Matrix3d R_BN = Triad(f_B, u_N, Vector3d::UnitX(), v);
      NominalState x0;
      x0.t_ns = t_k;
      x0.q_BN = Eigen::Quaterniond(R_BN).normalized();
      const Vector3d v_k = v + a * dt_s;
      x0.v_B = R_BN * v_k;
      x0.p_NB =
          p + v * dt_s + 0.5 * a * dt_s * dt_s - R_BN.transpose() * est_options_.gps.lever_arm_B;
      const double sigma_f = na / std::sqrt(std::max(span_s, 1e-3));
      const double perp_var = (P_v(0, 0) + P_v(1, 1) + P_v(2, 2)) / 3.0;
      const double sigma_yaw =
          std::sqrt(perp_var / v_h.squaredNorm() + std::pow(StartHeadingSigmaRad(v_h.norm()), 2));
      Matrix3d P_bw = Matrix3d::Identity() * s0.beta_w_rps * s0.beta_w_rps;
      // The course turned over the window (from the fit's velocity at its two ends): the
      // constant acceleration does not hold, and the alignment over the window's IMU replaces
      // the fit's attitude (in_flight_alignment.h). On straight legs the fit's tilt, from the
      // last accel_average_s only, is the tighter one (a whole window's attitude also carries
      // the gyro bias's uncertainty over 4 s).
      const double span = ToSeconds(init_gps_.back().t_ns - init_gps_.front().t_ns);
      const Vector3d v0 = v - a * span;
      const Vector3d v0_h = v0 - v0.dot(up) * up;
      const double course_turn = std::atan2(up.dot(v0_h.cross(v_h)), v0_h.dot(v_h));
      if (o.in_flight_alignment && std::abs(course_turn) >= o.alignment_min_turn_deg * kDegToRad) {
        // The fit's attitude is the guess.
        InFlightAlignmentInputs in;
        in.g_N = g_N;
        in.lever_arm_B = est_options_.gps.lever_arm_B;
        in.use_velocity = est_options_.gps.use_velocity;
        in.sigma_beta_a_mps2 = s0.beta_a_mps2;
        in.sigma_heading_rad = StartHeadingSigmaRad(v_h.norm());
        in.R_BN_guess = R_BN;
        // The gyro bias prior: the window's mean rate minus the flight path's rotation when that
        // test passes (GyroBiasInFlight), else zero with the configured σ.
        in.P_beta_w = Matrix3d::Identity() * s0.beta_w_rps * s0.beta_w_rps;
        if (o.gyro_bias_from_window) {
          GyroBiasInFlight(v, a, P_a, R_BN, &in.beta_w_prior, &in.P_beta_w);
        }
        if (const std::optional<InFlightAlignment> al = AlignInFlight(init_gps_, init_imu_, in)) {
          const NominalState& xa = al->x;
          Matrix15d P0 = al->P;
          if (est_options_.velocity_error_frame() == VelocityErrorFrame::kBody) {
            // δv_B ≈ R_BN δv_N (the attitude coupling dropped, as for the fit's start).
            Matrix15d T = Matrix15d::Identity();
            T.block<3, 3>(I::kV, I::kV) = xa.q_BN.toRotationMatrix();
            P0 = T * al->P * T.transpose();
          }
          P0.diagonal().array() += 1e-12;
          StartFilter(xa, &P0, InitSource::kGps);
          est_->Propagate(last_imu);
          return;
        }
      }
      if (o.gyro_bias_from_window) {
        GyroBiasInFlight(v, a, P_a, R_BN, &x0.beta_w, &P_bw);
      }
      const Matrix15d P0 = InitialCovariance(f_B, R_BN, P_a, sigma_f, sigma_yaw, P_p, P_v, P_bw);
      StartFilter(x0, &P0, InitSource::kGps);
      est_->Propagate(last_imu);  // holds the input of the sample the filter starts at
      return;
    }
  }

  // Static alignment: the IMU at rest for static_s. Under auto, not while GPS is being
  // received or expected (ExpectGps): the heading of a vehicle at rest is unknown (no magnetometer
  // yet), and a static start with a guessed heading meets the first GPS velocities of the take-off
  // with a heading error far outside its σ (the real fixed-wing log diverged at 94.8 s that way);
  // the GPS + IMU start above takes over once the ground speed gives the course.
  if (o.mode == NavInitMode::kStatic ||
      (o.mode == NavInitMode::kAuto && init_gps_.empty() && !gps_expected_)) {
    Vector3d f_B, w_B, f_std, w_std;
    double span_s = 0.0;
    const int n = mean_imu(o.static_s, &f_B, &w_B, &f_std, &w_std, &span_s);
    if (n < 2 || span_s < 0.95 * o.static_s) return;
    if (std::abs(f_B.norm() - g) > o.static_accel_tol_mps2 ||
        f_std.maxCoeff() > o.static_accel_tol_mps2 || w_std.maxCoeff() > o.static_gyro_tol_rps) {
      return;
    }
    StartStatic(last_imu, f_B, w_B, f_std, span_s, n, /*at_rest=*/true);
  }
}

bool Navigator::StartFromLookAhead(const ImuSample& first) {
  // Without GPS in sight, the filter can start at the very first sample: the IMU samples of
  // the delay window ahead of the horizon are already buffered. Their mean specific force,
  // rotated into the first body frame with the gyro (R_BkBj = Π Exp(ω dt)), gives roll and
  // pitch when it is close to |g| (a vehicle at rest or hovering: not accelerating).
  const NavInitOptions& o = options_.init;
  if (o.mode == NavInitMode::kGps || !init_gps_.empty() ||
      (o.mode == NavInitMode::kAuto && gps_expected_)) {
    return false;
  }
  for (const auto& item : buffer_) {
    if (item->rank == 1) return false;  // a fix is coming: the GPS initialisation will do
  }
  if (pending_imu_.empty()) return false;
  const double span_s = ToSeconds(pending_imu_.back().t_ns - first.t_ns);
  if (span_s < 0.5 * options_.delay_window_s || span_s <= 0.0) return false;
  Matrix3d M = Matrix3d::Identity();
  Vector3d sf = first.a_B, sw = first.w_B;
  Vector3d sf2 = first.a_B.cwiseProduct(first.a_B), sw2 = first.w_B.cwiseProduct(first.w_B);
  const ImuSample* prev = &first;
  int n = 1;
  for (const ImuSample& s : pending_imu_) {
    M = M * Exp(prev->w_B * ToSeconds(s.t_ns - prev->t_ns));
    const Vector3d f = M * s.a_B;
    sf += f;
    sf2 += f.cwiseProduct(f);
    sw += s.w_B;
    sw2 += s.w_B.cwiseProduct(s.w_B);
    prev = &s;
    ++n;
  }
  const Vector3d f_B = sf / n, w_B = sw / n;
  const Vector3d f_std = (sf2 / n - f_B.cwiseProduct(f_B)).cwiseMax(0.0).cwiseSqrt();
  const Vector3d w_std = (sw2 / n - w_B.cwiseProduct(w_B)).cwiseMax(0.0).cwiseSqrt();
  const double g = est_options_.g_N.norm();
  if (std::abs(f_B.norm() - g) > o.static_accel_tol_mps2) return false;
  const bool at_rest =
      f_std.maxCoeff() <= o.static_accel_tol_mps2 && w_std.maxCoeff() <= o.static_gyro_tol_rps;
  StartStatic(first, f_B, w_B, f_std, span_s, n, at_rest);
  return true;
}

void Navigator::StartStatic(const ImuSample& at, const Vector3d& f_B, const Vector3d& w_B,
                            const Vector3d& f_std, double span_s, int n, bool at_rest) {
  const NavInitOptions& o = options_.init;
  const Vector3d g_N = est_options_.g_N;
  const InitialSigmas& s0 = est_options_.initial;
  // Yaw is the gauge: body x towards N's first horizontal axis.
  const Vector3d up = -g_N.normalized();
  Vector3d h = Vector3d::UnitX() - up.x() * up;
  if (h.norm() < 0.1) h = Vector3d::UnitY() - up.y() * up;
  const Matrix3d R_BN = Triad(f_B, -g_N, Vector3d::UnitX(), h);
  NominalState x0;
  x0.t_ns = at.t_ns;
  x0.q_BN = Eigen::Quaterniond(R_BN).normalized();
  Matrix3d P_p = Matrix3d::Identity() * s0.p_m * s0.p_m;
  if (!init_gps_.empty()) {
    Vector3d mean = Vector3d::Zero();
    for (const GpsFix& f : init_gps_) mean += f.p_N;
    x0.p_NB = mean / static_cast<double>(init_gps_.size()) -
              R_BN.transpose() * est_options_.gps.lever_arm_B;
    P_p = init_gps_.back().R_p;
  }
  // At rest the gyro measures its bias (σ: its noise over the period and the Earth's rate, not
  // modelled); vibrating or hovering, the mean rate is not the bias and the prior stays.
  constexpr double kEarthRate = 7.292115e-5;  // rad/s
  const double ng = imu_noise_.gyro_noise_density;
  double sigma_bw = s0.beta_w_rps;
  if (at_rest) {
    x0.beta_w = w_B;
    sigma_bw = std::sqrt(ng * ng / span_s + kEarthRate * kEarthRate);
  }
  const double sv = at_rest ? o.static_velocity_sigma_mps : o.moving_velocity_sigma_mps;
  // The noise of the mean specific force: the white noise, or the vibration when larger.
  const double sigma_f = std::max(imu_noise_.accel_noise_density / std::sqrt(span_s),
                                  f_std.maxCoeff() / std::sqrt(static_cast<double>(n)));
  const Matrix15d P0 = InitialCovariance(
      f_B, R_BN, Matrix3d::Zero(), sigma_f, o.static_yaw_sigma_deg * kDegToRad, P_p,
      Matrix3d::Identity() * sv * sv, Matrix3d::Identity() * sigma_bw * sigma_bw);
  StartFilter(x0, &P0, InitSource::kStatic);
  est_->Propagate(at);
  // The heading of a static start is a guess (the gauge without GPS): under auto, GPS motion
  // later replaces the whole start by the GPS + IMU one (ProcessGps).
  heading_from_gps_pending_ = o.mode == NavInitMode::kAuto;
}

void Navigator::RepredictOutput() {
  x_out_ = est_->state();
  P_out_ = est_->CoreCovariance();
  out_last_imu_ = est_->last_imu();
  out_stale_ = false;
  for (const ImuSample& s : pending_imu_) StepOutput(s);
}

void Navigator::StepOutput(const ImuSample& imu) {
  // The same step as Estimator::Propagate: the mean of the held and the new sample.
  if (out_last_imu_ && imu.t_ns > x_out_.t_ns) {
    const Vector3d w_m = 0.5 * (out_last_imu_->w_B + imu.w_B);
    const Vector3d a_m = 0.5 * (out_last_imu_->a_B + imu.a_B);
    const ImuStepInput u{w_m - x_out_.beta_w, a_m - x_out_.beta_a,
                         ToSeconds(imu.t_ns - x_out_.t_ns)};
    const NominalState x_next = PropagateNominal(x_out_, u, est_options_.g_N);
    const VelocityErrorFrame frame = est_options_.velocity_error_frame();
    const ErrorTransition phi = ComputeErrorTransition(x_out_, x_next, u, est_options_.g_N, frame);
    const Matrix15d Q_d = DiscreteProcessNoise(x_out_, imu_noise_, u.dt_s, frame);
    x_out_ = x_next;
    x_out_.t_ns = imu.t_ns;
    PropagateCoreCovariance(phi, Q_d, P_out_);
  }
  out_last_imu_ = imu;
}

void Navigator::EmitOutput() {
  if (!sink_ || !newest_imu_) return;
  NavOutput out;
  out.estimate = MakeEstimateSample(x_out_, P_out_, est_options_.velocity_error_frame());
  out.estimate.t_ns = newest_imu_->t_ns;
  out.status = status_;
  out.filter_t_ns = est_->state().t_ns;
  if (keyframes_) out.keyframe = keyframes_->Newest(*est_);
  sink_->OnEstimate(out);
}

void Navigator::MaybeZupt(TimeNs t_ns) {
  if (!zupt_ || !est_ || status_ == NavStatus::kDiverged) return;
  const ZuptOptions& o = options_.zupt;
  if (start_ns_ != zupt_armed_start_ns_) {  // a new start: a new static period
    zupt_armed_start_ns_ = start_ns_;
    zupt_moved_ = false;
    zupt_last_ns_ = t_ns;
    Vector3d w, var;
    zupt_->TakeRateMean(&w, &var);
    return;
  }
  if (ToSeconds(t_ns - zupt_last_ns_) < o.interval_s) return;
  zupt_last_ns_ = t_ns;
  Vector3d w_mean = Vector3d::Zero(), w_var = Vector3d::Zero();
  const int n_w = zupt_->TakeRateMean(&w_mean, &w_var);
  // static_start: the detector is trusted only while the vehicle has not moved since a static
  // initialisation; a start from GPS in flight never fires it.
  if (o.mode == ZuptMode::kStaticStart && (init_source_ != InitSource::kStatic || zupt_moved_)) {
    return;
  }
  const ZuptDecision d = zupt_->Decide(t_ns);
  if (!d.stationary) {
    if (d.moving) zupt_moved_ = true;
    return;
  }
  const int n = est_->ErrorSize();
  const LinearMeasurement v =
      ZeroVelocityMeasurement(est_->state(), est_options_.velocity_error_frame(), n);
  const bool rate = o.angular_rate && n_w > 0;
  const int rows = rate ? 6 : 3;
  Eigen::MatrixXd H(rows, n);
  Eigen::VectorXd r(rows);
  Eigen::MatrixXd R = Eigen::MatrixXd::Zero(rows, rows);
  H.topRows(3) = v.H;
  r.head(3) = v.r;
  R.topLeftCorner(3, 3).diagonal().setConstant(o.velocity_sigma_mps * o.velocity_sigma_mps);
  if (rate) {
    const LinearMeasurement w = ZeroRateMeasurement(est_->state(), w_mean, n);
    H.bottomRows(3) = w.H;
    r.tail(3) = w.r;
    // The mean's noise, a rotation the cue cannot see, and the Earth's rate (not modelled).
    constexpr double kEarthRate = 7.292115e-5;  // rad/s
    const double unseen2 = d.rate_bound_rps * d.rate_bound_rps + kEarthRate * kEarthRate;
    R.bottomRightCorner(3, 3).diagonal() = w_var.array() + unseen2;
  }
  const double gate = o.gate_probability >= 1.0 ? std::numeric_limits<double>::infinity()
                                                : ChiSquareQuantile(o.gate_probability, rows);
  UpdateReport rep = est_->Update(H, r, R, gate, MeasurementKind::kZupt);
  rep.t_ns = t_ns;
  if (rep.accepted) {
    ++stats_.zupt_updates;
    out_stale_ = true;
  } else {
    zupt_moved_ = true;  // v = 0 contradicts the filter: not at rest after all
  }
  // Reported, but kept out of the divergence test: a wrong rest decision is the detector's
  // failure, not the filter's.
  if (sink_) sink_->OnUpdate(rep);
}

}  // namespace vigil
