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

namespace cagemark {

namespace {

using Index = Eigen::Index;

/// Kept: eigenvalues of an average at least this (an average is a projection: 0 or 1 exactly
/// for automorphisms; the share of a pattern's energy that survives, otherwise).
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

}  // namespace

Positions average_displacement(const Positions& d, const SymmetryGroup& g) {
  if (g.elements.empty()) return d;
  Positions sum = Positions::Zero(d.rows(), 3);
  for (const SymmetryElement& e : g.elements)
    for (Index i = 0; i < d.rows(); ++i)
      sum.row(i) += d.row(e.map[static_cast<std::size_t>(i)]) * e.R;
  return sum / static_cast<double>(g.elements.size());
}

InvariantCarriers invariant_carriers(const SpectralBasis& basis, std::size_t first,
                                     const SymmetryGroup& group, double /*cluster_tolerance*/) {
  InvariantCarriers out;
  const Index n = basis.vectors.rows(), k = basis.vectors.cols();
  if (first > static_cast<std::size_t>(k))
    throw InternalError("invariant_carriers: first column beyond the basis");
  out.band_columns = static_cast<std::size_t>(k) - first;
  out.fields.resize(3 * n, 0);
  if (group.elements.empty()) return out;
  for (const SymmetryElement& e : group.elements)
    if (static_cast<Index>(e.map.size()) != n)
      throw InternalError("invariant_carriers: a group map has " + std::to_string(e.map.size()) +
                          " entries for a " + std::to_string(n) + "-vertex basis");
  const Eigen::SparseMatrix<double> Q = orbit_fields(group, n);
  // P = [Q_xᵀ W, Q_yᵀ W, Q_zᵀ W] (W: the band): PᵀP holds the band's share of the invariant
  // fields' energy; its eigenvectors v with λ >= 1/2 give the carriers Q P v / √λ. For a band of
  // every non-null column that is every invariant field but the translations.
  const Index d = static_cast<Index>(out.band_columns);
  const Eigen::MatrixXd W = basis.vectors.rightCols(d);
  Eigen::MatrixXd P(Q.cols(), 3 * d);
  for (int axis = 0; axis < 3; ++axis)
    P.middleCols(axis * d, d) =
        Eigen::SparseMatrix<double>(Q.middleRows(axis * n, n)).transpose() * W;
  // The smaller of P Pᵀ (invariant fields) and Pᵀ P (band coordinates) has the same non-zero
  // eigenvalues; its eigenvectors give the carriers either way.
  const bool by_fields = P.rows() <= P.cols();
  const Eigen::MatrixXd C =
      by_fields ? Eigen::MatrixXd(P * P.transpose()) : Eigen::MatrixXd(P.transpose() * P);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(C);
  std::vector<Index> kept;
  for (Index i = 0; i < C.rows(); ++i) {
    const double l = eig.eigenvalues()[i];
    out.projection_error = std::max(out.projection_error, std::min(std::abs(l), std::abs(l - 1.0)));
    if (l >= kKeep) kept.push_back(i);
  }
  Eigen::MatrixXd V(C.rows(), static_cast<Index>(kept.size()));
  for (std::size_t j = 0; j < kept.size(); ++j)
    V.col(static_cast<Index>(j)) = eig.eigenvectors().col(kept[j]);
  if (!by_fields)
    for (std::size_t j = 0; j < kept.size(); ++j)
      V.col(static_cast<Index>(j)) /= std::sqrt(eig.eigenvalues()[kept[j]]);
  const Eigen::MatrixXd U = by_fields ? Eigen::MatrixXd(Q * V) : Eigen::MatrixXd(Q * (P * V));
  out.fields = canonical_span(U);
  return out;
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
