// The barometer, pitot airspeed, wind and magnetometer models of air_data.h.
#include "vigil/sim/air_data.h"

#include <algorithm>
#include <cmath>

#include "vigil/core/error.h"
#include "vigil/core/units.h"
#include "vigil/core/validate.h"
#include "vigil/sim/simulator.h"

namespace vigil {
namespace {

constexpr double kMaxRate_hz = 1e6;  // as the IMU: a period of at least 1 µs

// Stream constants: each sensor's seed is the flight seed mixed with its own constant, unrelated
// to the simulator's Rng(seed) forks and its fault stream.
constexpr std::uint64_t kBaroStream = 0xBA40'5EED'0000'0001ULL;
constexpr std::uint64_t kAirspeedStream = 0xA125'5EED'0000'0002ULL;
constexpr std::uint64_t kWindStream = 0x3147'5EED'0000'0003ULL;
constexpr std::uint64_t kMagStream = 0x3A60'5EED'0000'0004ULL;

// SplitMix64 finaliser of seed ^ stream.
std::uint64_t StreamSeed(std::uint64_t seed, std::uint64_t stream) {
  std::uint64_t x = (seed ^ stream) + 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

void RequireRate(double rate_hz, const std::string& where) {
  RequirePositive(rate_hz, where, "rate_hz");
  RequireInRange(rate_hz, 0.0, kMaxRate_hz, where, "rate_hz");
}

TimeNs PeriodNs(double rate_hz) { return std::llround(1e9 / rate_hz); }

}  // namespace

void BaroSimOptions::Validate(const std::string& where) const {
  RequireRate(rate_hz, where);
  RequireNonNegative(noise_sigma_m, where, "noise_sigma_m");
  RequireNonNegative(offset_sigma_m, where, "offset_sigma_m");
  RequireNonNegative(drift_mps_sqrt, where, "drift_mps_sqrt");
  RequireNonNegative(scale_sigma, where, "scale_sigma");
}

void WindSimOptions::Validate(const std::string& where) const {
  RequireNonNegative(speed_mps, where, "speed_mps");
  RequireInRange(from_deg, -360.0, 360.0, where, "from_deg");
  RequireNonNegative(gust_sigma_mps, where, "gust_sigma_mps");
  RequirePositiveDuration(gust_tau_s, where, "gust_tau_s");
}

void AirspeedSimOptions::Validate(const std::string& where) const {
  RequireRate(rate_hz, where);
  RequireNonNegative(noise_sigma_mps, where, "noise_sigma_mps");
  RequireNonNegative(scale_sigma, where, "scale_sigma");
}

void MagSimOptions::Validate(const std::string& where) const {
  RequireRate(rate_hz, where);
  RequireNonNegative(intensity_gauss, where, "intensity_gauss");
  RequireInRange(inclination_deg, -90.0, 90.0, where, "inclination_deg");
  RequireInRange(declination_deg, -180.0, 180.0, where, "declination_deg");
  RequireNonNegative(hard_iron_sigma_gauss, where, "hard_iron_sigma_gauss");
  RequireNonNegative(soft_iron_sigma, where, "soft_iron_sigma");
  RequireNonNegative(noise_sigma_gauss, where, "noise_sigma_gauss");
}

double IsaPressureKpa(double pressure_altitude_m) {
  const double base = 1.0 - 2.25577e-5 * pressure_altitude_m;
  return base > 0.0 ? 101.325 * std::pow(base, 5.25588) : 0.0;
}

double IsaDensity(double altitude_m) {
  const double T = 288.15 - 0.0065 * altitude_m;
  return T > 0.0 ? kIsaSeaLevelDensity * std::pow(T / 288.15, 4.25588) : 0.0;
}

Eigen::Vector3d MeanWind(const WindSimOptions& wind, const Eigen::Vector3d& g_N) {
  // It blows from `from_deg`, that is towards from_deg + 180°.
  const double from = wind.from_deg * kDegToRad;
  return NedToWorld(-wind.speed_mps * Eigen::Vector3d(std::cos(from), std::sin(from), 0.0), g_N);
}

Eigen::Vector3d EarthField(const MagSimOptions& mag, const Eigen::Vector3d& g_N) {
  const double I = mag.inclination_deg * kDegToRad, D = mag.declination_deg * kDegToRad;
  return NedToWorld(mag.intensity_gauss * Eigen::Vector3d(std::cos(I) * std::cos(D),
                                                          std::cos(I) * std::sin(D), std::sin(I)),
                    g_N);
}

AirDataSimulator::AirDataSimulator(const SimOptions& options, std::uint64_t seed)
    : baro_(options.baro),
      airspeed_(options.airspeed),
      wind_(options.wind),
      mag_(options.mag),
      origin_h_m_(options.origin.h_m),
      baro_rng_(StreamSeed(seed, kBaroStream)),
      airspeed_rng_(StreamSeed(seed, kAirspeedStream)),
      wind_rng_(StreamSeed(seed, kWindStream)),
      mag_rng_(StreamSeed(seed, kMagStream)) {
  baro_.Validate("sim.baro");
  airspeed_.Validate("sim.airspeed");
  wind_.Validate("sim.wind");
  mag_.Validate("sim.mag");
  RequireFinite(options.g_N, "sim", "g_N");
  if (options.g_N.norm() <= 0.0) throw InputError("sim.g_N: must not be zero");

  const Eigen::Matrix3d ned = NedAxesInWorld(options.g_N);
  north_N_ = ned.col(0);
  east_N_ = ned.col(1);
  up_N_ = -ned.col(2);
  mean_wind_N_ = MeanWind(wind_, options.g_N);
  baro_period_ns_ = PeriodNs(baro_.rate_hz);
  airspeed_period_ns_ = PeriodNs(airspeed_.rate_hz);
  mag_period_ns_ = PeriodNs(mag_.rate_hz);

  // Per-flight errors first, so that the rates never change them.
  truth_.baro_offset_m = baro_.offset_sigma_m * baro_rng_.Normal();
  truth_.baro_scale = baro_.scale_sigma * baro_rng_.Normal();
  truth_.baro_bias_m = truth_.baro_offset_m;
  truth_.pitot_scale = airspeed_.scale_sigma * airspeed_rng_.Normal();
  gust_ = wind_.gust_sigma_mps * wind_rng_.NormalVector<2>();  // stationary start
  truth_.wind_N = mean_wind_N_ + gust_.x() * north_N_ + gust_.y() * east_N_;
  truth_.field_N = EarthField(mag_, options.g_N);
  truth_.hard_iron_B = mag_.hard_iron_sigma_gauss * mag_rng_.NormalVector<3>();
  for (int i = 0; i < 3; ++i) {
    for (int j = i; j < 3; ++j) {
      const double e = mag_.soft_iron_sigma * mag_rng_.Normal();
      truth_.soft_iron(i, j) += e;
      if (j != i) truth_.soft_iron(j, i) += e;
    }
  }
}

AirDataSimulator::Sensor AirDataSimulator::NextSensor() const {
  Sensor best = Sensor::kNone;
  TimeNs t_best = kNoSample;
  // Strictly earlier wins: at equal times the order baro, airspeed, magnetometer.
  if (baro_.enabled && baro_tick_ * baro_period_ns_ < t_best) {
    best = Sensor::kBaro;
    t_best = baro_tick_ * baro_period_ns_;
  }
  if (airspeed_.enabled && airspeed_tick_ * airspeed_period_ns_ < t_best) {
    best = Sensor::kAirspeed;
    t_best = airspeed_tick_ * airspeed_period_ns_;
  }
  if (mag_.enabled && mag_tick_ * mag_period_ns_ < t_best) best = Sensor::kMag;
  return best;
}

TimeNs AirDataSimulator::next_t_ns() const {
  switch (NextSensor()) {
    case Sensor::kBaro:
      return baro_tick_ * baro_period_ns_;
    case Sensor::kAirspeed:
      return airspeed_tick_ * airspeed_period_ns_;
    case Sensor::kMag:
      return mag_tick_ * mag_period_ns_;
    case Sensor::kNone:
      break;
  }
  return kNoSample;
}

void AirDataSimulator::Next(const KinematicState& x, StreamSample& sample) {
  const Sensor sensor = NextSensor();
  VIGIL_CHECK(sensor != Sensor::kNone, "AirDataSimulator::Next needs an enabled sensor");
  switch (sensor) {
    case Sensor::kBaro:
      sample.kind = SampleKind::kBaro;
      Baro(baro_tick_++ * baro_period_ns_, x, sample.baro);
      return;
    case Sensor::kAirspeed:
      sample.kind = SampleKind::kAirspeed;
      Airspeed(airspeed_tick_++ * airspeed_period_ns_, x, sample.airspeed);
      return;
    case Sensor::kMag:
      sample.kind = SampleKind::kMag;
      Mag(mag_tick_++ * mag_period_ns_, x, sample.mag);
      return;
    case Sensor::kNone:
      return;
  }
}

void AirDataSimulator::Baro(TimeNs t_ns, const KinematicState& x, BaroSample& out) {
  if (t_ns > 0)
    drift_m_ += baro_.drift_mps_sqrt * std::sqrt(ToSeconds(baro_period_ns_)) * baro_rng_.Normal();
  truth_.baro_bias_m = truth_.baro_offset_m + drift_m_;
  const double h = up_N_.dot(x.p_N);
  out.t_ns = t_ns;
  out.pressure_altitude_m = origin_h_m_ + (1.0 + truth_.baro_scale) * h + truth_.baro_bias_m +
                            baro_.noise_sigma_m * baro_rng_.Normal();
  out.static_pressure_kpa = IsaPressureKpa(out.pressure_altitude_m);
}

void AirDataSimulator::Airspeed(TimeNs t_ns, const KinematicState& x, AirspeedSample& out) {
  if (t_ns > 0) {
    const double phi = std::exp(-ToSeconds(airspeed_period_ns_) / wind_.gust_tau_s);
    gust_ = phi * gust_ +
            wind_.gust_sigma_mps * std::sqrt(1.0 - phi * phi) * wind_rng_.NormalVector<2>();
  }
  truth_.wind_N = mean_wind_N_ + gust_.x() * north_N_ + gust_.y() * east_N_;
  truth_.wind_t_ns = t_ns;
  truth_.true_airspeed_mps = (x.v_N - truth_.wind_N).norm();
  const double rho = IsaDensity(origin_h_m_ + up_N_.dot(x.p_N));
  const double ias = truth_.true_airspeed_mps * std::sqrt(rho / kIsaSeaLevelDensity);
  out.t_ns = t_ns;
  out.indicated_mps = std::max(
      0.0, (1.0 + truth_.pitot_scale) * ias + airspeed_.noise_sigma_mps * airspeed_rng_.Normal());
}

void AirDataSimulator::Mag(TimeNs t_ns, const KinematicState& x, MagSample& out) {
  out.t_ns = t_ns;
  out.m_B = truth_.soft_iron * (x.R_NB.transpose() * truth_.field_N) + truth_.hard_iron_B +
            mag_.noise_sigma_gauss * mag_rng_.NormalVector<3>();
}

}  // namespace vigil
