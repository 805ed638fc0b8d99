#pragma once
/// \file group.h
/// The approximate symmetry group of a cage: vertex permutations σ that preserve the
/// connectivity (edges onto edges) and under which one isometry about the vertex centroid c —
/// a rotation, a reflection or a product of both — carries every vertex near its image:
/// |R·(x_i − c) + c − x_σ(i)| <= tolerance. Surfaces of revolution have a dihedral group (N
/// rotations about the axis and N mirror planes through it), mirrored models a reflection.
///
/// Averaging positions over the group (symmetrise) is the removal attack: it keeps exactly the
/// part of a displacement that the group leaves invariant, and costs an exactly symmetric cage
/// nothing but the mark.
#include <Eigen/Core>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "mesh/cage.h"

namespace cagemark {

struct SymmetryOptions {
  /// Per-vertex bound on |R·(x_i − c) + c − x_σ(i)|, as a fraction of the bounding box's
  /// largest side. The watermark derives it from the mark strength (see watermark/options.h).
  double tolerance = 0.01;
  /// Largest group kept (the enumeration stops there; a cube's 48 and a 24-fold surface of
  /// revolution's 48 fit).
  std::size_t max_order = 256;
  bool reflections = true;  ///< include orientation-reversing isometries (mirror symmetries)
};

/// One group element: σ and the orthogonal R (about the centroid) fitted to it.
struct SymmetryElement {
  std::vector<std::uint32_t> map;                   ///< σ: vertex i ↦ map[i]
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  ///< det +1 rotation or det −1 reflection
  double rms = 0;  ///< RMS residual, fraction of the bbox's largest side
  double max = 0;  ///< largest residual, same units
  /// σ maps edges onto edges. A surface of revolution whose pole is capped by quads (a pawn:
  /// 24 vertices per ring, 12 quads at the pole) has more isometries than automorphisms.
  bool automorphism = false;
};

struct SymmetryGroup {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  ///< vertex centroid (positions' units)
  double tolerance = 0;                   ///< the per-vertex bound used (fraction of bbox side)
  std::vector<SymmetryElement> elements;  ///< the identity first; closed under composition
  std::size_t order() const { return elements.size(); }
  bool trivial() const { return elements.size() <= 1; }
};

/// Finds the group (the identity alone when there is none). Two searches, whose maps are then
/// closed under composition (R refitted per element):
/// - automorphisms: registration's face-consistent map enumeration (cage_symmetries), each map
///   checked against the tolerance (up to registration's face bound);
/// - the attacker's: isometries fixed by two anchor vertices and candidate images at the same
///   distance from the centroid, each vertex sent to its nearest vertex, kept when that is a
///   bijection within the tolerance (edges need not be preserved).
/// Throws InputError when the positions do not match the topology.
SymmetryGroup find_symmetry_group(const Topology& topology, const Positions& positions,
                                  const SymmetryOptions& options = {});

/// The attacker's shortcut for surfaces of revolution: the axis from the principal moments (the
/// one whose moment differs most from the other two, through the centroid), the largest fold N
/// (2..64) whose turn by 2π/N pairs every vertex with a distinct vertex at an RMS distance within
/// `tolerance` (fraction of the bbox side; a pair at most 3× that apart), and, with `reflections`,
/// the N mirror planes through the axis when one fits as well (a plane through the vertex farthest
/// from the axis, or half a turn beside it). Vertex maps by nearest vertices (paired greedily), no
/// connectivity needed. The identity alone when no fold fits.
SymmetryGroup revolution_group(const Positions& positions, double tolerance,
                               bool reflections = true);

/// The average over the group: y_i = c + (1/|G|) Σ_g R_gᵀ (x_σg(i) − c), #V by 3. For the
/// exactly symmetric original this is the identity; on a marked copy it removes every part of
/// the mark that the group does not leave invariant. InputError on a size mismatch.
Positions symmetrise(const Positions& positions, const SymmetryGroup& group);

/// Hex SHA-256 of the group's maps (sorted), so a verifier can check it found the same group.
std::string group_digest(const SymmetryGroup& group);

/// For people and reports: order, rotations (and the largest number about one axis, N-fold),
/// reflections, rotatory reflections, worst residual.
struct GroupSummary {
  std::size_t order = 1, rotations = 0, reflections = 0, rotoreflections = 0;
  std::size_t fold = 1;  ///< largest cyclic rotation group about one axis
  double worst_rms = 0;  ///< fraction of the bbox side
  std::string text;      ///< e.g. "order 48: 24-fold axis, 23 rotations, 24 reflections"
};
GroupSummary summarise(const SymmetryGroup& group);
nlohmann::json group_json(const SymmetryGroup& group);

}  // namespace cagemark
