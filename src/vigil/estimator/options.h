// Options of the error-state Kalman filter (math.md §2–3, §7.1). Defaults are scenarios.md §1:
// the filter noise matches the simulator, P0 covers the true initial biases.
#pragma once

#include <Eigen/Core>
#include <array>
#include <limits>
#include <string>

#include "vigil/core/enum_names.h"
#include "vigil/estimator/state.h"
#include "vigil/estimator/update.h"
#include "vigil/estimator/visual_options.h"
#include "vigil/sensors/types.h"

namespace vigil {

struct InitialSigmas {
  double p_m = 0.1;
  double theta_deg = 0.1;
  double v_mps = 0.1;
  double beta_a_mps2 = 0.5;
  double beta_w_rps = 0.05;

  template <class V>
  void Visit(V& v) {
    v("p_m", p_m, "initial position σ per axis, m");
    v("theta_deg", theta_deg, "initial attitude σ per axis, deg");
    v("v_mps", v_mps, "initial velocity σ per axis, m/s");
    v("beta_a_mps2", beta_a_mps2, "initial accelerometer-bias σ per axis, m/s²");
    v("beta_w_rps", beta_w_rps, "initial gyro-bias σ per axis, rad/s");
  }
  void Validate(const std::string& where) const;
};

struct GpsUpdateOptions {
  bool enabled = true;
  bool use_velocity = false;         ///< fuse the fix's velocity when it has one
  double gate_probability = 0.9999;  ///< χ² gate quantile on every fix (dof 3); 1 disables the gate
  Eigen::Vector3d lever_arm_B = Eigen::Vector3d::Zero();  ///< antenna position in B, m (eq. 7.1)

  template <class V>
  void Visit(V& v) {
    v("enabled", enabled, "fuse GPS fixes");
    v("use_velocity", use_velocity, "also fuse GPS velocity when present");
    v("gate_probability", gate_probability, "χ² gate quantile per fix; 1 = no gate");
    v("lever_arm_B", lever_arm_B, "antenna position in the body frame, m");
  }
  void Validate(const std::string& where) const;
};

/// Barometer update (issue 12, docs/estimator.md "Air data"): z = h_p = u·p + b_h + n with u the
/// up direction (-g_N/|g_N|) and b_h the pressure-altitude offset, a random-walk state that enters
/// the state at the first sample, fully unknown (delayed initialisation: it is the height
/// difference the baro cannot know, so the first sample fixes b_h, not the height).
struct BaroUpdateOptions {
  bool enabled = true;
  /// Measurement σ, m. The white noise of a MEMS baro is 0.1–0.5 m, but turbulence and the
  /// static port's airspeed error make it correlated over seconds; the autopilots use 3–3.5 m
  /// with 5 Hz updates. 2 m at max_rate_hz: 0.5 m (the simulator's white noise) gated 740 of the
  /// real UMN Thor log's samples and made its GPS outages end diverged (docs/benchmarks.md).
  double sigma_m = 2.0;
  /// Use the data's own statement of the baro's noise when it has one (the simulator states its
  /// white noise).
  bool sigma_from_dataset = true;
  double offset_walk_m_per_sqrt_s = 0.05;  ///< random walk of b_h, m/√s (metres per hour)
  /// Prior σ of s, the fractional scale error of pressure-altitude changes against height
  /// changes: z = u·p + s·(u·p − h_ref) + b_h, h_ref the height of the first sample. Pressure
  /// altitude assumes the standard temperature; the real air is warmer or colder, and the
  /// height difference between two pressure levels scales with T/T_ISA (≈ 3.5 % per 10 K).
  /// 0.03: ±10 K off standard at 1σ, not fitted. 0 = no scale state.
  double scale_sigma0 = 0.03;
  double scale_walk_per_sqrt_s = 1e-4;  ///< random walk of s, 1/√s (the air mass changes)
  double max_rate_hz = 5.0;             ///< samples are fused at most this often, Hz
  double gate_probability = 0.9999;     ///< χ² gate quantile (dof 1); 1 = no gate
  double min_altitude_m = -1000.0;      ///< pressure altitudes outside are refused as absurd
  double max_altitude_m = 20000.0;

