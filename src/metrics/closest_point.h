#pragma once
/// \file closest_point.h
/// Closest points on a triangle soup, backed by a CGAL AABB tree (Simple_cartesian<double>).
/// Pimpl: CGAL (and its -frounding-math flag) stays inside closest_point.cpp.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "mesh/cage.h"

namespace cagemark {

/// Closest point on triangle (a, b, c) to q, with barycentric coordinates (wa, wb, wc),
/// wa + wb + wc = 1, all >= 0, point = wa a + wb b + wc c. A degenerate triangle (zero area, or
/// an angle below ~1e-14 rad) is treated as the union of its three edges.
struct TrianglePoint {
  Eigen::Vector3d point;
  Eigen::Vector3d barycentric;
};
TrianglePoint closest_on_triangle(const Eigen::Vector3d& q, const Eigen::Vector3d& a,
                                  const Eigen::Vector3d& b, const Eigen::Vector3d& c);

/// A static index over triangles for closest-point queries. Built once, then queried from any
/// number of threads at the same time (everything lazy is built in the constructor).
class TriangleIndex {
 public:
  /// `vertices`: #V by 3; `triangles`: indices into vertices (each < #V). Both are kept (pass
  /// them with std::move to avoid copies). Throws InputError for
  /// an empty triangle list, an index out of range or non-finite coordinates.
  /// `accelerate`: also build CGAL's kd-tree of sample points, which finds a good start for
  /// queries without a hint (costs about as much as the tree itself); leave it off when every
  /// query comes with a hint triangle. `grid`: also build a uniform grid of the triangles for
  /// hinted queries (same answers; ~2x faster per query, worth its build beyond a few
  /// queries per triangle).
  TriangleIndex(Positions vertices, std::vector<std::array<std::uint32_t, 3>> triangles,
                bool accelerate = true, bool grid = true);
  ~TriangleIndex();
  TriangleIndex(TriangleIndex&&) noexcept;
  TriangleIndex& operator=(TriangleIndex&&) noexcept;
  TriangleIndex(const TriangleIndex&) = delete;
  TriangleIndex& operator=(const TriangleIndex&) = delete;

  struct Hit {
    double distance;              ///< Euclidean distance from the query to `point` (model units)
    std::uint32_t triangle;       ///< index into the constructor's triangle list
    Eigen::Vector3d point;        ///< closest point on the surface
    Eigen::Vector3d barycentric;  ///< weights of the triangle's 3 vertices; they sum to 1
  };
  /// Closest point of all triangles to `query`. Thread-safe.
  Hit closest(const Eigen::Vector3d& query) const;
  /// Same answer, searched from `hint_triangle` (any triangle; a near one makes it fast, e.g.
  /// the triangle that held the query point before it was displaced). Throws UsageError if the
  /// hint is out of range. Thread-safe.
  Hit closest(const Eigen::Vector3d& query, std::uint32_t hint_triangle) const;
  /// closest(query, hint_triangle) but for near ties: where two or more triangles are nearest
  /// within 1e-9 relative (a point nearest to the edge or vertex they share), the first of
  /// them the grid met rather than the one CGAL's tree would pick — the same distance up to
  /// rounding, without the tree search (~3 µs) that learning CGAL's pick costs. For scores
  /// that only sum distances (the turn sweep's). Thread-safe.
  Hit closest_any_tie(const Eigen::Vector3d& query, std::uint32_t hint_triangle) const;
  /// Number of triangles.
  std::size_t size() const;

 private:
  Hit hinted(const Eigen::Vector3d& query, std::uint32_t hint_triangle, bool any_tie) const;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cagemark
