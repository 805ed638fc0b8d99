#pragma once
/// \file codec.h
/// The watermark proper, on spectral coefficients (paper Sec. 3.5): message → code word →
/// three keyed interleavings → ±1 modulation of coefficients 1..m of P, Q, R; and back.
#include <Eigen/Core>
#include <vector>

#include "core/bits.h"
#include "core/prf.h"
#include "ecc/interleaver.h"
#include "watermark/options.h"

namespace cagemark {

/// Key-derived material for one cage: one interleaver per (axis, copy) — copy 0 of each axis
/// is the paper's I_1, I_2, I_3 (Eq. 15) — and the scrambler mask. The interleavers depend on
/// the key and the plan's salt (the digest of the original cage); the mask also on the message
/// when plan.bind_message, so extraction builds it for the message it expects.
struct KeyedTables {
  std::vector<Interleaver> perms;  ///< index axis * copies + copy
  Bits mask;                       ///< k bits (all zero when the plan does not scramble)
  const Interleaver& perm(int axis, std::size_t copy, std::size_t copies) const {
    return perms[static_cast<std::size_t>(axis) * copies + copy];
  }
};
KeyedTables keyed_tables(const Plan& plan, const Bytes& key, const Bits& message);

/// The scrambler mask alone (k bits; zero when the plan does not scramble): HMAC-keyed stream
/// over the salt, and over the message when plan.bind_message.
Bits scramble_mask(const Plan& plan, const Bytes& key, const Bits& message);

/// Message (k bits) → code word (plan.code_length bits): scramble, then convolutional
/// (zero tail) or cyclic repetition.
Bits encode_message(const Plan& plan, const Bits& message, const KeyedTables& t);

/// Coefficient changes (#used × 3, normalised units) for a code word: Eq. 16–17,
/// Δ = b' α β_i, with the code word interleaved per axis and repeated over the used range.
Eigen::MatrixXd modulation_delta(const Plan& plan, const Bits& codeword, const KeyedTables& t);

/// Soft code word (±1 scale; +1 ≈ bit 1) from coefficient differences ĉ − c (#used × 3):
/// Eq. 18, de-interleaving, and Eq. 19's mean over axes and copies — or, with
/// plan.weighted_combining, the maximum-ratio combination Σβ·Δ / (α Σβ²), which weights
/// the LFF-strengthened coefficients by their higher signal-to-noise ratio.
std::vector<double> soft_codeword(const Plan& plan, const Eigen::MatrixXd& diff,
                                  const KeyedTables& t);

/// Soft code word → message bits (soft Viterbi or repetition sum, then unscramble).
Bits decode_message(const Plan& plan, const std::vector<double>& soft, const KeyedTables& t);

}  // namespace cagemark
