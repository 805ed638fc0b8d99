#include "lod/band_fill.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <string>
#include <vector>

#include "core/error.h"

namespace cagemark {

Positions band_fill(const Positions& reference, const Positions& measured,
                    const Eigen::VectorXd& weights, const MarkBand& band, double ridge) {
  const Eigen::Index n = reference.rows();
  if (band.empty() || band.vectors->rows() != n || measured.rows() != n || weights.size() != n)
    throw InternalError("band_fill: " + std::to_string(n) + " reference rows, " +
                        std::to_string(measured.rows()) + " measured, " +
                        std::to_string(weights.size()) + " weights, band of " +
                        std::to_string(band.vectors ? band.vectors->rows() : 0) + " rows");
  const Eigen::Index m = band.vectors->cols() - band.first;
  const auto E = band.vectors->rightCols(m);
  // EᵀWE = base·I + Σ_v (w_v − base)·e_v e_vᵀ for orthonormal columns: with base the weight most
  // rows share (the survivors' 1 or the projections' weight), only the other rows cost m² each.
  std::size_t at_max = 0;
  const double w_max = weights.maxCoeff(), w_min = weights.minCoeff();
  for (Eigen::Index v = 0; v < n; ++v) at_max += weights[v] == w_max;
  const double base = 2 * at_max >= static_cast<std::size_t>(n) ? w_max : w_min;
  std::vector<Eigen::Index> rows;
  for (Eigen::Index v = 0; v < n; ++v)
    if (weights[v] != base) rows.push_back(v);
  Eigen::MatrixXd N = base * Eigen::MatrixXd::Identity(m, m);
  constexpr std::size_t kBlock = 1024;  // rows gathered per rank update
  for (std::size_t i = 0; i < rows.size(); i += kBlock) {
    const std::size_t count = std::min(kBlock, rows.size() - i);
    Eigen::MatrixXd block(static_cast<Eigen::Index>(count), m);
    Eigen::VectorXd w(static_cast<Eigen::Index>(count));
    for (std::size_t k = 0; k < count; ++k) {
      block.row(static_cast<Eigen::Index>(k)) = E.row(rows[i + k]);
      w[static_cast<Eigen::Index>(k)] = weights[rows[i + k]] - base;
    }
    N.noalias() += block.transpose() * w.asDiagonal() * block;
  }
  const Eigen::MatrixXd b = E.transpose() * (weights.asDiagonal() * (measured - reference));
  const double trace = N.trace();
  if (!(trace > 0)) return reference;  // nothing measured: no displacement at all
  N.diagonal().array() += ridge * trace / static_cast<double>(m);
  const Eigen::MatrixXd delta = N.ldlt().solve(b);
  Positions out = reference;
  out.noalias() += E * delta;
  return out;
}

}  // namespace cagemark
