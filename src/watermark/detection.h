#pragma once
/// \file detection.h
/// Detection statistics: the paper's correlation (Eq. 20) and the false-alarm probability.
#include <cstddef>

namespace cagemark {

/// Eq. 20 as a percentage: 100 · Σ C_i / k with C_i = +1 for a matching bit, −1 otherwise.
double correlation_percent(std::size_t matched, std::size_t k);

/// Probability that a cage carrying no mark of this key (whose decoded bits are then
/// independent fair coin flips — the keyed scrambler and interleavers make this hold) agrees with
/// the message in at least `matched` of k bits: P[Binomial(k, 1/2) >= matched].
double false_alarm_probability(std::size_t matched, std::size_t k);

/// The same probability corrected for trying `trials` independent records (1:N search):
/// 1 − (1 − p)^trials, computed without cancellation.
double false_alarm_probability_corrected(double p, std::size_t trials);

}  // namespace cagemark
