#pragma once
/// \file identity.h
/// The owner's identity key: an Ed25519 key pair (OpenSSL 3). The private key signs records and
/// registry rows; the public key — which anyone may hold — checks them without the secret
/// watermark key. Keys are PEM files (PKCS#8 private, SubjectPublicKeyInfo public); the public
/// key is named by its fingerprint, the hex SHA-256 of its 32 raw bytes.
#include <memory>
#include <string>

#include "core/prf.h"

namespace cagemark {

/// An Ed25519 key: a private one (can sign) or a public one (can only check).
class IdentityKey {
 public:
  /// A fresh random key pair (OpenSSL's generator).
  static IdentityKey generate();
  /// Reads a PEM private key file (InputError naming the file when it is not an Ed25519 private
  /// key) or public key file (a private key file is accepted too: its public half is used).
  static IdentityKey load_private(const std::string& path);
  static IdentityKey load_public(const std::string& path);
  /// From the 32 raw public bytes; InputError when they are not 32 bytes.
  static IdentityKey from_public_bytes(const Bytes& raw);

  IdentityKey(IdentityKey&&) noexcept;
  IdentityKey& operator=(IdentityKey&&) noexcept;
  ~IdentityKey();

  bool has_private() const { return has_private_; }
  Bytes public_bytes() const;       ///< 32 raw bytes
  std::string fingerprint() const;  ///< hex SHA-256 of public_bytes()
  std::string private_pem() const;  ///< PKCS#8 PEM (InternalError for a public key)
  std::string public_pem() const;

  /// Ed25519 signature (64 bytes) of `message` (InternalError for a public key).
  Bytes sign(const std::string& message) const;
  /// True when `signature` is a valid Ed25519 signature of `message` by this key.
  bool verify(const std::string& message, const Bytes& signature) const;

 private:
  IdentityKey(void* pkey, bool has_private) : pkey_(pkey), has_private_(has_private) {}
  void* pkey_ = nullptr;  ///< EVP_PKEY*
  bool has_private_ = false;
};

/// Cryptographically random bytes (OpenSSL's RAND_bytes), e.g. for a new watermark key.
Bytes random_bytes(std::size_t n);

/// Fingerprint (hex SHA-256) of raw public key bytes.
std::string key_fingerprint(const Bytes& public_bytes);

/// Standard base64 (RFC 4648, with padding) and back (InputError on bad input).
std::string base64_encode(const std::string& bytes);
std::string base64_decode(const std::string& text);
/// Hex → bytes (InputError on odd length or a non-hex digit).
Bytes hex_decode(const std::string& hex);

}  // namespace cagemark
