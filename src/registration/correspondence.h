#pragma once
/// \file correspondence.h
/// Vertex correspondence between a reference cage and a suspect with the same connectivity up to
/// a relabelling of vertices and faces (and a rotation or reversal of each face's vertex list).
#include <cstdint>
#include <vector>

#include "mesh/cage.h"
#include "registration/transform.h"

namespace cagemark {

/// Returns map[r] = suspect vertex of reference vertex r (size ref_topology.num_vertices), or an
/// empty vector when no bijection preserving every edge and face exists.
///
/// `suspect_aligned` must already be registered onto the reference (e.g. by align_icp): geometry
/// picks confident seeds (nearest suspect vertex with a ratio test against the second nearest);
/// topology does the rest—from a seed face pair, the map spreads face by face across shared edges
/// and is fully determined, so it works even where the noise exceeds the spacing of close
/// vertices. Per connected component several seeds and all their face alignments are tried; the
/// consistent map with the least sum of squared distances wins (this resolves symmetric cages).
/// Isolated vertices (in no face) are paired by distance. The result is verified: bijective, and
/// every reference edge maps to a suspect edge (the edge counts being equal).
///
/// ref: #V by 3, suspect_aligned: suspect_topology.num_vertices by 3. Throws InputError when a
/// position count does not match its topology; a suspect of another size just yields empty.
std::vector<std::uint32_t> match_vertices(const Topology& ref_topology, const Positions& ref,
                                          const Topology& suspect_topology,
                                          const Positions& suspect_aligned);

/// Like match_vertices, but for a reference with one connected component also returns the other
/// consistent maps found (automorphisms of a symmetric cage, e.g. a surface of revolution turned
/// by a ring step), best first, at most `max_maps` of them. When geometry alone cannot tell them
/// apart (noise comparable to the cage's asymmetry), the caller may decide with other evidence
/// — verify tries each and corrects the false-alarm probability for the number tried.
std::vector<std::vector<std::uint32_t>> match_vertex_candidates(const Topology& ref_topology,
                                                                const Positions& ref,
                                                                const Topology& suspect_topology,
                                                                const Positions& suspect_aligned,
                                                                std::size_t max_maps);

/// Whether vertex map `map` (row i ↦ map[i]) is the identity.
bool is_identity_map(const std::vector<std::uint32_t>& map);

/// The near-symmetries of a cage with several connected components (match_vertex_candidates
/// lists a one-component cage's automorphisms, but per component they would multiply): vertex
/// maps σ that preserve the connectivity and under which one proper similarity G carries every
/// vertex near its image: |G·x_i − x_σ(i)| <= `tolerance`, and within half the distance from
/// x_σ(i) to its nearest other vertex (so that the nearest vertex is the image). Four equal
/// icosahedra at the corners of a square (OpenSubdiv's loop_icos_semisharp without its creases)
/// have four: the identity and three half turns, each swapping the components in pairs. A copy
/// registered at one of those turns is the cage permuted by σ; the mark tells them apart.
///
/// Found by mapping the smallest component onto every component of the same face and vertex
/// counts in every consistent way, fitting G to that map, and keeping the G under which every
/// vertex lands near a vertex, bijectively, edges onto edges. The identity first, then by RMS
/// (lowest first); at most `max_maps`. Empty for one component, a non-manifold cage, or
/// more than 3000 faces (the enumeration's bound, as match_vertex_candidates').
std::vector<std::vector<std::uint32_t>> component_symmetries(const Topology& topology,
                                                             const Positions& positions,
                                                             double tolerance,
                                                             std::size_t max_maps);

/// What cage_symmetries searches for.
struct SymmetrySearch {
  double tolerance = 0;      ///< per-vertex bound |G·x_i − x_σ(i)| (positions' units)
  std::size_t max_maps = 8;  ///< at most this many maps (the identity included)
  bool reflections = false;  ///< also orientation-reversing G (mirror symmetries, det R = −1)
  bool single_component = false;  ///< also cages of one component (then every automorphism of it)
  /// One-component cages: take the map the connectivity determines and check only
  /// |G·x_i − x_σ(i)| <= tolerance (no nearest-neighbour test, so vertices closer together than
  /// the residual do not refuse a symmetry).
  bool trust_connectivity = false;
};

/// One near-symmetry: σ and the least-squares similarity G (fitted on the mapped component).
struct CageSymmetry {
  std::vector<std::uint32_t> map;  ///< σ: vertex i ↦ map[i]
  Similarity transform;            ///< G; R is a reflection for a mirror symmetry
  double rms = 0;                  ///< RMS over the vertices of |G·x_i − x_σ(i)|
};

/// component_symmetries' search, generalised: with `single_component` a one-component cage's
/// face-consistent automorphisms are tried too (the smallest component is the cage), and with
/// `reflections` each one is also fitted as a mirror image (a proper similarity after a fixed
/// reflection), so mirror and rotatory-reflection symmetries are found. Same acceptance rules
/// and order (identity first, then by RMS); empty under the same conditions.
std::vector<CageSymmetry> cage_symmetries(const Topology& topology, const Positions& positions,
                                          const SymmetrySearch& search);

}  // namespace cagemark
