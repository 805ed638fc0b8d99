#pragma once
/// \file reference.h
/// Second and third paths through OpenSubdiv, to cross-check refine()'s S (which is composed from
/// per-level masks): positions mixed directly by PrimvarRefiner, and S as Far::StencilTableFactory
/// builds it. Both are slower than refine()+apply().
#include "mesh/cage.h"
#include "subdiv/subdivide.h"

namespace cagemark {

/// Refined (or, with `limit`, limit) positions of the vertices of `cage` uniformly refined to
/// `level`: #refined vertices by 3, in the same vertex order as refine(cage, level, limit).S.
/// `positions` (#cage vertices by 3) replaces cage.positions. Same errors as refine().
Positions refine_positions_direct(const Cage& cage, const Positions& positions, int level,
                                  bool limit = false);

/// S for `level` (limit = false) from Far::StencilTableFactoryReal<double> (vertex stencils,
/// generateIntermediateLevels = false): #refined by #cage. Same errors as refine().
SparseRows stencil_table_matrix(const Cage& cage, int level);

}  // namespace cagemark
