#pragma once
/// \file manifold_split.h
/// The manifold split of a polygon topology: production meshes (USD render meshes, game and scan
/// meshes) are often non-manifold — an edge on three or more faces, two faces traversing an edge
/// in the same direction, bow-tie vertices — and a spectral mark and OpenSubdiv's stencils need a
/// 2-manifold cage. The split keeps every face (same order, sizes and corner order) and gives
/// each vertex one copy per fan: the corners around a vertex that are connected through manifold
/// edges (an edge used by exactly two faces in opposite directions). Every other edge is cut.
/// The split depends on the topology alone (no positions, no key), so embed and verify compute
/// the same one from a record's original.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "mesh/cage.h"

namespace cagemark {

struct ManifoldSplit {
  Topology topology;  ///< the split: the input's faces on the vertex copies
  /// #V' entries: the input vertex of each split vertex. Vertices 0..#V-1 keep their index (the
  /// copy of the fan with the lowest corner); added copies follow in order of first corner.
  std::vector<std::uint32_t> origin;
  std::size_t original_vertices = 0;
  /// Undirected input edges on more than two faces, or traversed twice in one direction.
  std::size_t non_manifold_edges = 0;
  /// Input vertices given more than one copy, and those of them on no non-manifold edge
  /// (bow-ties).
  std::size_t split_vertices = 0, bow_tie_vertices = 0;

  std::size_t added_vertices() const { return topology.num_vertices - original_vertices; }
  /// True when the input was already a 2-manifold: the split is the input itself and origin the
  /// identity.
  bool identity() const { return added_vertices() == 0 && non_manifold_edges == 0; }
};

/// The split of `t` (faces must pass validate_polygon_mesh: faces that no split can fix —
/// degenerate, repeated or out-of-range vertices — keep that error). Linear time up to the
/// per-vertex sort of the half-edges. The split is always a consistently oriented 2-manifold
/// (see the .cpp); a 2-manifold input gives itself with the identity origin.
ManifoldSplit manifold_split(const Topology& t);

/// #V' rows: row v' is the input's row origin[v'] (every copy where its vertex is).
Positions split_rows(const Positions& p, const ManifoldSplit& s);

/// #V rows: each input vertex at the mean of its copies' rows.
Positions merge_rows(const Positions& p, const ManifoldSplit& s);

/// The cage on its split: positions by split_rows; a crease on an input edge becomes a crease of
/// the same sharpness on every split edge over it (a cut edge keeps its sharpness on each sheet);
/// a corner tag goes to every copy of its vertex; holes keep their face indices.
Cage split_cage(const Cage& cage, const ManifoldSplit& s);

/// The cage a mark (and a synchronisation) lives on: the cage itself when it is a 2-manifold, else
/// its manifold split (split_cage). InputError, naming the input's first defect, when the split is
/// no valid cage either.
struct MarkingCage {
  Cage cage;
  std::shared_ptr<const ManifoldSplit> split;  ///< null: `cage` is the input
};
MarkingCage marking_cage(const Cage& cage);

}  // namespace cagemark
