#include "vigil/navigator/mag_orientation.h"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "vigil/core/units.h"
#include "vigil/core/validate.h"

namespace vigil {

using Eigen::Matrix3d;
using Eigen::Vector3d;

void MagOrientationOptions::Validate(const std::string& where) const {
  RequireInRange(min_heading_change_deg, 10.0, 360.0, where, "min_heading_change_deg");
  RequireInRange(static_cast<double>(min_pairs), 10.0, 1e5, where, "min_pairs");
  RequirePositiveDuration(pair_interval_s, where, "pair_interval_s");
  RequireInRange(static_cast<double>(max_pairs), static_cast<double>(min_pairs), 1e5, where,
                 "max_pairs");
  RequireInRange(max_residual_ratio, 0.01, 1.0, where, "max_residual_ratio");
}

const std::array<Matrix3d, 24>& SignedAxisRotations() {
  static const std::array<Matrix3d, 24> all = [] {
    std::array<Matrix3d, 24> out;
    int n = 0;
    const int perms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
    for (const auto& p : perms) {
      for (int s = 0; s < 8; ++s) {
        Matrix3d R = Matrix3d::Zero();
        for (int row = 0; row < 3; ++row) R(row, p[row]) = (s >> row) & 1 ? -1.0 : 1.0;
        if (R.determinant() > 0.0) out[n++] = R;
      }
    }
    return out;  // the identity is the first: permutation (0, 1, 2), no sign
  }();
  return all;
}

std::string SignedAxesName(const Matrix3d& R) {
  std::string out;
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 3; ++col) {
      if (R(row, col) == 0.0) continue;
      if (!out.empty()) out += ",";
      if (R(row, col) < 0.0) out += "-";
      out += static_cast<char>('x' + col);
    }
  }
  return out;
}

MagOrientationFit::MagOrientationFit(const MagOrientationOptions& options) : options_(options) {
  options_.Validate("navigator.mag_orientation");
}

void MagOrientationFit::Add(const Matrix3d& R_BN, const Vector3d& m_S) {
  // Heading of the body x axis in the plane of N's first two axes (gravity along z_N).
  const Vector3d x_N = R_BN.transpose().col(0);
  double heading = std::atan2(x_N.y(), x_N.x());
  if (!pairs_.empty()) {
    const double last = pairs_.back().heading_rad;
    heading = last + std::remainder(heading - last, 2.0 * kPi);
  }
  if (static_cast<int>(pairs_.size()) >= options_.max_pairs) pairs_.erase(pairs_.begin());
  pairs_.push_back(Pair{R_BN, m_S, heading});
}

bool MagOrientationFit::Ready() const {
  if (static_cast<int>(pairs_.size()) < options_.min_pairs) return false;
  const auto [lo, hi] = std::minmax_element(
      pairs_.begin(), pairs_.end(),
      [](const Pair& a, const Pair& b) { return a.heading_rad < b.heading_rad; });
  return (hi->heading_rad - lo->heading_rad) * kRadToDeg >= options_.min_heading_change_deg;
}

MagOrientationFit::Result MagOrientationFit::Fit() const {
  // Rows [R_BN, I] (m_N; b) = R m_S: the normal matrix is the same for every R.
  Eigen::Matrix<double, 6, 6> AtA = Eigen::Matrix<double, 6, 6>::Zero();
  for (const Pair& p : pairs_) {
    Eigen::Matrix<double, 3, 6> A;
    A << p.R_BN, Matrix3d::Identity();
    AtA += A.transpose() * A;
  }
  const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(AtA);
  Result best;
  best.rms = std::numeric_limits<double>::infinity();
  for (const Matrix3d& R : SignedAxisRotations()) {
    Eigen::Matrix<double, 6, 1> Atb = Eigen::Matrix<double, 6, 1>::Zero();
    for (const Pair& p : pairs_) {
      Eigen::Matrix<double, 3, 6> A;
      A << p.R_BN, Matrix3d::Identity();
      Atb += A.transpose() * (R * p.m_S);
    }
    const Eigen::Matrix<double, 6, 1> x = ldlt.solve(Atb);
    double ss = 0.0;
    for (const Pair& p : pairs_) {
      ss += (R * p.m_S - p.R_BN * x.head<3>() - x.tail<3>()).squaredNorm();
    }
    const double rms = std::sqrt(ss / (3.0 * static_cast<double>(pairs_.size())));
    if (R.isIdentity()) best.rms_identity = rms;
    if (rms < best.rms) {
      best.rms = rms;
      best.R = R;
      best.m_N = x.head<3>();
      best.b = x.tail<3>();
    }
  }
  return best;
}

}  // namespace vigil
