#include "evidence/identity.h"

#include <openssl/bio.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/rand.h>

#include <cctype>

#include "core/error.h"
#include "core/file_io.h"

namespace cagemark {

namespace {

EVP_PKEY* as_pkey(void* p) { return static_cast<EVP_PKEY*>(p); }

std::string bio_text(BIO* bio) {
  char* data = nullptr;
  const long n = BIO_get_mem_data(bio, &data);
  std::string s(data, static_cast<std::size_t>(n > 0 ? n : 0));
  BIO_free(bio);
  return s;
}

EVP_PKEY* read_pem(const std::string& path, bool want_private) {
  const std::string text = read_file(path, 1 << 16);
  BIO* bio = BIO_new_mem_buf(text.data(), static_cast<int>(text.size()));
  if (!bio) throw InternalError("out of memory reading '" + path + "'");
  EVP_PKEY* k = want_private ? PEM_read_bio_PrivateKey(bio, nullptr, nullptr, nullptr) : nullptr;
  if (!want_private) {
    k = PEM_read_bio_PUBKEY(bio, nullptr, nullptr, nullptr);
    if (!k) {  // a private key file names its public key too
      BIO_free(bio);
      bio = BIO_new_mem_buf(text.data(), static_cast<int>(text.size()));
      k = PEM_read_bio_PrivateKey(bio, nullptr, nullptr, nullptr);
    }
  }
  BIO_free(bio);
  if (!k)
    throw InputError("'" + path + "' is not a PEM " + (want_private ? "private" : "public") +
                     " key (make one with `cagemark keygen`)");
  if (EVP_PKEY_get_id(k) != EVP_PKEY_ED25519) {
    EVP_PKEY_free(k);
    throw InputError("'" + path + "' is not an Ed25519 key (make one with `cagemark keygen`)");
  }
  return k;
}

}  // namespace

IdentityKey IdentityKey::generate() {
  EVP_PKEY* k = EVP_PKEY_Q_keygen(nullptr, nullptr, "ED25519");
  if (!k) throw InternalError("OpenSSL could not generate an Ed25519 key");
  return IdentityKey(k, true);
}

IdentityKey IdentityKey::load_private(const std::string& path) {
  return IdentityKey(read_pem(path, true), true);
}

IdentityKey IdentityKey::load_public(const std::string& path) {
  EVP_PKEY* k = read_pem(path, false);
  // Keep only the public half, whatever the file held.
  unsigned char raw[32];
  std::size_t len = sizeof raw;
  if (EVP_PKEY_get_raw_public_key(k, raw, &len) != 1 || len != 32) {
    EVP_PKEY_free(k);
    throw InputError("'" + path + "': cannot read its Ed25519 public key");
  }
  EVP_PKEY_free(k);
  return from_public_bytes(Bytes(raw, raw + 32));
}

IdentityKey IdentityKey::from_public_bytes(const Bytes& raw) {
  if (raw.size() != 32)
    throw InputError("an Ed25519 public key has 32 bytes, got " + std::to_string(raw.size()));
  EVP_PKEY* k = EVP_PKEY_new_raw_public_key(EVP_PKEY_ED25519, nullptr, raw.data(), raw.size());
  if (!k) throw InputError("not a valid Ed25519 public key");
  return IdentityKey(k, false);
}

IdentityKey::IdentityKey(IdentityKey&& o) noexcept : pkey_(o.pkey_), has_private_(o.has_private_) {
  o.pkey_ = nullptr;
}
IdentityKey& IdentityKey::operator=(IdentityKey&& o) noexcept {
  if (this != &o) {
    EVP_PKEY_free(as_pkey(pkey_));
    pkey_ = o.pkey_;
    has_private_ = o.has_private_;
    o.pkey_ = nullptr;
  }
  return *this;
}
IdentityKey::~IdentityKey() { EVP_PKEY_free(as_pkey(pkey_)); }

Bytes IdentityKey::public_bytes() const {
  unsigned char raw[32];
  std::size_t len = sizeof raw;
  if (EVP_PKEY_get_raw_public_key(as_pkey(pkey_), raw, &len) != 1 || len != 32)
    throw InternalError("cannot read an Ed25519 public key");
  return Bytes(raw, raw + 32);
}

std::string IdentityKey::fingerprint() const { return key_fingerprint(public_bytes()); }

std::string IdentityKey::private_pem() const {
  if (!has_private_) throw InternalError("private_pem of a public key");
  BIO* bio = BIO_new(BIO_s_mem());
  if (!bio ||
      PEM_write_bio_PrivateKey(bio, as_pkey(pkey_), nullptr, nullptr, 0, nullptr, nullptr) != 1)
    throw InternalError("cannot encode the private key");
  return bio_text(bio);
}

std::string IdentityKey::public_pem() const {
  BIO* bio = BIO_new(BIO_s_mem());
  if (!bio || PEM_write_bio_PUBKEY(bio, as_pkey(pkey_)) != 1)
    throw InternalError("cannot encode the public key");
  return bio_text(bio);
}

Bytes IdentityKey::sign(const std::string& message) const {
  if (!has_private_) throw InternalError("signing needs a private key");
  EVP_MD_CTX* ctx = EVP_MD_CTX_new();
  Bytes sig(64);
  std::size_t len = sig.size();
  const bool ok =
      ctx && EVP_DigestSignInit(ctx, nullptr, nullptr, nullptr, as_pkey(pkey_)) == 1 &&
      EVP_DigestSign(ctx, sig.data(), &len, reinterpret_cast<const unsigned char*>(message.data()),
                     message.size()) == 1;
  EVP_MD_CTX_free(ctx);
  if (!ok || len != 64) throw InternalError("Ed25519 signing failed");
  return sig;
}

bool IdentityKey::verify(const std::string& message, const Bytes& signature) const {
  if (signature.size() != 64) return false;
  EVP_MD_CTX* ctx = EVP_MD_CTX_new();
  const bool ok =
      ctx && EVP_DigestVerifyInit(ctx, nullptr, nullptr, nullptr, as_pkey(pkey_)) == 1 &&
      EVP_DigestVerify(ctx, signature.data(), signature.size(),
                       reinterpret_cast<const unsigned char*>(message.data()), message.size()) == 1;
  EVP_MD_CTX_free(ctx);
  return ok;
}

Bytes random_bytes(std::size_t n) {
  Bytes b(n);
  if (n > 0 && RAND_bytes(b.data(), static_cast<int>(n)) != 1)
    throw InternalError("no random bytes from OpenSSL");
  return b;
}

std::string key_fingerprint(const Bytes& public_bytes) {
  return to_hex(sha256(public_bytes.data(), public_bytes.size()));
}

std::string base64_encode(const std::string& bytes) {
  std::string out(4 * ((bytes.size() + 2) / 3) + 1, '\0');
  const int n = EVP_EncodeBlock(reinterpret_cast<unsigned char*>(out.data()),
                                reinterpret_cast<const unsigned char*>(bytes.data()),
                                static_cast<int>(bytes.size()));
  out.resize(static_cast<std::size_t>(n));
  return out;
}

std::string base64_decode(const std::string& text) {
  if (text.size() % 4 != 0)
    throw InputError("base64 text has a length that is not a multiple of 4");
  for (char c : text)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '+' || c == '/' || c == '='))
      throw InputError("base64 text holds a character outside the alphabet");
  std::string out(3 * (text.size() / 4) + 1, '\0');
  const int n = EVP_DecodeBlock(reinterpret_cast<unsigned char*>(out.data()),
                                reinterpret_cast<const unsigned char*>(text.data()),
                                static_cast<int>(text.size()));
  if (n < 0) throw InputError("invalid base64 text");
  std::size_t len = static_cast<std::size_t>(n);
  // EVP_DecodeBlock counts the padding as zero bytes.
  for (std::size_t i = text.size(); i > 0 && text[i - 1] == '=' && len > 0; --i) --len;
  out.resize(len);
  return out;
}

Bytes hex_decode(const std::string& hex) {
  if (hex.size() % 2 != 0) throw InputError("hex text has an odd number of digits");
  auto digit = [](char c) -> int {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    throw InputError(std::string("'") + c + "' is not a hex digit");
  };
  Bytes out(hex.size() / 2);
  for (std::size_t i = 0; i < out.size(); ++i)
    out[i] = static_cast<std::uint8_t>(digit(hex[2 * i]) * 16 + digit(hex[2 * i + 1]));
  return out;
}

}  // namespace cagemark
