#pragma once
/// \file uniform_grid.h
/// The frame of a uniform grid of cubic cells over a bounding box, and the compressed rows of
/// the items in each cell: what the point grid (registration/point_index.cpp) and the triangle
/// grid (metrics/closest_point.cpp) of the hinted nearest searches share. Header only.
#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

namespace cagemark {

struct GridFrame {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  double inv_cell = 0;
  std::array<std::int64_t, 3> dims{1, 1, 1};

  /// Cells of side `cell` from `lo`, as many as cover `extent` (at least one per axis).
  GridFrame() = default;
  GridFrame(const Eigen::Vector3d& lo, const Eigen::Vector3d& extent, double cell)
      : origin(lo), inv_cell(1.0 / cell) {
    for (int k = 0; k < 3; ++k)
      dims[static_cast<std::size_t>(k)] =
          std::max<std::int64_t>(1, static_cast<std::int64_t>(extent(k) * inv_cell) + 1);
  }
  /// The number of cells side `h` gives over `extent`, in floating point (no integer overflow
  /// while a cell size is searched for).
  static double cells_for(const Eigen::Vector3d& extent, double h) {
    double total = 1;
    for (int k = 0; k < 3; ++k) total *= std::floor(extent(k) / h) + 1;
    return total;
  }
  std::size_t cells() const { return static_cast<std::size_t>(dims[0] * dims[1] * dims[2]); }
  /// Cell coordinate of x along axis k, clamped onto the grid in floating point before the
  /// conversion: a far (or non-finite) query must not overflow the integer.
  /// (Truncation is the floor for the non-negative values converted; no libm floor call on
  /// the queries' path.)
  std::int64_t coord(double x, int k) const {
    const double t = (x - origin(k)) * inv_cell;
    const std::int64_t last = dims[static_cast<std::size_t>(k)] - 1;
    if (!(t >= 0)) return 0;  // below the grid, or NaN
    return t >= static_cast<double>(last) ? last : static_cast<std::int64_t>(t);
  }
  std::size_t cell(std::int64_t x, std::int64_t y, std::int64_t z) const {
    return static_cast<std::size_t>((z * dims[1] + y) * dims[0] + x);
  }
  std::size_t cell_of(const Eigen::Vector3d& q) const {
    return cell(coord(q(0), 0), coord(q(1), 1), coord(q(2), 2));
  }

  /// The cells of a box (clamped onto the grid): corners lo and hi in cell coordinates.
  struct Box {
    std::array<std::int64_t, 3> lo{}, hi{};
    std::int64_t count() const {
      return (hi[0] - lo[0] + 1) * (hi[1] - lo[1] + 1) * (hi[2] - lo[2] + 1);
    }
  };
  Box box(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) const {
    Box b;
    for (int k = 0; k < 3; ++k) {
      b.lo[static_cast<std::size_t>(k)] = coord(lo(k), k);
      b.hi[static_cast<std::size_t>(k)] = coord(hi(k), k);
    }
    return b;
  }
  /// The box of the ball of radius r about q.
  Box ball(const Eigen::Vector3d& q, double r) const {
    return box(q - Eigen::Vector3d::Constant(r), q + Eigen::Vector3d::Constant(r));
  }
  /// Calls row(first, last) for each run of cells along x in the box (consecutive cell indices).
  template <class Row>
  void for_each_row(const Box& b, Row&& row) const {
    for (std::int64_t z = b.lo[2]; z <= b.hi[2]; ++z)
      for (std::int64_t y = b.lo[1]; y <= b.hi[1]; ++y)
        row(cell(b.lo[0], y, z), cell(b.hi[0], y, z));
  }
};

/// Compressed rows of items per cell: cell c's items are entry[start[c] .. start[c + 1]), in
/// item order. `for_cells(i, f)` calls f(cell) for every cell item i lies in.
template <class ForCells>
void fill_cells(std::size_t items, std::size_t cells, ForCells&& for_cells,
                std::vector<std::uint32_t>& start, std::vector<std::uint32_t>& entry) {
  std::vector<std::uint32_t> count(cells + 1, 0);
  for (std::size_t i = 0; i < items; ++i) for_cells(i, [&](std::size_t c) { ++count[c + 1]; });
  for (std::size_t c = 0; c < cells; ++c) count[c + 1] += count[c];
  entry.resize(count[cells]);
  std::vector<std::uint32_t> fill(count.begin(), count.end() - 1);
  for (std::size_t i = 0; i < items; ++i)
    for_cells(i, [&](std::size_t c) { entry[fill[c]++] = static_cast<std::uint32_t>(i); });
  start.swap(count);
}

}  // namespace cagemark
