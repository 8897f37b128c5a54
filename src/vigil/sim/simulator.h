// Flight simulator (scenarios.md §1–2, math.md §8): truth trajectories from coordinated flight
// (eq. 8.1) or a pose file, IMU synthesis with white noise and bias random walks (§8.1), GPS fixes
// inside an availability window, barometer, pitot airspeed in a wind field and magnetometer
// (sim/air_data.h). Deterministic for a seed: the same options and seed give the same samples bit
// for bit. Pose files are read by the io module; the simulator takes the loaded poses.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "vigil/core/enum_names.h"
#include "vigil/core/random.h"
#include "vigil/core/so3.h"
#include "vigil/geodesy/geodetic.h"
#include "vigil/sensors/stream.h"
#include "vigil/sensors/types.h"
#include "vigil/sim/air_data.h"
#include "vigil/sim/gps_faults.h"
#include "vigil/sim/height_grid.h"
#include "vigil/sim/landmarks.h"

namespace vigil {

/// The format of sim.trajectory.file: by its content (auto), TUM or EuRoC ground truth.
enum class TrajectoryFileFormat { kAuto, kTum, kEuroc };
constexpr std::array<EnumName<TrajectoryFileFormat>, 3> EnumNames(TrajectoryFileFormat) {
  return {{{TrajectoryFileFormat::kAuto, "auto"},
           {TrajectoryFileFormat::kTum, "tum"},
           {TrajectoryFileFormat::kEuroc, "euroc"}}};
}

/// The world / body convention of sim.trajectory.file (docs/trajectories.md).
enum class TrajectoryFrame { kNed, kEnu };
constexpr std::array<EnumName<TrajectoryFrame>, 2> EnumNames(TrajectoryFrame) {
  return {{{TrajectoryFrame::kNed, "ned"}, {TrajectoryFrame::kEnu, "enu"}}};
}

/// What a failed check of a trajectory file does: a warning, or an InputError.
enum class TrajectoryCheck { kWarn, kError };
constexpr std::array<EnumName<TrajectoryCheck>, 2> EnumNames(TrajectoryCheck) {
  return {{{TrajectoryCheck::kWarn, "warn"}, {TrajectoryCheck::kError, "error"}}};
}

/// The clock of sim.gps.file: flight time already, or the first fix at t = 0.
enum class GpsFileTime { kFlight, kFirstFix };
constexpr std::array<EnumName<GpsFileTime>, 2> EnumNames(GpsFileTime) {
  return {{{GpsFileTime::kFlight, "flight"}, {GpsFileTime::kFirstFix, "first_fix"}}};
}

/// Shape of the flight. Defaults are the paper's scenarios (scenarios.md §1–2).
struct TrajectoryOptions {
  double speed_mps = 25.0;                  ///< ground speed along the path (no wind)
  double altitude_agl_m = 150.0;            ///< level flights; ground is the z_N = 0 plane
  double alpha_deg = 2.0;                   ///< constant angle of attack (pitch offset about y_B)
  double heading_deg = 0.0;                 ///< straight flights: course from north towards east
  double duration_s = 0.0;                  ///< 0: the scenario's own length (120 s, long: 400 s)
  double descent_start_agl_m = 250.0;       ///< straight_descending
  double descent_start_long_agl_m = 600.0;  ///< straight_descending_long
  double descent_per_horizontal = 0.05;     ///< 10 m per 200 m
  double zigzag_amplitude_m = 50.0;         ///< east offset between -A and +A
  double zigzag_leg_north_m = 300.0;        ///< north distance of one leg
  double max_bank_deg = 30.0;               ///< corners are smoothed so the bank stays below this
  /// Parametric flights: the body's x axis along the air-relative velocity (ground velocity minus
  /// sim.wind's mean wind), as a fixed-wing in coordinated flight crabs into a crosswind; false:
  /// along the ground track (zero sideslip over the ground, the simulator before 2026-12-25,
  /// which a pitot in a crosswind contradicts). Gusts do not turn the aircraft: they are sideslip.
  bool crab = true;
  std::string file;  ///< from_file: TUM ("t x y z qx qy qz qw") or EuRoC GT CSV
  TrajectoryFileFormat file_format =
      TrajectoryFileFormat::kAuto;     ///< from_file: auto | tum | euroc
  double file_lift_m = 0.0;            ///< from_file: moved up (against g_N) by this, m
  double file_speed_scale = 1.0;       ///< from_file: time is divided by this factor
  double file_smoothing_knot_s = 0.1;  ///< from_file: B-spline knot spacing, s
  /// from_file: the file's conventions. ned: world x north, y east, z down, body FRD (x
  /// forward, y right, z down: the camera looks along +z_B); enu: world x east, y north, z up,
  /// body FLU, converted to NED/FRD on reading (sim.g_N stays the NED gravity).
  TrajectoryFrame frame = TrajectoryFrame::kNed;
  /// from_file: roll, pitch, yaw (deg, z-y-x) of the simulated body = IMU frame relative to the
  /// file's body frame after the frame conversion: R_NB = R_NB,file R_z(yaw) R_y(pitch) R_x(roll).
  Eigen::Vector3d file_body_rpy_deg = Eigen::Vector3d::Zero();
  /// from_file: the trajectory going below the ground (height along gravity under
  /// min_height_m): "warn" (recorded in the run's warnings) or "error" (InputError).
  TrajectoryCheck below_ground = TrajectoryCheck::kWarn;
  double min_height_m = 0.0;
  /// The camera seeing no landmark for longer than camera_blind_max_s: "warn" or "error".
  TrajectoryCheck camera_blind = TrajectoryCheck::kWarn;
  double camera_blind_max_s = 2.0;

