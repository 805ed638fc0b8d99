#pragma once
/// \file prf.h
/// Keyed and unkeyed deterministic randomness that gives the same numbers on every platform and
/// standard library. Never use <random>'s distributions or std::shuffle for anything persisted:
/// their output is implementation-defined.
///
/// - KeyedStream: HMAC-SHA256(key, label || counter) in counter mode — the keyed PRF behind the
///   interleavers and the message scrambler (secret-dependent, so cryptographic).
/// - DetRng: xoshiro256** seeded through SplitMix64 — fast, public, for attacks, benches and the
///   fixed probe vectors of the spectral basis.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace cagemark {

using Bytes = std::vector<std::uint8_t>;
using Digest = std::array<std::uint8_t, 32>;

Digest sha256(const void* data, std::size_t size);
Digest sha256(const std::string& s);
Digest hmac_sha256(const Bytes& key, const void* data, std::size_t size);
Digest hmac_sha256(const Bytes& key, const std::string& s);
/// Lower-case hex of bytes.
std::string to_hex(const std::uint8_t* data, std::size_t size);
std::string to_hex(const Digest& d);
/// Constant-time comparison (for MACs).
bool equal_constant_time(const std::string& a, const std::string& b);

/// Incremental SHA-256 (for hashing files and large arrays without copies).
class Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;
  void update(const void* data, std::size_t size);
  void update_u64(std::uint64_t v);  ///< little-endian
  void update_double(double v);      ///< IEEE bits, little-endian
  Digest finish();

 private:
  void* ctx_;
};

/// Keyed pseudo-random stream: block i = HMAC-SHA256(key, label || 0x00 || be64(i)).
class KeyedStream {
 public:
  KeyedStream(const Bytes& key, std::string label);
  std::uint64_t next_u64();
  /// Uniform integer in [0, n) by rejection sampling (no modulo bias). n > 0.
  std::uint64_t uniform_below(std::uint64_t n);

 private:
  void refill();
  Bytes key_;
  std::string label_;
  std::uint64_t counter_ = 0;
  Digest block_{};
  std::size_t used_ = 32;
};

/// Keyed uniform random permutation of {0..n-1} (Fisher–Yates driven by KeyedStream).
std::vector<std::uint32_t> keyed_permutation(const Bytes& key, const std::string& label,
                                             std::size_t n);

/// SplitMix64 step (public mixing function).
std::uint64_t splitmix64(std::uint64_t& state);

/// A seed from two seeds (non-secret: benches and sweeps derive per-case seeds with it).
std::uint64_t mix_seeds(std::uint64_t a, std::uint64_t b);

/// A seed from a string: the first 8 bytes of its SHA-256, little-endian.
std::uint64_t string_seed(const std::string& s);

/// Deterministic, non-secret RNG (xoshiro256**), identical on every platform.
class DetRng {
 public:
  explicit DetRng(std::uint64_t seed);
  std::uint64_t next_u64();
  /// Uniform in [0, 1) with 53 random bits.
  double uniform01();
  double uniform(double lo, double hi);
  /// Uniform integer in [0, n), n > 0 (rejection sampling).
  std::uint64_t below(std::uint64_t n);
  /// Standard normal (Box–Muller on uniform01; deterministic, no std::normal_distribution).
  double normal();
  /// Random bytes (e.g. for bench keys).
  Bytes bytes(std::size_t n);

 private:
  std::uint64_t s_[4];
};

}  // namespace cagemark
