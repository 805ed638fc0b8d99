#pragma once
/// \file eigensolvers.h
/// Internal to the spectral module: the raw eigensolvers behind compute_basis. They return
/// eigenpairs in ascending order but neither canonical nor with the exact null space; basis.cpp
/// does that. Only sparse_solver.cpp includes Spectra (its TU takes ~30 s to compile).
#include <Eigen/Core>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <cstdint>

namespace cagemark::detail {

using SpMat = Eigen::SparseMatrix<double>;

struct EigenPairs {
  Eigen::VectorXd values;   ///< k, ascending
  Eigen::MatrixXd vectors;  ///< #V by k, orthonormal columns
};

/// All #V eigenpairs of the symmetric matrix L by a dense self-adjoint solver (O(#V³) time,
/// 2 #V² doubles of memory).
EigenPairs dense_eigenpairs(const SpMat& L);

/// Lowest eigenpairs of a positive semi-definite sparse L by shift-invert Lanczos (Spectra) on
/// (L − σI)⁻¹, σ < 0 so that L − σI is positive definite although L is singular. The LDLᵀ
/// factorisation is computed once and shared by every call.
class PartialEigensolver {
 public:
  /// Factorises L − σI. Throws InternalError if the factorisation fails. Keeps a reference to L.
  explicit PartialEigensolver(const SpMat& L, double shift = -1e-3);

  /// The `nev` lowest eigenpairs of L on the orthogonal complement of span(found) (found: #V by
  /// m, orthonormal columns, may have 0 columns), i.e. the next eigenpairs after those found, plus
  /// any copies of repeated eigenvalues that earlier calls missed. Needs nev + m ≤ #V − 2.
  /// Throws InternalError when Lanczos does not converge.
  EigenPairs lowest(Eigen::Index nev, const Eigen::MatrixXd& found, std::uint64_t start_seed) const;

  /// One step of inverse subspace iteration on span(v) followed by a Rayleigh–Ritz projection with
  /// L: brings Lanczos vectors to ~1e-13 of the exact eigenvectors. `values` are v's Ritz values.
  EigenPairs refine(const Eigen::MatrixXd& v, const Eigen::VectorXd& values) const;

  /// Number of eigenvalues of L below tau (Sylvester's law of inertia: negative pivots of an
  /// LDLᵀ factorisation of L − tau·I). Proves that no eigenvalue below a gap was missed.
  Eigen::Index count_below(double tau) const;

  double tolerance = 1e-10;  ///< Spectra's relative tolerance on the shift-inverted Ritz values
  Eigen::Index max_restarts = 1000;

 private:
  const SpMat& L_;
  double shift_;
  Eigen::SimplicialLDLT<SpMat> ldlt_;
  mutable Eigen::SimplicialLDLT<SpMat> inertia_;  // symbolic analysis reused by count_below
  mutable bool inertia_analysed_ = false;
};

}  // namespace cagemark::detail
