// When is the vehicle at rest? The stationarity detector behind the Navigator's zero-velocity
// update (docs/estimator.md "Zero-velocity update"). It sees the measurements in time order at
// the filter horizon and combines three cues:
//  * camera (when frames come with a calibration): the median displacement of the features
//    tracked across the last window_s is within the pixel noise. Decisive when present: a
//    multirotor on the ground vibrates its IMU as much as in flight (EuRoC), and a fixed-wing in
//    steady straight flight has a quiet IMU but a ground that moves by tens of pixels.
//  * IMU (used only without a camera cue): the per-axis spread of specific force and angular
//    rate over window_s is within imu_std_factor times the white noise of one sample
//    (noise density × √rate). It cannot tell rest from steady straight flight, which is why the
//    default mode only trusts it after a static start.
//  * GPS: a recent fix whose speed is significantly above max_gps_speed_mps vetoes.
// Memory is bounded by window_s.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "vigil/core/enum_names.h"
#include "vigil/core/time.h"
#include "vigil/sensors/types.h"

namespace vigil {

/// When the zero-velocity update may fire (ZuptOptions::mode).
enum class ZuptMode { kStaticStart, kAlways, kOff };
constexpr std::array<EnumName<ZuptMode>, 3> EnumNames(ZuptMode) {
  return {{{ZuptMode::kStaticStart, "static_start"},
           {ZuptMode::kAlways, "always"},
           {ZuptMode::kOff, "off"}}};
}

struct ZuptOptions {
  /// static_start: only after a static initialisation, until the first evidence of motion;
  /// always: whenever the detector says so (ground vehicles, hovering with a camera); off.
  ZuptMode mode = ZuptMode::kStaticStart;
  double window_s = 0.5;             ///< cues judged over this long, s
  double interval_s = 0.1;           ///< at most one ZUPT per interval (non-overlapping means), s
  double imu_std_factor = 2.0;       ///< IMU at rest: spread ≤ this × the per-sample white noise
  double flow_sigma_factor = 3.0;    ///< camera at rest: median flow ≤ this × √2 × pixel σ
  int min_tracks = 10;               ///< features tracked over the window for a camera cue
  double max_gps_speed_mps = 0.5;    ///< a fix faster than this (by 3σ) vetoes
  double velocity_sigma_mps = 0.01;  ///< σ of v = 0 per axis (rotor jiggle, a wheel's creep), m/s
  bool angular_rate = true;          ///< also fuse ω̄ = β_ω (the gyro bias at rest)
  double gate_probability = 0.9999;  ///< χ² gate quantile; 1 disables the gate

  template <class V>
  void Visit(V& v) {
    v("mode", mode, "static_start | always | off: when the zero-velocity update may fire");
    v("window_s", window_s, "stationarity judged over this long, s");
    v("interval_s", interval_s, "at most one zero-velocity update per interval, s");
    v("imu_std_factor", imu_std_factor,
      "IMU at rest: spread of f and ω at most this × the per-sample white noise");
    v("flow_sigma_factor", flow_sigma_factor,
      "camera at rest: median feature flow over the window at most this × √2 × pixel σ");
    v("min_tracks", min_tracks, "features tracked over the window for a camera decision");
    v("max_gps_speed_mps", max_gps_speed_mps, "a GPS speed above this (by 3σ) vetoes, m/s");
    v("velocity_sigma_mps", velocity_sigma_mps, "σ of the zero-velocity pseudo-measurement, m/s");
    v("angular_rate", angular_rate, "also fuse the zero angular rate (gyro bias)");
    v("gate_probability", gate_probability, "χ² gate quantile; 1 = no gate");
  }
  void Validate(const std::string& where) const;
};

/// Which cue decided.
enum class ZuptCue { kNone, kImu, kCamera, kGps };

struct ZuptDecision {
  bool stationary = false;
  /// Positive evidence of motion (camera flow, GPS speed; the IMU's spread only without a
  /// camera): ends a static start.
  bool moving = false;
  ZuptCue cue = ZuptCue::kNone;
  /// Bound on an angular rate the deciding cue cannot see, rad/s (camera: the flow threshold
  /// over the window; IMU: 0).
  double rate_bound_rps = 0.0;
};

class ZuptDetector {
 public:
  /// `focal_px`: the camera's focal length (none: frames are ignored); `gps_valid_s`: a fix is
  /// evidence this long.
  ZuptDetector(const ZuptOptions& options, double accel_noise_density, double gyro_noise_density,
               std::optional<double> focal_px, double pixel_sigma_px, double gps_valid_s);

  void OnImu(const ImuSample& imu);
  void OnFrame(const CameraFrame& frame);
  void OnGps(const GpsFix& fix);
  /// The decision at t_ns (the newest processed sample).
  ZuptDecision Decide(TimeNs t_ns) const;
  /// Mean gyro reading since the last call, and the variance of that mean per axis (the spread
  /// of the samples over the window, divided by their number). Returns the number of samples
  /// (0: no rate measurement).
  int TakeRateMean(Eigen::Vector3d* mean, Eigen::Vector3d* var_of_mean);
  /// The last camera decision's median flow over the window, px (NaN if none).
  double last_flow_px() const { return flow_px_; }
  void Reset();

 private:
  struct Frame {
    TimeNs t_ns = 0;
    std::vector<std::pair<std::uint64_t, Eigen::Vector2d>> xn;  // sorted by id
  };
  ZuptOptions o_;
  double na_, ng_;
  std::optional<double> focal_px_;
  double pixel_sigma_px_;
  double gps_valid_s_;
  std::deque<ImuSample> imu_;
  std::deque<Frame> frames_;
  // Latest camera decision.
  TimeNs flow_t_ns_ = -1;
  bool flow_still_ = false;
  double flow_px_ = 0.0;
  // Latest GPS evidence.
  std::optional<GpsFix> last_fix_;
  TimeNs gps_moving_t_ns_ = -1;
  // Gyro sums since TakeRateMean.
  Eigen::Vector3d w_sum_ = Eigen::Vector3d::Zero();
  int w_n_ = 0;
};

}  // namespace vigil
