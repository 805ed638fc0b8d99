#include "ecc/repetition.h"

#include <cmath>
#include <string>

#include "core/error.h"

namespace cagemark {

Bits repetition_encode(const Bits& message, std::size_t m) {
  const std::size_t k = message.size();
  if (k == 0) throw UsageError("repetition_encode: the message is empty; it needs at least 1 bit");
  if (m < k)
    throw CapacityError("repetition code: " + std::to_string(m) +
                        " code positions cannot carry a " + std::to_string(k) +
                        "-bit message; at least " + std::to_string(k) + " are needed");
  for (std::size_t i = 0; i < k; ++i)
    if (message[i] > 1)
      throw UsageError("repetition_encode: message bit " + std::to_string(i) + " is " +
                       std::to_string(message[i]) + "; bits must be 0 or 1");
  Bits code(m);
  for (std::size_t j = 0; j < m; ++j) code[j] = message[j % k];
  return code;
}

Bits repetition_decode(const std::vector<double>& soft, std::size_t k) {
  if (k == 0) throw UsageError("repetition_decode: the message length must be at least 1 bit");
  if (soft.size() < k)
    throw CapacityError("repetition code: " + std::to_string(soft.size()) +
                        " code values cannot carry a " + std::to_string(k) +
                        "-bit message; at least " + std::to_string(k) + " are needed");
  // Summing the soft values (rather than voting on their signs) weighs each copy by its
  // confidence: the maximum-likelihood rule on an AWGN channel, as in Ohbuchi's averaging.
  std::vector<double> sum(k, 0.0);
  for (std::size_t j = 0; j < soft.size(); ++j) {
    if (!std::isfinite(soft[j]))
      throw UsageError("repetition_decode: soft value " + std::to_string(j) +
                       " is not finite; every value must be a finite real (0 for an erasure)");
    sum[j % k] += soft[j];
  }
  Bits bits(k);
  for (std::size_t i = 0; i < k; ++i) bits[i] = sum[i] > 0.0 ? 1 : 0;
  return bits;
}

}  // namespace cagemark
