#include "core/bits.h"

#include <cctype>

#include "core/error.h"

namespace cagemark {

namespace {
int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (c >= 'a' && c <= 'f') return 10 + c - 'a';
  return -1;
}
}  // namespace

Bits hex_to_bits(const std::string& hex, std::size_t k) {
  if (k == 0 || k > 64)
    throw UsageError("payload size must be 1..64 bits, got " + std::to_string(k));
  if (hex.empty()) throw UsageError("empty hex message");
  Bits all;
  for (char c : hex) {
    int v = hex_value(c);
    if (v < 0) throw UsageError(std::string("invalid hex digit '") + c + "' in message");
    for (int b = 3; b >= 0; --b) all.push_back(static_cast<std::uint8_t>((v >> b) & 1));
  }
  // Strip leading zero bits beyond k, refuse set bits beyond k.
  while (all.size() > k) {
    if (all.front()) {
      std::size_t needed = all.size();
      throw UsageError("message needs " + std::to_string(needed) + " bits but the payload is " +
                       std::to_string(k) + " bits; use --bits " + std::to_string(needed) +
                       " (at most 64) or a shorter message");
    }
    all.erase(all.begin());
  }
  Bits out(k - all.size(), 0);
  out.insert(out.end(), all.begin(), all.end());
  return out;
}

Bits parse_message(const std::string& message, std::size_t k) {
  if (message.rfind("hex:", 0) == 0) return hex_to_bits(message.substr(4), k);
  if (message.rfind("0x", 0) == 0 || message.rfind("0X", 0) == 0)
    return hex_to_bits(message.substr(2), k);
  if (message.empty())
    throw UsageError("empty message: give --message TEXT or --message hex:DIGITS");
  static const char* digits = "0123456789abcdef";
  std::string hex;
  for (unsigned char c : message) {
    hex.push_back(digits[c >> 4]);
    hex.push_back(digits[c & 15]);
  }
  return hex_to_bits(hex, k);
}

std::string bits_to_hex(const Bits& bits) {
  static const char* digits = "0123456789abcdef";
  std::size_t pad = (4 - bits.size() % 4) % 4;
  std::string out;
  int v = 0, n = 0;
  for (std::size_t i = 0; i < pad + bits.size(); ++i) {
    int b = i < pad ? 0 : bits[i - pad];
    v = (v << 1) | b;
    if (++n == 4) {
      out.push_back(digits[v]);
      v = 0;
      n = 0;
    }
  }
  return out;
}

std::size_t count_equal(const Bits& a, const Bits& b) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < a.size() && i < b.size(); ++i) n += a[i] == b[i];
  return n;
}

}  // namespace cagemark
