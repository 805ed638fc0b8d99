#include "watermark/mark.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "watermark/codec.h"
#include "watermark/detection.h"
#include "watermark/invariant_layout.h"
#include "watermark/plan.h"

namespace cagemark {

std::string cage_salt(const Cage& cage) {
  Digest d = cage_hash(cage);
  return to_hex(d.data(), 16);
}

namespace {

CageAnalysis analyse(const Cage& cage, std::size_t usable, const SpectralOptions& spectral,
                     const BasisSource& basis = {}) {
  CageAnalysis a;
  a.normalisation = normalisation_of(cage.positions);
  a.basis = basis ? basis(cage.topology, usable) : compute_basis(cage.topology, usable, spectral);
  a.coefficients = coefficients(a.basis, normalise(cage.positions, a.normalisation));
  return a;
}

/// Rows per original vertex -> rows the analysis uses (the split's, when there is one).
Positions analysis_rows(const CageAnalysis& a, const Positions& p) {
  return a.split ? split_rows(p, *a.split) : p;
}

}  // namespace

Prepared prepare_cage(const Cage& input, const WatermarkOptions& options,
                      const SpectralOptions& spectral) {
  const MarkingCage marking = marking_cage(input);
  const Cage& cage = marking.cage;
  const std::size_t n = cage.num_vertices();
  const std::size_t null_dim = connected_components(cage.topology);
  const std::size_t available = n > null_dim ? n - null_dim : 0;
  const bool dense =
      spectral.solver == SpectralOptions::Solver::Dense ||
      (spectral.solver == SpectralOptions::Solver::Auto && n <= spectral.dense_max_vertices);
  Prepared p;
  try {
    p.plan = resolve_code(options, n, null_dim, available, dense);
  } catch (const CapacityError& e) {
    if (!marking.split) throw;
    throw CapacityError("non-manifold " + std::to_string(input.num_vertices()) +
                        "-vertex cage, marked on its manifold split: " + e.what());
  }
  p.plan.salt = cage_salt(input);  // the input's digest: the split has no say in the tables
  p.analysis = analyse(cage, p.plan.used(), spectral);
  p.analysis.split = marking.split;
  if (p.analysis.basis.null_dimension != null_dim)
    throw InternalError("basis null dimension " + std::to_string(p.analysis.basis.null_dimension) +
                        " differs from the cage's " + std::to_string(null_dim) +
                        " connected components");
  plan_strengths(p.plan, p.analysis.coefficients, n, options.T);
  plan_invariant(cage, options, spectral, p);
  return p;
}

CageAnalysis analyse_for_plan(const Cage& input, Plan& plan, const SpectralOptions& spectral) {
  return analyse_for_plan(input, plan, spectral, BasisSource{});
}

CageAnalysis analyse_for_plan(const Cage& input, Plan& plan, const SpectralOptions& spectral,
                              const BasisSource& basis) {
  const MarkingCage marking = marking_cage(input);
  const Cage& original = marking.cage;
  CageAnalysis a = analyse(original, plan.used(), spectral, basis);
  a.split = marking.split;
  if (a.basis.null_dimension != plan.first_column)
    throw RecordError("the record's cage has " + std::to_string(a.basis.null_dimension) +
                      " connected components but the record says " +
                      std::to_string(plan.first_column));
  const double recorded_gradient = plan.lff_gradient;
  plan_strengths(plan, a.coefficients, original.num_vertices(), plan.T);
  if (std::abs(plan.lff_gradient - recorded_gradient) > 1e-9 * (1 + std::abs(recorded_gradient)))
    throw RecordError("the LFF gradient recomputed from the record's cage (" +
                      std::to_string(plan.lff_gradient) + ") differs from the recorded one (" +
                      std::to_string(recorded_gradient) + ")");
  if (plan.layout == Layout::Invariant) analyse_invariant(original, plan, a, spectral);
  return a;
}

Positions embed_positions(const Cage& cage, const Prepared& prepared, const Bits& message,
                          const Bytes& key) {
  const Plan& plan = prepared.plan;
  const CageAnalysis& a = prepared.analysis;
  KeyedTables t = keyed_tables(plan, key, message);
  Bits codeword = encode_message(plan, message, t);
  Positions normalised = normalise(analysis_rows(a, cage.positions), a.normalisation);
  Positions marked;
  if (plan.layout == Layout::Invariant) {
    marked =
        denormalise(normalised + invariant_delta(plan, a.carriers, codeword, t), a.normalisation);
  } else {
    Eigen::MatrixXd delta = Eigen::MatrixXd::Zero(a.basis.size(), 3);
    delta.middleRows(static_cast<Eigen::Index>(plan.first_column),
                     static_cast<Eigen::Index>(plan.used())) = modulation_delta(plan, codeword, t);
    marked = denormalise(apply_delta(a.basis, normalised, delta), a.normalisation);
  }
  // The file has one position per original vertex: its copies' mean (mesh/manifold_split.h).
  return a.split ? merge_rows(marked, *a.split) : marked;
}

Extraction extract(const Plan& plan, const CageAnalysis& a, const Positions& original_rows,
                   const Bytes& key, const Bits& expected) {
  Positions expanded;
  const Positions& suspect =
      a.split ? (expanded = split_rows(original_rows, *a.split)) : original_rows;
  if (static_cast<std::size_t>(suspect.rows()) != static_cast<std::size_t>(a.basis.vectors.rows()))
    throw InternalError("suspect has " + std::to_string(suspect.rows()) +
                        " vertices, the reference " + std::to_string(a.basis.vectors.rows()));
  KeyedTables t = keyed_tables(plan, key, expected);
  // Both cages on the reference basis, in the reference's normalised frame (Sec. 3.5.2).
  Extraction e;
  if (plan.layout == Layout::Invariant) {
    e.soft = invariant_soft(plan, a.carriers, normalise(suspect, a.normalisation) - a.original, t);
  } else {
    const Eigen::MatrixXd c_hat = coefficients(a.basis, normalise(suspect, a.normalisation));
    e.soft = soft_codeword(plan,
                           (c_hat - a.coefficients)
                               .middleRows(static_cast<Eigen::Index>(plan.first_column),
                                           static_cast<Eigen::Index>(plan.used())),
                           t);
  }
  e.decoded = decode_message(plan, e.soft, t);
  e.bound_to = expected;
  e.bits_total = plan.bits;
  e.bits_matched = count_equal(e.decoded, expected);
  e.bit_error_rate =
      static_cast<double>(e.bits_total - e.bits_matched) / static_cast<double>(e.bits_total);
  e.correlation = correlation_percent(e.bits_matched, e.bits_total);
  e.false_alarm_probability = false_alarm_probability(e.bits_matched, e.bits_total);
  // A suspect whose coefficients equal the original's carries no signal at all: every soft value
  // is an erasure and the decoder's tie-breaking, not the suspect, picks the bits. Report that
  // as "no mark" (probability 1) rather than let an all-zero message match an unmarked cage.
  double peak = 0;
  for (double v : e.soft) peak = std::max(peak, std::abs(v));
  if (peak < 1e-9) {
    e.false_alarm_probability = 1.0;
    e.no_signal = true;
  }
  Bits expected_code = encode_message(plan, expected, t);
  double s = 0;
  for (std::size_t i = 0; i < e.soft.size(); ++i) s += e.soft[i] * (expected_code[i] ? 1.0 : -1.0);
  e.mark_strength = e.soft.empty() ? 0 : s / static_cast<double>(e.soft.size());
  return e;
}

double decoding_confidence(const Plan& plan, const Extraction& e, const Bytes& key) {
  if (e.soft.empty()) return 0;
  const Bits code = encode_message(plan, e.decoded, keyed_tables(plan, key, e.bound_to));
  if (code.size() != e.soft.size())
    throw InternalError("decoding_confidence: code word and soft word differ in length");
  double agree = 0, power = 0;
  for (std::size_t i = 0; i < e.soft.size(); ++i) {
    agree += e.soft[i] * (code[i] ? 1.0 : -1.0);
    power += e.soft[i] * e.soft[i];
  }
  if (!(power > 0)) return 0;
  const double n = static_cast<double>(e.soft.size());
  return (agree / n) / std::sqrt(power / n);
}

Bits decoded_as(const Plan& plan, const Extraction& e, const Bytes& key, const Bits& message) {
  if (!plan.scramble || !plan.bind_message || message == e.bound_to) return e.decoded;
  const Bits from = scramble_mask(plan, key, e.bound_to), to = scramble_mask(plan, key, message);
  Bits out = e.decoded;
  for (std::size_t i = 0; i < out.size(); ++i) out[i] ^= static_cast<std::uint8_t>(from[i] ^ to[i]);
  return out;
}

}  // namespace cagemark
