#include <cmath>
#include <limits>
#include <string>

#include "core/error.h"
#include "ecc/convolutional.h"
#include "ecc/trellis.h"

namespace cagemark {

namespace {

void check_length(const char* who, std::size_t got, std::size_t want, std::size_t k) {
  if (got != want)
    throw UsageError(std::string(who) + ": got " + std::to_string(got) + " code values for a " +
                     std::to_string(k) + "-bit message; this code needs exactly " +
                     std::to_string(want));
}

}  // namespace

Bits viterbi_decode(const ConvCode& code, const std::vector<double>& soft, std::size_t k) {
  const std::size_t length = coded_length(code, k);  // validates the code
  check_length("viterbi_decode", soft.size(), length, k);
  for (std::size_t j = 0; j < soft.size(); ++j)
    if (!std::isfinite(soft[j]))
      throw UsageError("viterbi_decode: soft value " + std::to_string(j) +
                       " is not finite; every value must be a finite real (0 for an erasure)");

  const Trellis t(code);
  const std::size_t steps = length / t.n;
  const std::uint32_t S = t.states, mask = S - 1;
  const std::size_t symbols = std::size_t{1} << t.n;
  // Unreachable states carry -inf; -inf + finite stays -inf, and it never wins a comparison.
  const double unreachable = -std::numeric_limits<double>::infinity();
  std::vector<double> metric(S, unreachable), next(S);
  metric[0] = 0.0;  // the encoder starts in state 0
  std::vector<double> branch(symbols);
  // decision[i*S + s] is the oldest register bit dropped on the way into state s at step i:
  // together with s it names the surviving predecessor.
  std::vector<std::uint8_t> decision(steps * S);

  for (std::size_t i = 0; i < steps; ++i) {
    const double* r = soft.data() + i * t.n;
    for (std::size_t sym = 0; sym < symbols; ++sym) {
      double m = 0.0;  // correlation with the ±1 image of the symbol (Eq. 16)
      for (std::size_t j = 0; j < t.n; ++j) m += ((sym >> j) & 1u) ? r[j] : -r[j];
      branch[sym] = m;
    }
    for (std::uint32_t s = 0; s < S; ++s) {
      // The register that leads into s is (s << 1) | b, b the bit that falls out; its low K-1
      // bits are the predecessor state.
      const std::uint32_t reg0 = s << 1, reg1 = reg0 | 1u;
      const double m0 = metric[reg0 & mask] + branch[t.output[reg0]];
      const double m1 = metric[reg1 & mask] + branch[t.output[reg1]];
      const bool take1 = m1 > m0;  // ties keep b = 0 (documented rule)
      next[s] = take1 ? m1 : m0;
      decision[i * S + s] = take1 ? 1 : 0;
    }
    metric.swap(next);
  }

  // A zero tail leaves the encoder in state 0; otherwise take the best state, lowest on ties.
  std::uint32_t state = 0;
  if (!code.terminate)
    for (std::uint32_t s = 1; s < S; ++s)
      if (metric[s] > metric[state]) state = s;

  Bits inputs(steps);
  for (std::size_t i = steps; i-- > 0;) {
    inputs[i] = static_cast<std::uint8_t>(state >> (t.K - 2));  // U_n is the top state bit
    state = ((state << 1) | decision[i * S + state]) & mask;
  }
  inputs.resize(k);  // drop the tail
  return inputs;
}

Bits viterbi_decode_hard(const ConvCode& code, const Bits& received, std::size_t k) {
  check_length("viterbi_decode_hard", received.size(), coded_length(code, k), k);
  // Correlation with ±1 values equals length - 2 * Hamming distance, so maximising it minimises
  // the Hamming distance, with integer (exact) metrics.
  std::vector<double> soft(received.size());
  for (std::size_t j = 0; j < received.size(); ++j) {
    if (received[j] > 1)
      throw UsageError("viterbi_decode_hard: received bit " + std::to_string(j) + " is " +
                       std::to_string(received[j]) + "; bits must be 0 or 1");
    soft[j] = received[j] ? 1.0 : -1.0;
  }
  return viterbi_decode(code, soft, k);
}

}  // namespace cagemark
