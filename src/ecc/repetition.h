#pragma once
/// \file repetition.h
/// Repetition code, the baseline of Ohbuchi et al. that the paper compares against (§3.3):
/// the message is repeated cyclically to fill the m available code positions.
#include <cstddef>
#include <vector>

#include "core/bits.h"

namespace cagemark {

/// code[j] = message[j % k] for j = 0..m-1 (k = message.size()).
/// Throws UsageError for an empty message or an element other than 0/1, and CapacityError when
/// m < k (some message bits would not be carried at all).
Bits repetition_encode(const Bits& message, std::size_t m);

/// Soft majority decoding: bit i is 1 when the sum of soft[j] over all j with j % k == i is
/// positive, 0 otherwise (ties, e.g. all erasures, give 0). soft uses the ±1 scale of Eq. (16).
/// Throws UsageError for k = 0 or a non-finite value, CapacityError when soft.size() < k.
Bits repetition_decode(const std::vector<double>& soft, std::size_t k);

}  // namespace cagemark
