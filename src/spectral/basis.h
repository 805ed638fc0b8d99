#pragma once
/// \file basis.h
/// The spectral basis of a cage (paper Section 3.1): eigenvectors of the combinatorial
/// Laplacian L = D − A (laplacian.h) in ascending eigenvalue order, in the canonical form of
/// canonical.h, and the projections of positions on it (the spectra P, Q, R of Eq. 4).
///
/// The basis depends on topology only; build it once per cage and reuse it for embedding and
/// extraction. It is deterministic: the same topology gives the same basis bit for bit with the
/// same solver, and to ~1e-10 between the dense and the sparse solver.
#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <string>

#include "mesh/cage.h"

namespace cagemark {

struct SpectralOptions {
  enum class Solver {
    Auto,  ///< dense up to dense_max_vertices (or when most of the spectrum is wanted), else sparse
    Dense,   ///< full dense self-adjoint solve, O(#V³)
    Sparse,  ///< Spectra shift-invert Lanczos for the lowest eigenpairs; falls back to dense when
             ///< the request is too close to #V for a partial solver (SpectralBasis::solver says
             ///< so)
  };
  Solver solver = Solver::Auto;
  /// Auto: the dense solver is used up to this many vertices. Measured with usable = 103 on
  /// torus grids (2 cores, loaded): dense and sparse both take ~0.07 s at 300–500 vertices; at
  /// 750 dense takes 0.24 s, sparse 0.08 s; at 2000, 4.4 s against 0.2 s.
  std::size_t dense_max_vertices = 500;
  /// The dense solver is never run above this many vertices (it needs 2·8·#V² bytes and O(#V³)
  /// time); a request that would need it throws CapacityError.
  std::size_t dense_limit_vertices = 8000;
  /// Eigenvalues closer than this (absolute, chained through consecutive gaps) form one
  /// eigenspace; see canonical.h. Must be > 0.
  double cluster_tolerance = 1e-6;
  /// Sparse path: Spectra's relative convergence tolerance on the shift-inverted Ritz values.
  /// With the refinement step that follows, 1e-10 leaves eigen-residuals ‖Lw − λw‖ ≈ 4e-12 on a
  /// 10k-vertex torus grid (1e-12: 2e-15, for ~25 % more time).
  double sparse_tolerance = 1e-10;
};

/// The lowest eigenpairs of a cage's Laplacian, canonical (canonical.h).
struct SpectralBasis {
  Eigen::VectorXd eigenvalues;  ///< k, ascending; the first null_dimension are exactly 0
  Eigen::MatrixXd vectors;      ///< #V by k, orthonormal columns (to ~1e-13)
  std::size_t null_dimension =
      0;               ///< leading zero eigenvalues = connected components; never modulated
  std::string solver;  ///< "dense" or "sparse": the solver that produced it
  std::size_t size() const { return static_cast<std::size_t>(eigenvalues.size()); }  ///< k
  std::size_t num_vertices() const { return static_cast<std::size_t>(vectors.rows()); }
  /// k − null_dimension: columns that may carry a watermark.
  std::size_t usable() const { return size() - null_dimension; }
};

/// `usable` value that asks for the whole spectrum (all #V columns; forces the dense solver).
constexpr std::size_t kAllEigenvectors = SIZE_MAX;

/// The lowest eigenpairs of laplacian(t): the null space plus at least `usable` more columns,
/// extended to the end of the eigenspace (cluster) that contains the last requested one, so the
/// result is complete and identical whichever solver runs. usable == kAllEigenvectors gives all
/// #V columns.
/// Throws CapacityError if the cage has fewer than `usable` non-null eigenvectors (#V minus the
/// number of connected components; the message gives both), or if the request needs the dense
/// solver above dense_limit_vertices; UsageError for a non-positive cluster_tolerance;
/// InternalError if an eigensolver fails to converge or to find the complete spectrum.
SpectralBasis compute_basis(const Topology& t, std::size_t usable,
                            const SpectralOptions& options = {});

/// Spectral coefficients of positions: k by 3, column c = Wᵀ X_c over the basis columns W
/// (P, Q, R of the paper's Eq. 4 for X = x, y, z). Row i belongs to eigenvalue i.
/// Throws InputError if p does not have #V rows.
Eigen::MatrixXd coefficients(const SpectralBasis& b, const Positions& p);

/// Positions after changing the coefficients by `delta_coefficients` (k by 3):
/// p + W · delta. Components of p outside the computed columns are kept unchanged, so for a full
/// basis this equals W · (coefficients(b, p) + delta). Throws InputError if p does not have #V
/// rows, InternalError if delta is not k by 3.
Positions apply_delta(const SpectralBasis& b, const Positions& p,
                      const Eigen::MatrixXd& delta_coefficients);

}  // namespace cagemark
