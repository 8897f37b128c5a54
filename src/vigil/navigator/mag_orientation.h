// Which way the magnetometer is mounted (issue 12): its axes found from the flight itself, as an
// autopilot finds a compass's rotation. While GPS holds the attitude, pairs (R_BN, m_S) of the
// filter's attitude and the raw sample are kept; once the heading has turned far enough, every
// proper signed permutation R of the sensor's axes is tried in m_B = R m_S = R_BN m_N + b, a
// linear least-squares fit of the field m_N and the hard iron b, and the best one is the
// sensor's orientation. Bounded memory (max_pairs); no truth.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

namespace vigil {

struct MagOrientationOptions {
  bool enabled = true;
  double min_heading_change_deg = 90.0;  ///< the heading must have turned this far
  int min_pairs = 60;                    ///< ... over at least this many pairs
  double pair_interval_s = 1.0;          ///< one pair per this long
  int max_pairs = 600;                   ///< the oldest is dropped beyond
  /// Another orientation is taken only when its RMS residual is below this fraction of the
  /// stated axes' (a clear win, not a shade).
  double max_residual_ratio = 0.5;

  template <class V>
  void Visit(V& v) {
    v("enabled", enabled,
      "find the magnetometer's axes in flight (GPS-aided) instead of trusting the stated ones");
    v("min_heading_change_deg", min_heading_change_deg, "heading change needed to decide, deg");
    v("min_pairs", min_pairs, "attitude / sample pairs needed to decide");
    v("pair_interval_s", pair_interval_s, "one pair per this long, s");
    v("max_pairs", max_pairs, "pairs kept at most (bounded memory)");
    v("max_residual_ratio", max_residual_ratio,
      "another orientation needs an RMS residual below this fraction of the stated axes'");
  }
  void Validate(const std::string& where) const;
};

/// The 24 rotations that map axes onto signed axes, the identity first.
const std::array<Eigen::Matrix3d, 24>& SignedAxisRotations();
/// "x,-y,-z" for a signed-axis matrix (DatasetOptions::mag_axes' notation).
std::string SignedAxesName(const Eigen::Matrix3d& R);

class MagOrientationFit {
 public:
  explicit MagOrientationFit(const MagOrientationOptions& options);
  /// One pair: the body attitude R_BN and the sample in the sensor's axes.
  void Add(const Eigen::Matrix3d& R_BN, const Eigen::Vector3d& m_S);
  /// The heading has turned min_heading_change_deg over min_pairs pairs.
  bool Ready() const;
  struct Result {
    Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  ///< m_B = R m_S, the best orientation
    double rms = 0.0;                                 ///< its RMS residual per axis, sensor units
    double rms_identity = 0.0;                        ///< the stated axes'
    Eigen::Vector3d m_N = Eigen::Vector3d::Zero(), b = Eigen::Vector3d::Zero();
  };
  Result Fit() const;
  int pairs() const { return static_cast<int>(pairs_.size()); }

 private:
  struct Pair {
    Eigen::Matrix3d R_BN;
    Eigen::Vector3d m_S;
    double heading_rad;  ///< unwrapped, of the body x axis about z_N
  };
  MagOrientationOptions options_;
  std::vector<Pair> pairs_;
};

}  // namespace vigil
