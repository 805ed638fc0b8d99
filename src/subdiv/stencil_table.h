#pragma once
/// \file stencil_table.h
/// S as Far::StencilTableFactory builds it: a second path through OpenSubdiv to cross-check
/// refine()'s S, which is recorded from PrimvarRefiner instead (slower; for tests and benches).
#include "mesh/cage.h"
#include "subdiv/subdivide.h"

namespace cagemark {

/// S for `level` (limit = false) from Far::StencilTableFactoryReal<double> (vertex stencils,
/// generateIntermediateLevels = false): #refined by #cage. Same errors as refine().
SparseRows stencil_table_matrix(const Cage& cage, int level);

}  // namespace cagemark
