#pragma once
/// \file attacks.h
/// Deterministic geometric and connectivity attacks on a cage or a dense mesh, for
/// `cagemark attack`, the benches and the tests. Randomness comes only from the DetRng the caller
/// passes, drawn in a documented order, so a seed reproduces an attack everywhere.
///
/// "size" is the largest side of the axis-aligned bounding box of the *input* positions; all
/// amplitudes are fractions of it (the paper normalises objects to a bounding box of side 1).
/// Positions are #V by 3.
#include <cstdint>
#include <vector>

#include "core/prf.h"
#include "mesh/cage.h"
#include "registration/transform.h"
#include "symmetry/group.h"

namespace cagemark {

/// Paper §4.3.1 noise: every coordinate plus an offset uniform in [0, E]·size (so the object
/// also drifts by E/2·size per axis on average). Draws 3 uniforms per row, x, y, z, row by row.
/// E >= 0 (UsageError otherwise).
Positions noise_paper(const Positions& p, double E, DetRng& rng);

/// Zero-mean noise of the Wang et al. 2010 benchmark: every coordinate plus an offset uniform in
/// [−E, E]·size. Same drawing order as noise_paper. E >= 0.
Positions noise_symmetric(const Positions& p, double E, DetRng& rng);

/// Paper §4.3.2 non-uniform scaling: each axis multiplied (about the origin, "multiply the
/// corresponding coordinates") by a factor uniform in [1 − S, 1 + S], drawn x, y, z.
/// 0 <= S < 1 (UsageError otherwise). If `factors` is given, the three factors are written there.
Positions scale_axes(const Positions& p, double S, DetRng& rng, Eigen::Vector3d* factors = nullptr);

/// Paper §4.3.3 quantisation: per axis, 2^bits levels spread over that axis' [min, max], at
/// min + i·(max − min)/(2^bits − 1), i = 0 … 2^bits − 1; each value snaps to the nearest level
/// (ties away from min). The extreme levels are exactly min and max, so quantising again changes
/// nothing. An axis with max == min is left as is. 1 <= bits <= 30 (UsageError otherwise).
Positions quantize(const Positions& p, int bits);

/// A random similarity: rotation uniform over SO(3) (a uniform unit quaternion, Shoemake 1992:
/// 3 uniforms), scale log-uniform in [0.5, 2] (1 uniform; shrinking and growing equally likely),
/// translation uniform in [−1, 1]³·size (3 uniforms), drawn in that order. size >= 0.
Similarity random_similarity(DetRng& rng, double size = 1.0);

/// Symmetrisation, the removal attack on marks of symmetric cages: the positions replaced by
/// their average over the approximate symmetry group found on them with per-vertex tolerance
/// `tolerance` (fraction of the bounding box's largest side): find_symmetry_group's or, when
/// larger, revolution_group's (symmetry/group.h). Deterministic; the identity for a cage without
/// symmetry. `group` (optional) receives the group used.
Positions symmetrise_positions(const Topology& t, const Positions& p, double tolerance,
                               SymmetryGroup* group = nullptr);

/// A relabelled copy of a mesh: same geometry and connectivity, new vertex and face numbering.
struct Reordered {
  Topology topology;
  Positions positions;                         ///< positions.row(new_of_old[v]) == input row v
  std::vector<std::uint32_t> new_of_old;       ///< new vertex index of each input vertex
  std::vector<std::uint32_t> face_new_of_old;  ///< new face index of each input face
};

/// Random vertex relabelling, random face order, and a random rotation of each face's vertex
/// list (orientation kept). Draws: a Fisher–Yates permutation of the vertices, one of the faces,
/// then one rotation per face in the new face order. Throws InputError if the row count differs
/// from t.num_vertices or the face lists are inconsistent.
Reordered reorder(const Topology& t, const Positions& p, DetRng& rng);

/// The tags of the input, renumbered for a Reordered copy (crease and corner vertices, holes).
SubdivTags reorder_tags(const SubdivTags& tags, const Reordered& r);

}  // namespace cagemark
