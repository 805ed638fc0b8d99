#pragma once
/// \file subdivide.h
/// Subdivision as one sparse matrix: `refined = S · cage`. S is built once per topology (and
/// tags) from OpenSubdiv's own subdivision and limit masks — the same numbers as its stencil
/// tables — and then reused for any positions on that topology: subdividing the original and
/// the marked cage, distortion sampling, least-squares cage fits.
/// This module is the only place that includes OpenSubdiv; its types never leave src/subdiv.
#include <Eigen/SparseCore>
#include <vector>

#include "mesh/cage.h"

namespace cagemark {

/// Row-major sparse matrix, one row per refined vertex, one column per cage vertex.
using SparseRows = Eigen::SparseMatrix<double, Eigen::RowMajor>;

/// Highest refinement level refine() accepts (a 200-vertex quad cage has ~800k vertices at 6).
constexpr int kMaxRefinementLevel = 6;

/// The result of uniform refinement of a cage's topology (positions play no part).
struct Refinement {
  /// (#refined vertices) by (#cage vertices); refined positions = S * cage positions.
  /// Every row sums to 1 (affine invariance), up to rounding.
  SparseRows S;
  /// Faces of the refined mesh at `level`: quads for Catmull-Clark, triangles for Loop, the
  /// cage's own polygons split uniformly for Bilinear. Faces of holes are removed (their
  /// vertices stay, so vertex indices match the rows of S). num_vertices == S.rows().
  /// With BoundaryInterpolation::None OpenSubdiv treats the faces on boundary vertices as holes,
  /// so they are removed too. Vertex order is OpenSubdiv's default: the first #cage vertices
  /// are the children of the cage vertices (same index), then face points, then edge points.
  Topology topology;
  int level = 0;
  /// When true, row i gives the limit-surface position of refined vertex i
  /// (OpenSubdiv PrimvarRefiner::Limit semantics applied to the level's vertices).
  bool limit = false;
};

/// Uniformly refines `cage` (topology and tags: scheme, creases with sharpness, corners,
/// boundary interpolation, holes, smooth-triangle rule) to `level` in double precision.
/// Level 0 with limit=false is the identity (minus hole faces in `topology`).
/// Throws UsageError for a level outside 0..kMaxRefinementLevel (or a Catmull-Clark limit at
/// level 0 on a cage with non-quad faces, whose limit masks need quads), InputError when the
/// topology or tags are malformed or OpenSubdiv refuses them (e.g. Loop on non-triangles).
Refinement refine(const Cage& cage, int level, bool limit = false);

/// S * P: positions of the refined vertices (#refined by 3) from cage positions (#cage by 3).
/// Throws InputError when P's row count is not S.cols().
Positions apply(const Refinement& r, const Positions& cage_positions);

/// Refined positions of several position sets of one cage, from one pass of OpenSubdiv's
/// PrimvarRefiner (Interpolate level by level, then Limit) without building S. Same vertex order,
/// topology and errors as refine(). When S is not reused this needs far less memory than
/// refine() + apply() (S of a 200-vertex cage at level 3 alone is ~2 MB); it is also the
/// independent path the tests check S against.
struct RefinedPositions {
  Topology topology;                 ///< as Refinement::topology
  std::vector<Positions> positions;  ///< one per input set, #refined vertices by 3
  int level = 0;
  bool limit = false;
};
/// `sets`: each #cage vertices by 3 (InputError otherwise).
RefinedPositions refine_positions(const Cage& cage, const std::vector<Positions>& sets, int level,
                                  bool limit = false);

/// Triangles of a polygon topology: quads split along the 0-2 diagonal, n-gons fanned from
/// their first vertex, triangles kept. Same vertices; face_sizes all 3.
Topology triangulated(const Topology& t);

}  // namespace cagemark
