// Scenario dispatch, option validation, and the sensor synthesis of math.md §8.1: the ideal IMU
// (2.1), white noise σ_d = N/√Δt per sample, bias random walks N_β√Δt per step, GPS fixes with
// horizontal/vertical noise split along g_N.
#include "vigil/sim/simulator.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <utility>

#include "vigil/core/error.h"
#include "vigil/core/random.h"
#include "vigil/core/validate.h"
#include "vigil/sim/trajectory.h"

namespace vigil {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kShortDuration_s = 120.0;  // 3 km at 25 m/s (scenarios.md §2)
constexpr double kLongDuration_s = 400.0;   // 10 km at 25 m/s
constexpr double kMaxImuRate_hz = 1e6;
const std::string kLongSuffix = "_long";

std::string Field(const std::string& where, const char* field) {
  return where.empty() ? std::string(field) : where + "." + field;
}

// SplitMix64 finaliser: a seed for the fault stream that is unrelated to the sensor streams.
std::uint64_t MixSeed(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

void TrajectoryOptions::Validate(const std::string& where) const {
  RequirePositive(speed_mps, where, "speed_mps");
  RequirePositive(altitude_agl_m, where, "altitude_agl_m");
  RequireInRange(alpha_deg, -45.0, 45.0, where, "alpha_deg");
  RequireInRange(heading_deg, -360.0, 360.0, where, "heading_deg");
  RequireNonNegative(duration_s, where, "duration_s");
  RequirePositive(descent_start_agl_m, where, "descent_start_agl_m");
  RequirePositive(descent_start_long_agl_m, where, "descent_start_long_agl_m");
  RequireInRange(descent_per_horizontal, 0.0, 1.0, where, "descent_per_horizontal");
  RequirePositive(zigzag_amplitude_m, where, "zigzag_amplitude_m");
  RequirePositive(zigzag_leg_north_m, where, "zigzag_leg_north_m");
  RequirePositive(max_bank_deg, where, "max_bank_deg");
  RequireInRange(max_bank_deg, 0.0, 85.0, where, "max_bank_deg");
  if (file_format != "auto" && file_format != "tum" && file_format != "euroc") {
    throw InputError(Field(where, "file_format") + ": must be auto, tum or euroc, got '" +
                     file_format + "'");
  }
  RequireFinite(file_lift_m, where, "file_lift_m");
  RequirePositive(file_speed_scale, where, "file_speed_scale");
  RequirePositive(file_smoothing_knot_s, where, "file_smoothing_knot_s");
}

void ImuSimOptions::Validate(const std::string& where) const {
  RequirePositive(rate_hz, where, "rate_hz");
  RequireInRange(rate_hz, 0.0, kMaxImuRate_hz, where, "rate_hz");
  noise.Validate(Field(where, "noise"));
  RequireFinite(initial_beta_a, where, "initial_beta_a");
  RequireFinite(initial_beta_w, where, "initial_beta_w");
}

void GpsSimOptions::Validate(const std::string& where) const {
  RequirePositive(rate_hz, where, "rate_hz");
  RequireNonNegative(sigma_horizontal_m, where, "sigma_horizontal_m");
  RequireNonNegative(latency_s, where, "latency_s");
  RequireNonNegative(sigma_vertical_m, where, "sigma_vertical_m");
  RequireNonNegative(available_from_s, where, "available_from_s");
  RequireFinite(available_until_s, where, "available_until_s");
  RequireNonNegative(sigma_velocity_mps, where, "sigma_velocity_mps");
  attack.Validate(Field(where, "attack"));
  outage.Validate(Field(where, "outage"));
}

void SimOptions::Validate(const std::string& where) const {
  const std::vector<std::string> names = ScenarioNames();
  if (std::find(names.begin(), names.end(), scenario) == names.end()) {
    std::ostringstream os;
    os << Field(where, "scenario") << ": unknown scenario '" << scenario << "'; valid names:";
    for (const std::string& name : names) os << ' ' << name;
    throw InputError(os.str());
  }
  trajectory.Validate(Field(where, "trajectory"));
  imu.Validate(Field(where, "imu"));
  gps.Validate(Field(where, "gps"));
  camera_sim.Validate(Field(where, "camera_sim"));
  RequireFinite(g_N, where, "g_N");
  if (g_N.norm() <= 0.0) throw InputError(Field(where, "g_N") + ": must not be zero");
  if (scenario != "from_file" && (g_N.x() != 0.0 || g_N.y() != 0.0 || g_N.z() <= 0.0)) {
    throw InputError(Field(where, "g_N") +
                     ": the coordinated-flight scenarios fly in NED and need g_N = [0, 0, g > 0]");
  }
  if (gps.rate_hz > imu.rate_hz) {
    std::ostringstream os;
    os << Field(where, "gps.rate_hz") << ": must not exceed imu.rate_hz = " << imu.rate_hz
       << " (fixes sit on IMU sample times), got " << gps.rate_hz;
    throw InputError(os.str());
  }
}

std::vector<std::string> ScenarioNames() {
  return {"straight_level",      "straight_descending",      "zigzag_level",
          "straight_level_long", "straight_descending_long", "zigzag_level_long",
          "from_file"};
}

std::unique_ptr<Trajectory> MakeTrajectory(const SimOptions& options,
                                           const std::vector<PoseSample>& file_poses) {
  options.Validate("sim");
  const TrajectoryOptions& o = options.trajectory;
  if (options.scenario == "from_file") return MakeSplineTrajectory(o, file_poses, options.g_N);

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
  if (o.heading_deg != 0.0 && shape != "straight_level" && shape != "straight_descending") {
    throw InputError("sim.trajectory.heading_deg: only the straight scenarios take a heading; " +
                     options.scenario + " flies north (heading_deg must be 0)");
  }

  if (shape == "straight_level") {
    return MakeStraightTrajectory(Eigen::Vector3d(0.0, 0.0, -o.altitude_agl_m),
                                  V * course_N, alpha_rad, options.g_N,
                                  duration_s);
  }
  if (shape == "straight_descending") {
    // The ground speed V is along the flight path: horizontal V cos γ, sink V sin γ.
    const double gamma = std::atan(o.descent_per_horizontal);
    const double start_agl_m = long_variant ? o.descent_start_long_agl_m : o.descent_start_agl_m;
    const double end_agl_m = start_agl_m - V * std::sin(gamma) * duration_s;
    if (end_agl_m <= 0.0) {
      std::ostringstream os;
      os << "sim.trajectory."
         << (long_variant ? "descent_start_long_agl_m" : "descent_start_agl_m") << ": a descent from "
         << start_agl_m << " m over " << duration_s << " s reaches the ground (ends at "
         << end_agl_m << " m)";
      throw InputError(os.str());
    }
    return MakeStraightTrajectory(Eigen::Vector3d(0.0, 0.0, -start_agl_m),
                                  V * (std::cos(gamma) * course_N +
                                       std::sin(gamma) * Eigen::Vector3d::UnitZ()),
                                  alpha_rad, options.g_N, duration_s);
  }
  VIGIL_CHECK(shape == "zigzag_level", "scenario list and dispatch disagree");
  return MakeZigzagTrajectory(o, Eigen::Vector3d(0.0, 0.0, -o.altitude_agl_m), options.g_N,
                              duration_s);
}

ImuSample IdealImu(const KinematicState& x, const Eigen::Vector3d& g_N, TimeNs t_ns) {
  // math.md (2.1) without bias and noise.
  ImuSample s;
  s.t_ns = t_ns;
  s.a_B = x.R_NB.transpose() * (x.a_N - g_N);
  s.w_B = x.w_B;
  return s;
}

Dataset Simulate(const SimOptions& options, std::uint64_t seed,
                 const std::vector<PoseSample>& file_poses) {
  const std::unique_ptr<Trajectory> trajectory = MakeTrajectory(options, file_poses);
  const ImuSimOptions& imu = options.imu;
  const GpsSimOptions& gps = options.gps;

  const TimeNs dt_ns = std::llround(1e9 / imu.rate_hz);
  const double dt = ToSeconds(dt_ns);
  const TimeNs end_ns = FromSeconds(trajectory->duration_s());
  const std::int64_t samples = end_ns / dt_ns + 1;

  // math.md §8.1: per-sample σ_d = N/√Δt, bias step N_β √Δt.
  const double sigma_a = imu.noise.accel_noise_density / std::sqrt(dt);
  const double sigma_w = imu.noise.gyro_noise_density / std::sqrt(dt);
  const double step_beta_a = imu.noise.accel_random_walk * std::sqrt(dt);
  const double step_beta_w = imu.noise.gyro_random_walk * std::sqrt(dt);

  // GPS: tick j at j·round(1e9/rate) ns, placed on the nearest IMU sample; the vertical axis is
  // the direction of g_N.
  const TimeNs gps_period_ns = std::llround(1e9 / gps.rate_hz);
  const TimeNs gps_from_ns = FromSeconds(gps.available_from_s);
  const TimeNs gps_until_ns = gps.available_until_s < 0.0
                                  ? std::numeric_limits<TimeNs>::max()
                                  : FromSeconds(gps.available_until_s);
  const Eigen::Vector3d down = options.g_N.normalized();
  const Eigen::Matrix3d vertical = down * down.transpose();
  const Eigen::Matrix3d horizontal = Eigen::Matrix3d::Identity() - vertical;
  const double sh = gps.sigma_horizontal_m, sv = gps.sigma_vertical_m;
  const Eigen::Matrix3d R_p = sh * sh * horizontal + sv * sv * vertical;
  const Eigen::Matrix3d R_v =
      gps.sigma_velocity_mps * gps.sigma_velocity_mps * Eigen::Matrix3d::Identity();

  Rng root(seed);
  Rng imu_rng = root.Fork();
  Rng bias_rng = root.Fork();
  Rng gps_rng = root.Fork();
  Rng gps_velocity_rng = root.Fork();

  Dataset data;
  data.name = options.scenario;
  data.g_N = options.g_N;
  data.imu_noise = imu.noise;
  data.gps_latency_s = options.gps.latency_s;
  data.imu.reserve(samples);
  data.truth.reserve(samples);

  Eigen::Vector3d beta_a = imu.initial_beta_a;
  Eigen::Vector3d beta_w = imu.initial_beta_w;
  Eigen::Quaterniond q_BN_previous = Eigen::Quaterniond::Identity();
  std::int64_t gps_tick = 0;
  std::int64_t gps_sample = 0;
  for (std::int64_t k = 0; k < samples; ++k) {
    const TimeNs t_ns = k * dt_ns;
    const KinematicState x = trajectory->At(ToSeconds(t_ns));

    TruthSample truth;
    truth.t_ns = t_ns;
    truth.p_NB = x.p_N;
    truth.q_BN = Eigen::Quaterniond(x.R_NB.transpose()).normalized();
    if (truth.q_BN.dot(q_BN_previous) < 0.0) truth.q_BN.coeffs() *= -1.0;  // sign-continuous
    q_BN_previous = truth.q_BN;
    truth.v_N = x.v_N;
    truth.beta_a = beta_a;
    truth.beta_w = beta_w;
    data.truth.push_back(truth);

    ImuSample m = IdealImu(x, options.g_N, t_ns);
    m.a_B += beta_a + sigma_a * imu_rng.NormalVector<3>();
    m.w_B += beta_w + sigma_w * imu_rng.NormalVector<3>();
    data.imu.push_back(m);

    if (k == gps_sample) {
      // Noise is drawn for every tick, so the window does not shift the noise of other fixes.
      const Eigen::Vector3d xi = gps_rng.NormalVector<3>();
      const Eigen::Vector3d xi_v = gps_velocity_rng.NormalVector<3>();
      if (t_ns >= gps_from_ns && t_ns < gps_until_ns) {
        GpsFix fix;
        fix.t_ns = t_ns;
        fix.p_N = x.p_N + sh * (horizontal * xi) + sv * (vertical * xi);
        fix.R_p = R_p;
        if (gps.report_velocity) {
          fix.v_N = x.v_N + gps.sigma_velocity_mps * xi_v;
          fix.R_v = R_v;
        }
        data.gps.push_back(fix);
      }
      ++gps_tick;
      gps_sample = (gps_tick * gps_period_ns + dt_ns / 2) / dt_ns;
      VIGIL_CHECK(gps_sample > k, "GPS ticks must be at most one per IMU sample");
    }

    beta_a += step_beta_a * bias_rng.NormalVector<3>();
    beta_w += step_beta_w * bias_rng.NormalVector<3>();
  }

  // scenarios.md §5: faults act on the finished genuine stream, with their own random stream.
  GpsFaultResult faulted =
      ApplyGpsFaults(data.gps, data.truth, gps.attack, gps.outage, options.g_N, MixSeed(seed));
  data.gps = std::move(faulted.gps);
  data.gps_attacked = std::move(faulted.attacked);

  if (options.camera_sim.enabled) {
    // Frames on every n-th IMU sample (scenarios.md §1: synchronous with every 10th at 20 Hz).
    const double ratio = imu.rate_hz / options.camera_sim.rate_hz;
    const int every = static_cast<int>(std::lround(ratio));
    if (every < 1 || std::abs(ratio - every) > 1e-9 * ratio) {
      throw InputError("sim.camera_sim.rate_hz: must divide imu.rate_hz = " +
                       std::to_string(imu.rate_hz) + ", got " +
                       std::to_string(options.camera_sim.rate_hz));
    }
    data.frames = SimulateCameraFrames(data.truth, every, options.camera_sim, root.NextSeed());
    data.camera = options.camera_sim.camera;
    data.pixel_sigma_px = options.camera_sim.pixel_sigma_px;
  }
  return data;
}

}  // namespace vigil
