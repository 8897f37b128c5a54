// Plain sensor and state sample types shared by the simulator, the dataset readers, the estimator
// and the evaluation. Frames follow math.md §1: N is the gravity-aligned world frame (NED in the
// paper's scenarios, z-up in EuRoC), B the IMU/body frame. Names are monograms (style.md §2).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "vigil/core/time.h"
#include "vigil/sensors/camera.h"

namespace vigil {

/// One IMU sample, in the IMU (body) frame B.
struct ImuSample {
  TimeNs t_ns = 0;
  Eigen::Vector3d w_B = Eigen::Vector3d::Zero();  ///< measured angular rate ω_m, rad/s
  Eigen::Vector3d a_B = Eigen::Vector3d::Zero();  ///< measured specific force a_m, m/s²
};

/// The input a fraction u ∈ [0, 1] of the way from sample a to sample b, linear in u, at
/// a.t_ns + round(u (b.t_ns − a.t_ns)).
ImuSample InterpolateImu(const ImuSample& a, const ImuSample& b, double u);

/// A point on or above the WGS-84 ellipsoid (geodesy/geodetic.h converts it to and from N).
struct GeodeticPoint {
  double lat_deg = 0.0;  ///< latitude, deg, positive north
  double lon_deg = 0.0;  ///< longitude, deg, positive east
  double h_m = 0.0;      ///< height above the WGS-84 ellipsoid, m

