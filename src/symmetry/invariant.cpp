#include "symmetry/invariant.h"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <string>

#include "core/error.h"
#include "core/prf.h"
#include "spectral/laplacian.h"

namespace cagemark {

namespace {

using Index = Eigen::Index;

/// Kept: an orbit's averaged unit displacements whose singular value is at least this share of
/// the largest (a vertex on a mirror plane or on the axis keeps only the directions its
/// stabiliser fixes).
constexpr double kKeep = 0.5;

/// Canonical orthonormal basis of span(U) (orthonormal columns): Q of QR(U Uᵀ G) with R's
/// diagonal positive, G the public probes; independent of which basis of the span U is.
Eigen::MatrixXd canonical_span(const Eigen::MatrixXd& U) {
  const Index dim = U.rows(), r = U.cols();
  if (r == 0) return U;
  Eigen::MatrixXd G(dim, r);
  for (Index j = 0; j < r; ++j) {
    DetRng rng(kCarrierProbeSeed + static_cast<std::uint64_t>(j));
    for (Index i = 0; i < dim; ++i) G(i, j) = rng.uniform(-1.0, 1.0);
  }
  const Eigen::MatrixXd B = U * (U.transpose() * G);
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(B);
  Eigen::MatrixXd Q = qr.householderQ() * Eigen::MatrixXd::Identity(dim, r);
  const Eigen::MatrixXd Rm = qr.matrixQR().topRows(r).triangularView<Eigen::Upper>();
  const double scale = std::max(1.0, Rm.diagonal().cwiseAbs().maxCoeff());
  for (Index i = 0; i < r; ++i) {
    if (std::abs(Rm(i, i)) < 1e-8 * scale)
      throw InternalError(
          "invariant carriers are not well defined: probe " + std::to_string(i + 1) +
          " is (numerically) orthogonal to the invariant space; please report this cage");
    if (Rm(i, i) < 0) Q.col(i) = -Q.col(i);
  }
  return Q;
}

Positions as_positions(const Eigen::VectorXd& f, Index n) {
  Positions p(n, 3);
  for (int axis = 0; axis < 3; ++axis) p.col(axis) = f.segment(axis * n, n);
  return p;
}

Eigen::VectorXd as_field(const Positions& p) {
  const Index n = p.rows();
  Eigen::VectorXd f(3 * n);
  for (int axis = 0; axis < 3; ++axis) f.segment(axis * n, n) = p.col(axis);
  return f;
}

/// Orthonormal basis of the invariant displacement fields, orbit by orbit: the group average of
/// a unit displacement of one vertex of each orbit along x, y and z, orthonormalised (fields of
/// different orbits have disjoint supports). The stabiliser of the vertex leaves 0-3 of them.
Eigen::SparseMatrix<double> orbit_fields(const SymmetryGroup& g, Index n) {
  std::vector<bool> seen(static_cast<std::size_t>(n), false);
  std::vector<Eigen::Triplet<double>> entries;
  Index columns = 0;
  for (Index i0 = 0; i0 < n; ++i0) {
    if (seen[static_cast<std::size_t>(i0)]) continue;
    std::vector<Index> orbit;
    for (const SymmetryElement& e : g.elements) {
      // σ maps vertex i to σ(i); the orbit of i0 is every vertex some σ sends onto i0, and back.
      const Index j = e.map[static_cast<std::size_t>(i0)];
      if (!seen[static_cast<std::size_t>(j)])
        seen[static_cast<std::size_t>(j)] = true, orbit.push_back(j);
    }
    Eigen::MatrixXd F = Eigen::MatrixXd::Zero(3 * static_cast<Index>(orbit.size()), 3);
    // The average of a unit displacement e_axis of i0: vertex i gets R_gᵀ e_axis / |G| for
    // every g with σ_g(i) = i0.
    std::vector<Index> slot(static_cast<std::size_t>(n), -1);
    for (std::size_t k = 0; k < orbit.size(); ++k)
      slot[static_cast<std::size_t>(orbit[k])] = static_cast<Index>(k);
    const double w = 1.0 / static_cast<double>(g.elements.size());
    for (const SymmetryElement& e : g.elements)
      for (std::size_t k = 0; k < orbit.size(); ++k)
        if (e.map[static_cast<std::size_t>(orbit[k])] == static_cast<std::uint32_t>(i0))
          for (int axis = 0; axis < 3; ++axis)
            for (int c = 0; c < 3; ++c)
              F(c * static_cast<Index>(orbit.size()) + static_cast<Index>(k), axis) +=
                  w * e.R(axis, c);
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(F, Eigen::ComputeThinU);
    const double top = svd.singularValues()(0);
    for (Index j = 0; j < svd.singularValues().size(); ++j) {
      if (!(svd.singularValues()(j) > kKeep * top) || !(top > 0)) continue;
      for (std::size_t k = 0; k < orbit.size(); ++k)
        for (int c = 0; c < 3; ++c) {
          const double v =
              svd.matrixU()(c * static_cast<Index>(orbit.size()) + static_cast<Index>(k), j);
          if (v != 0) entries.emplace_back(c * n + orbit[k], columns, v);
        }
      ++columns;
    }
  }
  Eigen::SparseMatrix<double> Q(3 * n, columns);
  Q.setFromTriplets(entries.begin(), entries.end());
  return Q;
}

/// The similarity motions about `centre` as 3·#V fields (axis-major): three translations,
/// three rotations, one uniform scale.
Eigen::MatrixXd similarity_fields(const Positions& p, const Eigen::Vector3d& centre) {
  const Index n = p.rows();
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(3 * n, 7);
  for (Index i = 0; i < n; ++i) {
    const Eigen::Vector3d x = p.row(i).transpose() - centre;
    for (int a = 0; a < 3; ++a) {
      S(a * n + i, a) = 1.0;
      const Eigen::Vector3d twist = Eigen::Vector3d::Unit(a).cross(x);
      for (int c = 0; c < 3; ++c) S(c * n + i, 3 + a) = twist[c];
      S(a * n + i, 6) = x[a];
    }
  }
  return S;
}

/// Orthonormal basis (columns) of the coordinates, in the invariant fields Q, of the invariant
/// fields orthogonal to every similarity motion: the complement of span(Qᵀ S).
Eigen::MatrixXd free_coordinates(const Eigen::SparseMatrix<double>& Q, const Eigen::MatrixXd& S) {
  const Eigen::MatrixXd C = Eigen::MatrixXd(Q.transpose() * S);
  const Index nb = C.rows();
  if (nb == 0) return Eigen::MatrixXd(0, 0);
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(C);
  qr.setThreshold(1e-9);
  const Index rank = qr.rank();
  const Eigen::MatrixXd full = qr.householderQ() * Eigen::MatrixXd::Identity(nb, nb);
  return full.rightCols(nb - rank);
}

/// Qᵀ (L ⊗ I₃) Q: the vector Laplacian on the invariant fields' coordinates.
Eigen::MatrixXd restricted_laplacian(const Eigen::SparseMatrix<double>& L,
                                     const Eigen::SparseMatrix<double>& Q) {
  const Index n = L.rows();
  Eigen::MatrixXd R = Eigen::MatrixXd::Zero(Q.cols(), Q.cols());
  for (int axis = 0; axis < 3; ++axis) {
    const Eigen::SparseMatrix<double> Qa = Q.middleRows(axis * n, n);
    R += Eigen::MatrixXd(Eigen::SparseMatrix<double>(Qa.transpose()) * (L * Qa));
  }
  return R;
}

}  // namespace

Positions average_displacement(const Positions& d, const SymmetryGroup& g) {
  if (g.elements.empty()) return d;
  Positions sum = Positions::Zero(d.rows(), 3);
  for (const SymmetryElement& e : g.elements)
    for (Index i = 0; i < d.rows(); ++i)
      sum.row(i) += d.row(e.map[static_cast<std::size_t>(i)]) * e.R;
  return sum / static_cast<double>(g.elements.size());
}

InvariantCarriers invariant_carriers(const Topology& topology, const Positions& positions,
                                     const SymmetryGroup& group, std::size_t count,
                                     double cluster_tolerance, bool exact) {
  InvariantCarriers out;
  const Index n = positions.rows();
  out.fields.resize(3 * n, 0);
  if (group.elements.empty() || count == 0) return out;
  if (static_cast<Index>(topology.num_vertices) != n)
    throw InternalError("invariant_carriers: topology and positions differ in vertex count");
  for (const SymmetryElement& e : group.elements)
    if (static_cast<Index>(e.map.size()) != n)
      throw InternalError("invariant_carriers: a group map has " + std::to_string(e.map.size()) +
                          " entries for a " + std::to_string(n) + "-vertex cage");
  const Eigen::SparseMatrix<double> Q = orbit_fields(group, n);
  out.space = Q;
  if (static_cast<std::size_t>(Q.cols()) > kMaxInvariantDimension + 7) {
    out.invariant_dimension = static_cast<std::size_t>(Q.cols());
    return out;
  }
  const Eigen::MatrixXd Z = free_coordinates(Q, similarity_fields(positions, group.centre));
  out.invariant_dimension = static_cast<std::size_t>(Z.cols());
  if (Z.cols() == 0 || out.invariant_dimension > kMaxInvariantDimension) return out;
  const Eigen::MatrixXd Lz = Z.transpose() * (restricted_laplacian(laplacian(topology), Q) * Z);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(Lz);
  const Eigen::VectorXd& values = eig.eigenvalues();
  // Per-component translations of a disconnected cage sit at 0 like the global ones.
  const double floor = 1e-9 * std::max(1.0, values.cwiseAbs().maxCoeff());
  Index first = 0;
  while (first < values.size() && values[first] < floor) ++first;
  Index last = std::min<Index>(values.size(), first + static_cast<Index>(count));
  if (!exact)
    while (last < values.size() && last > first &&
           values[last] - values[last - 1] < cluster_tolerance)
      ++last;
  if (last <= first) return out;
  out.top_eigenvalue = values[last - 1];
  const Eigen::MatrixXd U = Q * (Z * eig.eigenvectors().middleCols(first, last - first));
  out.fields = canonical_span(U);
  return out;
}

Positions remove_invariant(const InvariantCarriers& c, const Positions& d) {
  if (3 * d.rows() != c.space.rows())
    throw InternalError("remove_invariant: displacements have " + std::to_string(d.rows()) +
                        " rows, the invariant fields " + std::to_string(c.space.rows() / 3));
  const Eigen::VectorXd f = as_field(d);
  const Eigen::VectorXd inside = c.space * (c.space.transpose() * f);
  return as_positions(f - inside, d.rows());
}

Positions carrier_delta(const InvariantCarriers& c, const std::vector<double>& amplitude) {
  if (amplitude.size() != c.size())
    throw InternalError("carrier_delta: " + std::to_string(amplitude.size()) + " amplitudes for " +
                        std::to_string(c.size()) + " carriers");
  const Eigen::VectorXd a =
      Eigen::Map<const Eigen::VectorXd>(amplitude.data(), static_cast<Index>(amplitude.size()));
  return as_positions(c.fields * a, c.fields.rows() / 3);
}

std::vector<double> carrier_projections(const InvariantCarriers& c, const Positions& diff) {
  if (3 * diff.rows() != c.fields.rows())
    throw InternalError("carrier_projections: displacements have " + std::to_string(diff.rows()) +
                        " rows, carriers " + std::to_string(c.fields.rows() / 3));
  const Eigen::VectorXd p = c.fields.transpose() * as_field(diff);
  return std::vector<double>(p.data(), p.data() + p.size());
}

}  // namespace cagemark
