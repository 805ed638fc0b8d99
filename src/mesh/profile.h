#pragma once
/// \file profile.h
/// A similarity-invariant summary of a point set's shape.
#include <vector>

#include "mesh/cage.h"

namespace cagemark {

/// Sorted distances of the points to their centroid over their RMS, at 32 quantiles: exact
/// invariants of a point set under relabelling and similarity, stable under noise, quantisation,
/// welding, tessellation and simplification (of a surface's area samples). Compared by the
/// synchronisation's shape gate and by identification's ranking of look-alike candidates.
std::vector<double> radial_profile(const Positions& points);

}  // namespace cagemark
