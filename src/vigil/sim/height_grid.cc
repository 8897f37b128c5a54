#include "vigil/sim/height_grid.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <utility>

#include "vigil/core/error.h"

namespace vigil {
namespace {

/// Index i of an axis of n nodes mirrored about its end nodes into [0, n - 1].
long Fold(long i, long n) {
  const long period = 2 * (n - 1);
  long m = i % period;
  if (m < 0) m += period;
  return m > n - 1 ? period - m : m;
}

}  // namespace

HeightGrid::HeightGrid(int rows, int cols, double spacing_m, double north_m, double west_m,
                       std::vector<float> heights, const std::string& where)
    : rows_(rows),
      cols_(cols),
      spacing_(spacing_m),
      north_(north_m),
      west_(west_m),
      h_(std::move(heights)) {
  if (rows < 2 || cols < 2) {
    throw InputError(where + ": a height grid needs at least 2×2 nodes, got " +
                     std::to_string(rows) + "×" + std::to_string(cols));
  }
  if (!(spacing_m > 0.0) || !std::isfinite(spacing_m)) {
    throw InputError(where + ": the node spacing must be positive, got " +
                     std::to_string(spacing_m));
  }
  if (!std::isfinite(north_m) || !std::isfinite(west_m)) {
    throw InputError(where + ": the grid's corner must be finite");
  }
  if (h_.size() != static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols)) {
    throw InputError(where + ": " + std::to_string(h_.size()) + " heights for a " +
                     std::to_string(rows) + "×" + std::to_string(cols) + " grid");
  }
  std::size_t bad = 0, first_bad = 0;
  for (std::size_t k = 0; k < h_.size(); ++k) {
    if (!std::isfinite(h_[k]) && bad++ == 0) first_bad = k;
  }
  if (bad > 0) {
    std::ostringstream os;
    os << where << ": " << bad << " height" << (bad == 1 ? " is" : "s are")
       << " not finite (no data), the first at row " << first_bad / cols << ", column "
       << first_bad % cols << "; a simulated world needs the ground everywhere";
    throw InputError(os.str());
  }
  const auto [lo, hi] = std::minmax_element(h_.begin(), h_.end());
  min_ = *lo;
  max_ = *hi;
  // In a cell, ∂h/∂u is linear between its two edge differences along u (likewise v), so the
  // gradient's norm is below the norm of the larger edge differences.
  double bound = 0.0;
  for (int r = 0; r + 1 < rows_; ++r) {
    for (int c = 0; c + 1 < cols_; ++c) {
      const double h00 = Node(r, c), h01 = Node(r, c + 1);
      const double h10 = Node(r + 1, c), h11 = Node(r + 1, c + 1);
      const double du = std::max(std::abs(h10 - h00), std::abs(h11 - h01));
      const double dv = std::max(std::abs(h01 - h00), std::abs(h11 - h10));
      bound = std::max(bound, std::hypot(du, dv));
    }
  }
  slope_bound_ = bound / spacing_;
}

double HeightGrid::Node(long r, long c) const {
  return h_[static_cast<std::size_t>(Fold(r, rows_) * cols_ + Fold(c, cols_))];
}

HeightGrid::Cell HeightGrid::CellAt(double x_N, double y_N) const {
  const double u = (north_ - x_N) / spacing_;
  const double v = (y_N - west_) / spacing_;
  const double fu = std::floor(u), fv = std::floor(v);
  Cell cell;
  cell.a = u - fu;
  cell.b = v - fv;
  const auto r = static_cast<long>(fu);
  const auto c = static_cast<long>(fv);
  cell.h00 = Node(r, c);
  cell.h10 = Node(r + 1, c);
  cell.h01 = Node(r, c + 1);
  cell.h11 = Node(r + 1, c + 1);
  return cell;
}