  template <class V>
  void Visit(V& v) {
    v("speed_mps", speed_mps, "ground speed along the flight path, m/s");
    v("altitude_agl_m", altitude_agl_m, "altitude above the ground plane of level flights, m");
    v("alpha_deg", alpha_deg, "angle of attack (pitch offset), deg");
    v("heading_deg", heading_deg,
      "straight flights: course over ground from north towards east, deg (315 = north-west)");
    v("duration_s", duration_s, "flight length, s; 0 = the scenario's own (120 s, long 400 s)");
    v("descent_start_agl_m", descent_start_agl_m, "start altitude of straight_descending, m");
    v("descent_start_long_agl_m", descent_start_long_agl_m,
      "start altitude of straight_descending_long, m");
    v("descent_per_horizontal", descent_per_horizontal,
      "sink per horizontal distance (0.05 = 10 m / 200 m)");
    v("zigzag_amplitude_m", zigzag_amplitude_m, "zigzag east offset amplitude, m");
    v("zigzag_leg_north_m", zigzag_leg_north_m, "zigzag north distance per leg, m");
    v("max_bank_deg", max_bank_deg, "bank limit of smoothed corners, deg");
    v("crab", crab,
      "parametric flights: body x along the air velocity (crabbed into sim.wind's mean wind); "
      "false: along the ground track");
    v("file", file, "from_file: trajectory file (TUM or EuRoC ground truth CSV)");
    v("file_format", file_format, "from_file: auto | tum | euroc");
    v("file_lift_m", file_lift_m, "from_file: height added to the file's trajectory, m");
    v("file_speed_scale", file_speed_scale, "from_file: speed-up factor of the file's motion");
    v("file_smoothing_knot_s", file_smoothing_knot_s, "from_file: B-spline knot spacing, s");
    v("frame", frame, "from_file: ned (world NED, body FRD) | enu (world ENU, body FLU)");
    v("file_body_rpy_deg", file_body_rpy_deg,
      "from_file: roll, pitch, yaw of the IMU body frame relative to the file's body, deg");
    v("below_ground", below_ground, "trajectory below min_height_m above the ground: warn | error");
    v("min_height_m", min_height_m, "lowest height above the ground along gravity, m");
    v("camera_blind", camera_blind,
      "camera seeing no landmark for camera_blind_max_s: warn | error");
    v("camera_blind_max_s", camera_blind_max_s, "longest tolerated time without landmarks, s");
  }
  void Validate(const std::string& where) const;
};

struct ImuSimOptions {
  double rate_hz = 200.0;
  ImuNoise noise;  ///< truth noise (Table 2 read as per-sample σ at 200 Hz)
  Eigen::Vector3d initial_beta_a = Eigen::Vector3d(0.5, -0.4, 0.4);      ///< m/s²
  Eigen::Vector3d initial_beta_w = Eigen::Vector3d(0.04, -0.05, -0.05);  ///< rad/s

