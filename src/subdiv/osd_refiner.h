#pragma once
/// \file osd_refiner.h
/// INTERNAL to src/subdiv (includes OpenSubdiv; never include it from other modules).
/// Turns a cagemark Cage into an OpenSubdiv Far::TopologyRefiner refined uniformly.
#include <opensubdiv/far/topologyRefiner.h>

#include <memory>

#include "mesh/cage.h"

namespace cagemark::subdiv_detail {

namespace Far = OpenSubdiv::Far;
namespace Sdc = OpenSubdiv::Sdc;

/// Checks what OpenSubdiv would not check (or would crash on) and throws InputError naming the
/// problem: face sizes vs indices, indices out of range, faces with < 3 vertices, Loop on
/// non-triangles, crease/corner/hole tags that reference missing vertices, edges or faces,
/// sharpness that is negative or not finite.
void check_cage_topology(const Cage& cage);

/// Throws UsageError unless 0 <= level <= kMaxRefinementLevel, and for a Catmull-Clark limit
/// at level 0 on a cage with non-quad faces (OpenSubdiv's limit masks assume quads there).
void check_request(const Cage& cage, int level, bool limit);

/// Builds the refiner from topology and tags and refines it uniformly to `level` (0 = no
/// refinement). `full_topology` keeps the last level's full topology (needed by Limit).
/// Throws InputError with OpenSubdiv's own message when it refuses the topology.
std::unique_ptr<Far::TopologyRefiner> make_refiner(const Cage& cage, int level, bool full_topology);

/// Faces of the refiner's last level, hole faces removed.
Topology last_level_topology(const Far::TopologyRefiner& refiner);

}  // namespace cagemark::subdiv_detail
