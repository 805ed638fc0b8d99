#pragma once
/// \file digest.h
/// A short fingerprint of a spectral basis, stored in the watermark record so that a verifier
/// whose eigensolver, tolerance or cage topology yields a different basis fails loudly instead
/// of extracting noise.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "spectral/basis.h"

namespace cagemark {

/// Seed of the public digest probe h (h[i] = i-th draw of DetRng(kDigestProbeSeed).uniform(−1, 1)).
/// Distinct from the canonicalisation probes, so the digest tests more than the sign rule.
constexpr std::uint64_t kDigestProbeSeed = 0x63616765'64696731ULL;  // "cagedig1"

/// Fingerprint of the first `count` non-null columns w_i (basis columns null_dimension + i).
struct BasisDigest {
  std::vector<double> eigenvalues;  ///< count: λ of each column
  std::vector<double> probes;       ///< count: ⟨w_i, h⟩, h as above (length #V)
  /// Lower-case hex SHA-256 of: the ASCII label "cagemark-basis-digest-v1", count (u64), then for
  /// each column llround(λ·1e7) and llround(probe·1e7) as little-endian two's-complement 64-bit
  /// integers. An identifier only: two bases are the same when compare_digest says so, because
  /// values within tolerance can round to different integers.
  std::string sha256;
};

/// Digest of the first `count` non-null columns of b. Throws UsageError if b has fewer.
BasisDigest basis_digest(const SpectralBasis& b, std::size_t count);

/// "" if the digests agree (same count; |Δλ| ≤ 1e-6·(1 + |λ|) and |Δprobe| ≤ 1e-6 for every
/// column), otherwise a message naming the first differing non-null column and both values.
std::string compare_digest(const BasisDigest& expected, const BasisDigest& actual);

}  // namespace cagemark