  template <class V>
  void Visit(V& v) {
    v("rate_hz", rate_hz, "IMU rate, Hz");
    v("noise", noise, "truth IMU noise densities");
    v("initial_beta_a", initial_beta_a, "true initial accelerometer bias, m/s²");
    v("initial_beta_w", initial_beta_w, "true initial gyro bias, rad/s");
  }
  void Validate(const std::string& where) const;
};

struct GpsSimOptions {
  double rate_hz = 5.0;
  double sigma_horizontal_m = 0.3;  ///< per axis
  double sigma_vertical_m = 0.5;
  double available_from_s = 0.0;    ///< fixes exist for available_from_s <= t < available_until_s
  double available_until_s = 30.0;  ///< a negative value: available for the whole flight
  bool report_velocity = false;
  double sigma_velocity_mps = 0.1;  ///< per axis, when report_velocity
  /// Fixes are delivered this long after their time of validity (receiver latency), s.
  double latency_s = 0.0;
  GpsAttackOptions attack;  ///< spoofing / jamming (scenarios.md §5); type "none" by default
  GpsOutageOptions outage;  ///< dropout window; none by default
  /// Recorded GPS (docs/trajectories.md "Recorded GPS"): a geodetic GPS CSV
  /// (io/geodetic_gps_csv.h) whose fixes replace the simulated ones, converted into N through
  /// sim.origin. The file is the GPS: rate_hz, the availability window, report_velocity and the
  /// simulated noise do not apply to it; its sigma columns give R_p / R_v, else
  /// sigma_horizontal_m, sigma_vertical_m, sigma_velocity_mps do. latency_s, outage and attack
  /// apply on top of it (its fixes are the genuine stream the attack transforms).
  std::string file;
  /// With `file`: attack labels "START_S:LEN_S,..." (flight seconds, each labelling
  /// START_S <= t < START_S + LEN_S). When set it replaces the file's `attacked` column (a
  /// warning says so); empty: the column's labels, or none. A simulated attack labels its own fixes
  /// too.
  std::string file_attacks;
  /// With `file`: flight time of a fix. flight: its timestamp is the flight time already (files
  /// written by `vigil simulate`); first_fix: the file's first fix is at t = 0 (a receiver log).
  GpsFileTime file_time = GpsFileTime::kFlight;

  template <class V>
  void Visit(V& v) {
    v("rate_hz", rate_hz, "GPS fix rate, Hz");
    v("sigma_horizontal_m", sigma_horizontal_m, "position noise per horizontal axis, m");
    v("sigma_vertical_m", sigma_vertical_m, "vertical position noise, m");
    v("available_from_s", available_from_s, "first time with fixes, s");
    v("available_until_s", available_until_s, "fixes stop at this time, s; < 0: whole flight");
    v("report_velocity", report_velocity, "fixes also carry velocity");
    v("sigma_velocity_mps", sigma_velocity_mps, "velocity noise per axis, m/s");
    v("latency_s", latency_s, "fixes delivered this long after their time of validity, s");
    v("attack", attack, "GPS attack applied to the genuine fixes (scenarios.md §5)");
    v("outage", outage, "GPS dropout window, combinable with the attack");
    v("file", file,
      "recorded GPS: geodetic GPS CSV whose fixes replace the simulated ones (via sim.origin)");
    v("file_attacks", file_attacks,
      "with file: attack labels START_S:LEN_S,... in flight seconds; replaces the file's "
      "attacked column");
    v("file_time", file_time,
      "with file: flight (timestamps are flight time) | first_fix (the first fix is t = 0)");
  }
  void Validate(const std::string& where) const;
};

/// How a flight over an elevation model holds its height (SimTerrainOptions::altitude).
enum class TerrainAltitude { kConstant, kFollow };
constexpr std::array<EnumName<TerrainAltitude>, 2> EnumNames(TerrainAltitude) {
  return {{{TerrainAltitude::kConstant, "constant"}, {TerrainAltitude::kFollow, "follow"}}};
}

/// The simulated world's relief from an elevation model (issue 13; sim/height_grid.h). With a
/// model, the landmarks lie on it, the renderer casts its rays against it and the flight is
/// lifted over it: trajectory.altitude_agl_m (and the descents' start heights) become the least
/// height above the terrain under the flight path. constant: the whole flight raised by one
/// amount, so that its lowest height over the terrain is the configured one; follow: the flight
/// also follows the terrain smoothed by a Gaussian of follow_smoothing_m (a cubic B-spline of it,
/// so acceleration and attitude stay smooth), coordinated-flight attitude recomputed for the new
/// path (the parametric scenarios only).
struct SimTerrainOptions {
  /// Elevation model (GeoTIFF or any raster GDAL reads) in a projected CRS in metres; empty: the
  /// flat ground or camera_sim.terrain_relief_m. Read by the map module (map/terrain_grid.h),
  /// which fills `grid`; a simulator given a dem without its grid refuses to run.
  std::string dem;
  /// Where N's origin (the flight's start) lies in the model, relative to its centre, m along its
  /// grid north and east. The heights are taken relative to the ground there.
  double start_north_m = 0.0;
  double start_east_m = 0.0;
  TerrainAltitude altitude = TerrainAltitude::kConstant;
  double follow_smoothing_m = 300.0;
  /// The model's relief in N, filled from `dem` (not a configuration key).
  std::shared_ptr<const HeightGrid> grid;

