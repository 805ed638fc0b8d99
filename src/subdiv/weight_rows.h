#pragma once
/// \file weight_rows.h
/// INTERNAL to src/subdiv: rows of weights over the cage vertices, pushed through OpenSubdiv's
/// own PrimvarRefiner (Interpolate level by level, then Limit) by using them as the primvar.
/// The rows of the last stage are the rows of S.
#include "subdiv/osd_refiner.h"
#include "subdiv/subdivide.h"

namespace cagemark::subdiv_detail {

/// Replaces `rows` (#V(level-1) by #cage, compressed: the rows of level-1 over the cage
/// vertices) by the rows of `level` (1..max level), PrimvarRefiner::Interpolate semantics.
/// In/out by reference because Eigen 3.4 sparse matrices cannot be moved, only swapped.
void interpolate_rows(const Far::TopologyRefiner& refiner, int level, SparseRows& rows);

/// Replaces the rows of the last level by their limit rows (PrimvarRefiner::Limit); the
/// refiner needs full topology in its last level.
void limit_rows(const Far::TopologyRefiner& refiner, SparseRows& rows);

}  // namespace cagemark::subdiv_detail
