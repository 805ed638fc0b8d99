#pragma once
/// \file invariant.h
/// The group-invariant part of a cage's spectral coefficient space.
///
/// A graph automorphism σ commutes with the Laplacian, so it maps every eigenspace onto itself:
/// P_σ W_c = W_c M_c with M_c = W_cᵀ P_σ W_c orthogonal (W_c: the basis columns of one cluster,
/// canonical.h). A displacement D = W Δ (Δ: coefficients, columns x, y, z) is then averaged by
/// the group as Δ ↦ (1/|G|) Σ_g M_g Δ R_g, cluster by cluster. That map is the orthogonal
/// projection onto the coefficient patterns the group leaves invariant; its range, per cluster,
/// is spanned by the *carriers* below. A mark made of carriers survives symmetrisation exactly.
///
/// Carriers are canonical: the range's orthonormal basis is fixed by the same public probe rule
/// as the eigenbasis itself (projected probes, QR with a positive diagonal), so embed and verify
/// (and two builds) derive the same carriers from the same cage.
#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "spectral/basis.h"
#include "symmetry/group.h"

namespace cagemark {

struct InvariantCarriers {
  /// Unit-norm, mutually orthogonal displacement fields, one per column, 3·#V rows (axis-major:
  /// row axis·#V + i is vertex i's coordinate), each left unchanged by the group average.
  Eigen::MatrixXd fields;
  std::size_t band_columns = 0;  ///< basis columns analysed (from the first non-null column)
  /// Largest distance of the band-share eigenvalues from 0 or 1: ~1e-12 when the band is every
  /// non-null column or the group's maps are automorphisms (which commute with the Laplacian);
  /// larger when carriers reach above a partial band.
  double projection_error = 0;
  std::size_t size() const { return static_cast<std::size_t>(fields.cols()); }
};

/// Seed of the first carrier probe (probe j uses kCarrierProbeSeed + j).
constexpr std::uint64_t kCarrierProbeSeed = 0x63616765'696e7631ULL;  // "cageinv1"

/// The invariant carriers of basis columns [first, basis.size()) (first = the null dimension:
/// translations are never carriers). The invariant displacement fields are built orbit by orbit
/// (the group average of one vertex's unit displacements); of their span, the directions with
/// at least half their energy in the band are kept, in a canonical basis. They are exactly
/// invariant (a map need not be an automorphism: a pawn's pole is capped by 12 quads, its rings
/// have 24 vertices). `cluster_tolerance` is unused (kept for the interface). InternalError when
/// the group's maps do not match the basis' vertex count.
InvariantCarriers invariant_carriers(const SpectralBasis& basis, std::size_t first,
                                     const SymmetryGroup& group, double cluster_tolerance);

/// Σ_j amplitude_j · carrier_j as #V × 3 displacements.
Positions carrier_delta(const InvariantCarriers& c, const std::vector<double>& amplitude);

/// ⟨diff, carrier_j⟩ for every carrier (diff: #V × 3 displacements).
std::vector<double> carrier_projections(const InvariantCarriers& c, const Positions& diff);

/// The group average of a displacement field (#V × 3): (1/|G|) Σ_g R_gᵀ d_σg(i).
Positions average_displacement(const Positions& d, const SymmetryGroup& group);

}  // namespace cagemark