  template <class V>
  void Visit(V& v) {
    v("dem", dem,
      "elevation model under the simulated world (GeoTIFF, projected CRS in m); empty: flat");
    v("start_north_m", start_north_m, "the flight's start north of the model's centre, m");
    v("start_east_m", start_east_m, "the flight's start east of the model's centre, m");
    v("altitude", altitude,
      "constant (raised to clear the terrain by altitude_agl_m) | follow (follows the smoothed "
      "terrain)");
    v("follow_smoothing_m", follow_smoothing_m,
      "follow: σ of the Gaussian smoothing of the terrain the flight follows, m");
  }
  void Validate(const std::string& where) const;
};

struct SimOptions {
  std::string scenario = "straight_level";  ///< see ScenarioNames()
  TrajectoryOptions trajectory;
  ImuSimOptions imu;
  GpsSimOptions gps;
  CameraSimOptions camera_sim;  ///< camera observations of ground landmarks
  BaroSimOptions baro;          ///< barometer (sim/air_data.h)
  AirspeedSimOptions airspeed;  ///< pitot airspeed, seeing `wind`
  WindSimOptions wind;          ///< wind field of the airspeed sensor
  MagSimOptions mag;            ///< 3-axis magnetometer
  SimTerrainOptions terrain;    ///< relief from an elevation model
  Eigen::Vector3d g_N = Eigen::Vector3d(0.0, 0.0, 9.81);  ///< gravity of the simulated world
  /// Geodetic origin of the simulated NED world (p_N = 0): the GPS fixes written by `vigil
  /// simulate` are geodetic around it. Default: an airfield-like spot near Zurich.
  GeodeticPoint origin{47.397742, 8.545594, 488.0};

