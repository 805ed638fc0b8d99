// The only translation unit that includes Spectra: it is slow to compile (~30 s), so everything
// else in the module talks to it through eigensolvers.h.
#include <Spectra/SymEigsShiftSolver.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <string>

#include "core/error.h"
#include "core/prf.h"
#include "spectral/eigensolvers.h"

namespace cagemark::detail {

namespace {

SpMat shifted(const SpMat& L, double sigma) {
  SpMat identity(L.rows(), L.cols());
  identity.setIdentity();
  return L - sigma * identity;
}

/// y = P (L − σI)⁻¹ P x with P = I − Z Zᵀ, Z the eigenvectors found so far. Spectra's own
/// SparseSymShiftSolve uses SparseLU, slower than LDLᵀ on these positive definite systems, and
/// cannot deflate. The deflated directions get Ritz value 0, so they are never selected.
class DeflatedShiftInvert {
 public:
  using Scalar = double;
  DeflatedShiftInvert(const Eigen::SimplicialLDLT<SpMat>& ldlt, const Eigen::MatrixXd& z)
      : ldlt_(ldlt), z_(z) {}
  Eigen::Index rows() const { return z_.rows(); }
  Eigen::Index cols() const { return z_.rows(); }
  void set_shift(double) {}  // the factorisation of L − σI is done once, by PartialEigensolver
  void perform_op(const double* x_in, double* y_out) const {
    Eigen::Map<const Eigen::VectorXd> x(x_in, rows());
    Eigen::Map<Eigen::VectorXd> y(y_out, rows());
    if (z_.cols() == 0) {
      y = ldlt_.solve(x);
      return;
    }
    Eigen::VectorXd px = x - z_ * (z_.transpose() * x);
    y = ldlt_.solve(px);
    y -= z_ * (z_.transpose() * y);
  }

