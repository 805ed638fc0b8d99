#include "core/prf.h"

#include <openssl/evp.h>
#include <openssl/hmac.h>

#include <cmath>
#include <cstring>
#include <stdexcept>

namespace cagemark {

Digest sha256(const void* data, std::size_t size) {
  Sha256 h;
  h.update(data, size);
  return h.finish();
}

Digest sha256(const std::string& s) { return sha256(s.data(), s.size()); }

Digest hmac_sha256(const Bytes& key, const void* data, std::size_t size) {
  Digest out{};
  unsigned int len = 0;
  static const std::uint8_t empty = 0;
  if (!HMAC(EVP_sha256(), key.empty() ? &empty : key.data(), static_cast<int>(key.size()),
            static_cast<const unsigned char*>(data), size, out.data(), &len) ||
      len != out.size())
    throw std::runtime_error("HMAC-SHA256 failed");
  return out;
}

Digest hmac_sha256(const Bytes& key, const std::string& s) {
  return hmac_sha256(key, s.data(), s.size());
}

std::string to_hex(const std::uint8_t* data, std::size_t size) {
  static const char* digits = "0123456789abcdef";
  std::string s(size * 2, '0');
  for (std::size_t i = 0; i < size; ++i) {
    s[2 * i] = digits[data[i] >> 4];
    s[2 * i + 1] = digits[data[i] & 15];
  }
  return s;
}

std::string to_hex(const Digest& d) { return to_hex(d.data(), d.size()); }

bool equal_constant_time(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) return false;
  unsigned char diff = 0;
  for (std::size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

Sha256::Sha256() : ctx_(EVP_MD_CTX_new()) {
  if (!ctx_ || !EVP_DigestInit_ex(static_cast<EVP_MD_CTX*>(ctx_), EVP_sha256(), nullptr))
    throw std::runtime_error("SHA-256 init failed");
}

Sha256::~Sha256() { EVP_MD_CTX_free(static_cast<EVP_MD_CTX*>(ctx_)); }

void Sha256::update(const void* data, std::size_t size) {
  if (size && !EVP_DigestUpdate(static_cast<EVP_MD_CTX*>(ctx_), data, size))
    throw std::runtime_error("SHA-256 update failed");
}

void Sha256::update_u64(std::uint64_t v) {
  std::uint8_t b[8];
  for (int i = 0; i < 8; ++i) b[i] = static_cast<std::uint8_t>(v >> (8 * i));
  update(b, 8);
}

void Sha256::update_double(double v) {
  std::uint64_t bits;
  std::memcpy(&bits, &v, 8);
  update_u64(bits);
}

Digest Sha256::finish() {
  Digest out{};
  unsigned int len = 0;
  if (!EVP_DigestFinal_ex(static_cast<EVP_MD_CTX*>(ctx_), out.data(), &len))
    throw std::runtime_error("SHA-256 final failed");
  return out;
}

KeyedStream::KeyedStream(const Bytes& key, std::string label)
    : key_(key), label_(std::move(label)) {}

void KeyedStream::refill() {
  std::string msg = label_;
  msg.push_back('\0');
  for (int i = 7; i >= 0; --i) msg.push_back(static_cast<char>((counter_ >> (8 * i)) & 0xff));
  block_ = hmac_sha256(key_, msg);
  ++counter_;
  used_ = 0;
}

std::uint64_t KeyedStream::next_u64() {
  if (used_ + 8 > block_.size()) refill();
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= static_cast<std::uint64_t>(block_[used_ + i]) << (8 * i);
  used_ += 8;
  return v;
}

std::uint64_t KeyedStream::uniform_below(std::uint64_t n) {
  if (n == 0) throw std::invalid_argument("uniform_below(0)");
  // Reject the top partial bucket so every value is equally likely.
  const std::uint64_t limit = UINT64_MAX - (UINT64_MAX % n + 1) % n;
  for (;;) {
    std::uint64_t v = next_u64();
    if (v <= limit) return v % n;
  }
}

std::vector<std::uint32_t> keyed_permutation(const Bytes& key, const std::string& label,
                                             std::size_t n) {
  std::vector<std::uint32_t> p(n);
  for (std::size_t i = 0; i < n; ++i) p[i] = static_cast<std::uint32_t>(i);
  KeyedStream ks(key, label);
  for (std::size_t i = n; i > 1; --i) {
    std::size_t j = static_cast<std::size_t>(ks.uniform_below(i));
    std::swap(p[i - 1], p[j]);
  }
  return p;
}

std::uint64_t splitmix64(std::uint64_t& state) {
  std::uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

std::uint64_t mix_seeds(std::uint64_t a, std::uint64_t b) {
  std::uint64_t s = a * 0x9e3779b97f4a7c15ULL ^ (b + 0x632be59bd9b4e019ULL);
  return splitmix64(s);
}

std::uint64_t string_seed(const std::string& s) {
  const Digest d = sha256(s);
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i)
    v |= static_cast<std::uint64_t>(d[static_cast<std::size_t>(i)]) << (8 * i);
  return v;
}

DetRng::DetRng(std::uint64_t seed) {
  for (auto& s : s_) s = splitmix64(seed);
}

static inline std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

std::uint64_t DetRng::next_u64() {
  const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
  const std::uint64_t t = s_[1] << 17;
  s_[2] ^= s_[0];
  s_[3] ^= s_[1];
  s_[1] ^= s_[2];
  s_[0] ^= s_[3];
  s_[2] ^= t;
  s_[3] = rotl(s_[3], 45);
  return result;
}

double DetRng::uniform01() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }

double DetRng::uniform(double lo, double hi) { return lo + (hi - lo) * uniform01(); }

std::uint64_t DetRng::below(std::uint64_t n) {
  if (n == 0) throw std::invalid_argument("below(0)");
  const std::uint64_t limit = UINT64_MAX - (UINT64_MAX % n + 1) % n;
  for (;;) {
    std::uint64_t v = next_u64();
    if (v <= limit) return v % n;
  }
}

double DetRng::normal() {
  // Box–Muller; u1 in (0,1] so the log is finite.
  const double u1 = 1.0 - uniform01();
  const double u2 = uniform01();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

Bytes DetRng::bytes(std::size_t n) {
  Bytes b(n);
  for (std::size_t i = 0; i < n; ++i) b[i] = static_cast<std::uint8_t>(next_u64() >> 56);
  return b;
}

}  // namespace cagemark
