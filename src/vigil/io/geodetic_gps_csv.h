// vigil's geodetic GPS file: ASL-style CSV, one row per receiver fix, as in a recorded log's
// mav0/gps0/data.csv. Columns are identified by their header names (any order after the time):
//
//   #timestamp [ns],latitude [deg],longitude [deg],altitude [m]          required, in this order
//   ,v_N [m s^-1],v_E [m s^-1],v_D [m s^-1]    optional NED velocity, all three or none; a row
//                                               whose three fields are empty has no velocity
//   ,sigma_h [m],sigma_v [m],sigma_vel [m s^-1] optional 1-σ accuracy: per horizontal axis,
//                                               vertical, per velocity axis (sigma_vel may be
//                                               empty in a row without velocity)
//   ,attacked                                   optional evaluation label, 0 or 1 (simulated
//                                               spoofing windows; never used to navigate)
//
// `timestamp` is the fix's time of validity in integer ns on the IMU's clock; `altitude` is the
// WGS-84 ellipsoidal height. A column that is absent takes its accuracy from GpsAccuracyDefaults
// (config keys dataset.gps.sigma_h_m, sigma_v_m, sigma_vel_mps). Strict: an unknown or repeated
// column, a missing header, a malformed number, timestamps that do not increase, or a fix that
// ValidateGeodeticFix refuses (latitude, longitude, height out of range; NaN, zero or negative
// accuracy; absurd speed) throws InputError naming the file, the line and the field.
#pragma once

#include <string>
#include <vector>

#include "vigil/geodesy/geodetic.h"
#include "vigil/sensors/dataset_options.h"
#include "vigil/sim/simulator.h"

namespace vigil {

/// Whether a CSV's header names geodetic columns (latitude): tells vigil's geodetic gps0 file
/// from the older local-NED one (io/euroc.h). Throws InputError when it cannot be opened.
bool IsGeodeticGpsCsv(const std::string& path);

GeodeticGpsLog ReadGeodeticGpsCsv(const std::string& path,
                                  const GpsAccuracyDefaults& defaults = {});

/// The recorded GPS of sim.gps.file for the simulator (sim/simulator.h): ReadGeodeticGpsCsv with
/// sim.gps.sigma_horizontal_m, sigma_vertical_m and sigma_velocity_mps as the accuracy of fixes
/// whose file states none. Every InputError starts with the key "sim.gps.file: " (a missing file:
/// "sim.gps.file: <path>: cannot open file"; a bad row names the file and the line).
GeodeticGpsLog ReadSimGpsFile(const GpsSimOptions& gps);

/// Writes every column the fixes need (velocity columns when any fix has a velocity; `attacked`
/// when `attacked` is not empty, then parallel to fixes). The file stores σ_h, σ_v and σ_vel
/// only: a covariance that is not diag(σ_h², σ_h², σ_v²) (resp. σ_vel² I) within 1 % throws
/// InputError naming the fix; within that, σ_h = √((R_NN + R_EE)/2), σ_v = √R_DD,
/// σ_vel = √(tr R_v / 3). Numbers are written in shortest round-trip form.
void WriteGeodeticGpsCsv(const std::string& path, const std::vector<GeodeticFix>& fixes,
                         const std::vector<bool>& attacked = {});

/// The estimate beside the local trajectory, geodetically (LocalFrame::ToGeodetic): one row per
/// sample, "#timestamp [ns],latitude [deg],longitude [deg],altitude [m],v_N [m s^-1],
/// v_E [m s^-1],v_D [m s^-1],sigma_N [m],sigma_E [m],sigma_D [m]" (altitude WGS-84 ellipsoidal;
/// velocity and σ in the NED axes at the point).
void WriteGeodeticEstimateCsv(const std::string& path, const std::vector<EstimateSample>& estimate,
                              const LocalFrame& frame);

}  // namespace vigil
