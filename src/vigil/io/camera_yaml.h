// Reader and writer of EuRoC / Kalibr camera calibration files (mav0/cam0/sensor.yaml): pinhole
// intrinsics, radial-tangential or equidistant distortion, resolution and the extrinsics T_BS,
// converted from / to CameraOptions (sensors/camera.h). T_BS maps camera coordinates to body
// coordinates, p_B = R_BS p_S + t_BS, so R_CB = R_BSᵀ and p_BC = t_BS.
#pragma once

#include <string>

#include "vigil/sensors/camera.h"

namespace vigil {

/// Reads `path`. The "%YAML:1.0" directive line that OpenCV writes (and yaml-cpp rejects) is
/// skipped. Throws InputError naming the file and the key for a missing file, a missing key, a
/// list of the wrong length, a value that is not a number, an unsupported camera or distortion
/// model, or a T_BS whose rotation is not orthonormal (tolerance 1e-6).
CameraOptions ReadEurocCameraYaml(const std::string& path);

/// Writes a Kalibr/EuRoC camera sensor.yaml: T_BS = [R_CBᵀ, p_BC; 0 0 0 1], rate_hz, resolution,
/// camera_model pinhole, intrinsics [fx, fy, cx, cy], distortion_model and its 4 coefficients
/// (radtan: k1 k2 p1 p2; equidistant: k1..k4; none: no coefficients). Numbers keep 17 significant
/// digits. Throws InputError for a radtan k3 != 0 (the format has no slot for it) or when the file
/// cannot be written.
void WriteEurocCameraYaml(const std::string& path, const CameraOptions& camera, double rate_hz);

}  // namespace vigil
