#pragma once
/// \file icp.h
/// Rigid-plus-uniform-scale registration of two point sets without known correspondence:
/// moment-based initial poses, then trimmed ICP (point-to-point, Umeyama fit per iteration, with a
/// step-doubling line search so that sets which must slide a long way converge quickly).
/// Works for a suspect cage against its reference cage (same vertex count) and for dense
/// samplings of two surfaces (different counts, outliers, partial overlap).
#include <vector>

#include "mesh/cage.h"
#include "registration/transform.h"

namespace cagemark {

struct IcpOptions {
  /// Iteration cap of the final refinement (each iteration = one nearest-neighbour pass + one fit).
  int max_iterations = 60;
  /// Fraction of moving points, the closest to `fixed`, kept as pairs each iteration, in (0, 1].
  /// Lower it when only part of `moving` overlaps `fixed`.
  double trim_fraction = 0.9;
  /// Try the 4 proper sign combinations of the principal axes (and, when two or three principal
  /// moments are nearly equal, a sweep of rotations about the well-defined axis or over the
  /// rotation group). false: only the identity pose and the unflipped principal-axes pose.
  bool try_sign_flips = true;
  /// Also try mirrored poses; the returned R may then have det −1.
  bool allow_reflection = false;
  /// Stop when the trimmed RMS improves by less than tolerance × RMS in one iteration.
  double tolerance = 1e-10;
  /// Every start is first screened by `coarse_iterations` ICP iterations on at most
  /// `coarse_points` moving points (an even stride); the `refine_best` best distinct ones (poses
  /// more than 2° / 2 % apart) are then run to convergence on the same points and scored; only
  /// the winner is finished on all points. Keeps ~100 starts affordable for 50k-point inputs.
  int coarse_iterations = 10;
  int coarse_points = 1000;
  int refine_best = 6;
  /// Moving points (an even stride) the distinct screened poses are refined and scored on
  /// (0 = the screening's coarse_points).
  int refine_points = 0;
  /// After the winner and the alternatives are finished on all points: up to this many
  /// point-to-plane iterations of their rotation and translation (refine_point_to_plane with
  /// fit_scale off, normals of fixed from its 12 nearest neighbours; 0 = none). Point-to-point ICP
  /// stops short of the optimum where points must slide along the surface (a near surface of
  /// revolution turning about its axis: ~2° off on a torus); the tangent planes take that slide
  /// in a few steps. With it, runner-ups within 5° of a pose already finished are not finished
  /// again (the finish merges such basins), and finished runner-ups whose truncated
  /// point-to-plane score is more than alternative_ratio × the best are dropped: that score
  /// tells a true near-symmetry (ratio ~1) from a pose that only the sample spacing made look as
  /// good (the bench torus: 1.47×). The winner stays the point-to-point one.
  int plane_iterations = 0;
  /// The point-to-plane result is kept only if it turned the pose by at most this (radians);
  /// otherwise the point-to-point pose stays (on a near-sphere the planes do not pin the
  /// rotation and the refinement wanders: the Loop icosahedron of test_sync_independent).
  double plane_max_turn = 3.0 * 3.14159265358979323846 / 180.0;
  /// false: the point-to-plane poses only score (and prune) the runner-ups; the returned poses
  /// stay the point-to-point ones, and runner-ups within 5° are not merged.
  bool plane_moves_poses = true;
  /// After trimmed ICP converges, refit up to this many times on every pair within 3 × the median
  /// trimmed distance (0 disables): trimming discards good pairs too, and with noise alone that
  /// costs precision; far outliers and non-overlapping parts stay excluded.
  int polish_iterations = 10;
  /// Also return the other distinct refined poses whose truncated score is within this factor
  /// of the winner's (IcpResult::alternatives; 0 = none), each finished on all points like the
  /// winner. For shapes with a near-symmetry (a surface symmetric where its points are not)
  /// point distances cannot tell the poses apart; the caller decides with a finer test.
  double alternative_ratio = 0;
  int max_alternatives = 3;
};

struct IcpResult {
  Similarity transform;  ///< maps moving → fixed
  double rms = 0;        ///< trimmed RMS distance (units of `fixed`) after `transform`
  int iterations = 0;    ///< ICP iterations spent on the winning start (coarse + refinement)
  int start = 0;         ///< winning initial pose: 0 = identity, 1.. = moment-based poses
  int starts_tried = 0;  ///< number of initial poses screened
  /// IcpOptions::alternative_ratio > 0: the runner-up poses (moving → fixed), best first, with
  /// their trimmed RMS; empty otherwise.
  struct Alternative {
    Similarity transform;
    double rms = 0;
    double score_ratio = 1;  ///< truncated score / the winner's (>= 1)
  };
  std::vector<Alternative> alternatives;
};

/// Aligns point set `moving` (#N by 3, N >= 3; e.g. suspect vertices) onto `fixed` (#M by 3,
/// M >= 3; reference vertices or a dense sampling of the reference surface), no correspondence
/// known. Initial poses: the identity (most suspects are not moved), then centroids + principal
/// axes with scale from the RMS radii (moments of the points within 3 × the median distance of
/// the coordinate-wise median, so far outliers do not steer them), over the sign combinations of
/// the axes and the sweeps for degenerate moments (see IcpOptions::try_sign_flips). Each start
/// runs trimmed ICP with uniform scale, then the polish. The winner has the lowest
/// truncated-quadratic score over all moving points, measured in moving's units: all points
/// count (the few distinctive vertices of a nearly symmetric cage decide between its turns,
/// where a trimmed RMS would drop exactly them), outliers are capped at 3 × the best median
/// pair distance, and a start that shrank moving onto a few fixed points cannot win.
/// Deterministic. Throws InputError for too few or non-finite points, UsageError for bad options.
IcpResult align_icp(const Positions& moving, const Positions& fixed, const IcpOptions& = {});

}  // namespace cagemark
