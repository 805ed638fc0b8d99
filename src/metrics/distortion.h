#pragma once
/// \file distortion.h
/// Geometric distortion between surfaces, as in the paper's Table 2 (Lavoué et al. 2007,
/// Sec. 4.2): for every vertex of the watermarked limit surface, its distance to the original
/// limit surface; reported as mean (L1), root mean square (L2) and maximum (L∞), relative to
/// the size of the object (the paper scales every object to a bounding box of length 1).
#include <cstddef>

#include "mesh/cage.h"
#include "subdiv/subdivide.h"

namespace cagemark {

/// Distances divided by the reference object's bounding-box largest side (so 1e-3 = 0.1 % of
/// the object's size, the units of the paper's Table 2).
struct Distortion {
  double l1 = 0;            ///< mean distance
  double l2 = 0;            ///< root mean square distance
  double linf = 0;          ///< maximum distance
  int level = 0;            ///< subdivision level of the sampled surfaces (0 for mesh_distance)
  std::size_t samples = 0;  ///< number of sample points (per direction when symmetric)
};

/// Distortion of a marked cage against the original, both subdivided to `level` with the same
/// refinement (topology and tags are the original's; only positions differ). The level-`level`
/// meshes stand in for the limit surfaces, as dense subdivided meshes do in the paper's figures
/// (at level 3 a vertex lies within 5e-4 of the side of its limit position on a 200-vertex torus,
/// 6e-3 on a bare cube, and both surfaces are refined alike; pass a refine(..., limit = true)
/// refinement to the overload below to sample limit positions instead). Samples are the vertices of
/// the marked refined mesh that belong to a face (vertices of hole faces only are skipped); each is
/// measured to the triangulated original refined surface, then divided by the ORIGINAL cage's
/// largest bounding-box side. `symmetric`: also measure the original's samples to the marked
/// surface and report, for each of L1, L2 and L∞, the larger of the two directions. `marked` is #V
/// by 3 with the original cage's vertex count (InputError otherwise); level as refine() (UsageError
/// outside 0..6; level 0 uses the cage's own vertices and faces).
Distortion surface_distortion(const Cage& original, const Positions& marked, int level = 3,
                              bool symmetric = false);

/// Same, with the refinement already built (e.g. once per topology, reused for many marked
/// versions): `r` from refine(cage, level, limit) — limit rows sample the limit surface —,
/// `original` and `marked` the cage positions (#V by 3 each).
Distortion surface_distortion(const Refinement& r, const Positions& original,
                              const Positions& marked, bool symmetric = false);

/// One-sided distance of two arbitrary meshes (`cagemark distortion A B`): every vertex of A
/// that belongs to a face of A, to the triangulated surface of B, relative to B's largest
/// bounding-box side. Polygons are fanned into triangles. level is 0 in the result.
/// Throws InputError for empty meshes, bad indices or a B of zero extent.
Distortion mesh_distance(const Topology& a, const Positions& pa, const Topology& b,
                         const Positions& pb);

}  // namespace cagemark
