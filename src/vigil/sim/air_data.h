// Simulated air-data and heading sensors of every flight (issue 12): a barometer, a pitot-static
// airspeed sensor that sees a wind field, and a 3-axis magnetometer. Each sensor samples at
// t = j·round(1e9/rate_hz) ns, evaluated on the truth at that exact time, with per-flight errors
// (the unknown QNH, a pitot scale, hard and soft iron) drawn from the seed. The generator owns its
// random streams, seeded from the seed mixed with constants of its own, so that the IMU, GPS and
// camera samples of a seed are the same whether air data is simulated or not.
//
// Vectors given as north/east/down (wind, magnetic field) are mapped into the world frame N by
// NedToWorld: N is NED when g_N points to +z_N, ENU (x east, y north, z up) when it points to -z_N.
// Altitudes: the origin of N (p_N = 0) is at sim.origin.h_m, taken as the altitude above mean sea
// level; heights are measured along gravity (up = -g_N/|g_N|).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <string>

#include "vigil/core/ned_axes.h"
#include "vigil/core/random.h"
#include "vigil/core/time.h"
#include "vigil/sensors/stream.h"
#include "vigil/sensors/types.h"

namespace vigil {

struct SimOptions;
struct KinematicState;

/// Barometer (key sim.baro). Pressure altitude, m:
///   h_p = h_0 + (1 + s)·h + o + d(t) + n,
/// h_0 = sim.origin.h_m, h = height above the origin along gravity, s ~ N(0, scale_sigma) per
/// flight (a non-standard temperature), o ~ N(0, offset_sigma_m) per flight (the unknown QNH),
/// d a random walk from d(0) = 0 with steps drift_mps_sqrt·√Δt·N(0, 1), n ~ N(0, noise_sigma_m)
/// white. The static pressure is the ISA one at h_p (IsaPressureKpa).
struct BaroSimOptions {
  bool enabled = true;
  double rate_hz = 25.0;
  double noise_sigma_m = 0.3;
  double offset_sigma_m = 20.0;
  double drift_mps_sqrt = 0.033;
  double scale_sigma = 0.02;

  template <class V>
  void Visit(V& v) {
    v("enabled", enabled, "simulate a barometer (default true)");
    v("rate_hz", rate_hz, "barometer rate, Hz (default 25, a typical MEMS barometer output rate)");
    v("noise_sigma_m", noise_sigma_m,
      "white noise of the pressure altitude, m (default 0.3, a MEMS barometer's resolution)");
    v("offset_sigma_m", offset_sigma_m,
      "σ of the per-flight offset of pressure altitude from geometric altitude (the unknown QNH), "
      "m (default 20, about ±2.4 hPa)");
    v("drift_mps_sqrt", drift_mps_sqrt,
      "random walk of the offset (weather), m/√s (default 0.033: about 2 m per hour)");
    v("scale_sigma", scale_sigma,
      "σ of the per-flight fractional scale error of the height above the origin (non-standard "
      "temperature; default 0.02, about ±6 K)");
  }
  void Validate(const std::string& where) const;
};

/// Wind field (key sim.wind), in N: w(t) = w̄ + g_n(t)·north + g_e(t)·east, no vertical wind.
/// w̄ = -speed_mps·(cos φ, sin φ, 0) in north/east/down, φ = from_deg (the direction the wind
/// blows from, clockwise from north). Each gust g is a first-order Gauss–Markov process of
/// stationary σ = gust_sigma_mps: g(t+Δt) = e^{-Δt/τ} g(t) + σ √(1 - e^{-2Δt/τ}) N(0, 1),
/// g(0) ~ N(0, σ), τ = gust_tau_s. It is evaluated at the airspeed samples.
struct WindSimOptions {
  double speed_mps = 5.0;
  double from_deg = 250.0;
  double gust_sigma_mps = 1.0;
  double gust_tau_s = 5.0;

