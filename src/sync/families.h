#pragma once
/// \file families.h
/// The subdivision rule families other tools refine a cage by. A suspect refined by a DCC tool
/// need not follow the cage's own scheme: its "simple" subdivision is bilinear, another tool's
/// Loop runs on the cage triangulated, OpenMesh and most importers drop the creases. Each family
/// is the same control points under other rules, so a fit of any family recovers the same cage
/// (the mark): synchronise() tries the families in its vertex steps and fits the surface of the
/// one that lies nearest to the suspect.
#include <string>
#include <vector>

#include "mesh/cage.h"

namespace cagemark {

enum class Family {
  Own,       ///< the cage's own scheme and tags
  Untagged,  ///< the cage's scheme without creases and corners (OpenMesh, tag-dropping importers)
  Bilinear,  ///< bilinear ("simple") subdivision of the cage's polygons
  Loop,      ///< Loop subdivision of the cage triangulated along each quad's shorter diagonal
};

/// " untagged", " bilinear", " loop" (the suffix of a candidate's name); "" for Own.
const char* family_suffix(Family f);

/// The reference under family `f`: same control points (same rows of positions), other rules.
/// Loop: the cage's faces triangulated (quads along the shorter diagonal of the reference's
/// positions, other polygons fanned), creases and corners dropped; Bilinear: the scheme set to
/// bilinear, tags dropped; Untagged: creases and corners dropped. Holes and the boundary rule are
/// kept (a triangulated hole face becomes its triangles). `diagonals_by` (#V by 3, any frame):
/// the positions whose shorter quad diagonals are taken instead of the reference's — the marked
/// cage's, as estimated by a fit, which the other tool triangulated.
Cage family_cage(const Cage& reference, Family f, const Positions* diagonals_by = nullptr);

/// The families worth trying for `reference` after its own: Untagged when it has creases or
/// corners; Bilinear unless its scheme is bilinear; Loop unless it already is Loop.
std::vector<Family> other_families(const Cage& reference);

}  // namespace cagemark
