#pragma once
/// \file invariant.h
/// The group-invariant displacement fields of a cage: where a symmetry-aware mark goes.
///
/// Averaging a cage over its symmetry group (σ_g, R_g) maps a displacement d to
/// (1/|G|) Σ_g R_gᵀ d_σg(i): the orthogonal projection onto the fields the group leaves
/// invariant. A mark made of such fields (the *carriers*) survives symmetrisation exactly; a
/// spectral mark keeps only ~1/|G| of its energy. The invariant fields are about 3·#V/|G|
/// dimensions; the carriers are their lowest-frequency part under the vector Laplacian, the
/// counterpart of the spectral layout's low coefficients.
///
/// Carriers are canonical: their span's orthonormal basis is fixed by a public probe rule
/// (projected probes, QR with a positive diagonal), so embed and verify derive the same
/// carriers from the same cage.
#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <cstddef>
#include <vector>

#include "mesh/cage.h"
#include "symmetry/group.h"

namespace cagemark {

struct InvariantCarriers {
  /// Unit-norm, mutually orthogonal displacement fields, one per column, 3·#V rows (axis-major:
  /// row axis·#V + i is vertex i's coordinate), each left unchanged by the group average.
  Eigen::MatrixXd fields;
  /// Dimension of the invariant displacement fields outside the group-invariant similarity
  /// motions (what the carriers are chosen from): about 3·#V/|G|.
  std::size_t invariant_dimension = 0;
  /// Rayleigh quotient (vector Laplacian) of the last carrier: how high in frequency they reach.
  double top_eigenvalue = 0;
  /// Orthonormal basis (columns, 3·#V rows, sparse: one orbit each) of every invariant field,
  /// similarity motions included: what the group average projects onto.
  Eigen::SparseMatrix<double> space;
  std::size_t size() const { return static_cast<std::size_t>(fields.cols()); }
};

/// Seed of the first carrier probe (probe j uses kCarrierProbeSeed + j).
constexpr std::uint64_t kCarrierProbeSeed = 0x63616765'696e7631ULL;  // "cageinv1"

/// Largest invariant dimension solved for (a dense eigenproblem of that size: ~10 s at 2500);
/// a larger one — a big cage with a small group — has no carriers (the layout falls back).
constexpr std::size_t kMaxInvariantDimension = 2500;

/// The `count` lowest-frequency invariant carriers of a cage: of the displacement fields the
/// group average leaves unchanged (built orbit by orbit: the average of one vertex's unit
/// displacements; exactly invariant, whether or not a map is an automorphism — a pawn's pole is
/// capped by 12 quads, its rings have 24 vertices) and orthogonal to the invariant similarity
/// motions (translation along an axis, a twist, a uniform scale: registration would remove
/// them), the eigenvectors of the vector Laplacian L ⊗ I₃ restricted to them, lowest first —
/// the invariant counterpart of the spectral band, solved on a space |G| times smaller than the
/// cage's. `count` is extended to the end of an eigenvalue cluster (tolerance
/// `cluster_tolerance`) unless `exact`, then the span put in a canonical basis (public probes),
/// so embed and verify derive the same carriers. Fewer when the space is smaller; none above
/// kMaxInvariantDimension. InternalError when the group's maps do not match the cage.
InvariantCarriers invariant_carriers(const Topology& topology, const Positions& positions,
                                     const SymmetryGroup& group, std::size_t count,
                                     double cluster_tolerance, bool exact);

/// Σ_j amplitude_j · carrier_j as #V × 3 displacements.
Positions carrier_delta(const InvariantCarriers& c, const std::vector<double>& amplitude);

/// ⟨diff, carrier_j⟩ for every carrier (diff: #V × 3 displacements).
std::vector<double> carrier_projections(const InvariantCarriers& c, const Positions& diff);

/// d minus its projection onto every invariant field (c.space): the part of a displacement that
/// the group average removes (#V × 3).
Positions remove_invariant(const InvariantCarriers& c, const Positions& d);

/// The group average of a displacement field (#V × 3): (1/|G|) Σ_g R_gᵀ d_σg(i).
Positions average_displacement(const Positions& d, const SymmetryGroup& group);

}  // namespace cagemark