  template <class V>
  void Visit(V& v) {
    v("speed_mps", speed_mps, "mean horizontal wind speed, m/s (default 5, a light breeze)");
    v("from_deg", from_deg,
      "direction the wind blows from, clockwise from north, deg (default 250, the prevailing "
      "westerly of central Europe)");
    v("gust_sigma_mps", gust_sigma_mps,
      "stationary σ of the Gauss–Markov gust per horizontal axis, m/s (default 1, light "
      "turbulence)");
    v("gust_tau_s", gust_tau_s, "correlation time of the gusts, s (default 5)");
  }
  void Validate(const std::string& where) const;
};

/// Pitot-static airspeed (key sim.airspeed). The true airspeed is TAS = |v_N - w_N(t)| (3-D);
/// the indicated one IAS = TAS·√(ρ/ρ₀), ρ = IsaDensity at the true altitude h_0 + h; measured:
///   IAS_m = max(0, (1 + k)·IAS + n),
/// k ~ N(0, scale_sigma) per flight (pitot scale error), n ~ N(0, noise_sigma_mps) white, clamped
/// at 0 (a pitot reads no negative airspeed).
struct AirspeedSimOptions {
  bool enabled = true;
  double rate_hz = 25.0;
  double noise_sigma_mps = 0.5;
  double scale_sigma = 0.02;

  template <class V>
  void Visit(V& v) {
    v("enabled", enabled, "simulate a pitot airspeed sensor (default true)");
    v("rate_hz", rate_hz, "airspeed rate, Hz (default 25, a typical differential-pressure sensor)");
    v("noise_sigma_mps", noise_sigma_mps,
      "white noise of the indicated airspeed, m/s (default 0.5, a MEMS differential-pressure "
      "sensor at cruise speed)");
    v("scale_sigma", scale_sigma,
      "σ of the per-flight pitot scale error (installation and calibration; default 0.02)");
  }
  void Validate(const std::string& where) const;
};

/// 3-axis magnetometer (key sim.mag), gauss: m_B = A·R_BN·m_N + b + n, with the Earth field in
/// north/east/down F·(cos I cos D, cos I sin D, sin I) mapped into N; b ~ N(0,
/// hard_iron_sigma_gauss) per axis per flight (hard iron); A = I + E, E symmetric with E_ij = E_ji
/// ~ N(0, soft_iron_sigma) per flight (soft iron); n ~ N(0, noise_sigma_gauss) white per axis.
struct MagSimOptions {
  bool enabled = true;
  double rate_hz = 50.0;
  double intensity_gauss = 0.48;
  double inclination_deg = 63.5;
  double declination_deg = 2.5;
  double hard_iron_sigma_gauss = 0.05;
  double soft_iron_sigma = 0.02;
  double noise_sigma_gauss = 0.005;

