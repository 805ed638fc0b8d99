#include "watermark/mark.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "ecc/joint.h"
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

/// Bits, counts and probability of `e.decoded` against `expected`; no_signal for an all-zero
/// soft word.
void judge_bits(Extraction& e, const Bits& expected) {
  e.bound_to = expected;
  e.bits_total = expected.size();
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
}

/// Mean of soft[from, to) · (±1 code[from, to)), over `intact` (what an intact mark reads).
double strength_of(const std::vector<double>& soft, const Bits& code, std::size_t from,
                   std::size_t to, double intact) {
  if (to <= from) return 0;
  double s = 0;
  for (std::size_t i = from; i < to; ++i) s += soft[i] * (code[i] ? 1.0 : -1.0);
  return s / static_cast<double>(to - from) / intact;
}

/// Decoded bits, counts and probabilities of a soft code word read with `plan`.
Extraction read_soft(const Plan& plan, std::vector<double> soft, const KeyedTables& t,
                     const Bits& expected) {
  Extraction e;
  e.soft = std::move(soft);
  e.decoded = decode_message(plan, e.soft, t);
  judge_bits(e, expected);
  e.mark_strength = strength_of(e.soft, encode_message(plan, expected, t), 0, e.soft.size(), 1.0);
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

/// An invariant-layout plan's two marks: their plans and keyed tables (one scrambler mask: the
/// tables differ only in their interleavers' lengths).
struct HybridParts {
  HybridParts(const Plan& plan, const Bytes& key, const Bits& message)
      : carriers(carrier_part(plan)),
        spectral(spectral_part(plan)),
        tc(keyed_tables(carriers, key, message)),
        ts(keyed_tables(spectral, key, message)),
        share(plan.carrier_share) {}
  Plan carriers, spectral;
  KeyedTables tc, ts;
  double share;
  /// What the spectral mark's soft values read when intact (it is embedded at √(1 − share)).
  double spectral_intact() const { return std::sqrt(1 - share); }
  /// One trellis holds both code words: convolutional codes of one K and tail, or repetition.
  bool joint() const {
    if (share >= 1) return false;
    const bool cc = carriers.code == CodeKind::Convolutional,
               sc = spectral.code == CodeKind::Convolutional;
    return !(cc && sc) || (carriers.conv.constraint_length == spectral.conv.constraint_length &&
                           carriers.conv.terminate == spectral.conv.terminate);
  }
  /// Prior maximum-ratio weights (white noise on the cage): mean over variance per soft value.
  /// A carrier value reads 1 intact at a variance ∝ m_c / share, a spectral one √(1 − share) at
  /// a variance ∝ m_s (both marks spend the plan's energy E over their own code length).
  double carrier_prior() const { return share / static_cast<double>(carriers.code_length); }
  double spectral_prior() const {
    return spectral_intact() / static_cast<double>(spectral.code_length);
  }
  Bits decode(const std::vector<double>& soft, std::size_t split, double wc, double ws) const {
    const std::vector<double> c(soft.begin(), soft.begin() + static_cast<std::ptrdiff_t>(split)),
        s(soft.begin() + static_cast<std::ptrdiff_t>(split), soft.end());
    const SoftWord a{carriers.code == CodeKind::Convolutional ? &carriers.conv : nullptr, &c, wc};
    const SoftWord b{spectral.code == CodeKind::Convolutional ? &spectral.conv : nullptr, &s, ws};
    Bits m = viterbi_decode_joint({a, b}, carriers.bits);
    for (std::size_t i = 0; i < m.size(); ++i) m[i] ^= tc.mask[i];
    return m;
  }
  Bits encode(const Bits& message) const {
    Bits code = encode_message(carriers, message, tc);
    const Bits s = encode_message(spectral, message, ts);
    code.insert(code.end(), s.begin(), s.end());
    return code;
  }
};

/// A mark's maximum-ratio weight measured on its own reading: mean over noise variance of its
/// soft values against the code word of its own decoding, the mean at most what the intact
/// mark reads (an attack adds error, it cannot strengthen the mark) and the variance what the
/// values' power leaves beside that mean. So a mark the suspect lost (tiny values, or values
/// swamped by error: a symmetric quantisation on the carriers) weighs little, one that survives
/// counts at its own reliability.
double measured_weight(const std::vector<double>& soft, const Bits& own_code, double intact) {
  if (soft.empty()) return 0;
  const double n = static_cast<double>(soft.size());
  double agree = 0, power = 0;
  for (std::size_t i = 0; i < soft.size(); ++i) {
    agree += soft[i] * (own_code[i] ? 1.0 : -1.0);
    power += soft[i] * soft[i];
  }
  const double mean = std::clamp(agree / n, 0.0, intact);
  const double var = std::max(power / n - mean * mean, 1e-6 * (power / n) + 1e-12);
  return mean / var;
}

/// Both marks read as one: the carriers' soft values, then the spectral mark's, decoded in one
/// trellis search, each mark weighted by measured_weight on its own reading (the white-noise
/// prior weights when neither reads anything). No expected message is involved.
Extraction read_joint(const HybridParts& h, const Extraction& carriers, const Extraction& spectral,
                      const Bits& expected) {
  Extraction e;
  e.part = MarkPart::Joint;
  e.carrier_values = carriers.soft.size();
  e.soft = carriers.soft;
  e.soft.insert(e.soft.end(), spectral.soft.begin(), spectral.soft.end());
  const std::size_t split = e.carrier_values;
  // Each mark weighed on its own decoding, then again on the joint decoding these weights give
  // (better decisions, so better estimates), and the final decoding with those.
  auto weigh = [&](const Bits& code_c, const Bits& code_s) {
    double wc = measured_weight(carriers.soft, code_c, 1.0),
           ws = measured_weight(spectral.soft, code_s, h.spectral_intact());
    if (!(wc + ws > 0)) wc = h.carrier_prior(), ws = h.spectral_prior();
    e.carrier_weight = wc / (wc + ws);
    e.spectral_weight = ws / (wc + ws);
    e.decoded = h.decode(e.soft, split, e.carrier_weight, e.spectral_weight);
  };
  weigh(encode_message(h.carriers, carriers.decoded, h.tc),
        encode_message(h.spectral, spectral.decoded, h.ts));
  weigh(encode_message(h.carriers, e.decoded, h.tc), encode_message(h.spectral, e.decoded, h.ts));
  judge_bits(e, expected);
  const Bits code = h.encode(expected);
  const double mc = static_cast<double>(split), ms = static_cast<double>(spectral.soft.size());
  e.mark_strength = (mc * strength_of(e.soft, code, 0, split, 1.0) +
                     ms * strength_of(e.soft, code, split, e.soft.size(), h.spectral_intact())) /
                    (mc + ms);
  return e;
}

/// The readings of an invariant-layout plan: each mark alone and, when one trellis holds both,
/// the two together.
struct HybridReading {
  Extraction carriers, spectral, joint;
  bool has_spectral = false, has_joint = false;
};

HybridReading read_hybrid(const Plan& plan, const CageAnalysis& a, const Positions& diff,
                          const Bytes& key, const Bits& expected) {
  const HybridParts h(plan, key, expected);
  HybridReading r;
  r.carriers =
      read_soft(h.carriers, invariant_soft(h.carriers, a.carriers, diff, h.tc), h.tc, expected);
  r.carriers.part = MarkPart::Carriers;
  if (plan.carrier_share >= 1) return r;
  r.spectral = extract_spectral(
      h.spectral, a.basis.vectors.transpose() * remove_invariant(a.carriers, diff), key, expected);
  r.spectral.part = MarkPart::Spectral;
  r.has_spectral = true;
  if (h.joint()) {
    r.joint = read_joint(h, r.carriers, r.spectral, expected);
    r.has_joint = true;
  }
  return r;
}

/// The code word of `message` in the part `e` was read from (both parts' words, carriers first,
/// for a joint reading), scrambled with the mask `e` was read under (of e.bound_to).
Bits code_of(const Plan& plan, const Extraction& e, const Bytes& key, const Bits& message) {
  if (e.part == MarkPart::Joint) return HybridParts(plan, key, e.bound_to).encode(message);
  const Plan p = part_plan(plan, e);
  return encode_message(p, message, keyed_tables(p, key, e.bound_to));
}

/// Public seed of the noise words behind null_confidence.
constexpr std::uint64_t kNullConfidenceSeed = 0x6e756c6c'636f6e66ULL;  // "nullconf"
constexpr int kNullConfidenceDraws = 16;

/// A noise reading of `part`: Gaussian soft values at the variances white noise on the cage
/// gives each part's values (a joint reading's two words at their ratio, HybridParts).
Extraction noise_reading(const Plan& plan, MarkPart part, const Bytes& key, DetRng& rng) {
  const Bits zeros(plan.bits, 0);
  auto draw = [&](std::size_t n, double sd) {
    std::vector<double> v(n);
    for (double& x : v) x = sd * rng.normal();
    return v;
  };
  if (part != MarkPart::Joint) {
    Extraction probe;
    probe.part = part;
    const Plan p = part_plan(plan, probe);
    const KeyedTables t = keyed_tables(p, key, zeros);
    Extraction e = read_soft(p, draw(p.code_length, 1.0), t, zeros);
    e.part = part;
    return e;
  }
  const HybridParts h(plan, key, zeros);
  const Extraction c =
      read_soft(h.carriers,
                draw(h.carriers.code_length,
                     std::sqrt(static_cast<double>(h.carriers.code_length) / h.share)),
                h.tc, zeros);
  const Extraction s = read_soft(
      h.spectral,
      draw(h.spectral.code_length, std::sqrt(static_cast<double>(h.spectral.code_length))), h.ts,
      zeros);
  return read_joint(h, c, s, zeros);
}

/// Where decoding_confidence sits for soft words of noise alone (the mean of 16 draws from a
/// public seed) under `part`'s code: ~0.4 for the convolutional codes, ~0.8 for the uncoded
/// message (each bit is then its own best decoding).
double null_confidence(const Plan& plan, MarkPart part, const Bytes& key) {
  DetRng rng(kNullConfidenceSeed);
  double sum = 0;
  for (int d = 0; d < kNullConfidenceDraws; ++d)
    sum += decoding_confidence(plan, noise_reading(plan, part, key, rng), key);
  return sum / kNullConfidenceDraws;
}

/// A reading's confidence as a share of the way from its code's noise level to an intact mark
/// (1): comparable between the readings' codes. Blind: no expected message involved.
double excess_confidence(const Plan& plan, const Extraction& e, const Bytes& key) {
  const double floor = null_confidence(plan, e.part, key);
  return (decoding_confidence(plan, e, key) - floor) / std::max(1e-9, 1 - floor);
}

/// The readings of `r` that exist.
std::vector<Extraction*> readings(HybridReading& r) {
  std::vector<Extraction*> out{&r.carriers};
  if (r.has_spectral) out.push_back(&r.spectral);
  if (r.has_joint) out.push_back(&r.joint);
  return out;
}

/// The joint reading when one trellis holds both marks: its measured weights follow whichever
/// mark survived (symmetrisation, symmetric quantisation) and add both where both survive
/// (docs/threat-model.md). Otherwise the reading whose confidence stands further above its
/// code's noise level. Either way blind, so the kept reading's probability needs no correction.
Extraction choose_reading(const Plan& plan, HybridReading& r, const Bytes& key) {
  if (r.has_joint) return std::move(r.joint);
  Extraction* best = nullptr;
  double best_excess = 0;
  for (Extraction* e : readings(r)) {
    const double x = excess_confidence(plan, *e, key);
    if (best == nullptr || x > best_excess) best = e, best_excess = x;
  }
  return std::move(*best);
}

/// The suspect's rows in the analysis' order (the split's, when there is one), after a check of
/// their number.
Positions suspect_rows(const CageAnalysis& a, const Positions& original_rows) {
  Positions rows = a.split ? split_rows(original_rows, *a.split) : original_rows;
  if (static_cast<std::size_t>(rows.rows()) != static_cast<std::size_t>(a.basis.vectors.rows()))
    throw InternalError("suspect has " + std::to_string(rows.rows()) + " vertices, the reference " +
                        std::to_string(a.basis.vectors.rows()));
  return rows;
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
  // Both cages on the reference basis, in the reference's normalised frame (Sec. 3.5.2).
  const Positions normalised = normalise(suspect_rows(a, original_rows), a.normalisation);
  if (plan.layout == Layout::Invariant) {
    HybridReading r = read_hybrid(plan, a, normalised - a.original, key, expected);
    return choose_reading(plan, r, key);
  }
  return extract_spectral(plan, coefficients(a.basis, normalised) - a.coefficients, key, expected);
}

std::vector<Extraction> extract_readings(const Plan& plan, const CageAnalysis& a,
                                         const Positions& original_rows, const Bytes& key,
                                         const Bits& expected) {
  if (plan.layout != Layout::Invariant) return {extract(plan, a, original_rows, key, expected)};
  const Positions normalised = normalise(suspect_rows(a, original_rows), a.normalisation);
  HybridReading r = read_hybrid(plan, a, normalised - a.original, key, expected);
  std::vector<Extraction> out;
  for (Extraction* e : readings(r)) out.push_back(std::move(*e));
  return out;
}

Plan part_plan(const Plan& plan, const Extraction& e) {
  switch (e.part) {
    case MarkPart::Carriers:
      return carrier_part(plan);
    case MarkPart::Spectral:
      return spectral_part(plan);
    case MarkPart::Joint:
      throw InternalError("part_plan: a joint reading belongs to both of the plan's marks");
    case MarkPart::Whole:
      break;
  }
  return plan;
}

std::vector<double> part_soft(const Extraction& e, MarkPart part) {
  if (e.part == part) return e.soft;
  if (e.part != MarkPart::Joint) return {};
  const auto split = e.soft.begin() + static_cast<std::ptrdiff_t>(e.carrier_values);
  if (part == MarkPart::Carriers) return {e.soft.begin(), split};
  if (part == MarkPart::Spectral) return {split, e.soft.end()};
  return {};
}

double decoding_confidence(const Plan& plan, const Extraction& e, const Bytes& key) {
  if (e.soft.empty()) return 0;
  const Bits code = code_of(plan, e, key, e.decoded);
  if (code.size() != e.soft.size())
    throw InternalError("decoding_confidence: code word and soft word differ in length");
  double agree = 0, power = 0;
  for (std::size_t i = 0; i < e.soft.size(); ++i) {
    const double w = e.part != MarkPart::Joint ? 1.0
                     : i < e.carrier_values    ? e.carrier_weight
                                               : e.spectral_weight;
    agree += w * e.soft[i] * (code[i] ? 1.0 : -1.0);
    power += w * w * e.soft[i] * e.soft[i];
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
  HybridReading r = read_hybrid(
      plan, a, normalise(suspect_rows(a, suspect), a.normalisation) - a.original, key, zeros);
  double best = -1;
  for (const Extraction* e : readings(r)) best = std::max(best, excess_confidence(plan, *e, key));
  return best;
}

Bits decoded_as(const Plan& plan, const Extraction& e, const Bytes& key, const Bits& message) {
  if (!plan.scramble || !plan.bind_message || message == e.bound_to) return e.decoded;
  const Bits from = scramble_mask(plan, key, e.bound_to), to = scramble_mask(plan, key, message);
  Bits out = e.decoded;
  for (std::size_t i = 0; i < out.size(); ++i) out[i] ^= static_cast<std::uint8_t>(from[i] ^ to[i]);
  return out;
}

}  // namespace cagemark
