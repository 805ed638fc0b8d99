#pragma once
/// \file interleaver.h
/// Keyed random interleavers I_1, I_2, I_3 of the paper's Eq. (15), and their inverses used to
/// merge the three extracted sequences (Eq. 19).
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "core/prf.h"

namespace cagemark {

/// A permutation of m positions: interleave gives out[i] = in[perm[i]].
struct Interleaver {
  std::vector<std::uint32_t> perm;  ///< m entries, each of 0..m-1 exactly once
};

/// The keyed interleaver for (key, label) over m positions: keyed_permutation(key, label, m)
/// (HMAC-SHA256-driven Fisher–Yates, src/core/prf.h). The same key and label always give the
/// same permutation; use distinct labels for I_1, I_2, I_3.
/// Throws UsageError when m does not fit in 32 bits.
Interleaver make_interleaver(const Bytes& key, const std::string& label, std::size_t m);

/// Throws UsageError unless il.perm is a permutation of 0..size-1 with size == `size`
/// (`who` names the caller in the message).
void check_interleaver(const Interleaver& il, std::size_t size, const char* who);

/// out[i] = in[perm[i]]. Throws UsageError if in.size() != perm.size() or perm is not a
/// permutation.
template <class T>
std::vector<T> interleave(const Interleaver& il, const std::vector<T>& in) {
  check_interleaver(il, in.size(), "interleave");
  std::vector<T> out;
  out.reserve(in.size());
  for (std::uint32_t p : il.perm) out.push_back(in[p]);
  return out;
}

/// The inverse: out[perm[i]] = in[i], so deinterleave(il, interleave(il, x)) == x.
/// Throws UsageError if in.size() != perm.size() or perm is not a permutation.
template <class T>
std::vector<T> deinterleave(const Interleaver& il, const std::vector<T>& in) {
  check_interleaver(il, in.size(), "deinterleave");
  std::vector<T> out(in.size());
  for (std::size_t i = 0; i < in.size(); ++i) out[il.perm[i]] = in[i];
  return out;
}

}  // namespace cagemark
