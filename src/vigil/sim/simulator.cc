// Scenario dispatch, option validation, and the sensor synthesis of math.md §8.1: the ideal IMU
// (2.1), white noise σ_d = N/√Δt per sample, bias random walks N_β√Δt per step, GPS fixes with
// horizontal/vertical noise split along g_N; the air-data samples of sim/air_data.h merged in.
#include "vigil/sim/simulator.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>

#include "vigil/core/error.h"
#include "vigil/core/random.h"
#include "vigil/core/units.h"
#include "vigil/core/validate.h"
#include "vigil/geodesy/geodetic.h"
#include "vigil/sim/trajectory.h"

namespace vigil {
namespace {

constexpr double kShortDuration_s = 120.0;  // 3 km at 25 m/s (scenarios.md §2)
constexpr double kLongDuration_s = 400.0;   // 10 km at 25 m/s
constexpr double kMaxImuRate_hz = 1e6;
constexpr std::string_view kLongSuffix = "_long";

// SplitMix64 finaliser: a seed for the fault stream that is unrelated to the sensor streams.
std::uint64_t MixSeed(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

bool EndsWith(const std::string& s, std::string_view suffix) { return s.ends_with(suffix); }

}  // namespace

void TrajectoryOptions::Validate(const std::string& where) const {
  RequirePositive(speed_mps, where, "speed_mps");
  RequirePositive(altitude_agl_m, where, "altitude_agl_m");
  RequireInRange(alpha_deg, -45.0, 45.0, where, "alpha_deg");
  RequireInRange(heading_deg, -360.0, 360.0, where, "heading_deg");
  RequireDuration(duration_s, where, "duration_s");
  RequirePositive(descent_start_agl_m, where, "descent_start_agl_m");
  RequirePositive(descent_start_long_agl_m, where, "descent_start_long_agl_m");
  RequireInRange(descent_per_horizontal, 0.0, 1.0, where, "descent_per_horizontal");
  RequirePositive(zigzag_amplitude_m, where, "zigzag_amplitude_m");
  RequirePositive(zigzag_leg_north_m, where, "zigzag_leg_north_m");
  RequirePositive(max_bank_deg, where, "max_bank_deg");
  RequireInRange(max_bank_deg, 0.0, 85.0, where, "max_bank_deg");
  RequireFinite(file_lift_m, where, "file_lift_m");
  RequirePositive(file_speed_scale, where, "file_speed_scale");
  RequirePositiveDuration(file_smoothing_knot_s, where, "file_smoothing_knot_s");
  RequireFinite(file_body_rpy_deg, where, "file_body_rpy_deg");
  RequireFinite(min_height_m, where, "min_height_m");
  RequirePositiveDuration(camera_blind_max_s, where, "camera_blind_max_s");
}

void ImuSimOptions::Validate(const std::string& where) const {
  RequirePositive(rate_hz, where, "rate_hz");
  RequireInRange(rate_hz, 0.0, kMaxImuRate_hz, where, "rate_hz");
  noise.Validate(FieldName(where, "noise"));
  RequireFinite(initial_beta_a, where, "initial_beta_a");
  RequireFinite(initial_beta_w, where, "initial_beta_w");
}

void GpsSimOptions::Validate(const std::string& where) const {
  RequirePositive(rate_hz, where, "rate_hz");
  RequireNonNegative(sigma_horizontal_m, where, "sigma_horizontal_m");
  RequireDuration(latency_s, where, "latency_s");
  RequireNonNegative(sigma_vertical_m, where, "sigma_vertical_m");
  RequireDuration(available_from_s, where, "available_from_s");
  RequireTime(available_until_s, where, "available_until_s");
  RequireNonNegative(sigma_velocity_mps, where, "sigma_velocity_mps");
  attack.Validate(FieldName(where, "attack"));
  outage.Validate(FieldName(where, "outage"));
  ParseGpsLabelIntervals(file_attacks, FieldName(where, "file_attacks"));
  if (!file.empty()) {
    // They become the accuracy of fixes whose file states none, and a fix needs a positive one.
    for (const auto& [name, value] :
         {std::pair<const char*, double>{"sigma_horizontal_m", sigma_horizontal_m},
          {"sigma_vertical_m", sigma_vertical_m},
          {"sigma_velocity_mps", sigma_velocity_mps}}) {
      if (!(value > 0.0)) {
        std::ostringstream os;
        os << FieldName(where, name) << ": must be > 0 with " << FieldName(where, "file")
           << " (the accuracy of recorded fixes that state none), got " << value;
        throw InputError(os.str());
      }
    }
  }
}

std::vector<GpsLabelInterval> ParseGpsLabelIntervals(const std::string& text,
                                                     const std::string& key) {
  std::vector<GpsLabelInterval> out;
  std::size_t begin = 0;
  while (begin <= text.size() && !text.empty()) {
    const std::size_t comma = std::min(text.find(',', begin), text.size());
    std::string item = text.substr(begin, comma - begin);
    item.erase(0, std::min(item.find_first_not_of(" \t"), item.size()));
    item.erase(std::min(item.find_last_not_of(" \t") + 1, item.size()));
    const auto bad = [&](const std::string& why) {
      return InputError(key + ": item '" + item + "' " + why + " (expected START_S:LEN_S,...)");
    };
    const std::size_t colon = item.find(':');
    if (colon == std::string::npos) throw bad("has no ':'");
    GpsLabelInterval interval;
    for (const auto& [part, value] :
         {std::pair<std::string, double*>{item.substr(0, colon), &interval.start_s},
          {item.substr(colon + 1), &interval.duration_s}}) {
      std::size_t used = 0;
      try {
        *value = std::stod(part, &used);
      } catch (const std::exception&) {
        throw bad("is not two numbers");
      }
      if (used != part.size() || !std::isfinite(*value)) throw bad("is not two numbers");
    }
    if (interval.start_s < 0.0) throw bad("starts before the flight (START_S < 0)");
    if (!(interval.duration_s > 0.0)) throw bad("has a length that is not positive");
    if (interval.start_s + interval.duration_s > kMaxConfigSeconds) {
      throw bad("ends after " + std::to_string(kMaxConfigSeconds) + " s");
    }
    out.push_back(interval);
    begin = comma + 1;
  }
  return out;
}

void SimTerrainOptions::Validate(const std::string& where) const {
  RequireFinite(start_north_m, where, "start_north_m");
  RequireFinite(start_east_m, where, "start_east_m");
  RequireInRange(follow_smoothing_m, 1.0, 1e5, where, "follow_smoothing_m");
}

void SimOptions::Validate(const std::string& where) const {
  const std::vector<std::string> names = ScenarioNames();
  if (std::find(names.begin(), names.end(), scenario) == names.end()) {
    std::ostringstream os;
    os << FieldName(where, "scenario") << ": unknown scenario '" << scenario << "'; valid names:";
    for (const std::string& name : names) os << ' ' << name;
    throw InputError(os.str());
  }
  trajectory.Validate(FieldName(where, "trajectory"));
  imu.Validate(FieldName(where, "imu"));
  gps.Validate(FieldName(where, "gps"));
  camera_sim.Validate(FieldName(where, "camera_sim"));
  baro.Validate(FieldName(where, "baro"));
  airspeed.Validate(FieldName(where, "airspeed"));
  wind.Validate(FieldName(where, "wind"));
  mag.Validate(FieldName(where, "mag"));
  RequireFinite(g_N, where, "g_N");
  if (const std::string why = ValidateGeodeticPoint(origin); !why.empty()) {
    throw InputError(FieldName(where, "origin") + ": " + why);
  }
  if (g_N.norm() <= 0.0) throw InputError(FieldName(where, "g_N") + ": must not be zero");
  if (camera_sim.enabled && (g_N.x() != 0.0 || g_N.y() != 0.0)) {
    throw InputError(FieldName(where, "g_N") +
                     ": the simulated ground is the plane z_N = 0, level only for gravity along "
                     "z_N; got a tilted g_N (for a z-up file use sim.trajectory.frame = enu)");
  }
  if (scenario != "from_file" && (g_N.x() != 0.0 || g_N.y() != 0.0 || g_N.z() <= 0.0)) {
    throw InputError(FieldName(where, "g_N") +
                     ": the coordinated-flight scenarios fly in NED and need g_N = [0, 0, g > 0]");
  }
  terrain.Validate(FieldName(where, "terrain"));
  if (!terrain.dem.empty() && camera_sim.terrain_relief_m > 0.0) {
    throw InputError(FieldName(where, "camera_sim.terrain_relief_m") +
                     ": the ground is the elevation model sim.terrain.dem; set the procedural "
                     "relief to 0 or remove the model");
  }
  if (!terrain.dem.empty() && (g_N.x() != 0.0 || g_N.y() != 0.0 || g_N.z() <= 0.0)) {
    throw InputError(FieldName(where, "g_N") +
                     ": a world over an elevation model is NED and needs g_N = [0, 0, g > 0]");
  }
  if (gps.rate_hz > imu.rate_hz) {
    std::ostringstream os;
    os << FieldName(where, "gps.rate_hz") << ": must not exceed imu.rate_hz = " << imu.rate_hz
       << " (fixes sit on IMU sample times), got " << gps.rate_hz;
    throw InputError(os.str());
  }
}

std::vector<std::string> ScenarioNames() {
  return {"straight_level",           "straight_descending", "zigzag_level", "straight_level_long",
          "straight_descending_long", "zigzag_level_long",   "from_file"};
}

namespace {

/// The mean wind the parametric flights crab into (sim.trajectory.crab), zero without crab.
Eigen::Vector3d FlightWind(const SimOptions& options) {
  if (!options.trajectory.crab) return Eigen::Vector3d::Zero();
  if (options.wind.speed_mps >= options.trajectory.speed_mps) {
    std::ostringstream os;
    os << "sim.wind.speed_mps: a crabbed flight (sim.trajectory.crab) needs the ground speed "
          "above the wind speed (wind "
       << options.wind.speed_mps << " m/s, sim.trajectory.speed_mps "
       << options.trajectory.speed_mps << " m/s)";
    throw InputError(os.str());
  }
  return MeanWind(options.wind, options.g_N);
}

/// The scenario's flight over the flat ground z_N = 0.
std::unique_ptr<Trajectory> MakeFlatTrajectory(const SimOptions& options,
                                               const std::vector<PoseSample>& file_poses) {
  const TrajectoryOptions& o = options.trajectory;
  if (options.scenario == "from_file") {
    if (file_poses.empty() && o.file.empty()) {
      throw InputError(
          "sim.trajectory.file: the from_file scenario needs a trajectory file "
          "(TUM or EuRoC ground-truth CSV); none is set and 0 poses were given");
    }
    return MakeSplineTrajectory(o, file_poses, options.g_N);
  }

  const bool long_variant = EndsWith(options.scenario, kLongSuffix);
  const std::string shape =
      long_variant ? options.scenario.substr(0, options.scenario.size() - kLongSuffix.size())
                   : options.scenario;
  const double duration_s =
      o.duration_s > 0.0 ? o.duration_s : (long_variant ? kLongDuration_s : kShortDuration_s);
  const double alpha_rad = o.alpha_deg * kPi / 180.0;
  const double V = o.speed_mps;
  // Unit horizontal course of the straight flights (north = x_N, east = y_N).
  const double psi = o.heading_deg * kPi / 180.0;
  const Eigen::Vector3d course_N(std::cos(psi), std::sin(psi), 0.0);
  const Eigen::Vector3d wind_N = FlightWind(options);
  if (o.heading_deg != 0.0 && shape != "straight_level" && shape != "straight_descending") {
    throw InputError("sim.trajectory.heading_deg: only the straight scenarios take a heading; " +
                     options.scenario + " flies north (heading_deg must be 0)");
  }

  if (shape == "straight_level") {
    return MakeStraightTrajectory(Eigen::Vector3d(0.0, 0.0, -o.altitude_agl_m), V * course_N,
                                  alpha_rad, options.g_N, wind_N, duration_s);
  }
  if (shape == "straight_descending") {
    // The ground speed V is along the flight path: horizontal V cos γ, sink V sin γ.
    const double gamma = std::atan(o.descent_per_horizontal);
    const double start_agl_m = long_variant ? o.descent_start_long_agl_m : o.descent_start_agl_m;
    const double end_agl_m = start_agl_m - V * std::sin(gamma) * duration_s;
    if (end_agl_m <= 0.0) {
      std::ostringstream os;
      os << "sim.trajectory." << (long_variant ? "descent_start_long_agl_m" : "descent_start_agl_m")
         << ": a descent from " << start_agl_m << " m over " << duration_s
         << " s reaches the ground (ends at " << end_agl_m << " m)";
      throw InputError(os.str());
    }
    return MakeStraightTrajectory(
        Eigen::Vector3d(0.0, 0.0, -start_agl_m),
        V * (std::cos(gamma) * course_N + std::sin(gamma) * Eigen::Vector3d::UnitZ()), alpha_rad,
        options.g_N, wind_N, duration_s);
  }
  VIGIL_CHECK(shape == "zigzag_level", "scenario list and dispatch disagree");
  return MakeZigzagTrajectory(o, Eigen::Vector3d(0.0, 0.0, -o.altitude_agl_m), options.g_N, wind_N,
                              duration_s);
}

}  // namespace

void RequireTerrainGrid(const SimTerrainOptions& terrain, const std::string& where) {
  if (!terrain.dem.empty() && terrain.grid == nullptr) {
    throw InputError(where + ".dem: the elevation model '" + terrain.dem +
                     "' was not loaded (the map module's LoadTerrain reads it; vigil run and the "
                     "Python module do)");
  }
}

std::unique_ptr<Trajectory> MakeTrajectory(const SimOptions& options,
                                           const std::vector<PoseSample>& file_poses) {
  options.Validate("sim");
  RequireTerrainGrid(options.terrain, "sim.terrain");
  std::unique_ptr<Trajectory> flat = MakeFlatTrajectory(options, file_poses);
  if (options.terrain.grid == nullptr) return flat;
  return LiftOverTerrain(
      std::move(flat), options.terrain, options.scenario != "from_file",
      options.trajectory.alpha_deg * kPi / 180.0, options.g_N,
      options.scenario != "from_file" ? FlightWind(options) : Eigen::Vector3d::Zero());
}

ImuSample IdealImu(const KinematicState& x, const Eigen::Vector3d& g_N, TimeNs t_ns) {
  // math.md (2.1) without bias and noise.
  ImuSample s;
  s.t_ns = t_ns;
  s.a_B = x.R_NB.transpose() * (x.a_N - g_N);
  s.w_B = x.w_B;
  return s;
}

SimulationStream::SimulationStream(const SimOptions& options, std::uint64_t seed,
                                   const std::vector<PoseSample>& file_poses,
                                   const GeodeticGpsLog* recorded_gps)
    : options_(options) {
  trajectory_ = MakeTrajectory(options_, file_poses);
  const ImuSimOptions& imu = options_.imu;
  const GpsSimOptions& gps = options_.gps;

  dt_ns_ = std::llround(1e9 / imu.rate_hz);
  const double dt = ToSeconds(dt_ns_);
  const TimeNs end_ns = FromSeconds(trajectory_->duration_s());
  samples_ = end_ns / dt_ns_ + 1;

  // math.md §8.1: per-sample σ_d = N/√Δt, bias step N_β √Δt.
  sigma_a_ = imu.noise.accel_noise_density / std::sqrt(dt);
  sigma_w_ = imu.noise.gyro_noise_density / std::sqrt(dt);
  step_beta_a_ = imu.noise.accel_random_walk * std::sqrt(dt);
  step_beta_w_ = imu.noise.gyro_random_walk * std::sqrt(dt);

  // GPS: tick j at j·round(1e9/rate) ns, placed on the nearest IMU sample; the vertical axis is
  // the direction of g_N.
  gps_period_ns_ = std::llround(1e9 / gps.rate_hz);
  gps_from_ns_ = FromSeconds(gps.available_from_s);
  gps_until_ns_ = gps.available_until_s < 0.0 ? std::numeric_limits<TimeNs>::max()
                                              : FromSeconds(gps.available_until_s);
  const Eigen::Vector3d down = options_.g_N.normalized();
  vertical_ = down * down.transpose();
  horizontal_ = Eigen::Matrix3d::Identity() - vertical_;
  const double sh = gps.sigma_horizontal_m, sv = gps.sigma_vertical_m;
  R_p_ = sh * sh * horizontal_ + sv * sv * vertical_;
  R_v_ = gps.sigma_velocity_mps * gps.sigma_velocity_mps * Eigen::Matrix3d::Identity();

  Rng root(seed);
  imu_rng_ = root.Fork();
  bias_rng_ = root.Fork();
  gps_rng_ = root.Fork();
  gps_velocity_rng_ = root.Fork();
  // scenarios.md §5: faults act on the genuine stream, with their own random stream.
  faults_ = std::make_unique<GpsFaultStream>(gps.attack, gps.outage, options_.g_N, MixSeed(seed));
  // Air data: streams of its own from `seed`, so the samples above are the same without it.
  air_data_ = std::make_unique<AirDataSimulator>(options_, seed);

  info_.name = options_.scenario;
  info_.g_N = options_.g_N;
  info_.imu_noise = imu.noise;
  info_.has_truth = true;
  info_.has_gps = recorded_gps != nullptr || options_.gps.available_until_s < 0.0 ||
                  options_.gps.available_until_s > options_.gps.available_from_s;
  info_.has_baro = options_.baro.enabled;
  info_.has_airspeed = options_.airspeed.enabled;
  info_.has_mag = options_.mag.enabled;
  if (options_.mag.enabled) {
    info_.mag_declination_deg = options_.mag.declination_deg;
    // Its error per axis: the white noise and the soft iron (E m, var σ²|m|² per axis); the hard
    // iron is a state of the filter.
    const double noise = options_.mag.noise_sigma_gauss / options_.mag.intensity_gauss;
    info_.mag_sigma_relative = std::hypot(noise, options_.mag.soft_iron_sigma);
  }
  if (options_.baro.enabled) info_.baro_sigma_m = options_.baro.noise_sigma_m;
  if (options_.airspeed.enabled) info_.airspeed_sigma_mps = options_.airspeed.noise_sigma_mps;
  // The parametric flights are a fixed-wing's, with no sideslip against the mean wind when they
  // crab into it (or there is none); a file's attitude is whatever the file's vehicle flew.
  info_.zero_sideslip = options_.scenario != "from_file" &&
                        (options_.trajectory.crab || options_.wind.speed_mps == 0.0);
  info_.mag_axes_stated = options_.mag.enabled;  // the simulator's are the body's
  info_.gps_latency_s = options_.gps.latency_s;
  info_.gps_labelled = true;
  info_.duration_s = ToSeconds((samples_ - 1) * dt_ns_);
  if (options_.camera_sim.enabled) {
    // Frames on every n-th IMU sample (scenarios.md §1: synchronous with every 10th at 20 Hz).
    const double ratio = imu.rate_hz / options_.camera_sim.rate_hz;
    frame_every_ = static_cast<int>(std::lround(ratio));
    if (frame_every_ < 1 || std::abs(ratio - frame_every_) > 1e-9 * ratio) {
      throw InputError(
          "sim.camera_sim.rate_hz: must divide imu.rate_hz = " + std::to_string(imu.rate_hz) +
          ", got " + std::to_string(options_.camera_sim.rate_hz));
    }
    camera_ = std::make_unique<CameraFrameSimulator>(options_.camera_sim, root.NextSeed(),
                                                     options_.g_N, options_.terrain.grid);
    info_.camera = options_.camera_sim.camera;
    info_.pixel_sigma_px = options_.camera_sim.pixel_sigma_px;
    info_.has_frames = true;
    info_.last_frame_t_ns = ((samples_ - 1) / frame_every_) * frame_every_ * dt_ns_;
  }
  beta_a_ = imu.initial_beta_a;
  beta_w_ = imu.initial_beta_w;

  if (recorded_gps) {
    LoadRecorded(*recorded_gps, (samples_ - 1) * dt_ns_);
  } else if (!gps.file.empty()) {
    throw InputError("sim.gps.file: set to '" + gps.file +
                     "', but its fixes were not given to the simulator (this command cannot "
                     "replay recorded GPS yet; io/geodetic_gps_csv.h ReadSimGpsFile loads them)");
  } else if (!gps.file_attacks.empty()) {
    throw InputError("sim.gps.file_attacks: labels recorded GPS, but sim.gps.file is not set");
  }
}

void SimulationStream::LoadRecorded(const GeodeticGpsLog& log, TimeNs end_ns) {
  const GpsSimOptions& gps = options_.gps;
  const std::string source = gps.file.empty() ? std::string("sim.gps.file (fixes given in memory)")
                                              : "sim.gps.file: " + gps.file;
  const Eigen::Vector3d& g = options_.g_N;
  if (g.x() != 0.0 || g.y() != 0.0 || g.z() <= 0.0) {
    throw InputError(
        "sim.g_N: recorded GPS (sim.gps.file) is converted into the NED frame at "
        "sim.origin, so the simulated world must be NED (g_N = [0, 0, g > 0]); for a "
        "z-up trajectory file keep g_N and set sim.trajectory.frame = enu");
  }
  if (!log.attacked.empty() && log.attacked.size() != log.fixes.size()) {
    throw InputError(source + ": " + std::to_string(log.attacked.size()) + " attack labels for " +
                     std::to_string(log.fixes.size()) + " fixes");
  }
  for (std::size_t i = 1; i < log.fixes.size(); ++i) {
    if (log.fixes[i].t_ns <= log.fixes[i - 1].t_ns) {
      throw InputError(source + ": fix " + std::to_string(i + 1) + " at t_ns " +
                       std::to_string(log.fixes[i].t_ns) + " is not after the previous one");
    }
  }
  const std::vector<GpsLabelInterval> intervals =
      ParseGpsLabelIntervals(gps.file_attacks, "sim.gps.file_attacks");
  if (!intervals.empty() && !log.attacked.empty()) {
    info_.warnings.push_back("sim.gps.file_attacks: replaces the attacked column of " + source);
  }
  const auto labelled = [&](TimeNs t_ns) {
    for (const GpsLabelInterval& in : intervals) {
      if (t_ns >= FromSeconds(in.start_s) && t_ns < FromSeconds(in.start_s + in.duration_s)) {
        return true;
      }
    }
    return false;
  };
  const TimeNs shift =
      gps.file_time == GpsFileTime::kFirstFix && !log.fixes.empty() ? log.fixes.front().t_ns : 0;
  const LocalFrame frame(options_.origin);
  std::size_t before = 0, after = 0;
  for (std::size_t i = 0; i < log.fixes.size(); ++i) {
    const TimeNs t_ns = log.fixes[i].t_ns - shift;
    if (t_ns < 0) {
      ++before;
      continue;
    }
    if (t_ns > end_ns) {
      ++after;
      continue;
    }
    GpsFix local;
    try {
      local = frame.ToLocal(log.fixes[i]);
    } catch (const InputError& e) {
      throw InputError(source + ": fix " + std::to_string(i + 1) + ": " + e.what());
    }
    local.t_ns = t_ns;
    recorded_.push_back(local);
    recorded_attacked_.push_back(intervals.empty() ? !log.attacked.empty() && log.attacked[i]
                                                   : labelled(t_ns));
  }
  std::ostringstream span;
  span << "the flight spans 0 to " << ToSeconds(end_ns) << " s";
  if (!log.fixes.empty()) {
    span << ", the file's " << log.fixes.size() << " fixes "
         << ToSeconds(log.fixes.front().t_ns - shift) << " to "
         << ToSeconds(log.fixes.back().t_ns - shift) << " s";
  }
  span << " (sim.gps.file_time = " << ToString(gps.file_time) << ")";
  if (recorded_.empty()) {
    throw InputError(source + ": no fix inside the flight: " + span.str());
  }
  if (before + after > 0) {
    std::ostringstream os;
    os << source << ": dropped " << before + after << " fixes outside the flight (" << before
       << " before, " << after << " after): " << span.str();
    info_.warnings.push_back(os.str());
  }
  recorded_used_ = true;
}

void SimulationStream::QueueGps(const GpsFix& g, bool labelled, const Eigen::Vector3d& p_true) {
  bool attacked = false;
  const std::optional<GpsFix> reported = faults_->Apply(g, p_true, &attacked);
  if (!reported) return;
  StreamSample& gs = queue_.emplace_back();
  gs.kind = SampleKind::kGps;
  gs.gps = *reported;
  gs.gps_attacked = attacked || labelled;
}

void SimulationStream::QueueRecorded(TimeNs from_ns, TimeNs to_ns) {
  while (recorded_next_ < recorded_.size() && recorded_[recorded_next_].t_ns < to_ns) {
    const GpsFix& g = recorded_[recorded_next_];
    VIGIL_CHECK(g.t_ns >= from_ns, "recorded fixes are queued in time order");
    QueueGps(g, recorded_attacked_[recorded_next_], trajectory_->At(ToSeconds(g.t_ns)).p_N);
    ++recorded_next_;
  }
}

SimulationStream::~SimulationStream() = default;

std::size_t SimulationStream::landmark_cells_held() const {
  return camera_ ? camera_->cells_held() : 0;
}

const AirDataTruth& SimulationStream::air_data_truth() const { return air_data_->truth(); }

bool SimulationStream::Next(StreamSample& sample) {
  if (queue_.empty() && k_ < samples_) Step();
  if (queue_.empty()) return false;
  sample = std::move(queue_.front());
  queue_.pop_front();
  return true;
}

void SimulationStream::Step() {
  const GpsSimOptions& gps = options_.gps;
  const std::int64_t k = k_++;
  const TimeNs t_ns = k * dt_ns_;
  const KinematicState x = trajectory_->At(ToSeconds(t_ns));

  StreamSample& ts = queue_.emplace_back();
  ts.kind = SampleKind::kTruth;
  TruthSample& truth = ts.truth;
  truth.t_ns = t_ns;
  truth.p_NB = x.p_N;
  truth.q_BN = Eigen::Quaterniond(x.R_NB.transpose()).normalized();
  if (truth.q_BN.dot(q_BN_previous_) < 0.0) truth.q_BN.coeffs() *= -1.0;  // sign-continuous
  q_BN_previous_ = truth.q_BN;
  truth.v_N = x.v_N;
  truth.beta_a = beta_a_;
  truth.beta_w = beta_w_;

  StreamSample& is = queue_.emplace_back();
  is.kind = SampleKind::kImu;
  is.imu = IdealImu(x, options_.g_N, t_ns);
  is.imu.a_B += beta_a_ + sigma_a_ * imu_rng_.NormalVector<3>();
  is.imu.w_B += beta_w_ + sigma_w_ * imu_rng_.NormalVector<3>();

  if (recorded_used_) {
    QueueRecorded(t_ns, t_ns + 1);  // a fix at this tick: before its frame, as a simulated one
  } else if (k == gps_sample_) {
    // Noise is drawn for every tick, so the window does not shift the noise of other fixes.
    const Eigen::Vector3d xi = gps_rng_.NormalVector<3>();
    const Eigen::Vector3d xi_v = gps_velocity_rng_.NormalVector<3>();
    if (t_ns >= gps_from_ns_ && t_ns < gps_until_ns_) {
      GpsFix fix;
      fix.t_ns = t_ns;
      fix.p_N = x.p_N + gps.sigma_horizontal_m * (horizontal_ * xi) +
                gps.sigma_vertical_m * (vertical_ * xi);
      fix.R_p = R_p_;
      if (gps.report_velocity) {
        fix.v_N = x.v_N + gps.sigma_velocity_mps * xi_v;
        fix.R_v = R_v_;
      }
      QueueGps(fix, false, x.p_N);
    }
    ++gps_tick_;
    gps_sample_ = (gps_tick_ * gps_period_ns_ + dt_ns_ / 2) / dt_ns_;
    VIGIL_CHECK(gps_sample_ > k, "GPS ticks must be at most one per IMU sample");
  }

  if (camera_ && k % frame_every_ == 0) {
    const TruthSample frame_truth = truth;  // copied: the deque grows below
    StreamSample& fs = queue_.emplace_back();
    fs.kind = SampleKind::kFrame;
    fs.frame = camera_->Frame(frame_truth);
  }
  // Air data and the recorded fixes between this tick and the next come after this tick's frame
  // (time order); the last tick takes the air-data samples at its own time only.
  QueueAirData(t_ns, k + 1 < samples_ ? t_ns + dt_ns_ : t_ns + 1, x);

  beta_a_ += step_beta_a_ * bias_rng_.NormalVector<3>();
  beta_w_ += step_beta_w_ * bias_rng_.NormalVector<3>();
}

void SimulationStream::QueueAirData(TimeNs t_ns, TimeNs until_ns, const KinematicState& x) {
  TimeNs recorded_from_ns = t_ns + 1;  // the fixes at t_ns are queued already
  for (TimeNs ta_ns = air_data_->next_t_ns(); ta_ns < until_ns; ta_ns = air_data_->next_t_ns()) {
    VIGIL_CHECK(ta_ns >= t_ns, "air-data samples are queued in time order");
    if (recorded_used_ && ta_ns >= recorded_from_ns) {
      QueueRecorded(recorded_from_ns, ta_ns + 1);  // a fix at the same time comes first
      recorded_from_ns = ta_ns + 1;
    }
    // Evaluated on the truth at the sample's own time (the IMU tick's when they coincide).
    const KinematicState xa = ta_ns == t_ns ? x : trajectory_->At(ToSeconds(ta_ns));
    air_data_->Next(xa, queue_.emplace_back());
  }
  if (recorded_used_) QueueRecorded(recorded_from_ns, t_ns + dt_ns_);
}

Dataset Simulate(const SimOptions& options, std::uint64_t seed,
                 const std::vector<PoseSample>& file_poses, const GeodeticGpsLog* recorded_gps) {
  SimulationStream stream(options, seed, file_poses, recorded_gps);
  const StreamInfo& info = stream.info();
  Dataset data;
  data.name = info.name;
  data.warnings = info.warnings;
  data.g_N = info.g_N;
  if (options.g_N.x() == 0.0 && options.g_N.y() == 0.0 && options.g_N.z() > 0.0) {
    data.geo_origin = options.origin;
  }
  data.imu_noise = info.imu_noise;
  data.mag_declination_deg = info.mag_declination_deg;
  data.mag_sigma_relative = info.mag_sigma_relative;
  data.baro_sigma_m = info.baro_sigma_m;
  data.airspeed_sigma_mps = info.airspeed_sigma_mps;
  data.zero_sideslip = info.zero_sideslip;
  data.mag_axes_stated = info.mag_axes_stated;
  data.gps_latency_s = options.gps.latency_s;
  data.camera = info.camera;
  if (info.has_frames) data.pixel_sigma_px = info.pixel_sigma_px;
  const TimeNs dt_ns = std::llround(1e9 / options.imu.rate_hz);
  const std::size_t samples = static_cast<std::size_t>(info.duration_s * 1e9 / dt_ns + 1.5);
  data.imu.reserve(samples);
  data.truth.reserve(samples);
  StreamSample s;
  while (stream.Next(s)) {
    switch (s.kind) {
      case SampleKind::kTruth:
        data.truth.push_back(s.truth);
        break;
      case SampleKind::kImu:
        data.imu.push_back(s.imu);
        break;
      case SampleKind::kGps:
        data.gps.push_back(s.gps);
        data.gps_attacked.push_back(s.gps_attacked);
        break;
      case SampleKind::kFrame:
        data.frames.push_back(std::move(s.frame));
        break;
      case SampleKind::kBaro:
        data.baro.push_back(s.baro);
        break;
      case SampleKind::kAirspeed:
        data.airspeed.push_back(s.airspeed);
        break;
      case SampleKind::kMag:
        data.mag.push_back(s.mag);
        break;
    }
  }
  // The ground is the plane z_N = 0 (procedural relief aside) or the elevation model; heights
  // are measured along gravity.
  const double up_sign = options.g_N.z() > 0.0 ? -1.0 : 1.0;  // +z_N is up when g_N points to -z
  if (options.scenario == "from_file") {
    const TrajectoryOptions& o = options.trajectory;
    const HeightGrid* ground = options.terrain.grid.get();
    double lowest = std::numeric_limits<double>::infinity();
    TimeNs lowest_t = 0;
    for (const TruthSample& t : data.truth) {
      const double h =
          up_sign * t.p_NB.z() - (ground ? ground->Height(t.p_NB.x(), t.p_NB.y()) : 0.0);
      if (h < lowest) {
        lowest = h;
        lowest_t = t.t_ns;
      }
    }
    if (lowest < o.min_height_m) {
      std::ostringstream os;
      os << "sim.trajectory.below_ground: the trajectory is " << lowest
         << " m above the ground (along gravity) at t = " << ToSeconds(lowest_t)
         << " s, below sim.trajectory.min_height_m = " << o.min_height_m
         << " (raise it with sim.trajectory.file_lift_m, or check sim.trajectory.frame)";
      if (o.below_ground == TrajectoryCheck::kError) throw InputError(os.str());
      data.warnings.push_back(os.str());
    }
  }
  if (info.has_frames) {
    // A camera that sees nothing for long leaves a "visual" run inertial-only without a word.
    const TrajectoryOptions& o = options.trajectory;
    double longest_s = 0.0;
    TimeNs blind_from = 0, longest_from = 0;
    bool blind = false;
    for (const CameraFrame& f : data.frames) {
      if (!f.features.empty()) {
        blind = false;
        continue;
      }
      if (!blind) blind_from = f.t_ns;
      blind = true;
      const double span_s = ToSeconds(f.t_ns - blind_from) + 1.0 / options.camera_sim.rate_hz;
      if (span_s > longest_s) {
        longest_s = span_s;
        longest_from = blind_from;
      }
    }
    if (longest_s > o.camera_blind_max_s) {
      std::ostringstream os;
      os << "sim.trajectory.camera_blind: the camera sees no landmark for " << longest_s
         << " s from t = " << ToSeconds(longest_from)
         << " s (sim.trajectory.camera_blind_max_s = " << o.camera_blind_max_s
         << "; is the camera looking at the ground? check "
         << "sim.trajectory.frame and file_body_rpy_deg)";
      if (o.camera_blind == TrajectoryCheck::kError) throw InputError(os.str());
      data.warnings.push_back(os.str());
    }
  }
  return data;
}

}  // namespace vigil
