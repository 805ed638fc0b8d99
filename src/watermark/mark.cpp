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

namespace {

/// The spectral mark's change of coefficients (basis columns × 3, normalised units) for `plan`
/// (layout Spectral).
Eigen::MatrixXd spectral_delta(const Plan& plan, const CageAnalysis& a, const Bits& message,
                               const Bytes& key) {
  const KeyedTables t = keyed_tables(plan, key, message);
  Eigen::MatrixXd delta = Eigen::MatrixXd::Zero(a.basis.size(), 3);
  delta.middleRows(static_cast<Eigen::Index>(plan.first_column),
                   static_cast<Eigen::Index>(plan.used())) =
      modulation_delta(plan, encode_message(plan, message, t), t);
  return delta;
}

/// The invariant layout's displacement: the carriers' mark plus the spectral one (at
/// √(1 − share)) less its invariant part, so the two are orthogonal.
Positions hybrid_delta(const Plan& plan, const CageAnalysis& a, const Bits& message,
                       const Bytes& key) {
  const Plan cp = carrier_part(plan);
  const KeyedTables t = keyed_tables(cp, key, message);
  Positions d = invariant_delta(cp, a.carriers, encode_message(cp, message, t), t);
  if (plan.carrier_share < 1)
    d += std::sqrt(1 - plan.carrier_share) *
         remove_invariant(a.carriers,
                          a.basis.vectors * spectral_delta(spectral_part(plan), a, message, key));
  return d;
}

/// Decoded bits, counts and probabilities of a soft code word read with `plan`.
Extraction read_soft(const Plan& plan, std::vector<double> soft, const KeyedTables& t,
                     const Bits& expected) {
  Extraction e;
  e.soft = std::move(soft);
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

/// The spectral mark read from the change of coefficients `c` (basis columns × 3).
Extraction extract_spectral(const Plan& plan, const Eigen::MatrixXd& c, const Bytes& key,
                            const Bits& expected) {
  const KeyedTables t = keyed_tables(plan, key, expected);
  return read_soft(plan,
                   soft_codeword(plan,
                                 c.middleRows(static_cast<Eigen::Index>(plan.first_column),
                                              static_cast<Eigen::Index>(plan.used())),
                                 t),
                   t, expected);
}

/// The two marks of an invariant-layout plan, each read with its own plan.
struct HybridReading {
  Extraction carriers, spectral;
};

HybridReading read_hybrid(const Plan& plan, const CageAnalysis& a, const Positions& diff,
                          const Bytes& key, const Bits& expected) {
  const Plan cp = carrier_part(plan);
  const KeyedTables t = keyed_tables(cp, key, expected);
  HybridReading r;
  r.carriers = read_soft(cp, invariant_soft(cp, a.carriers, diff, t), t, expected);
  r.carriers.part = MarkPart::Carriers;
  if (plan.carrier_share < 1) {
    r.spectral = extract_spectral(spectral_part(plan),
                                  a.basis.vectors.transpose() * remove_invariant(a.carriers, diff),
                                  key, expected);
    r.spectral.part = MarkPart::Spectral;
  }
  return r;
}

/// Public seed of the noise words behind null_confidence.
constexpr std::uint64_t kNullConfidenceSeed = 0x6e756c6c'636f6e66ULL;  // "nullconf"
constexpr int kNullConfidenceDraws = 16;

/// Where decoding_confidence sits for soft words of noise alone (the mean of 16 Gaussian words
/// from a public seed) under `part`'s code: ~0.4 for the convolutional codes, ~0.8 for the
/// uncoded message (each bit is then its own best decoding).
double null_confidence(const Plan& part, const Bytes& key) {
  const Bits zeros(part.bits, 0);
  const KeyedTables t = keyed_tables(part, key, zeros);
  DetRng rng(kNullConfidenceSeed);
  double sum = 0;
  for (int d = 0; d < kNullConfidenceDraws; ++d) {
    std::vector<double> soft(part.code_length);
    for (double& v : soft) v = rng.normal();
    sum += decoding_confidence(part, read_soft(part, std::move(soft), t, zeros), key);
  }
  return sum / kNullConfidenceDraws;
}

/// A reading's confidence as a share of the way from its code's noise level to an intact mark
/// (1): comparable between the two marks' codes. Blind: no expected message involved.
double excess_confidence(const Plan& part, const Extraction& e, const Bytes& key) {
  const double floor = null_confidence(part, key);
  return (decoding_confidence(part, e, key) - floor) / std::max(1e-9, 1 - floor);
}

/// Both marks read; the one whose confidence stands further above its code's noise level is
/// kept. The choice is blind, so the kept reading's probability needs no correction (as for a
/// symmetric cage's candidate maps).
Extraction extract_hybrid(const Plan& plan, const CageAnalysis& a, const Positions& diff,
                          const Bytes& key, const Bits& expected) {
  HybridReading r = read_hybrid(plan, a, diff, key, expected);
  if (plan.carrier_share >= 1) return r.carriers;
  const bool spectral = excess_confidence(spectral_part(plan), r.spectral, key) >
                        excess_confidence(carrier_part(plan), r.carriers, key);
  return spectral ? std::move(r.spectral) : std::move(r.carriers);
}

}  // namespace

Positions embed_positions(const Cage& cage, const Prepared& prepared, const Bits& message,
                          const Bytes& key) {
  const Plan& plan = prepared.plan;
  const CageAnalysis& a = prepared.analysis;
  const Positions normalised = normalise(analysis_rows(a, cage.positions), a.normalisation);
  const Positions marked =
      plan.layout == Layout::Invariant
          ? denormalise(normalised + hybrid_delta(plan, a, message, key), a.normalisation)
          : denormalise(apply_delta(a.basis, normalised, spectral_delta(plan, a, message, key)),
                        a.normalisation);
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
  // Both cages on the reference basis, in the reference's normalised frame (Sec. 3.5.2).
  const Positions normalised = normalise(suspect, a.normalisation);
  if (plan.layout == Layout::Invariant)
    return extract_hybrid(plan, a, normalised - a.original, key, expected);
  return extract_spectral(plan, coefficients(a.basis, normalised) - a.coefficients, key, expected);
}

Plan part_plan(const Plan& plan, const Extraction& e) {
  switch (e.part) {
    case MarkPart::Carriers:
      return carrier_part(plan);
    case MarkPart::Spectral:
      return spectral_part(plan);
    case MarkPart::Whole:
      break;
  }
  return plan;
}

double decoding_confidence(const Plan& plan, const Extraction& e, const Bytes& key) {
  if (e.soft.empty()) return 0;
  const Plan p = part_plan(plan, e);
  const Bits code = encode_message(p, e.decoded, keyed_tables(p, key, e.bound_to));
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

double blind_confidence(const Plan& plan, const CageAnalysis& a, const Positions& suspect,
                        const Bytes& key) {
  const Bits zeros(plan.bits, 0);  // sets bits_matched only, which no confidence reads
  if (plan.layout != Layout::Invariant)
    return decoding_confidence(plan, extract(plan, a, suspect, key, zeros), key);
  Positions expanded;
  const Positions& rows = a.split ? (expanded = split_rows(suspect, *a.split)) : suspect;
  const HybridReading r =
      read_hybrid(plan, a, normalise(rows, a.normalisation) - a.original, key, zeros);
  const double c = excess_confidence(carrier_part(plan), r.carriers, key);
  if (plan.carrier_share >= 1) return c;
  return std::max(c, excess_confidence(spectral_part(plan), r.spectral, key));
}

Bits decoded_as(const Plan& plan, const Extraction& e, const Bytes& key, const Bits& message) {
  if (!plan.scramble || !plan.bind_message || message == e.bound_to) return e.decoded;
  const Bits from = scramble_mask(plan, key, e.bound_to), to = scramble_mask(plan, key, message);
  Bits out = e.decoded;
  for (std::size_t i = 0; i < out.size(); ++i) out[i] ^= static_cast<std::uint8_t>(from[i] ^ to[i]);
  return out;
}

}  // namespace cagemark
