#pragma once
/// \file band_fill.h
/// Missing rows of a displacement filled from the rows that were measured, within the band a mark
/// can occupy. A level of detail keeps some of the cage's vertices exactly where the mark put
/// them and removes the others; a removed vertex's position on the simplified surface carries the
/// simplifier's chordal error, much larger than the mark, so it is a poor measurement. The mark
/// is a combination of a few spectral basis columns: those coefficients are estimated by
/// weighted, ridge-regularised least squares on the measured rows, and the cage is rebuilt from
/// them. A coefficient the measured rows do not determine is pulled towards zero (no mark), so
/// the decoder sees less confidence where data is missing, never invented evidence.
#include <Eigen/Core>

#include "mesh/cage.h"

namespace cagemark {

/// The basis columns a mark can occupy: columns [first, vectors.cols()) of `vectors`
/// (#V(reference) rows, orthonormal columns).
struct MarkBand {
  const Eigen::MatrixXd* vectors = nullptr;
  Eigen::Index first = 0;
  bool empty() const { return vectors == nullptr || first >= vectors->cols(); }
};

/// reference + E·δ, δ = argmin Σ_v w_v ‖reference_v + (E·δ)_v − measured_v‖² + λ‖δ‖² over the
/// band's columns E, λ = ridge · trace(EᵀWE) / #columns. `measured` and `reference` are #V by 3
/// in the reference's frame and vertex order; `weights` #V, ≥ 0 (0: missing). InternalError on
/// mismatched sizes.
Positions band_fill(const Positions& reference, const Positions& measured,
                    const Eigen::VectorXd& weights, const MarkBand& band, double ridge);

}  // namespace cagemark
