#pragma once
/// \file level.h
/// Hypotheses of how a dense suspect was made from the reference cage, and the paper's test
/// between them (Sec. 3.4.2: "we take the version which minimizes the mean L1 error to the
/// target suspect surface"), extended with a third level and the limit surface:
///   "cage"    the cage polyhedron itself (e.g. the cage triangulated or re-exported),
///   "1", "2", "3"  uniform refinement to that level (OpenSubdiv, the cage's own tags),
///   "limit"   limit positions of the level-2 vertices (tools that place vertices on the limit
///             surface; also the best stand-in for 4+ subdivisions).
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "metrics/closest_point.h"
#include "registration/transform.h"
#include "subdiv/subdivide.h"

namespace cagemark {

struct LevelCandidate {
  std::string name;  ///< "cage", "1", "2", "3", "limit"
  int level = 0;     ///< refinement level of the rows (limit: 2)
  bool limit = false;
  /// Rows and faces of the candidate's own mesh (the refined vertices; for "cage" the cage):
  /// the surface fitted to the suspect, and the vertex set a one-to-one suspect matches.
  SparseRows mesh_rows;
  /// The surface fit's samples are the first `forward_rows` rows of mesh_rows: all of them,
  /// except for "3": the children of the level-2 vertices only (OpenSubdiv numbers them first;
  /// on the level-3 surface, 4x fewer than all).
  Eigen::Index forward_rows = 0;
  std::vector<std::array<std::uint32_t, 3>> triangles;  ///< over mesh_rows' rows
};

/// The candidates for a cage, cheapest first: cage, 1, 2, 3 (if max_level >= 3), limit (if
/// `limit`). Bilinear cages get only "cage" and "1" (their refinement does not move the surface;
/// "1" gives the fit more samples). Throws like refine() on malformed cages.
std::vector<LevelCandidate> level_candidates(const Cage& reference, int max_level = 3,
                                             bool limit = true);

/// One candidate: level 0 is "cage"; `limit` puts the level's vertices on the limit surface
/// (named "limit" at level 2, "limit L" otherwise).
LevelCandidate make_candidate(const Cage& reference, int level, bool limit);

/// Vertex count of the uniform refinement at each level 0..max_level, from the topology alone
/// (Catmull-Clark and bilinear: V' = V + E + F; Loop: V' = V + E), without refining.
std::vector<std::size_t> refined_vertex_counts(const Cage& reference, int max_level);

/// A candidate's match to the suspect after registration.
struct LevelScore {
  std::string name;
  double mean_l1 = 0;       ///< trimmed mean distance candidate → suspect, / reference bbox side
  Similarity registration;  ///< suspect → reference frame, refined for this candidate
};

}  // namespace cagemark
