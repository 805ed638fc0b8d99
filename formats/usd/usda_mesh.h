#pragma once
/// \file usda_mesh.h
/// From the raw attributes of a Mesh prim to a validated cage (the USD → SubdivTags mapping
/// documented in usda.h). Internal to formats/usd/.
#include <string>

#include "formats/usd/usda_scan.h"
#include "mesh/cage.h"

namespace cagemark::usd {

/// Empty when the prim authors default values of points, faceVertexCounts and
/// faceVertexIndices, and no recognised attribute only as time samples; else why not, for a
/// message ("'points' has only time samples (line 12); ...").
std::string missing_geometry(const RawMesh& m);

/// Builds the cage of a complete mesh (missing_geometry empty) and validates it
/// (validate_polygon_cage — non-manifold meshes are accepted — and no vertex outside every face).
/// `left_handed` tells whether faces were reversed. InputError "<label>, line <n>: Mesh <path>:
/// <what is wrong and what is needed>".
Cage build_cage(const RawMesh& m, const std::string& label, bool& left_handed);

}  // namespace cagemark::usd
