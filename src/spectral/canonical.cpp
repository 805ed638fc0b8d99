#include "spectral/canonical.h"

#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <string>

#include "core/error.h"
#include "core/prf.h"

namespace cagemark {

std::vector<std::pair<std::size_t, std::size_t>> eigen_clusters(const Eigen::VectorXd& eigenvalues,
                                                                std::size_t null_dimension,
                                                                double tolerance) {
  const auto k = static_cast<std::size_t>(eigenvalues.size());
  if (null_dimension > k)
    throw InternalError("eigen_clusters: null dimension " + std::to_string(null_dimension) +
                        " exceeds the " + std::to_string(k) + " eigenvalues given");
  std::vector<std::pair<std::size_t, std::size_t>> clusters;
  // The null space is exact (component indicators), so it is one cluster whatever the size of
  // the first non-zero eigenvalue: on a long path graph λ_1 can be below the tolerance.
  if (null_dimension > 0) clusters.emplace_back(0, null_dimension);
  std::size_t begin = null_dimension;
  for (std::size_t i = null_dimension + 1; i <= k; ++i) {
    if (i == k ||
        eigenvalues[static_cast<Eigen::Index>(i)] - eigenvalues[static_cast<Eigen::Index>(i - 1)] >=
            tolerance) {
      clusters.emplace_back(begin, i);
      begin = i;
    }
  }
  return clusters;
}

Eigen::MatrixXd canonical_probes(std::size_t n, std::size_t d) {
  Eigen::MatrixXd g(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(d));
  // One generator per column, so g_j does not depend on how many probes a caller asks for.
  for (std::size_t j = 0; j < d; ++j) {
    DetRng rng(kProbeSeed + j);
    for (std::size_t i = 0; i < n; ++i)
      g(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = rng.uniform(-1.0, 1.0);
  }
  return g;
}

void canonicalise(const Eigen::VectorXd& eigenvalues, Eigen::MatrixXd& vectors,
                  std::size_t null_dimension, double tolerance) {
  if (vectors.cols() != eigenvalues.size())
    throw InternalError("canonicalise: " + std::to_string(vectors.cols()) + " vectors but " +
                        std::to_string(eigenvalues.size()) + " eigenvalues");
  const auto clusters = eigen_clusters(eigenvalues, null_dimension, tolerance);
  std::size_t widest = 0;
  for (const auto& [b, e] : clusters) widest = std::max(widest, e - b);
  const Eigen::MatrixXd g = canonical_probes(static_cast<std::size_t>(vectors.rows()), widest);

  for (const auto& [b, e] : clusters) {
    const auto d = static_cast<Eigen::Index>(e - b);
    auto block = vectors.middleCols(static_cast<Eigen::Index>(b), d);
    const Eigen::MatrixXd m = block.transpose() * g.leftCols(d);
    Eigen::HouseholderQR<Eigen::MatrixXd> qr(m);
    Eigen::MatrixXd q = qr.householderQ();
    const Eigen::MatrixXd r = qr.matrixQR().triangularView<Eigen::Upper>();
    // Householder QR leaves the signs of R's diagonal arbitrary; flipping column i of Q with
    // row i of R makes the factorisation the unique one with a positive diagonal.
    const double scale = std::max(1.0, r.diagonal().cwiseAbs().maxCoeff());
    for (Eigen::Index i = 0; i < d; ++i) {
      // |R_ii| is the probe's reach into the eigenspace beyond the earlier probes; a typical
      // value is ~0.5 (a unit vector against uniform(−1,1) entries). Near zero, the rotation
      // would amplify solver noise without bound.
      if (std::abs(r(i, i)) < 1e-8 * scale)
        throw InternalError("canonical basis is not well defined: probe " + std::to_string(i + 1) +
                            " is (numerically) orthogonal to the eigenspace of columns " +
                            std::to_string(b) + ".." + std::to_string(e - 1) +
                            "; please report this cage");
      if (r(i, i) < 0) q.col(i) = -q.col(i);
    }
    block = (block * q).eval();
  }
}

}  // namespace cagemark