  template <class V>
  void Visit(V& v) {
    v("enabled", enabled, "fuse barometric pressure altitude (with an offset state)");
    v("sigma_m", sigma_m, "baro measurement σ, m");
    v("sigma_from_dataset", sigma_from_dataset,
      "prefer the data's baro σ when it states one (the simulator does)");
    v("offset_walk_m_per_sqrt_s", offset_walk_m_per_sqrt_s,
      "random walk of the pressure-altitude offset, m/√s");
    v("scale_sigma0", scale_sigma0,
      "prior σ of the fractional scale error of pressure-altitude changes (non-standard "
      "temperature: ≈ 0.035 per 10 K); 0 = not estimated");
    v("scale_walk_per_sqrt_s", scale_walk_per_sqrt_s, "random walk of that scale error, 1/√s");
    v("max_rate_hz", max_rate_hz, "baro samples fused at most this often, Hz");
    v("gate_probability", gate_probability, "χ² gate quantile (dof 1); 1 = no gate");
    v("min_altitude_m", min_altitude_m, "pressure altitude below this is refused, m");
    v("max_altitude_m", max_altitude_m, "pressure altitude above this is refused, m");
  }
  void Validate(const std::string& where) const;
};

/// The zero-sideslip pseudo-measurement: on, off, or auto (on where the data state that their
/// vehicle flies at zero sideslip: the simulator's fixed-wing flights; off for data that state
/// nothing, a real log, or deny it, a trajectory file's attitude).
enum class SideslipMode { kAuto, kOn, kOff };
constexpr std::array<EnumName<SideslipMode>, 3> EnumNames(SideslipMode) {
  return {{{SideslipMode::kAuto, "auto"}, {SideslipMode::kOn, "on"}, {SideslipMode::kOff, "off"}}};
}

/// Pitot airspeed update (issue 12): z = IAS·√(ρ₀/ρ) = |v_N − w − g| + n, the true airspeed, with
/// w the horizontal wind (two random-walk states entering at the first sample with wind_sigma0),
/// g the gust (two Gauss–Markov states: turbulence is correlated over seconds, and fused as white
/// noise it would hold a velocity error for as long) and ρ from the standard atmosphere at the
/// baro's pressure altitude (sea level without a baro).
struct AirspeedUpdateOptions {
  bool enabled = true;
  /// Measurement σ, m/s: the white part (the gust is a state). The autopilots use 1.4 m/s,
  /// gusts and scale error included; 1 m/s for data that state nothing.
  double sigma_mps = 1.0;
  /// Use the data's own statement of the pitot's white noise when it has one (the simulator
  /// states it, as for the IMU, the baro and the magnetometer).
  bool sigma_from_dataset = true;
  double wind_sigma0_mps = 8.0;            ///< prior σ of each wind component, m/s
  double wind_walk_mps_per_sqrt_s = 0.05;  ///< random walk of the wind, m/s/√s
  /// Gust: stationary σ per horizontal axis and correlation time. 1 m/s and 5 s are light
  /// turbulence at low altitude (Dryden: σ ≈ 1 m/s, length scale ≈ 150–200 m at 30–40 m/s), a
  /// physical prior, not fitted. gust_sigma_mps = 0: no gust states.
  double gust_sigma_mps = 1.0;
  double gust_tau_s = 5.0;
  /// Zero sideslip (docs/estimator.md "Sideslip"): sin β = e_yᵀ R_BN (v_N − w)/|v_N − w| = 0 with
  /// σ sideslip_sigma_deg, fused with the airspeed samples in the pitot's range (flying) at most
  /// sideslip_max_rate_hz. 5°: the UMN Thor log's sideslip against its own EKF's attitude and a
  /// constant wind is 6.1° RMS, the EKF's yaw error included. 1 Hz: what is not zero is
  /// turbulence the aircraft has not yet turned into, correlated over the gust time.
  SideslipMode sideslip = SideslipMode::kAuto;
  double sideslip_sigma_deg = 5.0;
  double sideslip_max_rate_hz = 1.0;
  double min_mps = 8.0;    ///< the pitot is blind below this (indicated), m/s: not fused
  double max_mps = 150.0;  ///< indicated airspeed above this is refused as absurd, m/s
  double max_rate_hz = 5.0;
  double gate_probability = 0.9999;

