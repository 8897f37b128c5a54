// Terrain relief for the simulated worlds (issue 13): a regular grid of ground heights in the
// NED world frame N, read from an elevation model by the map module (map/terrain_grid.h) and
// shared by everything that needs the ground — the landmark camera (sim/landmarks.h), the
// renderer's ray caster (render/world.h), the map the matcher compares against and the
// trajectory that flies over it (sim/trajectory.h).
//
// Heights are bilinear between the nodes. Beyond the grid the terrain continues as its mirror
// image about the edge nodes (period 2·(n − 1) nodes per axis), so that the relief is continuous
// and defined everywhere: a 10 km flight crosses a 5 km model twice, mirrored. The simulated
// world is flat-Earth (gravity along z_N everywhere), so the grid is the model's relief on its
// own projected grid, not a geodetic transformation of it (map/geotiff_map.h does that for
// recorded flights).
//
// HeightGrid is immutable after construction and safe to share between threads.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

namespace vigil {

class HeightGrid {
 public:
  /// rows × cols heights (m, positive up: the ground is at z_N = -height), row-major; node (r, c)
  /// lies at x_N = north_m - r·spacing_m, y_N = west_m + c·spacing_m (rows run south, columns
  /// east). Throws InputError naming `where` for fewer than 2 rows or columns, a spacing that is
  /// not positive, a size mismatch, or a height that is not finite (names its node).
  HeightGrid(int rows, int cols, double spacing_m, double north_m, double west_m,
             std::vector<float> heights, const std::string& where);

  /// Height of the ground at (x_N, y_N), m: bilinear between nodes, mirrored beyond the edges.
  /// NaN for a non-finite position.
  double Height(double x_N, double y_N) const;

  /// ∇h = (∂h/∂x_N, ∂h/∂y_N) of the bilinear patch of the cell holding (x_N, y_N) (on a cell
  /// edge, the cell to its south-east side); NaN for a non-finite position.
  Eigen::Vector2d Gradient(double x_N, double y_N) const;

  /// The least height of the ground over a box of N (exact: a bilinear surface takes its extremes
  /// at nodes, so this is the least node touching the box, mirrored). For a box larger than the
  /// grid, the least height of all.
  double MinHeightOver(const Eigen::AlignedBox2d& box_N) const;
  /// The same for the greatest height.
  double MaxHeightOver(const Eigen::AlignedBox2d& box_N) const;

  /// The grid smoothed by a Gaussian of σ = sigma_m (over the mirrored extension, so the edges
  /// stay continuous), on the same nodes. sigma_m ≤ 0 returns a copy.
  HeightGrid Smoothed(double sigma_m) const;

  double min_height() const { return min_; }
  double max_height() const { return max_; }
  /// An upper bound of |∇h| anywhere (m per m), for conservative ray marching.
  double slope_bound() const { return slope_bound_; }
  int rows() const { return rows_; }
  int cols() const { return cols_; }
  double spacing_m() const { return spacing_; }
  double north_m() const { return north_; }
  double west_m() const { return west_; }
  /// Height of node (r, c) for r, c of any sign (mirrored).
  double Node(long r, long c) const;

 private:
  /// The cell holding (x_N, y_N): the fractions a (along the rows, south) and b (along the
  /// columns, east) and its corner heights.
  struct Cell {
    double a = 0.0, b = 0.0;
    double h00 = 0.0, h10 = 0.0, h01 = 0.0, h11 = 0.0;
  };
  Cell CellAt(double x_N, double y_N) const;

  template <class Pick>
  double ExtremeOver(const Eigen::AlignedBox2d& box_N, double all, Pick pick) const;

  int rows_ = 0, cols_ = 0;
  double spacing_ = 0.0, north_ = 0.0, west_ = 0.0;
  std::vector<float> h_;
  double min_ = 0.0, max_ = 0.0, slope_bound_ = 0.0;
};

}  // namespace vigil