double HeightGrid::Height(double x_N, double y_N) const {
  if (!std::isfinite(x_N) || !std::isfinite(y_N)) return std::numeric_limits<double>::quiet_NaN();
  const Cell k = CellAt(x_N, y_N);
  return (1.0 - k.a) * ((1.0 - k.b) * k.h00 + k.b * k.h01) +
         k.a * ((1.0 - k.b) * k.h10 + k.b * k.h11);
}

Eigen::Vector2d HeightGrid::Gradient(double x_N, double y_N) const {
  if (!std::isfinite(x_N) || !std::isfinite(y_N)) {
    return Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
  }
  const Cell k = CellAt(x_N, y_N);
  const double twist = k.h00 - k.h10 - k.h01 + k.h11;
  const double dh_du = (k.h10 - k.h00) + twist * k.b;
  const double dh_dv = (k.h01 - k.h00) + twist * k.a;
  // x = north - u·s, y = west + v·s.
  return Eigen::Vector2d(-dh_du / spacing_, dh_dv / spacing_);
}

template <class Pick>
double HeightGrid::ExtremeOver(const Eigen::AlignedBox2d& box, double all, Pick pick) const {
  if (box.isEmpty()) return all;
  const auto r0 = static_cast<long>(std::floor((north_ - box.max().x()) / spacing_));
  const auto r1 = static_cast<long>(std::ceil((north_ - box.min().x()) / spacing_));
  const auto c0 = static_cast<long>(std::floor((box.min().y() - west_) / spacing_));
  const auto c1 = static_cast<long>(std::ceil((box.max().y() - west_) / spacing_));
  if (r1 - r0 >= 2L * (rows_ - 1) || c1 - c0 >= 2L * (cols_ - 1)) return all;
  double e = Node(r0, c0);
  for (long r = r0; r <= r1; ++r) {
    for (long c = c0; c <= c1; ++c) e = pick(e, Node(r, c));
  }
  return e;
}

double HeightGrid::MinHeightOver(const Eigen::AlignedBox2d& box_N) const {
  return ExtremeOver(box_N, min_, [](double a, double b) { return std::min(a, b); });
}

double HeightGrid::MaxHeightOver(const Eigen::AlignedBox2d& box_N) const {
  return ExtremeOver(box_N, max_, [](double a, double b) { return std::max(a, b); });
}

HeightGrid HeightGrid::Smoothed(double sigma_m) const {
  if (!(sigma_m > 0.0)) return *this;
  const double sigma = sigma_m / spacing_;  // nodes
  const int radius = static_cast<int>(std::ceil(3.0 * sigma));
  std::vector<double> w(static_cast<std::size_t>(2 * radius + 1));
  double sum = 0.0;
  for (int k = -radius; k <= radius; ++k) {
    sum += w[static_cast<std::size_t>(k + radius)] = std::exp(-0.5 * k * k / (sigma * sigma));
  }
  for (double& x : w) x /= sum;
  // Separable: along the columns of each row, then along the rows of each column.
  std::vector<double> across(h_.size());
  for (int r = 0; r < rows_; ++r) {
    for (int c = 0; c < cols_; ++c) {
      double s = 0.0;
      for (int k = -radius; k <= radius; ++k)
        s += w[static_cast<std::size_t>(k + radius)] * Node(r, c + k);
      across[static_cast<std::size_t>(r) * cols_ + c] = s;
    }
  }
  std::vector<float> out(h_.size());
  for (int r = 0; r < rows_; ++r) {
    for (int c = 0; c < cols_; ++c) {
      double s = 0.0;
      for (int k = -radius; k <= radius; ++k) {
        s += w[static_cast<std::size_t>(k + radius)] *
             across[static_cast<std::size_t>(Fold(r + k, rows_)) * cols_ + c];
      }
      out[static_cast<std::size_t>(r) * cols_ + c] = static_cast<float>(s);
    }
  }
  return HeightGrid(rows_, cols_, spacing_, north_, west_, std::move(out), "HeightGrid::Smoothed");
}

}  // namespace vigil
