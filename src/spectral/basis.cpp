#include "spectral/basis.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>
#include <vector>

#include "core/error.h"
#include "spectral/canonical.h"
#include "spectral/eigensolvers.h"
#include "spectral/laplacian.h"

namespace cagemark {

namespace {

using detail::EigenPairs;
using Index = Eigen::Index;

/// End (exclusive) of the cluster that holds column `last`, scanning gaps forward through the
/// `values` computed so far. A result equal to values.size() means the cluster may go on past
/// what was computed.
std::size_t cluster_end(const Eigen::VectorXd& values, std::size_t last, std::size_t null_dim,
                        double tolerance) {
  if (last < null_dim) return null_dim;
  std::size_t e = last + 1;
  while (e < static_cast<std::size_t>(values.size()) &&
         values[static_cast<Index>(e)] - values[static_cast<Index>(e - 1)] < tolerance)
    ++e;
  return e;
}

/// Extra eigenpairs requested beyond the `need` kept ones, so that the last kept cluster is
/// (usually) complete and the slowest-converging Ritz pairs are not among those kept. On 10k-vertex
/// torus grids (need 104) 10 extra cost ~25 % less than 20; a cluster that is cut or has a
/// missed copy then costs one more, small, deflated round (~15 % of the first).
Index sparse_extra(std::size_t need) {
  return static_cast<Index>(std::max<std::size_t>(10, need / 10));
}

struct Truncated {
  EigenPairs pairs;
  std::string solver;
};

Truncated keep(const EigenPairs& pairs, std::size_t end, std::string solver) {
  const auto k = static_cast<Index>(end);
  EigenPairs kept;
  kept.values = pairs.values.head(k);
  kept.vectors = pairs.vectors.leftCols(k);
  return {std::move(kept), std::move(solver)};
}

/// found ∪ more, sorted by eigenvalue.
EigenPairs merge(const EigenPairs& found, const EigenPairs& more) {
  const Index a = found.values.size(), m = a + more.values.size();
  Eigen::VectorXd values(m);
  values << found.values, more.values;
  std::vector<Index> order(static_cast<std::size_t>(m));
  std::iota(order.begin(), order.end(), Index{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](Index i, Index j) { return values[i] < values[j]; });
  EigenPairs out;
  out.values.resize(m);
  out.vectors.resize(more.vectors.rows(), m);
  for (Index c = 0; c < m; ++c) {
    const Index i = order[static_cast<std::size_t>(c)];
    out.values[c] = values[i];
    out.vectors.col(c) = i < a ? found.vectors.col(i) : more.vectors.col(i - a);
  }
  return out;
}

Truncated solve_dense(const Eigen::SparseMatrix<double>& L, std::size_t need, bool all,
                      std::size_t null_dim, const SpectralOptions& o) {
  const auto n = static_cast<std::size_t>(L.rows());
  if (n > o.dense_limit_vertices)
    throw CapacityError("the cage has " + std::to_string(n) + " vertices; computing " +
                        (all ? std::string("all") : std::to_string(need)) +
                        " of its Laplacian eigenvectors needs the dense eigensolver, which is "
                        "limited to " +
                        std::to_string(o.dense_limit_vertices) +
                        " vertices; request fewer spectral coefficients (at most about a third "
                        "of the vertex count) so that the partial solver can be used");
  EigenPairs pairs = detail::dense_eigenpairs(L);
  const std::size_t end =
      all ? n : cluster_end(pairs.values, need - 1, null_dim, o.cluster_tolerance);
  return keep(pairs, end, "dense");
}

/// Partial solve, extended until the last kept cluster is provably complete: it must end before
/// the last computed eigenvalue, and Sylvester's inertia must count exactly that many eigenvalues
/// below the gap that ends it. Lanczos from one start vector can miss copies of a repeated
/// eigenvalue (seen on torus grids: 7 of 8 copies on 100×100); a missed copy, like a cluster cut
/// at the end of the computed range, is recovered by a further Lanczos run deflated by the
/// vectors already found. Returns false when the request outgrows what a partial solver can do.
bool solve_sparse(const Eigen::SparseMatrix<double>& L, std::size_t need, const Components& comps,
                  const SpectralOptions& o, Truncated& out) {
  const std::size_t null_dim = comps.count;
  const Index n = L.rows();
  const Index extra = sparse_extra(need);
  detail::PartialEigensolver solver(L);
  solver.tolerance = o.sparse_tolerance;
  // The null space is known exactly, so Lanczos starts deflated by it and searches only the rest
  // (a cage of many parts would otherwise have a highly repeated eigenvalue 0 for Lanczos to find).
  EigenPairs found;
  found.vectors = null_space_basis(comps);
  found.values = Eigen::VectorXd::Zero(found.vectors.cols());
  Index want = static_cast<Index>(need - null_dim) + extra;
  bool refined = false;
  std::size_t certified = 0;  // cluster end proven complete by the inertia count (0: none yet)
  constexpr int kRounds = 12;
  for (int round = 0; round < kRounds; ++round) {
    if (want > 0) {
      if (want + found.values.size() > n - 2) return false;
      found = merge(found, solver.lowest(want, found.vectors, static_cast<std::uint64_t>(round)));
      refined = false;
      want = 0;
    }
    const std::size_t end = cluster_end(found.values, need - 1, null_dim, o.cluster_tolerance);
    if (end == static_cast<std::size_t>(found.values.size())) {  // the cluster may go on
      want = extra;
      continue;
    }
    if (end != certified) {
      const double tau =
          0.5 * (found.values[static_cast<Index>(end - 1)] + found.values[static_cast<Index>(end)]);
      const Index below = solver.count_below(tau);
      if (below < static_cast<Index>(end))
        throw InternalError("partial eigensolver returned " + std::to_string(end) +
                            " eigenvalues below " + std::to_string(tau) + " but L has only " +
                            std::to_string(below) + " (spurious Ritz values)");
      if (below > static_cast<Index>(end)) {  // copies were missed below the gap
        want = below - static_cast<Index>(end) + std::max<Index>(8, extra / 2);
        continue;
      }
      certified = end;
    }
    if (!refined) {  // refinement moves eigenvalues by ~1e-13: re-check the cluster end after it
      found = solver.refine(found.vectors, found.values);
      refined = true;
      continue;
    }
    out = keep(found, end, "sparse");
    return true;
  }
  throw InternalError("partial eigensolver could not certify the lowest " + std::to_string(need) +
                      " Laplacian eigenpairs of the " + std::to_string(n) + "-vertex cage in " +
                      std::to_string(kRounds) +
                      " rounds (eigenspaces kept being cut or missed); use the dense solver");
}

}  // namespace

SpectralBasis compute_basis(const Topology& t, std::size_t usable, const SpectralOptions& o) {
  if (!(o.cluster_tolerance > 0.0) || !std::isfinite(o.cluster_tolerance))
    throw UsageError("spectral cluster tolerance must be a positive number, got " +
                     std::to_string(o.cluster_tolerance));
  if (!(o.sparse_tolerance > 0.0 && o.sparse_tolerance < 1e-3))
    throw UsageError("sparse eigensolver tolerance must be in (0, 1e-3), got " +
                     std::to_string(o.sparse_tolerance));
  const Components comps = component_labels(t);
  const std::size_t n = t.num_vertices, c = comps.count;
  const std::size_t available = n - c;
  const bool all = usable == kAllEigenvectors || usable == available;
  if (!all && usable > available)
    throw CapacityError("the cage has " + std::to_string(n) + " vertices in " + std::to_string(c) +
                        " connected component(s), so only " + std::to_string(available) +
                        " non-constant Laplacian eigenvectors (spectral coefficients per axis); " +
                        std::to_string(usable) + " are needed");
  const std::size_t need = all ? n : c + usable;
  const Eigen::SparseMatrix<double> L = laplacian(t);

  Truncated result;
  bool done = false;
  if (!all && n > 0 && need < n) {
    const bool want_sparse =
        o.solver == SpectralOptions::Solver::Sparse ||
        (o.solver == SpectralOptions::Solver::Auto && n > o.dense_max_vertices &&
         // A partial solve of a third of the spectrum or more costs as much as the dense one.
         3 * (need + static_cast<std::size_t>(sparse_extra(need))) <= n);
    if (want_sparse) done = solve_sparse(L, need, comps, o, result);
  }
  if (!done) result = solve_dense(L, need, all, c, o);

  SpectralBasis b;
  b.null_dimension = c;
  b.solver = std::move(result.solver);
  b.eigenvalues = std::move(result.pairs.values);
  b.vectors = std::move(result.pairs.vectors);
  // The null space is known exactly (component indicators); replacing the solver's approximation
  // removes one source of solver dependence. A solver that did not find c near-zero eigenvalues
  // has failed (the Laplacian's null space is exactly the span of the indicators).
  const double scale = 1.0 + (b.size() > 0 ? b.eigenvalues.cwiseAbs().maxCoeff() : 0.0);
  for (std::size_t i = 0; i < c; ++i)
    if (std::abs(b.eigenvalues[static_cast<Index>(i)]) > 1e-8 * scale)
      throw InternalError("eigensolver returned eigenvalue " +
                          std::to_string(b.eigenvalues[static_cast<Index>(i)]) + " at position " +
                          std::to_string(i) + " but the cage has " + std::to_string(c) +
                          " connected components, so the first " + std::to_string(c) +
                          " eigenvalues must be 0");
  if (c > 0) {
    b.vectors.leftCols(static_cast<Index>(c)) = null_space_basis(comps);
    b.eigenvalues.head(static_cast<Index>(c)).setZero();
  }
  canonicalise(b.eigenvalues, b.vectors, c, o.cluster_tolerance);
  return b;
}

Eigen::MatrixXd coefficients(const SpectralBasis& b, const Positions& p) {
  if (static_cast<std::size_t>(p.rows()) != b.num_vertices())
    throw InputError("positions have " + std::to_string(p.rows()) +
                     " rows but the spectral basis "
                     "was built for " +
                     std::to_string(b.num_vertices()) + " vertices");
  return b.vectors.transpose() * p;
}

Positions apply_delta(const SpectralBasis& b, const Positions& p,
                      const Eigen::MatrixXd& delta_coefficients) {
  if (static_cast<std::size_t>(p.rows()) != b.num_vertices())
    throw InputError("positions have " + std::to_string(p.rows()) +
                     " rows but the spectral basis "
                     "was built for " +
                     std::to_string(b.num_vertices()) + " vertices");
  if (static_cast<std::size_t>(delta_coefficients.rows()) != b.size() ||
      delta_coefficients.cols() != 3)
    throw InternalError("apply_delta: coefficient change is " +
                        std::to_string(delta_coefficients.rows()) + " by " +
                        std::to_string(delta_coefficients.cols()) + " but the basis needs " +
                        std::to_string(b.size()) + " by 3");
  Positions out = p;
  out.noalias() += b.vectors * delta_coefficients;
  return out;
}

}  // namespace cagemark