  template <class V>
  void Visit(V& v) {
    v("enabled", enabled, "fuse pitot airspeed (with two horizontal wind states)");
    v("sigma_mps", sigma_mps, "true-airspeed measurement σ (white part), m/s");
    v("sigma_from_dataset", sigma_from_dataset,
      "prefer the data's pitot σ when it states one (the simulator does)");
    v("wind_sigma0_mps", wind_sigma0_mps, "prior σ of each horizontal wind component, m/s");
    v("wind_walk_mps_per_sqrt_s", wind_walk_mps_per_sqrt_s, "random walk of the wind, m/s/√s");
    v("gust_sigma_mps", gust_sigma_mps,
      "stationary σ of the Gauss–Markov gust per horizontal axis, m/s; 0 = no gust states");
    v("gust_tau_s", gust_tau_s, "correlation time of the gust, s");
    v("sideslip", sideslip,
      "zero-sideslip pseudo-measurement of a fixed-wing: auto (on where the data state zero "
      "sideslip, as the simulator's fixed-wing flights do) | on | off");
    v("sideslip_sigma_deg", sideslip_sigma_deg, "σ of the sideslip angle, deg");
    v("sideslip_max_rate_hz", sideslip_max_rate_hz, "sideslip fused at most this often, Hz");
    v("min_mps", min_mps, "indicated airspeed below this is not fused (pitot blind), m/s");
    v("max_mps", max_mps, "indicated airspeed above this is refused as absurd, m/s");
    v("max_rate_hz", max_rate_hz, "airspeed samples fused at most this often, Hz");
    v("gate_probability", gate_probability, "χ² gate quantile (dof 1); 1 = no gate");
  }
  void Validate(const std::string& where) const;
};

/// Three-axis magnetometer update (issue 12): z = R_BN m_N + b_m + n with the earth field m_N (in
/// N) and the body-frame hard-iron offset b_m as states, learnt in flight as the autopilots do:
/// b_m enters with prior bias_sigma0, m_N from the first sample (delayed initialisation), then a
/// declination pseudo-measurement fixes its horizontal direction (without one, the magnetometer
/// cannot tell the heading; with GPS the filter learns it). Soft iron is not estimated: it and
/// what the hard iron leaves are the measurement noise. Units are the sensor's (gauss in the
/// simulator, normalised in an uncalibrated log: the σ scale with the field's magnitude).
struct MagUpdateOptions {
  bool enabled = true;
  /// Measurement σ per axis as a fraction of the field's magnitude |m_N|: 0.1, the autopilots'
  /// 0.05 gauss of a 0.5 gauss field (motor currents, soft iron). The simulator's 2 % soft iron
  /// would allow 0.02, which the real UMN Thor log (uncalibrated) refuses: 1900 of 2270 samples
  /// gated and the GPS-aided solution 39 m off the aircraft's own EKF (docs/benchmarks.md).
  double sigma_relative = 0.1;
  /// Use the data's own statement of the magnetometer's error when it has one (the simulator
  /// states its noise and soft iron, as imu_noise_from_dataset for the IMU).
  bool sigma_from_dataset = true;
  double bias_sigma0_relative = 0.3;  ///< prior σ of the hard-iron offset, fraction of |m|
  double bias_walk_relative_per_sqrt_s = 1e-4;   ///< random walk of b_m, fraction of |m| per √s
  double field_walk_relative_per_sqrt_s = 1e-5;  ///< random walk of m_N, fraction of |m| per √s
  /// Magnetic declination at the flight (from a world magnetic model), deg east of north; NaN:
  /// the data's when it states one (the simulator does), else unknown (the heading of m_N is
  /// then learnt from GPS only).
  double declination_deg = std::numeric_limits<double>::quiet_NaN();
  double declination_sigma_deg = 1.0;
  double max_rate_hz = 5.0;
  double gate_probability = 0.9999;  ///< dof 3

