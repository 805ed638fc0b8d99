#pragma once
/// \file canonical.h
/// The canonical, solver-independent form of a Laplacian eigenbasis.
///
/// An eigensolver returns each eigenvector only up to sign, and each eigenspace of a repeated
/// eigenvalue (common on symmetric cages such as a torus grid) only up to an arbitrary
/// orthogonal rotation. cagemark fixes both by one public rule:
///
/// 1. **Clusters.** The null space (the first `null_dimension` columns, one per connected
///    component) is one cluster. The remaining eigenvalues, ascending, are split wherever two
///    consecutive values differ by at least `tolerance` (absolute), so clusters chain: a run of
///    gaps all below `tolerance` is one cluster however wide it is in total.
/// 2. **Probes.** g_1, g_2, … are fixed public pseudo-random vectors of length #V:
///    g_j[i] = the i-th draw of DetRng(kProbeSeed + j − 1).uniform(−1, 1), i = 0..#V−1.
///    Every cluster uses the same g_1..g_d (d = its size).
/// 3. **Rotation.** For a cluster with orthonormal basis U (#V by d), M = Uᵀ [g_1 … g_d]
///    (d by d) is factored M = Q R with R's diagonal positive; the canonical block is U Q.
///    If U' = U O for any orthogonal O then M' = Oᵀ M, Q' = Oᵀ Q and U' Q' = U Q: the result
///    does not depend on which basis of the eigenspace the solver returned. For d = 1 this is
///    the sign rule ⟨w, g_1⟩ > 0.
///
/// The rule fails (the result becomes solver-dependent) only when M is singular, i.e. a probe
/// is orthogonal to an eigenspace, which has probability zero for generic cages, or when two
/// solvers put a gap on different sides of `tolerance`; the basis digest (digest.h) catches both.
#include <Eigen/Core>
#include <cstdint>
#include <utility>
#include <vector>

namespace cagemark {

/// Seed of the first canonical probe vector g_1 (g_j uses kProbeSeed + j − 1).
constexpr std::uint64_t kProbeSeed = 0x63616765'62617331ULL;  // "cagebas1"

/// Half-open column ranges [begin, end) of the clusters described above, covering
/// [0, eigenvalues.size()). `eigenvalues` must be ascending; null_dimension ≤ its size.
std::vector<std::pair<std::size_t, std::size_t>> eigen_clusters(const Eigen::VectorXd& eigenvalues,
                                                                std::size_t null_dimension,
                                                                double tolerance);

/// The probe vectors [g_1 … g_d] as a #V by d matrix (n = #V).
Eigen::MatrixXd canonical_probes(std::size_t n, std::size_t d);

/// Rotates every cluster of `vectors` (#V by k, orthonormal columns, ascending `eigenvalues`
/// of size k) into its canonical form, in place. Throws InternalError if a cluster's probe
/// matrix is numerically singular (the canonical form would not be well defined).
void canonicalise(const Eigen::VectorXd& eigenvalues, Eigen::MatrixXd& vectors,
                  std::size_t null_dimension, double tolerance);

}  // namespace cagemark
