#pragma once
/// \file draco_attack.h
/// The Draco compression attack (`cagemark attack IN OUT --draco Q`, the Draco sweep): a mesh
/// compressed and decompressed with Draco exactly as an asset pipeline does it — faces
/// fan-triangulated, equal positions merged (Draco's loaders deduplicate values and points),
/// edgebreaker at speed 3 (draco_encoder's default level 7), positions quantised to Q bits over
/// the largest bounding-box side — and decoded back. The result is triangles in Draco's order:
/// vertices relabelled, faces reordered, degenerate faces dropped, so a verifier has to find
/// the correspondence again.
#include "mesh/cage.h"

namespace cagemark {

struct DracoRoundTrip {
  Topology topology;    ///< triangles, Draco's point order
  Positions positions;  ///< #points by 3, dequantised
};

/// Q in 1..30 (UsageError otherwise). InputError when Draco cannot encode the mesh (e.g. no
/// faces). Deterministic: the same input gives the same output.
DracoRoundTrip draco_roundtrip(const Topology& topology, const Positions& positions,
                               int position_bits);

}  // namespace cagemark