  template <class V>
  void Visit(V& v) {
    v("enabled", enabled, "fuse the 3-axis magnetometer (earth-field and hard-iron states)");
    v("sigma_relative", sigma_relative, "measurement σ per axis, fraction of the field's norm");
    v("sigma_from_dataset", sigma_from_dataset,
      "prefer the data's magnetometer σ when it states one (the simulator does)");
    v("bias_sigma0_relative", bias_sigma0_relative,
      "prior σ of the hard-iron offset, fraction of the field's norm");
    v("bias_walk_relative_per_sqrt_s", bias_walk_relative_per_sqrt_s,
      "random walk of the hard-iron offset, fraction of the norm per √s");
    v("field_walk_relative_per_sqrt_s", field_walk_relative_per_sqrt_s,
      "random walk of the earth field, fraction of the norm per √s");
    v("declination_deg", declination_deg,
      "magnetic declination, deg east (world magnetic model); nan = the data's, else unknown");
    v("declination_sigma_deg", declination_sigma_deg, "σ of the declination, deg");
    v("max_rate_hz", max_rate_hz, "magnetometer samples fused at most this often, Hz");
    v("gate_probability", gate_probability, "χ² gate quantile (dof 3); 1 = no gate");
  }
  void Validate(const std::string& where) const;
};

/// Map-matched position fixes (estimator/map_update.h; the matcher is map/map_matcher.h).
struct MapUpdateOptions {
  bool enabled = true;              ///< fuse the map fixes the caller pushes
  double gate_probability = 0.999;  ///< χ² gate quantile (dof 2); 1 = no gate

  template <class V>
  void Visit(V& v) {
    v("enabled", enabled, "fuse map-matched position fixes when the run makes them (map.*)");
    v("gate_probability", gate_probability, "χ² gate quantile (dof 2); 1 = no gate");
  }
  void Validate(const std::string& where) const;
};

struct EstimatorOptions {
  /// Gravity in N, m/s². Not a config key: the world frame belongs to the data, so the runner
  /// sets it from the dataset (NED in the simulator, z-up in EuRoC); library users set it here.
  Eigen::Vector3d g_N = Eigen::Vector3d(0.0, 0.0, 9.81);
  ImuNoise imu_noise;                  ///< filter Q (matched to the simulator by default)
  bool imu_noise_from_dataset = true;  ///< use the dataset's noise model when it states one
  InitialSigmas initial;
  GpsUpdateOptions gps;
  BaroUpdateOptions baro;
  AirspeedUpdateOptions airspeed;
  MagUpdateOptions mag;
  MapUpdateOptions map;
  int max_clones = 12;  ///< sliding-window size N of pose clones (math.md §6.4)
  VisualOptions visual;
  /// world (δv_N) | body (δv_b, math.md §3.1); state.h
  VelocityErrorFrame velocity_error = VelocityErrorFrame::kWorld;
  /// How every update evaluates the covariance (estimator/update.h): the Joseph form, or the
  /// optimal-gain form P - W Wᵀ at about half the cost of a keyframe update.
  CovarianceForm covariance_form = CovarianceForm::kJoseph;

  VelocityErrorFrame velocity_error_frame() const { return velocity_error; }

  template <class V>
  void Visit(V& v) {
    v("imu_noise", imu_noise, "filter IMU noise densities");
    v("imu_noise_from_dataset", imu_noise_from_dataset, "prefer the dataset's IMU noise model");
    v("initial", initial, "initial covariance P0");
    v("gps", gps, "GPS update");
    v("baro", baro, "barometer update");
    v("airspeed", airspeed, "pitot airspeed update");
    v("mag", mag, "magnetometer update");
    v("map", map, "map-matched position update");
    v("max_clones", max_clones, "sliding-window size (pose clones)");
    v("visual", visual, "visual update");
    v("velocity_error", velocity_error,
      "velocity error of the covariance: world (δv_N, default) | body (δv_b, math.md §3.1)");
    v("covariance_form", covariance_form,
      "covariance update: joseph (default; any-gain expansion) | optimal_gain (P - W Wᵀ, cheaper)");
  }
  void Validate(const std::string& where) const;
};

}  // namespace vigil
