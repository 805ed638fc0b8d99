#pragma once
/// \file mesh.h
/// Free functions on cages: validation, edges, bounding box, normalisation, hashing.
#include <array>
#include <string>
#include <utility>
#include <vector>

#include "core/prf.h"
#include "mesh/cage.h"

namespace cagemark {

/// Unique undirected polygon edges (v0 < v1), sorted lexicographically.
std::vector<std::pair<std::uint32_t, std::uint32_t>> unique_edges(const Topology& t);

/// Number of connected components (isolated vertices count as components).
std::size_t connected_components(const Topology& t);

/// Checks a cage and throws InputError with a message that names the first problem and what is
/// needed: out-of-range indices, faces with < 3 or repeated vertices, NaN/Inf coordinates,
/// edges shared by more than two faces, faces with inconsistent orientation, non-manifold
/// (bow-tie) vertices, tags that reference missing vertices/faces/edges, and row count mismatch.
void validate_cage(const Cage& cage);

/// Same checks on topology + positions only (used for suspects, which carry no tags).
void validate_mesh(const Topology& t, const Positions& p);

/// validate_cage / validate_mesh without the 2-manifold checks (edges on more than two faces,
/// two faces traversing an edge in the same direction, bow-tie vertices): what every reader
/// demands of a mesh. Production meshes are often non-manifold; embed and verify mark them
/// through their manifold split (mesh/manifold_split.h).
void validate_polygon_cage(const Cage& cage);
void validate_polygon_mesh(const Topology& t, const Positions& p);

/// The first 2-manifold defect of a topology that passed validate_polygon_mesh, as the message
/// validate_mesh would throw; empty for a consistently oriented 2-manifold. Linear time up to
/// the per-vertex sort of its edges.
std::string manifold_problem(const Topology& t);

struct BoundingBox {
  Eigen::Vector3d min, max;
  Eigen::Vector3d center() const { return 0.5 * (min + max); }
  Eigen::Vector3d extent() const { return max - min; }
  double largest_side() const { return extent().maxCoeff(); }
};
BoundingBox bounding_box(const Positions& p);

/// At most `count` rows of `p` in an even stride (row (i · n) / count for i < count); all of them
/// when there are no more than `count`.
Positions even_stride(const Positions& p, Eigen::Index count);

/// The paper's normalisation: the object is scaled so that its axis-aligned bounding box has a
/// largest side of length 1 ("every object is scaled to a bounding box of length equal to 1").
/// normalised = (p - center) * scale, with scale = 1 / largest side. All strengths (α), noise
/// amplitudes and distortions are expressed in these units.
struct Normalisation {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double scale = 1.0;
};
Normalisation normalisation_of(const Positions& p);
Positions normalise(const Positions& p, const Normalisation& n);
Positions denormalise(const Positions& p, const Normalisation& n);

/// SHA-256 of the topology (sizes and indices, little-endian u64 each).
Digest topology_hash(const Topology& t);
/// SHA-256 of topology, positions (IEEE bits) and tags.
Digest cage_hash(const Cage& c);

/// Triangulate polygons by fans from their first vertex (for distances, closest points).
std::vector<std::array<std::uint32_t, 3>> fan_triangulate(const Topology& t);

/// One line summary: "<V> vertices, <F> faces (a tri, b quad, c n-gon), <E> edges, <B> boundary
/// edges".
std::string describe(const Topology& t);

}  // namespace cagemark
