#pragma once
/// \file bits.h
/// Payload bits: a message of k bits (1..64) given as text or hex, and helpers to move between
/// bit vectors (one byte per bit, values 0/1, most significant bit of the message first) and hex.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace cagemark {

using Bits = std::vector<std::uint8_t>;  ///< one bit per element, 0 or 1

/// Parse a message: "hex:0123abcd" or "0x0123abcd" → hex digits, most significant first;
/// anything else is text, whose UTF-8 bytes are taken most significant first.
/// The result has exactly `k` bits: text/hex shorter than k is left-padded with zero bits; a
/// value that needs more than k bits is refused (UsageError) with the number it needs.
Bits parse_message(const std::string& message, std::size_t k);

/// Bits → lower-case hex, left-padded to ceil(k/4) digits (the top digit holds the k%4 bits).
std::string bits_to_hex(const Bits& bits);

/// Hex → bits of length k (digits beyond k bits must be zero). Throws UsageError.
Bits hex_to_bits(const std::string& hex, std::size_t k);

/// Number of positions where a and b agree (sizes must match).
std::size_t count_equal(const Bits& a, const Bits& b);

}  // namespace cagemark
