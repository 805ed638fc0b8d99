#include "lod/band_fill.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <string>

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
  // Normal equations accumulated in row blocks: no #V-by-m weighted copy of the basis.
  Eigen::MatrixXd N = Eigen::MatrixXd::Zero(m, m), b = Eigen::MatrixXd::Zero(m, 3);
  constexpr Eigen::Index kBlock = 2048;
  for (Eigen::Index i = 0; i < n; i += kBlock) {
    const Eigen::Index rows = std::min(kBlock, n - i);
    const Eigen::MatrixXd weighted =
        weights.segment(i, rows).asDiagonal() * E.middleRows(i, rows);
    N.noalias() += weighted.transpose() * E.middleRows(i, rows);
    b.noalias() +=
        weighted.transpose() * (measured.middleRows(i, rows) - reference.middleRows(i, rows));
  }
  const double trace = N.trace();
  if (!(trace > 0)) return reference;  // nothing measured: no displacement at all
  N.diagonal().array() += ridge * trace / static_cast<double>(m);
  const Eigen::MatrixXd delta = N.ldlt().solve(b);
  Positions out = reference;
  out.noalias() += E * delta;
  return out;
}

}  // namespace cagemark