  template <class V>
  void Visit(V& v) {
    v("lat_deg", lat_deg, "latitude, deg (WGS-84), positive north");
    v("lon_deg", lon_deg, "longitude, deg (WGS-84), positive east");
    v("h_m", h_m, "height above the WGS-84 ellipsoid, m");
  }
};

/// One GPS fix: antenna position in N with its covariance, optionally velocity.
struct GpsFix {
  TimeNs t_ns = 0;
  Eigen::Vector3d p_N = Eigen::Vector3d::Zero();      ///< m
  Eigen::Matrix3d R_p = Eigen::Matrix3d::Identity();  ///< position covariance, m²
  std::optional<Eigen::Vector3d> v_N;                 ///< m/s, when the receiver reports it
  Eigen::Matrix3d R_v = Eigen::Matrix3d::Identity();  ///< velocity covariance, (m/s)²
};

/// One barometer sample (issue 12): the pressure altitude the sensor computes from static
/// pressure with the standard atmosphere. It differs from the geometric height by an offset that
/// drifts with the weather and by a few % of the height difference (a non-standard temperature).
struct BaroSample {
  TimeNs t_ns = 0;
  double pressure_altitude_m = 0.0;           ///< m, up
  std::optional<double> static_pressure_kpa;  ///< kPa, when the log has it (not used to navigate)
};

/// One pitot-static airspeed sample: the indicated airspeed (IAS, from the dynamic pressure with
/// sea-level density). True airspeed is IAS·√(ρ₀/ρ).
struct AirspeedSample {
  TimeNs t_ns = 0;
  double indicated_mps = 0.0;  ///< m/s; a pitot cannot measure a negative airspeed
};

/// One 3-axis magnetometer sample in the body frame B, in the sensor's units (gauss, or the
/// normalised units of an uncalibrated log): hard- and soft-iron errors included.
struct MagSample {
  TimeNs t_ns = 0;
  Eigen::Vector3d m_B = Eigen::Vector3d::Zero();
};

/// An absolute horizontal position from matching a camera image against a georeferenced map
/// (map/map_matcher.h): the ground point seen along the line of sight `ray_B` from the camera
/// centre lies at ground_N, its x and y from the map with covariance R_xy and its height from the
/// map's elevation (z = ground_N.z(), σ ground_height_sigma_m). The filter predicts the same
/// point from its own pose (estimator/map_update.h), so the fix constrains attitude as well as
/// position.
struct MapFix {
  TimeNs t_ns = 0;                                     ///< exposure time of the image
  Eigen::Vector3d ray_B = Eigen::Vector3d::UnitZ();    ///< line of sight in B (any length)
  Eigen::Vector3d p_BC = Eigen::Vector3d::Zero();      ///< camera centre in B, m
  Eigen::Vector3d ground_N = Eigen::Vector3d::Zero();  ///< the ground point in N, m
  Eigen::Matrix2d R_xy = Eigen::Matrix2d::Identity();  ///< covariance of ground_N.x, .y, m²
  double ground_height_sigma_m = 0.0;                  ///< σ of the map's ground height, m
  /// Slope of the ground at ground_N, ∇h = (∂h/∂x_N, ∂h/∂y_N) of the height h = -z_N (m/m): the
  /// filter's line of sight meets the tangent plane there, not a level plane (0: level ground).
  Eigen::Vector2d ground_slope = Eigen::Vector2d::Zero();
  /// The map's georeferencing error as its maker states it: σ per axis, m, correlated over
  /// georeference_correlation_m of distance (0: a map placed exactly, as the simulator's own).
  double georeference_sigma_m = 0.0;
  double georeference_correlation_m = 500.0;
  double score = 0.0;  ///< the match's correlation peak (for the record; not used to fuse)
};

/// Ground-truth state of the body at one instant.
struct TruthSample {
  TimeNs t_ns = 0;
  Eigen::Vector3d p_NB = Eigen::Vector3d::Zero();            ///< m
  Eigen::Quaterniond q_BN = Eigen::Quaterniond::Identity();  ///< world -> body (math.md §1.2)
  Eigen::Vector3d v_N = Eigen::Vector3d::Zero();             ///< ground velocity in N, m/s
  Eigen::Vector3d beta_a = Eigen::Vector3d::Zero();          ///< accelerometer bias, m/s²
  Eigen::Vector3d beta_w = Eigen::Vector3d::Zero();          ///< gyro bias, rad/s
};

/// A timed pose, as read from a trajectory file (TUM or EuRoC ground truth).
struct PoseSample {
  TimeNs t_ns = 0;
  Eigen::Vector3d p_NB = Eigen::Vector3d::Zero();            ///< m
  Eigen::Quaterniond q_BN = Eigen::Quaterniond::Identity();  ///< world -> body
};

/// Continuous-time IMU noise model (math.md §3.3, eq. 3.6). Densities, as in EuRoC's sensor.yaml.
/// A per-sample σ_d at rate 1/Δt corresponds to the density σ_d·√Δt.
struct ImuNoise {
  double accel_noise_density = 1.0 * 0.070710678118654752;                   ///< N_a, m/s²/√Hz
  double gyro_noise_density = 1.7453292519943296e-3 * 0.070710678118654752;  ///< N_ω, rad/s/√Hz
  double accel_random_walk = 1e-6;                                           ///< N_βa, m/s³/√Hz
  double gyro_random_walk = 1.7453292519943296e-9;  ///< N_βω, rad/s²/√Hz

