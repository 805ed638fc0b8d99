#include "ecc/joint.h"

#include <cmath>
#include <limits>
#include <string>

#include "core/error.h"
#include "ecc/repetition.h"
#include "ecc/trellis.h"

namespace cagemark {

namespace {

/// The words' common trellis code (the first convolutional one), after the checks.
const ConvCode* check_words(const std::vector<SoftWord>& words, std::size_t k) {
  if (words.empty()) throw UsageError("viterbi_decode_joint: no code word given");
  if (k == 0) throw UsageError("viterbi_decode_joint: the message has no bits");
  const ConvCode* first = nullptr;
  for (const SoftWord& w : words) {
    if (w.soft == nullptr) throw UsageError("viterbi_decode_joint: a word has no soft values");
    if (!std::isfinite(w.weight)) throw UsageError("viterbi_decode_joint: weight not finite");
    for (double v : *w.soft)
      if (!std::isfinite(v)) throw UsageError("viterbi_decode_joint: soft value not finite");
    const std::size_t want = w.code ? coded_length(*w.code, k) : w.soft->size();
    if (w.soft->size() != want || w.soft->size() < k)
      throw UsageError("viterbi_decode_joint: a word has " + std::to_string(w.soft->size()) +
                       " values; its code needs " + std::to_string(w.code ? want : k) +
                       (w.code ? "" : " or more"));
    if (!w.code) continue;
    if (first == nullptr) {
      first = w.code;
    } else if (w.code->constraint_length != first->constraint_length ||
               w.code->terminate != first->terminate) {
      throw UsageError("viterbi_decode_joint: the codes' constraint lengths or tails differ");
    }
  }
  return first;
}

/// Per message bit, the weighted sum of the repetition words' values carrying it.
std::vector<double> repetition_prior(const std::vector<SoftWord>& words, std::size_t k) {
  std::vector<double> prior(k, 0.0);
  for (const SoftWord& w : words)
    if (!w.code)
      for (std::size_t j = 0; j < w.soft->size(); ++j) prior[j % k] += w.weight * (*w.soft)[j];
  return prior;
}

}  // namespace

Bits viterbi_decode_joint(const std::vector<SoftWord>& words, std::size_t k) {
  const ConvCode* base = check_words(words, k);
  const std::vector<double> prior = repetition_prior(words, k);
  if (base == nullptr) return repetition_decode(prior, k);

  std::vector<Trellis> trellis;
  std::vector<const SoftWord*> conv;
  for (const SoftWord& w : words)
    if (w.code) trellis.emplace_back(*w.code), conv.push_back(&w);
  const Trellis& t0 = trellis.front();
  const std::size_t steps = coded_length(*base, k) / t0.n;
  const std::uint32_t S = t0.states, mask = S - 1, regs = 2 * S;
  const double unreachable = -std::numeric_limits<double>::infinity();
  std::vector<double> metric(S, unreachable), next(S), branch(regs);
  metric[0] = 0.0;
  std::vector<std::uint8_t> decision(steps * S);

  for (std::size_t i = 0; i < steps; ++i) {
    for (std::uint32_t reg = 0; reg < regs; ++reg) {
      const bool u = (reg >> (t0.K - 1)) & 1u;
      double m = i < k ? (u ? prior[i] : -prior[i]) : 0.0;
      for (std::size_t c = 0; c < conv.size(); ++c) {
        const double* r = conv[c]->soft->data() + i * trellis[c].n;
        const std::uint32_t sym = trellis[c].output[reg];
        double s = 0.0;
        for (std::size_t j = 0; j < trellis[c].n; ++j) s += ((sym >> j) & 1u) ? r[j] : -r[j];
        m += conv[c]->weight * s;
      }
      branch[reg] = m;
    }
    for (std::uint32_t s = 0; s < S; ++s) {
      const std::uint32_t reg0 = s << 1, reg1 = reg0 | 1u;
      const double m0 = metric[reg0 & mask] + branch[reg0];
      const double m1 = metric[reg1 & mask] + branch[reg1];
      const bool take1 = m1 > m0;  // ties keep b = 0, as viterbi_decode
      next[s] = take1 ? m1 : m0;
      decision[i * S + s] = take1 ? 1 : 0;
    }
    metric.swap(next);
  }

  std::uint32_t state = 0;
  if (!base->terminate)
    for (std::uint32_t s = 1; s < S; ++s)
      if (metric[s] > metric[state]) state = s;
  Bits inputs(steps);
  for (std::size_t i = steps; i-- > 0;) {
    inputs[i] = static_cast<std::uint8_t>(state >> (t0.K - 2));
    state = ((state << 1) | decision[i * S + state]) & mask;
  }
  inputs.resize(k);
  return inputs;
}

}  // namespace cagemark
