#include "ecc/interleaver.h"

#include <limits>

#include "core/error.h"

namespace cagemark {

Interleaver make_interleaver(const Bytes& key, const std::string& label, std::size_t m) {
  if (m > std::numeric_limits<std::uint32_t>::max())
    throw UsageError("make_interleaver: " + std::to_string(m) +
                     " positions do not fit a 32-bit permutation");
  return Interleaver{keyed_permutation(key, label, m)};
}

void check_interleaver(const Interleaver& il, std::size_t size, const char* who) {
  if (il.perm.size() != size)
    throw UsageError(std::string(who) + ": the interleaver has " + std::to_string(il.perm.size()) +
                     " positions but the sequence has " + std::to_string(size) +
                     "; they must be equal");
  // A hand-made or deserialised perm with a repeat or an out-of-range entry would read out of
  // bounds or lose values, so check it is a true permutation (O(m), cheap next to decoding).
  std::vector<std::uint8_t> seen(size, 0);
  for (std::size_t i = 0; i < size; ++i) {
    const std::uint32_t p = il.perm[i];
    if (p >= size || seen[p])
      throw UsageError(std::string(who) + ": interleaver entry " + std::to_string(i) + " = " +
                       std::to_string(p) + " is " + (p >= size ? "out of range" : "repeated") +
                       "; it must be a permutation of 0.." + std::to_string(size - 1));
    seen[p] = 1;
  }
}

}  // namespace cagemark