  template <class V>
  void Visit(V& v) {
    v("scenario", scenario,
      "straight_level | straight_descending | zigzag_level | *_long | from_file");
    v("trajectory", trajectory, "flight shape");
    v("imu", imu, "simulated IMU");
    v("gps", gps, "simulated GPS");
    v("camera_sim", camera_sim, "simulated camera observations of ground landmarks");
    v("baro", baro, "simulated barometer: pressure altitude with offset, drift, scale and noise");
    v("airspeed", airspeed, "simulated pitot airspeed sensor (indicated airspeed in sim.wind)");
    v("wind", wind, "wind field seen by the airspeed sensor (mean plus Gauss–Markov gusts)");
    v("mag", mag, "simulated 3-axis magnetometer with hard and soft iron, gauss");
    v("terrain", terrain, "relief of the simulated world from an elevation model");
    v("g_N", g_N, "gravity in the world frame, m/s²");
    v("origin", origin, "geodetic origin of the NED world (written GPS fixes are geodetic)");
  }
  void Validate(const std::string& where) const;
};

/// One labelled interval of GpsSimOptions::file_attacks: start_s <= t < start_s + duration_s.
struct GpsLabelInterval {
  double start_s = 0.0;
  double duration_s = 0.0;
};

/// Parses "START_S:LEN_S,..." (empty: none). Throws InputError naming `key` for a malformed item,
/// a negative start or a length that is not positive.
std::vector<GpsLabelInterval> ParseGpsLabelIntervals(const std::string& text,
                                                     const std::string& key);

/// The kinematic truth at one instant. R_NB from coordinated flight (8.1) or from the file.
struct KinematicState {
  Eigen::Vector3d p_N = Eigen::Vector3d::Zero();  ///< m
  Eigen::Vector3d v_N = Eigen::Vector3d::Zero();  ///< m/s
  Eigen::Vector3d a_N = Eigen::Vector3d::Zero();  ///< m/s²
  Eigen::Matrix3d R_NB = Eigen::Matrix3d::Identity();
  Eigen::Vector3d w_B = Eigen::Vector3d::Zero();  ///< body angular rate, rad/s
};

/// A smooth truth trajectory on t in [0, duration_s()], differentiable twice in position and
/// once in attitude, so that IMU synthesis is exact.
class Trajectory {
 public:
  virtual ~Trajectory() = default;
  virtual double duration_s() const = 0;
  virtual KinematicState At(double t_s) const = 0;
};

/// Names accepted by SimOptions::scenario. The flights start at p_N = (0, 0, -start altitude)
/// heading north (the straight ones at trajectory.heading_deg): straight_level; straight_descending
/// (speed along the path, sink V sin γ, tan γ = descent_per_horizontal); zigzag_level (smoothed
/// triangle wave whose corners peak at ±A, one leg per zigzag_leg_north_m, raised-cosine corners at
/// max_bank_deg; see trajectory.cc); each also as *_long (400 s instead of 120 s); from_file (a
/// spline through loaded poses).
std::vector<std::string> ScenarioNames();

/// Builds the trajectory of a scenario. `file_poses` are the poses of trajectory.file, already
/// loaded by the io module; only `from_file` uses them. Throws InputError for bad options or
/// poses that cannot make a smooth trajectory (too few, time not increasing, too short).
std::unique_ptr<Trajectory> MakeTrajectory(const SimOptions& options,
                                           const std::vector<PoseSample>& file_poses = {});

/// Throws InputError naming `where`.dem when terrain.dem is set but terrain.grid is not loaded.
void RequireTerrainGrid(const SimTerrainOptions& terrain, const std::string& where);

/// Noise-free specific force and rate of a kinematic state: a_m = R_BN (a_N - g_N), ω_m = ω_B.
ImuSample IdealImu(const KinematicState& x, const Eigen::Vector3d& g_N, TimeNs t_ns);

/// The simulated flight of Simulate() one sample at a time (truth, IMU, GPS fix, camera frame of
/// each IMU tick, in that order; a recorded fix between two IMU ticks after the earlier tick's
/// frame; barometer, airspeed and magnetometer samples at their own times, evaluated on the truth
/// there, after the samples of an IMU tick and a fix of the same time): the same samples bit
/// for bit, in constant memory whatever the flight's length, except that recorded GPS
/// (sim.gps.file) is held whole, converted into N (its fixes only: 5 Hz over an hour is 18 000).
/// Simulate() is this stream collected into a Dataset.
class SimulationStream : public SampleStream {
 public:
  /// `recorded_gps`: the fixes of options.gps.file (io/geodetic_gps_csv.h ReadSimGpsFile loads
  /// them; the simulator reads no files), which replace the simulated GPS; may be given without
  /// options.gps.file for fixes made in memory. Fixes outside the flight's time span [0, T] are
  /// dropped with a warning (info().warnings). Throws InputError for bad options (as Simulate),
  /// options.gps.file set without `recorded_gps`, recorded fixes not in time order, none inside
  /// the flight, or a world that is not NED (g_N not along +z_N: geodetic fixes are NED).
  SimulationStream(const SimOptions& options, std::uint64_t seed,
                   const std::vector<PoseSample>& file_poses = {},
                   const GeodeticGpsLog* recorded_gps = nullptr);
  ~SimulationStream() override;
  const StreamInfo& info() const override { return info_; }
  bool Next(StreamSample& sample) override;
  /// Samples generated but not yet returned (bounded by the samples of one IMU tick).
  std::size_t queued() const { return queue_.size(); }
  /// Landmark cells held by the camera simulator (bounded; 0 without camera).
  std::size_t landmark_cells_held() const;
  /// The truth behind the latest air-data samples generated (at most one IMU tick ahead of those
  /// returned): wind, baro offset, pitot scale, hard and soft iron. For evaluation only.
  const AirDataTruth& air_data_truth() const;

