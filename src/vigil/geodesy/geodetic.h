// WGS-84 geodesy for GPS input and geodetic output: a receiver's fix as latitude, longitude and
// ellipsoidal height with its accuracy (GeodeticFix), its validation, and the local NED tangent
// frame N anchored at a geodetic origin (LocalFrame) in which the filter navigates.
//
// LocalFrame wraps GeographicLib::LocalCartesian, whose axes are east-north-up at the origin; N is
// north-east-down at the origin, so (x_N, y_N, z_N) = (y_ENU, x_ENU, -z_ENU). The mapping is exact
// (through ECEF, no flat-earth approximation), so a round trip reproduces a point to round-off.
// A covariance stated in the NED frame *at a fix* (receivers give horizontal/vertical accuracy
// there) is rotated into N with R_NL, the rotation from the fix's NED axes to N's; the two differ
// by the angle subtended at the Earth's centre (about 0.009 deg per km).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "vigil/core/time.h"
#include "vigil/eval/run_record.h"
#include "vigil/sensors/types.h"

namespace vigil {

/// Heights outside this range (m above the WGS-84 ellipsoid) are refused as absurd: the lowest
/// land surface is about 500 m below the ellipsoid, and nothing vigil navigates flies above 100 km.
inline constexpr double kMinGeodeticHeightM = -1000.0;
inline constexpr double kMaxGeodeticHeightM = 100000.0;
/// Speeds above this (m/s) are refused (GPS receivers stop reporting at 515 m/s).
inline constexpr double kMaxGpsSpeedMps = 1000.0;

/// One GPS fix as a receiver reports it: WGS-84 position with its accuracy, optionally NED
/// velocity.
struct GeodeticFix {
  TimeNs t_ns = 0;  ///< time of validity, ns
  GeodeticPoint position;
  /// Position covariance in the NED axes at the fix, m² (diag(σ_h², σ_h², σ_v²) for a receiver
  /// that states a horizontal and a vertical accuracy; MakeGeodeticFix builds it).
  Eigen::Matrix3d R_p_NED = Eigen::Matrix3d::Identity();
  std::optional<Eigen::Vector3d> v_NED;  ///< velocity north, east, down at the fix, m/s
  Eigen::Matrix3d R_v_NED = Eigen::Matrix3d::Identity();  ///< velocity covariance, (m/s)²
};

/// A receiver's fixes as a log holds them (io/geodetic_gps_csv.h reads and writes the file), e.g.
/// the recorded GPS that the simulator replays (sim.gps.file, sim/simulator.h).
struct GeodeticGpsLog {
  std::vector<GeodeticFix> fixes;  ///< time-ordered
  std::vector<bool> attacked;      ///< parallel to fixes when the file has an `attacked` column
  bool has_accuracy = false;  ///< the file states sigma_h and sigma_v (else the defaults apply)
};

/// A fix with diagonal accuracy: σ_h per horizontal axis, σ_v vertical, σ_vel per velocity axis
/// (used only with a velocity).
GeodeticFix MakeGeodeticFix(TimeNs t_ns, const GeodeticPoint& position, double sigma_h_m,
                            double sigma_v_m, const std::optional<Eigen::Vector3d>& v_NED = {},
                            double sigma_vel_mps = 0.0);

/// Why a fix cannot be used, naming the field and its value ("latitude 91 deg is outside
/// [-90, 90]"), or "" when it is valid. Checks: latitude in [-90, 90], longitude in [-180, 180],
/// height in [kMinGeodeticHeightM, kMaxGeodeticHeightM], all finite; covariances finite, symmetric
/// and positive definite (a NaN, zero or negative accuracy is refused); velocity finite with speed
/// at most kMaxGpsSpeedMps. For streaming callers that refuse a fix and carry on.
std::string ValidateGeodeticFix(const GeodeticFix& fix);
/// Same for a bare point (no accuracy): "" when valid.
std::string ValidateGeodeticPoint(const GeodeticPoint& point);

/// Throws InputError "<where>: <reason>" when ValidateGeodeticFix finds a problem.
void RequireValidGeodeticFix(const GeodeticFix& fix, const std::string& where);

/// The estimate expressed geodetically: position as latitude, longitude, height with its
/// covariance in the NED axes at that position; velocity in the same axes.
struct GeodeticEstimate {
  TimeNs t_ns = 0;
  GeodeticPoint position;
  Eigen::Matrix3d P_p_NED = Eigen::Matrix3d::Zero();  ///< m²
  Eigen::Vector3d v_NED = Eigen::Vector3d::Zero();    ///< m/s
  Eigen::Matrix3d P_v_NED = Eigen::Matrix3d::Zero();  ///< (m/s)²
};

/// Local NED tangent frame N anchored at a geodetic origin (the first fix of a log by default).
class LocalFrame {
 public:
  /// Throws InputError when the origin is not a valid geodetic point (names the field).
  explicit LocalFrame(const GeodeticPoint& origin);
  ~LocalFrame();
  LocalFrame(const LocalFrame& other);
  LocalFrame& operator=(const LocalFrame& other);

  const GeodeticPoint& origin() const { return origin_; }

  /// Position in N of a geodetic point, m.
  Eigen::Vector3d ToNed(const GeodeticPoint& point) const;
  /// The geodetic point at p_N.
  GeodeticPoint ToGeodetic(const Eigen::Vector3d& p_N) const;
  /// Rotation from the NED axes at `point` to the axes of N (identity at the origin).
  Eigen::Matrix3d R_NL(const GeodeticPoint& point) const;

  /// The fix in N: position, covariances and velocity rotated from the fix's NED axes into N's.
  /// Throws InputError (naming the field) for a fix that ValidateGeodeticFix refuses.
  GpsFix ToLocal(const GeodeticFix& fix) const;
  /// The inverse of ToLocal (covariances rotated back into the NED axes at the fix).
  GeodeticFix ToGeodetic(const GpsFix& fix) const;
  /// The estimate's position, velocity and their covariances in geodetic form.
  GeodeticEstimate ToGeodetic(const EstimateSample& estimate) const;

 private:
  struct Impl;
  GeodeticPoint origin_;
  std::unique_ptr<Impl> impl_;
};

/// Normal gravity of the WGS-84 ellipsoid at a point, m/s² (GeographicLib::NormalGravity): the
/// magnitude for g_N of a dataset navigating in a local NED frame there.
double NormalGravityMagnitude(const GeodeticPoint& point);

}  // namespace vigil
