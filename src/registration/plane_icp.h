#pragma once
/// \file plane_icp.h
/// Point-to-plane refinement of a similarity (rotation, uniform scale, translation) between a
/// point set and a dense sampling of a surface with normals: Gauss-Newton on the distances of the
/// moving points to the tangent planes of their nearest fixed samples. Point-to-point ICP creeps
/// when points must slide along a surface (a turn about the axis of a near surface of revolution
/// moves every pair only by a fraction of the sample spacing) and stops short of the optimum;
/// point-to-plane steps take such slides in a few iterations.
#include <vector>

#include "mesh/cage.h"
#include "registration/point_index.h"
#include "registration/transform.h"

namespace cagemark {

/// Unit normals (#N by 3, orientation arbitrary) of the points of `index`, sampled on a surface:
/// the least principal axis of each point's `k` nearest neighbours (itself included).
Positions estimate_normals(const PointIndex& index, int k = 12);

struct PlaneIcpOptions {
  int max_iterations = 60;
  /// Stop when an update moves the points by less than this fraction of their RMS radius.
  double tolerance = 1e-6;
  /// Pairs farther apart than this × the median pair distance are left out (outliers, parts of
  /// one set the other lacks, points beyond a boundary).
  double inlier_factor = 3.0;
  /// Weight of the full point-to-point distance added to the point-to-plane one. Near a
  /// continuous near-symmetry of the surface (a spherical cap turning about its axis) the
  /// tangent planes hardly constrain the pose and Gauss-Newton steps would wander along it;
  /// a small point-to-point term keeps such directions anchored to the pairs. It also holds
  /// every step back towards the current pairs, so a larger weight stops short of the optimum
  /// (bench torus, 30 iterations: 0.05 left it 0.9-1.6° off depending on the start, 0.01
  /// 0.81-0.84°, 0 0.75°). align_icp's finish uses 0.05 (see icp.cpp).
  double point_weight = 0.01;
  /// Largest rotation (radians) and relative scale change one update may make; bigger steps are
  /// scaled down (a trust region: the linearisation holds only near the current pose).
  double max_step = 0.05;
  /// Refine the scale too (false: rotation and translation only, the scale stays the start's).
  /// Tangent planes fit the scale to the surface's shape: a suspect refined by other rules (a
  /// tool that ignores creases or has its own boundary rule) is a slightly shrunk surface, which
  /// a point-to-plane scale follows further than point-to-point does (the helmet of
  /// test_sync_independent decimated to 3x: true scale 1.8014, point-to-point 1.8055,
  /// point-to-plane 1.8153, and the surface fit anchored at that pose lost a bit).
  bool fit_scale = true;
};

struct PlaneIcpResult {
  Similarity transform;  ///< moving → fixed
  double rms = 0;        ///< RMS point-to-plane distance of the inlier pairs (fixed units)
  int iterations = 0;    ///< updates applied
};

/// Refines `start` (moving → fixed) by robust point-to-plane ICP with uniform scale. `normals`
/// are those of fixed's points (estimate_normals). Deterministic; never moves to a pose whose
/// inlier point-to-plane cost is higher than the start's. Throws InputError when `normals` and
/// fixed differ in size or moving has fewer than 3 rows.
PlaneIcpResult refine_point_to_plane(const Positions& moving, const PointIndex& fixed,
                                     const Positions& normals, const Similarity& start,
                                     const PlaneIcpOptions& = {});

}  // namespace cagemark