 private:
  void Step();
  /// Sets up the recorded fixes (constructor).
  void LoadRecorded(const GeodeticGpsLog& log, TimeNs end_ns);
  /// Queues the reported fix for the genuine fix `g` (faults applied), labelled attacked when
  /// `labelled` or the simulated attack says so.
  void QueueGps(const GpsFix& g, bool labelled, const Eigen::Vector3d& p_true);
  /// Queues the recorded fixes with t_ns in [from_ns, to_ns).
  void QueueRecorded(TimeNs from_ns, TimeNs to_ns);
  /// Queues the air-data samples of [t_ns, until_ns) and the recorded fixes of (t_ns, until_ns)
  /// in time order (a fix before an air-data sample of the same time); `x` is the truth at t_ns.
  void QueueAirData(TimeNs t_ns, TimeNs until_ns, const KinematicState& x);

  SimOptions options_;
  StreamInfo info_;
  std::unique_ptr<Trajectory> trajectory_;
  TimeNs dt_ns_ = 0;
  std::int64_t samples_ = 0, k_ = 0;
  double sigma_a_ = 0.0, sigma_w_ = 0.0, step_beta_a_ = 0.0, step_beta_w_ = 0.0;
  TimeNs gps_period_ns_ = 0, gps_from_ns_ = 0, gps_until_ns_ = 0;
  Eigen::Matrix3d vertical_, horizontal_, R_p_, R_v_;
  Rng imu_rng_{0}, bias_rng_{0}, gps_rng_{0}, gps_velocity_rng_{0};
  Eigen::Vector3d beta_a_, beta_w_;
  Eigen::Quaterniond q_BN_previous_ = Eigen::Quaterniond::Identity();
  std::int64_t gps_tick_ = 0, gps_sample_ = 0;
  int frame_every_ = 0;
  std::unique_ptr<GpsFaultStream> faults_;
  bool recorded_used_ = false;           ///< GPS comes from recorded fixes
  std::vector<GpsFix> recorded_;         ///< in N, inside the flight, time-ordered
  std::vector<bool> recorded_attacked_;  ///< their labels (file column or file_attacks)
  std::size_t recorded_next_ = 0;
  std::unique_ptr<CameraFrameSimulator> camera_;
  std::unique_ptr<AirDataSimulator> air_data_;  ///< streams of its own: IMU and GPS unchanged
  std::deque<StreamSample> queue_;
};

/// Simulates the whole flight: truth at every IMU sample, IMU with noise and bias random walks,
/// GPS fixes inside the availability window, barometer, airspeed and magnetometer samples of the
/// enabled air-data sensors (sim/air_data.h). The dataset's imu_noise is the truth noise.
/// IMU samples are at t = k·round(1e9/imu.rate_hz) ns for t in [0, T]; each GPS fix sits on the
/// IMU sample nearest to its own tick j·round(1e9/gps.rate_hz) ns. IMU noise, bias walks and
/// GPS noise use separate streams forked from `seed`, so GPS options never change the IMU data;
/// the air-data sensors draw from streams of their own (seed mixed with constants), so that they
/// and their options never change the IMU, GPS or camera samples.
/// The attack and outage (gps.attack, gps.outage) are then applied by ApplyGpsFaults with a seed
/// derived from `seed`, so they never change the genuine IMU and GPS noise; the dataset's
/// gps_attacked labels the attacked fixes. When g_N points down the z axis (an NED world) the
/// dataset's geo_origin is options.origin, so that its fixes can be written geodetically.
/// With `recorded_gps` (sim.gps.file) its fixes replace the simulated GPS, as in SimulationStream,
/// and its warnings go to the dataset's.
Dataset Simulate(const SimOptions& options, std::uint64_t seed,
                 const std::vector<PoseSample>& file_poses = {},
                 const GeodeticGpsLog* recorded_gps = nullptr);

}  // namespace vigil
