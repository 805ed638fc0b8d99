#pragma once
// Step 2 of synchronisation: the suspect's pose against the reference's level-2 surface.
#include <vector>

#include "mesh/mesh.h"
#include "registration/transform.h"

namespace cagemark {

/// Poses (suspect -> reference) of the area samples `moving` against `fixed`: the first is the
/// best; the others fit nearly as well (near-symmetric poses the surface fit decides between).
/// `accept` is the RMS (reference units) under which a pose near the identity is taken at once.
std::vector<Similarity> initial_registration(const Positions& moving, const Positions& fixed, double accept);

}  // namespace cagemark