 private:
  const Eigen::SimplicialLDLT<SpMat>& ldlt_;
  const Eigen::MatrixXd& z_;
};

/// Q with orthonormal columns spanning Y, by Cholesky QR twice: the second pass repairs the
/// orthogonality the first loses to rounding (cond(Y)² · eps); Y is well conditioned here.
Eigen::MatrixXd orthonormalise(Eigen::MatrixXd y) {
  for (int pass = 0; pass < 2; ++pass) {
    const Eigen::MatrixXd gram = y.transpose() * y;
    Eigen::LLT<Eigen::MatrixXd> llt(gram);
    if (llt.info() != Eigen::Success)
      throw InternalError(
          "partial eigensolver: the Ritz vectors are linearly dependent "
          "(Cholesky QR failed); the Lanczos result is unusable");
    const Eigen::MatrixXd u = llt.matrixU();
    u.triangularView<Eigen::Upper>().solveInPlace<Eigen::OnTheRight>(y);
  }
  return y;
}

}  // namespace

PartialEigensolver::PartialEigensolver(const SpMat& L, double shift) : L_(L), shift_(shift) {
  ldlt_.compute(shifted(L, shift));
  if (ldlt_.info() != Eigen::Success)
    throw InternalError("sparse LDLT factorisation of L - sigma*I failed (sigma = " +
                        std::to_string(shift) + ", " + std::to_string(L.rows()) + " vertices)");
}

EigenPairs PartialEigensolver::lowest(Eigen::Index nev, const Eigen::MatrixXd& found,
                                      std::uint64_t start_seed) const {
  const Eigen::Index n = L_.rows(), m = found.cols();
  if (nev < 1 || nev + m > n - 2)
    throw InternalError("partial eigensolver asked for " + std::to_string(nev) +
                        " eigenpairs beyond " + std::to_string(m) + " found ones on " +
                        std::to_string(n) +
                        " vertices; it needs 1 <= nev and nev + found <= n - 2");
  // Subspace twice the wanted size (ARPACK's advice): on torus grids of 10k and 100k vertices
  // 1.5× and 2× cost the same (±10 %), 1.3× and 2.6× more; 2× is large enough that the one-vector
  // Krylov space rarely misses a copy of a repeated eigenvalue (those that are missed are recovered
  // by the next, deflated call).
  const Eigen::Index ncv = std::min(n - m, 2 * nev + 1);
  DeflatedShiftInvert op(ldlt_, found);
  Spectra::SymEigsShiftSolver<DeflatedShiftInvert> solver(op, nev, ncv, shift_);

  // Our own deterministic start vector, projected off the found space (a different seed per call,
  // so a repeated call does not retrace the same Krylov space).
  DetRng rng(0x7370656374726131ULL ^ start_seed);
  Eigen::VectorXd start(n);
  for (Eigen::Index i = 0; i < n; ++i) start[i] = rng.uniform(-0.5, 0.5);
  if (m > 0) start -= found * (found.transpose() * start);
  Eigen::Index nconv = 0;
  try {
    solver.init(start.data());
    nconv = solver.compute(Spectra::SortRule::LargestMagn, max_restarts, tolerance,
                           Spectra::SortRule::SmallestAlge);
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {  // Spectra reports misuse and breakdowns as std exceptions
    throw InternalError(std::string("partial eigensolver (Spectra) failed: ") + e.what());
  }
  if (solver.info() != Spectra::CompInfo::Successful)
    throw InternalError("partial eigensolver (Spectra shift-invert Lanczos) did not converge: " +
                        std::to_string(nconv) + " of " + std::to_string(nev) +
                        " eigenpairs after " + std::to_string(solver.num_iterations()) +
                        " restarts (ncv = " + std::to_string(ncv) + ", " + std::to_string(n) +
                        " vertices)");
  EigenPairs out;
  out.values = solver.eigenvalues();
  out.vectors = solver.eigenvectors();
  return out;
}

EigenPairs PartialEigensolver::refine(const Eigen::MatrixXd& v,
                                      const Eigen::VectorXd& values) const {
  // Inverse iteration multiplies the component of column i along eigenvector j by
  // (λ_i − σ)/(λ_j − σ), damping what Lanczos left of the unwanted spectrum. Rescaling by
  // (λ_i − σ) keeps Y ≈ V, so Cholesky QR stays accurate.
  Eigen::MatrixXd y = ldlt_.solve(v);
  for (Eigen::Index i = 0; i < y.cols(); ++i) y.col(i) *= (values[i] - shift_);
  const Eigen::MatrixXd q = orthonormalise(std::move(y));
  // Rayleigh–Ritz with L itself: the best eigenpairs in span(Q), eigenvalue errors quadratic in
  // the vector errors.
  const Eigen::MatrixXd lq = L_ * q;
  Eigen::MatrixXd projected = q.transpose() * lq;
  projected = (0.5 * (projected + projected.transpose())).eval();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> small(projected);
  if (small.info() != Eigen::Success)
    throw InternalError("Rayleigh-Ritz step of the partial eigensolver did not converge");
  EigenPairs out;
  out.values = small.eigenvalues();
  out.vectors = q * small.eigenvectors();
  return out;
}

Eigen::Index PartialEigensolver::count_below(double tau) const {
  // L − τI has the pattern of L − σI, so the fill-reducing ordering is computed only once.
  if (!inertia_analysed_) {
    inertia_.analyzePattern(shifted(L_, shift_));
    inertia_analysed_ = true;
  }
  Eigen::SimplicialLDLT<SpMat>& ldlt = inertia_;
  ldlt.factorize(shifted(L_, tau));
  if (ldlt.info() != Eigen::Success)
    throw InternalError("inertia count: LDLT of L - tau*I broke down (tau = " +
                        std::to_string(tau) + "); cannot prove the partial spectrum complete");
  return static_cast<Eigen::Index>((ldlt.vectorD().array() < 0.0).count());
}

}  // namespace cagemark::detail
