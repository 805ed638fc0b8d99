#pragma once
/// \file joint.h
/// Maximum-likelihood decoding of one message carried by several code words at once (the two
/// marks of an invariant-layout plan): the Viterbi search over the message's trellis with every
/// word's correlation added, each at its weight.
#include <cstddef>
#include <vector>

#include "ecc/convolutional.h"

namespace cagemark {

/// One code word of the message in a joint decoding, on the ±1 scale of viterbi_decode.
struct SoftWord {
  /// The word's convolutional code; null: the message bits repeated cyclically
  /// (repetition_encode: soft[j] carries message bit j % k).
  const ConvCode* code = nullptr;
  const std::vector<double>* soft = nullptr;
  double weight = 1;  ///< the word's share of the metric (maximum-ratio: mean / noise variance)
};

/// The k message bits maximising sum_w weight_w · sum_j soft_w[j]·(2 c_w,j − 1), c_w the
/// message's code word under word w's code. Convolutional words must share K and termination
/// (the trellis is the message's); ties break as in viterbi_decode, so a single convolutional
/// word decodes exactly as viterbi_decode does. Throws UsageError when no word is given, a
/// weight or value is not finite, a length is wrong, or the codes' K or termination differ.
Bits viterbi_decode_joint(const std::vector<SoftWord>& words, std::size_t k);

}  // namespace cagemark
