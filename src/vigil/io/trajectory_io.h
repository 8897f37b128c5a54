// Trajectory files: TUM (`t x y z qx qy qz qw`, seconds, p_NB and q_NB = conj(q_BN), x-y-z-w
// order) and EuRoC ground truth CSV (ns, p_RS_R, q_RS w-x-y-z with q_RS = q_NB, v_RS_R = v_N,
// gyro and accelerometer biases). Readers are strict: every bad row throws InputError naming the
// file and line; timestamps must be strictly increasing and quaternions of unit norm (±1e-3).
#pragma once

#include <string>
#include <vector>

#include "vigil/sensors/types.h"
#include "vigil/sim/simulator.h"

namespace vigil {

/// Reads a TUM trajectory (8 whitespace-separated columns; '#' lines are comments). Times in
/// decimal seconds are converted to nanoseconds exactly.
std::vector<PoseSample> ReadTum(const std::string& path);

/// The header and one line of WriteTum's format (for writers that stream).
const char* TumHeaderLine();
std::string TumLine(const PoseSample& pose);

/// Writes a TUM trajectory: t with 9 decimals, positions with 6, quaternions with 9.
void WriteTum(const std::string& path, const std::vector<PoseSample>& poses);

/// Reads EuRoC ground truth: 17 columns (position, quaternion, velocity, gyro bias, accelerometer
/// bias) or 8 (position and quaternion; then velocity comes from central differences of the
/// positions and the biases are zero).
std::vector<TruthSample> ReadEurocGroundTruth(const std::string& path);

/// Writes the 17-column EuRoC ground-truth CSV with shortest round-trip numbers.
void WriteEurocGroundTruth(const std::string& path, const std::vector<TruthSample>& truth);

/// Reads poses from a TUM or EuRoC ground-truth file. `format` auto: a comma in the first data
/// line means EuRoC, else TUM.
std::vector<PoseSample> ReadPoseFile(const std::string& path, TrajectoryFileFormat format);

}  // namespace vigil
