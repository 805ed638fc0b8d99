#pragma once
/// \file mark.h
/// Embedding in and extraction from one cage (positions in the cage's own units).
#include <functional>
#include <memory>
#include <string>

#include "core/bits.h"
#include "core/prf.h"
#include "mesh/manifold_split.h"
#include "mesh/mesh.h"
#include "spectral/basis.h"
#include "symmetry/invariant.h"
#include "watermark/options.h"

namespace cagemark {

/// The original cage's spectral analysis, reused by embed and every extraction against it.
/// A non-manifold original is analysed on its manifold split (mesh/manifold_split.h): the basis,
/// coefficients and carriers have one row per split vertex, while every position this header
/// takes or returns keeps one row per original vertex (expanded by split_rows on the way in; the
/// marked copies merged by their mean on the way out).
struct CageAnalysis {
  Normalisation normalisation;   ///< the paper's bbox-of-length-1 normalisation
  SpectralBasis basis;           ///< at least plan.first_column + plan.used() columns
  Eigen::MatrixXd coefficients;  ///< basis.size() × 3, of the normalised original positions
  SymmetryGroup group;  ///< the original's symmetry group (Auto/Invariant layouts; else empty)
  InvariantCarriers carriers;  ///< Layout::Invariant: the carriers of the band (else empty)
  Positions original;          ///< Layout::Invariant: the normalised original positions
  /// The manifold split the analysis lives on; null when the original is a 2-manifold.
  std::shared_ptr<const ManifoldSplit> split;
};

/// Plans the mark for a cage (code, rate, spreading, LFF strengths, salt) and computes the basis.
/// Throws CapacityError when the cage is too small for the payload.
struct Prepared {
  Plan plan;
  CageAnalysis analysis;
};
Prepared prepare_cage(const Cage& cage, const WatermarkOptions& options,
                      const SpectralOptions& spectral = {});

/// Recomputes the analysis for a plan read back from a record (same columns as at embed), and
/// the plan's LFF strengths β from it (records store T and the gradient g, not β); RecordError
/// when the recomputed gradient differs from the recorded one.
CageAnalysis analyse_for_plan(const Cage& original, Plan& plan,
                              const SpectralOptions& spectral = {});

/// The basis of a topology's Laplacian with at least `usable` non-null columns, as compute_basis
/// returns it. The Laplacian depends on the connectivity alone, so cages of one topology (the
/// variants of one mesh) can share one computation: bulk identification passes a cache.
using BasisSource = std::function<SpectralBasis(const Topology&, std::size_t usable)>;
/// analyse_for_plan with the basis taken from `basis` (compute_basis when empty).
CageAnalysis analyse_for_plan(const Cage& original, Plan& plan, const SpectralOptions& spectral,
                              const BasisSource& basis);

/// Per-cage salt: hex of the first 16 bytes of cage_hash(original), a digest of the original's
/// canonical bytes (topology, positions, tags) — of the input, never of its manifold split, which
/// the input's topology fixes. It feeds the keyed tables, so two cages marked
/// with one key get unrelated interleavers, and every reader recomputes it from the recorded
/// cage (record.h): a record can only carry the pattern its own original implies, so a
/// fabricated original (a published asset minus a chosen pattern) would have to be a fixed
/// point of the hash.
std::string cage_salt(const Cage& cage);

/// Marked positions (original units) for a message.
Positions embed_positions(const Cage& cage, const Prepared& prepared, const Bits& message,
                          const Bytes& key);

/// What extraction found in a suspect that is already in correspondence with the original
/// (row i = original vertex i) and aligned to it.
/// Which mark an extraction read: the plan's only one, or one of an invariant-layout plan's two.
enum class MarkPart {
  Whole,     ///< the spectral layout's mark
  Carriers,  ///< the invariant layout's carrier mark (carrier_part())
  Spectral,  ///< the invariant layout's spectral mark, orthogonal to the invariant fields
  Joint,     ///< both of the invariant layout's marks decoded as one (soft: the carriers' values,
             ///< then the spectral mark's; Extraction::carrier_values of them the carriers')
};

struct Extraction {
  MarkPart part = MarkPart::Whole;
  Bits decoded;              ///< k message bits
  std::vector<double> soft;  ///< soft code word (±1 scale)
  std::size_t bits_total = 0;
  std::size_t bits_matched = 0;
  double bit_error_rate = 0;
  double correlation = 0;  ///< Eq. 20, percent
  double false_alarm_probability = 1;
  double mark_strength =
      0;  ///< mean of soft·(±1 code word of the expected message); 1 = intact, ~0 = absent
  bool no_signal = false;  ///< the suspect's coefficients equal the original's (an unmarked copy)
  Bits bound_to;           ///< the message whose scrambler mask unscrambled `decoded`
  std::size_t carrier_values = 0;  ///< MarkPart::Joint: the carriers' share of `soft`
  /// MarkPart::Joint: the two words' measured weights (sum 1) in the decoding and its confidence.
  double carrier_weight = 0, spectral_weight = 0;
};
/// Reads the mark from a suspect in the reference's vertex order. An invariant-layout plan's two
/// marks are read as one (Extraction::part Joint): one message, both code words in one trellis
/// search, each weighted by the reliability measured on the suspect — the whole mark's energy
/// where both survive, the carriers' alone after symmetrisation, the spectral mark's alone under
/// errors that fall on the invariant fields. Blind (no expected message involved), so its
/// probability stands. (Codes that share no trellis: the single mark whose decoding confidence
/// stands further above its code's noise level.)
Extraction extract(const Plan& plan, const CageAnalysis& analysis, const Positions& suspect,
                   const Bytes& key, const Bits& expected);

/// Every reading of the mark: the plan's only one, or an invariant-layout plan's carriers,
/// spectral mark and (when one trellis holds both) joint reading, in that order — for reports and
/// benches; extract() returns the one verify uses.
std::vector<Extraction> extract_readings(const Plan& plan, const CageAnalysis& analysis,
                                         const Positions& suspect, const Bytes& key,
                                         const Bits& expected);

/// The plan `e`'s soft word and decoded bits belong to (plan itself, or one of its parts; a
/// joint reading's soft word belongs to both parts: InternalError).
Plan part_plan(const Plan& plan, const Extraction& e);
/// One part's soft values of `e`: the whole word, or a joint reading's carriers' (`part`
/// Carriers) or spectral mark's (Spectral) values. Empty when `e` holds none of that part.
std::vector<double> part_soft(const Extraction& e, MarkPart part);

/// Blind evidence of a mark, without the expected message: how well the soft code word agrees
/// with the code word of its own decoded message, mean(soft · (±1 code word)) / RMS(soft), in
/// [−1, 1]. An intact mark gives ~1; soft values of no mark give what the Viterbi decoder's best
/// path finds in noise (measured 0.3-0.5). 0 for an all-zero soft word. A choice between
/// candidates by it does not look at the expected message, so the chosen one's false-alarm
/// probability needs no correction for the number compared (under the null hypothesis its bits
/// are as independent of the expected message as any candidate's).
double decoding_confidence(const Plan& plan, const Extraction& e, const Bytes& key);

/// decoding_confidence of the mark in `suspect` (reference vertex order), for choosing among
/// candidate correspondences without the expected message. An invariant-layout plan: the largest
/// of its readings' (each mark alone, both together) confidences, each as a share of the way
/// from its code's noise level to 1.
double blind_confidence(const Plan& plan, const CageAnalysis& analysis, const Positions& suspect,
                        const Bytes& key);

/// What `e` decodes to when the mark is assumed to carry `message` (a message-bound plan
/// unscrambles with that message's mask): equal to `message` bit for bit only when the suspect
/// carries that very message. One extraction serves every candidate message of a group.
Bits decoded_as(const Plan& plan, const Extraction& e, const Bytes& key, const Bits& message);

}  // namespace cagemark
