#pragma once
/// \file convolutional.h
/// Convolutional code of rate 1/n and its Viterbi decoders (Lavoué, Denis, Dupont 2007,
/// §3.3.2–3.3.3).
///
/// Generator convention (it reproduces the paper's Fig. 4): a generator is an octal polynomial of
/// K bits; its most significant bit (bit K-1) taps the current input bit U_n, the next bit taps
/// U_{n-1}, ..., the least significant bit (bit 0) taps U_{n-K+1}. With K = 3 and (7, 5) the input
/// 1011 encodes to 11 10 00 01. Code bits are emitted per input bit in generator order.
///
/// Trellis state: the K-1 previous inputs, U_{n-1} in bit K-2 down to U_{n-K+1} in bit 0.
/// The encoder starts in state 0.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/bits.h"

namespace cagemark {

/// A rate 1/n convolutional code (n = generators.size()).
struct ConvCode {
  int constraint_length = 3;                         ///< K (l in the paper), 2..9
  std::vector<std::uint32_t> generators = {07, 05};  ///< octal polynomials, 2..4 of them
  bool terminate = true;  ///< zero tail: append K-1 zero bits so the trellis ends in state 0
};

/// The default code for rate 1/rate_inverse, terminated:
///  - 2: K = 3, (7, 5) — the paper's Fig. 4 code, free distance 5;
///  - 3: K = 3, (5, 7, 7) — the best K = 3 rate 1/3 code, free distance 8.
/// Throws UsageError for any other rate.
ConvCode default_code(int rate_inverse);

/// Checks a code. Throws UsageError when K is outside 2..9; there are not 2..4 generators; a
/// generator is 0 or does not fit in K bits; no generator taps the current input (bit K-1) or
/// the oldest register (bit 0) — the code would really have a smaller K; or the generators share
/// a common polynomial factor over GF(2) (a catastrophic code: a few channel errors can cause
/// unboundedly many decoding errors). Repeated generators are allowed (as in (5, 7, 7)).
void validate(const ConvCode& code);

/// Number of code bits for a k-bit message: (k + (terminate ? K-1 : 0)) * n.
/// Throws UsageError on a bad code or when the length overflows.
std::size_t coded_length(const ConvCode& code, std::size_t k);

/// Encodes message bits (each 0 or 1); the result has coded_length(code, message.size()) bits.
/// Throws UsageError on a bad code or a message element other than 0/1.
Bits conv_encode(const ConvCode& code, const Bits& message);

/// Soft-decision Viterbi decoder. soft[j] is the received real value of code bit j on the ±1
/// scale of the paper's Eq. (16): +1 means bit 1, -1 means bit 0, the magnitude is the confidence
/// and 0 an erasure. Returns the k message bits whose code word c maximises the correlation
/// sum_j soft[j] * (2 c_j - 1) (maximum likelihood on an AWGN channel). With terminate = true only
/// paths that end in state 0 are considered; otherwise the best final state is taken.
///
/// Tie-breaking (deterministic, exact comparisons of double metrics): when the two paths that
/// enter a state have equal metrics, the one coming from the predecessor whose oldest register bit
/// is 0 (the smaller predecessor state) survives; without termination, among final states with
/// equal metrics the smallest state number wins. So an all-erasure input decodes to all zeros.
///
/// Throws UsageError on a bad code, when soft.size() != coded_length(code, k), or when a value
/// is not finite.
Bits viterbi_decode(const ConvCode& code, const std::vector<double>& soft, std::size_t k);

/// Hard-decision Viterbi decoder: minimises the Hamming distance between `received` (bits 0/1,
/// coded_length(code, k) of them) and the code word. It is the soft decoder fed with ±1 values
/// (correlation = length - 2 * Hamming distance), so it has the same tie-breaking rule.
/// Throws UsageError on a bad code, a wrong length or an element other than 0/1.
Bits viterbi_decode_hard(const ConvCode& code, const Bits& received, std::size_t k);

}  // namespace cagemark
