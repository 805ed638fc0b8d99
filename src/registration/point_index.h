#pragma once
/// \file point_index.h
/// A static KD-tree (nanoflann, L2) over the rows of a #N by 3 point set, for nearest-neighbour
/// queries in ICP, correspondence and closest-point searches. The header hides nanoflann so that
/// users of cagemark_registration do not compile it.
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include "mesh/cage.h"

namespace cagemark {

class PointIndex {
 public:
  /// One query result: point index (row of the indexed set) and squared Euclidean distance.
  struct Neighbour {
    std::uint32_t index = 0;
    double squared_distance = 0;
  };

  /// Copies `points` (#N by 3, N >= 1, finite) and builds the tree. Throws InputError otherwise.
  explicit PointIndex(const Positions& points);
  ~PointIndex();
  PointIndex(PointIndex&&) noexcept;
  PointIndex& operator=(PointIndex&&) noexcept;
  PointIndex(const PointIndex&) = delete;
  PointIndex& operator=(const PointIndex&) = delete;

  std::size_t size() const;
  /// The indexed points (#N by 3).
  const Positions& points() const;

  /// The nearest indexed point to q.
  Neighbour nearest(const Eigen::Vector3d& q) const;
  /// The same point as nearest(q), found faster when indexed point `hint` is near q (ICP
  /// re-pairing after a small move: the last partner). The search starts bounded by the hint's
  /// distance (slightly widened), which prunes every subtree farther away; the bound only
  /// prunes, so the result, ties included, is exactly what nearest(q) returns.
  Neighbour nearest(const Eigen::Vector3d& q, std::uint32_t hint) const;
  /// The min(k, N) nearest points to q, closest first.
  std::vector<Neighbour> nearest_k(const Eigen::Vector3d& q, std::size_t k) const;
  /// All points within Euclidean distance `radius` (not squared) of q, closest first.
  std::vector<Neighbour> within(const Eigen::Vector3d& q, double radius) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cagemark