  template <class V>
  void Visit(V& v) {
    v("enabled", enabled, "simulate a 3-axis magnetometer (default true)");
    v("rate_hz", rate_hz, "magnetometer rate, Hz (default 50)");
    v("intensity_gauss", intensity_gauss,
      "total intensity F of the Earth field, gauss (default 0.48: the world magnetic model near "
      "the default sim.origin, Zurich)");
    v("inclination_deg", inclination_deg,
      "inclination I (dip, positive down), deg (default 63.5: the world magnetic model near "
      "Zurich)");
    v("declination_deg", declination_deg,
      "declination D (positive east of north), deg (default 2.5: the world magnetic model near "
      "Zurich)");
    v("hard_iron_sigma_gauss", hard_iron_sigma_gauss,
      "σ of the per-flight body-frame hard-iron offset per axis, gauss (default 0.05, an "
      "uncalibrated installation)");
    v("soft_iron_sigma", soft_iron_sigma,
      "σ of the per-flight symmetric soft-iron perturbation E of A = I + E (default 0.02)");
    v("noise_sigma_gauss", noise_sigma_gauss,
      "white noise per axis, gauss (default 0.005, a MEMS magnetometer)");
  }
  void Validate(const std::string& where) const;
};

/// ISA static pressure at pressure altitude h, kPa: 101.325·(1 - 2.25577e-5·h)^5.25588
/// (troposphere; 0 above the formula's range).
double IsaPressureKpa(double pressure_altitude_m);

/// ISA air density at altitude h above mean sea level, kg/m³: T = 288.15 - 0.0065·h K,
/// ρ = ρ₀ (T/288.15)^4.25588 with ρ₀ = kIsaSeaLevelDensity (troposphere; 0 above its range).
double IsaDensity(double altitude_m);
inline constexpr double kIsaSeaLevelDensity = 1.225;  ///< ρ₀, kg/m³

/// The mean wind of `wind` in N (no gust).
Eigen::Vector3d MeanWind(const WindSimOptions& wind, const Eigen::Vector3d& g_N);

/// The Earth magnetic field of `mag` in N, gauss.
Eigen::Vector3d EarthField(const MagSimOptions& mag, const Eigen::Vector3d& g_N);

/// The truth behind the air-data samples (for evaluation and tests; never used to navigate).
struct AirDataTruth {
  Eigen::Vector3d wind_N = Eigen::Vector3d::Zero();  ///< wind at wind_t_ns (mean + gust), m/s
  TimeNs wind_t_ns = 0;            ///< time of the latest airspeed sample (0 before the first)
  double baro_offset_m = 0.0;      ///< per-flight offset o (the unknown QNH), m
  double baro_bias_m = 0.0;        ///< o + d(t) at the latest baro sample, m
  double baro_scale = 0.0;         ///< s: h_p - h_0 = (1 + s)·h + ...
  double pitot_scale = 0.0;        ///< k: IAS_m = (1 + k)·IAS + n
  double true_airspeed_mps = 0.0;  ///< TAS at the latest airspeed sample, m/s
  Eigen::Vector3d field_N = Eigen::Vector3d::Zero();        ///< Earth field m_N, gauss
  Eigen::Vector3d hard_iron_B = Eigen::Vector3d::Zero();    ///< b, gauss
  Eigen::Matrix3d soft_iron = Eigen::Matrix3d::Identity();  ///< A = I + E
};

/// Barometer, airspeed and magnetometer samples of a flight, one at a time in time order. The
/// caller asks for the time of the next sample, evaluates the truth there and gets the sample;
/// memory is constant. Deterministic for (options, seed).
class AirDataSimulator {
 public:
  /// Uses options.baro, airspeed, wind, mag, origin and g_N (validated by SimOptions::Validate;
  /// throws InputError for invalid ones). `seed` is the flight's seed: the streams are its own.
  AirDataSimulator(const SimOptions& options, std::uint64_t seed);

  /// Time of the next sample of the enabled sensors (at equal times baro, then airspeed, then
  /// magnetometer); kNoSample when all are disabled.
  TimeNs next_t_ns() const;
  static constexpr TimeNs kNoSample = std::numeric_limits<TimeNs>::max();

  /// Makes the sample at next_t_ns() from the truth `x` at that time into `sample` (its kind and
  /// the member of that kind) and moves that sensor on to its next tick.
  void Next(const KinematicState& x, StreamSample& sample);

  const AirDataTruth& truth() const { return truth_; }

 private:
  enum class Sensor { kBaro, kAirspeed, kMag, kNone };
  Sensor NextSensor() const;
  void Baro(TimeNs t_ns, const KinematicState& x, BaroSample& out);
  void Airspeed(TimeNs t_ns, const KinematicState& x, AirspeedSample& out);
  void Mag(TimeNs t_ns, const KinematicState& x, MagSample& out);

  BaroSimOptions baro_;
  AirspeedSimOptions airspeed_;
  WindSimOptions wind_;
  MagSimOptions mag_;
  double origin_h_m_ = 0.0;
  Eigen::Vector3d up_N_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d north_N_ = Eigen::Vector3d::Zero(), east_N_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d mean_wind_N_ = Eigen::Vector3d::Zero();
  Eigen::Vector2d gust_ = Eigen::Vector2d::Zero();  ///< north, east, m/s
  double drift_m_ = 0.0;
  TimeNs baro_period_ns_ = 0, airspeed_period_ns_ = 0, mag_period_ns_ = 0;
  std::int64_t baro_tick_ = 0, airspeed_tick_ = 0, mag_tick_ = 0;
  Rng baro_rng_{0}, airspeed_rng_{0}, wind_rng_{0}, mag_rng_{0};
  AirDataTruth truth_;
};

}  // namespace vigil
