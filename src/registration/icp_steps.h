#pragma once
/// \file icp_steps.h
/// Internal to align_icp: the iterations of trimmed ICP with uniform scale, the robust polish
/// that follows, and the score that compares starts. Not part of the public API.
#include <cstdint>
#include <vector>

#include "mesh/cage.h"
#include "registration/point_index.h"
#include "registration/transform.h"

namespace cagemark::detail {

using Neighbour = PointIndex::Neighbour;

struct IcpRun {
  Similarity transform;
  double rms = 0;      ///< trimmed RMS (units of fixed) of `transform`
  int iterations = 0;  ///< fits performed
  /// trimmed_icp stopped on its own (converged, or no further fit possible) rather than at its
  /// iteration cap: resuming it from `transform` would change nothing.
  bool converged = false;
};

/// Nearest fixed point of every moving row under t (#N entries, squared distances in fixed units).
/// `hints` (the pairs of a nearby pose, one per row) only speed the searches up
/// (PointIndex::nearest with a hint): the result is the same.
std::vector<Neighbour> nearest_all(const Positions& moving, const Similarity& t,
                                   const PointIndex& fixed,
                                   const std::vector<Neighbour>* hints = nullptr);

/// Number of pairs trimmed ICP keeps out of n: ceil(trim·n), at least min(3, n).
std::size_t kept_count(std::size_t n, double trim);

/// Trimmed ICP (Chetverikov et al. 2002) with an Umeyama similarity fit per iteration, from
/// `start`, keeping the `kept_count` closest pairs. Stops after `max_iterations` fits, or when the
/// trimmed RMS improves by less than tolerance × RMS. No state but the pose carries from one
/// iteration to the next, so a run capped at j iterations and resumed from its pose for k more
/// is the run of j + k iterations (IcpRun::converged says whether resuming can change it).
IcpRun trimmed_icp(const Positions& moving, const PointIndex& fixed, const Similarity& start,
                   int max_iterations, double trim, double tolerance);

/// Refits on every pair within 3 × the median distance of the trimmed pairs (at most
/// `max_iterations` times): trimming throws away 1 − trim of the good pairs too, which costs
/// precision when nothing is an outlier; this wins it back while still ignoring far outliers and
/// non-overlapping parts. Returns the polished run with its trimmed RMS.
IcpRun polish(const Positions& moving, const PointIndex& fixed, IcpRun run, int max_iterations,
              double trim, double tolerance);

/// Trimmed RMS (fixed units) of the kept_count(n, trim) closest pairs.
double trimmed_rms(const std::vector<Neighbour>& nb, double trim);

/// Median of the trimmed pair distances, in moving's units (distance / s).
double median_kept_distance(const std::vector<Neighbour>& nb, double s, double trim);

/// Truncated-quadratic score in moving's units: sqrt(mean over all rows of min(d/s, tau)²). Every
/// point counts (so distinctive but noisy parts still tell near-symmetric poses apart), outliers
/// count at most tau, and measuring in moving's units stops a start that shrank moving onto a
/// few fixed points from winning.
double truncated_score(const std::vector<Neighbour>& nb, double s, double tau);

}  // namespace cagemark::detail
