#include <Eigen/Eigenvalues>

#include "core/error.h"
#include "spectral/eigensolvers.h"

namespace cagemark::detail {

EigenPairs dense_eigenpairs(const Eigen::SparseMatrix<double>& L) {
  EigenPairs out;
  if (L.rows() == 0) {
    out.vectors.resize(0, 0);
    return out;
  }
  const Eigen::MatrixXd dense = Eigen::MatrixXd(L);
  // Eigen's tridiagonal QR returns eigenvalues in ascending order already.
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(dense, Eigen::ComputeEigenvectors);
  if (es.info() != Eigen::Success)
    throw InternalError("dense eigensolver did not converge on the " + std::to_string(L.rows()) +
                        "-vertex cage Laplacian");
  out.values = es.eigenvalues();
  out.vectors = es.eigenvectors();
  return out;
}

}  // namespace cagemark::detail