  template <class V>
  void Visit(V& v) {
    v("accel_noise_density", accel_noise_density,
      "m/s²/√Hz (Table 2: 1 m/s² per sample at 200 Hz)");
    v("gyro_noise_density", gyro_noise_density,
      "rad/s/√Hz (Table 2: 0.1 °/s per sample at 200 Hz)");
    v("accel_random_walk", accel_random_walk, "m/s³/√Hz");
    v("gyro_random_walk", gyro_random_walk, "rad/s²/√Hz (Table 2: 1e-7 °/s²/√Hz)");
  }
  /// Throws InputError naming the field when a value is negative or not finite.
  void Validate(const std::string& where) const;
};

/// One tracked feature in one camera frame.
struct FeatureObservation {
  std::uint64_t id = 0;                          ///< track id, unique over the run
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();  ///< measured pixel (distorted, as on the sensor)
  Eigen::Vector2d xn = Eigen::Vector2d::Zero();  ///< undistorted normalised coordinates (x/z, y/z)
};

/// The features seen in one image (a front end's output, or simulated observations).
struct CameraFrame {
  TimeNs t_ns = 0;
  std::vector<FeatureObservation> features;
};

/// Everything a run consumes, whether simulated or read from disk. Samples are time-ordered.
struct Dataset {
  std::string name;
  std::vector<ImuSample> imu;
  std::vector<GpsFix> gps;
  /// Each fix reaches the navigator this long after its time of validity t_ns (receiver latency;
  /// a streaming runner pushes it after the IMU samples up to t_ns + latency), s.
  double gps_latency_s = 0.0;
  /// Evaluation label, parallel to gps: true for a fix produced inside a simulated attack window
  /// (sim/gps_faults.h). Empty when the data carries no labels (real data); never used to navigate.
  std::vector<bool> gps_attacked;
  std::vector<TruthSample> truth;        ///< may be empty for data without ground truth
  std::vector<BaroSample> baro;          ///< barometer, time-ordered (may be empty)
  std::vector<AirspeedSample> airspeed;  ///< pitot airspeed, time-ordered (may be empty)
  std::vector<MagSample> mag;            ///< magnetometer, time-ordered (may be empty)
  /// Magnetic declination at the flight, deg east, when the data states it (StreamInfo).
  std::optional<double> mag_declination_deg;
  /// The magnetometer's error per axis as a fraction of the field, when the data states it (a
  /// datasheet's noise and the soft iron left after calibration; the simulator states its own).
  std::optional<double> mag_sigma_relative;
  /// The barometer's white noise, m, when the data states it (the simulator does).
  std::optional<double> baro_sigma_m;
  /// The pitot's white noise on the indicated airspeed, m/s, when the data states it.
  std::optional<double> airspeed_sigma_mps;
  /// Whether the vehicle flies with zero sideslip against the air (a fixed-wing in coordinated
  /// flight: true; a multicopter, or a trajectory whose attitude ignores the wind: false), when
  /// the data states it; estimator.airspeed.sideslip = auto follows it.
  std::optional<bool> zero_sideslip;
  /// The magnetometer's axes are stated (the simulator's, a mag0/sensor.yaml, a non-default
  /// dataset.mag_axes); otherwise the navigator finds them before it fuses the magnetometer.
  bool mag_axes_stated = false;
  Eigen::Vector3d g_N = Eigen::Vector3d(0.0, 0.0, 9.81);  ///< gravity in N, m/s²
  std::optional<ImuNoise> imu_noise;    ///< the sensor's noise model, when the data states it
  std::vector<CameraFrame> frames;      ///< camera observations, time-ordered (may be empty)
  std::optional<CameraOptions> camera;  ///< calibration of the camera the frames come from
  double pixel_sigma_px = 0.7;          ///< measurement noise of the frames' pixels, per axis
  /// Geodetic origin of N when N is a local NED tangent frame (geodesy/geodetic.h LocalFrame):
  /// the first geodetic fix of a recorded log, or the simulator's sim.origin. Lets the fixes be
  /// written and the estimate be output as latitude, longitude and height.
  std::optional<GeodeticPoint> geo_origin;
  /// A navigation solution recorded with the data (e.g. the aircraft's own EKF), in N, for
  /// comparison only: never used to navigate, and not ground truth.
  std::vector<TruthSample> onboard;
  /// IMU samples the reader dropped because they repeat the previous one exactly (a logger that
  /// recorded a stale sample twice): their timestamps, so that a run can report them.
  std::vector<TimeNs> imu_repeats_dropped;
  /// What the reader left out of the data and why (e.g. sensor folders it does not use yet).
  std::vector<std::string> notes;
  /// What the producer of the data found questionable but not fatal (e.g. the simulator: a
  /// trajectory below the ground, a camera that sees nothing); the library never prints them.
  std::vector<std::string> warnings;
};

}  // namespace vigil
