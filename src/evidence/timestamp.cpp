#include "evidence/timestamp.h"

#include <curl/curl.h>
#include <openssl/bn.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/rand.h>
#include <openssl/ts.h>
#include <openssl/x509.h>

#include <cstring>
#include <ctime>
#include <memory>

#include "core/error.h"
#include "core/file_io.h"

namespace cagemark {

namespace {

template <typename T, void (*F)(T*)>
struct Deleter {
  void operator()(T* p) const { F(p); }
};
using ReqPtr = std::unique_ptr<TS_REQ, Deleter<TS_REQ, TS_REQ_free>>;
using RespPtr = std::unique_ptr<TS_RESP, Deleter<TS_RESP, TS_RESP_free>>;
using Pkcs7Ptr = std::unique_ptr<PKCS7, Deleter<PKCS7, PKCS7_free>>;
using TstPtr = std::unique_ptr<TS_TST_INFO, Deleter<TS_TST_INFO, TS_TST_INFO_free>>;
using ImprintPtr = std::unique_ptr<TS_MSG_IMPRINT, Deleter<TS_MSG_IMPRINT, TS_MSG_IMPRINT_free>>;
using AlgorPtr = std::unique_ptr<X509_ALGOR, Deleter<X509_ALGOR, X509_ALGOR_free>>;
using IntPtr = std::unique_ptr<ASN1_INTEGER, Deleter<ASN1_INTEGER, ASN1_INTEGER_free>>;
using BnPtr = std::unique_ptr<BIGNUM, Deleter<BIGNUM, BN_free>>;
using VerifyPtr = std::unique_ptr<TS_VERIFY_CTX, Deleter<TS_VERIFY_CTX, TS_VERIFY_CTX_free>>;

std::string openssl_error() {
  const unsigned long e = ERR_get_error();
  ERR_clear_error();
  if (e == 0) return "unknown OpenSSL error";
  char buf[256];
  ERR_error_string_n(e, buf, sizeof buf);
  return buf;
}

std::string integer_hex(const ASN1_INTEGER* v) {
  if (!v) return "";
  BnPtr bn(ASN1_INTEGER_to_BN(v, nullptr));
  if (!bn) return "";
  char* h = BN_bn2hex(bn.get());
  std::string s(h ? h : "");
  OPENSSL_free(h);
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string iso_time(const ASN1_GENERALIZEDTIME* t) {
  std::tm tm{};
  if (!t || ASN1_TIME_to_tm(t, &tm) != 1) return "";
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

/// Fills the informative fields of `out` from a token's TSTInfo.
void describe(const TS_TST_INFO* tst, PKCS7* p7, TimestampToken& out) {
  out.time = iso_time(TS_TST_INFO_get_time(tst));
  out.serial = integer_hex(TS_TST_INFO_get_serial(tst));
  if (const ASN1_OBJECT* pol = TS_TST_INFO_get_policy_id(const_cast<TS_TST_INFO*>(tst))) {
    char buf[128];
    OBJ_obj2txt(buf, sizeof buf, pol, 1);
    out.policy = buf;
  }
  if (p7 && PKCS7_type_is_signed(p7)) {
    STACK_OF(X509)* certs = p7->d.sign->cert;
    STACK_OF(PKCS7_SIGNER_INFO)* infos = PKCS7_get_signer_info(p7);
    if (certs && infos && sk_PKCS7_SIGNER_INFO_num(infos) == 1) {
      PKCS7_ISSUER_AND_SERIAL* ias = sk_PKCS7_SIGNER_INFO_value(infos, 0)->issuer_and_serial;
      X509* signer =
          ias ? X509_find_by_issuer_and_serial(certs, ias->issuer, ias->serial) : nullptr;
      if (signer) {
        char* name = X509_NAME_oneline(X509_get_subject_name(signer), nullptr, 0);
        out.tsa = name ? name : "";
        OPENSSL_free(name);
      }
    }
  }
}

/// RecordError unless the TSTInfo's imprint is SHA-256 `imprint`.
void check_imprint(TS_TST_INFO* tst, const Digest& imprint) {
  TS_MSG_IMPRINT* mi = TS_TST_INFO_get_msg_imprint(tst);
  X509_ALGOR* alg = mi ? TS_MSG_IMPRINT_get_algo(mi) : nullptr;
  const ASN1_OBJECT* obj = nullptr;
  if (alg) X509_ALGOR_get0(&obj, nullptr, nullptr, alg);
  if (!obj || OBJ_obj2nid(obj) != NID_sha256)
    throw RecordError("the timestamp token's imprint is not a SHA-256 digest");
  ASN1_OCTET_STRING* msg = TS_MSG_IMPRINT_get_msg(mi);
  if (!msg || ASN1_STRING_length(msg) != 32 ||
      std::memcmp(ASN1_STRING_get0_data(msg), imprint.data(), 32) != 0)
    throw RecordError(
        "the timestamp token covers another digest than this record's (it belongs to "
        "another record or the record was changed after it was timestamped)");
}

std::string der_of(PKCS7* p7) {
  unsigned char* buf = nullptr;
  const int n = i2d_PKCS7(p7, &buf);
  if (n <= 0) throw InternalError("cannot encode a timestamp token: " + openssl_error());
  std::string s(reinterpret_cast<char*>(buf), static_cast<std::size_t>(n));
  OPENSSL_free(buf);
  return s;
}

Pkcs7Ptr read_pkcs7(const std::string& der) {
  const unsigned char* p = reinterpret_cast<const unsigned char*>(der.data());
  Pkcs7Ptr p7(d2i_PKCS7(nullptr, &p, static_cast<long>(der.size())));
  ERR_clear_error();
  return p7;
}

}  // namespace

TimestampRequest make_timestamp_request(const Digest& imprint) {
  ReqPtr req(TS_REQ_new());
  ImprintPtr mi(TS_MSG_IMPRINT_new());
  AlgorPtr alg(X509_ALGOR_new());
  if (!req || !mi || !alg) throw InternalError("out of memory building a timestamp request");
  X509_ALGOR_set0(alg.get(), OBJ_nid2obj(NID_sha256), V_ASN1_NULL, nullptr);
  unsigned char nonce_bytes[8];
  if (RAND_bytes(nonce_bytes, sizeof nonce_bytes) != 1)
    throw InternalError("no random bytes for a nonce");
  nonce_bytes[0] &= 0x7f;  // a positive INTEGER
  BnPtr bn(BN_bin2bn(nonce_bytes, sizeof nonce_bytes, nullptr));
  IntPtr nonce(bn ? BN_to_ASN1_INTEGER(bn.get(), nullptr) : nullptr);
  if (!nonce || TS_REQ_set_version(req.get(), 1) != 1 ||
      TS_MSG_IMPRINT_set_algo(mi.get(), alg.get()) != 1 ||
      TS_MSG_IMPRINT_set_msg(mi.get(), const_cast<unsigned char*>(imprint.data()), 32) != 1 ||
      TS_REQ_set_msg_imprint(req.get(), mi.get()) != 1 ||
      TS_REQ_set_nonce(req.get(), nonce.get()) != 1 || TS_REQ_set_cert_req(req.get(), 1) != 1)
    throw InternalError("cannot build a timestamp request: " + openssl_error());
  unsigned char* buf = nullptr;
  const int n = i2d_TS_REQ(req.get(), &buf);
  if (n <= 0) throw InternalError("cannot encode a timestamp request: " + openssl_error());
  TimestampRequest out;
  out.der.assign(reinterpret_cast<char*>(buf), static_cast<std::size_t>(n));
  OPENSSL_free(buf);
  out.nonce_hex = integer_hex(nonce.get());
  return out;
}

TimestampToken token_from_response(const std::string& der, const Digest& imprint,
                                   const std::string& nonce_hex) {
  const unsigned char* p = reinterpret_cast<const unsigned char*>(der.data());
  RespPtr resp(d2i_TS_RESP(nullptr, &p, static_cast<long>(der.size())));
  ERR_clear_error();
  if (!resp) {
    // A bare token (what `openssl ts -reply -token_out` writes) is accepted too.
    TimestampToken t = parse_token(der);
    Pkcs7Ptr p7 = read_pkcs7(der);
    TstPtr tst(PKCS7_to_TS_TST_INFO(p7.get()));
    check_imprint(tst.get(), imprint);
    return t;
  }
  TS_STATUS_INFO* si = TS_RESP_get_status_info(resp.get());
  const long status = si ? ASN1_INTEGER_get(TS_STATUS_INFO_get0_status(si)) : -1;
  if (status != 0 && status != 1)
    throw RecordError("the TSA refused the request (PKIStatus " + std::to_string(status) + ")");
  PKCS7* token = TS_RESP_get_token(resp.get());
  TS_TST_INFO* tst = TS_RESP_get_tst_info(resp.get());
  if (!token || !tst) throw RecordError("the TSA's response carries no timestamp token");
  check_imprint(tst, imprint);
  if (!nonce_hex.empty() && integer_hex(TS_TST_INFO_get_nonce(tst)) != nonce_hex)
    throw RecordError("the TSA's response answers another request (nonce differs)");
  TimestampToken out;
  out.der = der_of(token);
  describe(tst, token, out);
  return out;
}

TimestampToken parse_token(const std::string& token_der) {
  Pkcs7Ptr p7 = read_pkcs7(token_der);
  if (!p7) throw RecordError("not a timestamp token (no DER CMS structure)");
  TstPtr tst(PKCS7_to_TS_TST_INFO(p7.get()));
  ERR_clear_error();
  if (!tst) throw RecordError("not a timestamp token (no TSTInfo inside the CMS structure)");
  TimestampToken out;
  out.der = token_der;
  describe(tst.get(), p7.get(), out);
  return out;
}

std::string verify_token(const std::string& token_der, const Digest& imprint,
                         const std::vector<std::string>& trust_pem_files, TimestampToken* info) {
  Pkcs7Ptr p7 = read_pkcs7(token_der);
  if (!p7) return "the timestamp token is not DER CMS";
  TstPtr tst(PKCS7_to_TS_TST_INFO(p7.get()));
  ERR_clear_error();
  if (!tst) return "the timestamp token holds no TSTInfo";
  TimestampToken parsed;
  parsed.der = token_der;
  describe(tst.get(), p7.get(), parsed);
  if (info) *info = parsed;
  try {
    check_imprint(tst.get(), imprint);
  } catch (const RecordError& e) {
    return e.what();
  }
  if (trust_pem_files.empty())
    return "no TSA certificate given to check the token against (--tsa-cert)";
  X509_STORE* store = X509_STORE_new();
  STACK_OF(X509)* untrusted = sk_X509_new_null();
  VerifyPtr ctx(TS_VERIFY_CTX_new());
  if (!store || !untrusted || !ctx) throw InternalError("out of memory verifying a timestamp");
  // The context owns the store and the certificates from here on.
  TS_VERIFY_CTX_set_store(ctx.get(), store);
  TS_VERIFY_CTX_set_certs(ctx.get(), untrusted);
  for (const std::string& path : trust_pem_files) {
    const std::string text = read_file(path, 1 << 20);
    BIO* bio = BIO_new_mem_buf(text.data(), static_cast<int>(text.size()));
    int count = 0;
    while (X509* cert = PEM_read_bio_X509(bio, nullptr, nullptr, nullptr)) {
      X509_STORE_add_cert(store, cert);
      sk_X509_push(untrusted, cert);  // also as a candidate signer: tokens without certificates
      ++count;
    }
    BIO_free(bio);
    ERR_clear_error();
    if (count == 0) throw InputError("'" + path + "' holds no PEM certificate (--tsa-cert)");
  }
  // The TSA's own certificate may be the anchor (it is rarely self-signed).
  X509_STORE_set_flags(store, X509_V_FLAG_PARTIAL_CHAIN);
  TS_VERIFY_CTX_set_flags(ctx.get(), TS_VFY_VERSION | TS_VFY_SIGNATURE);
  if (TS_RESP_verify_token(ctx.get(), p7.get()) != 1)
    return "the timestamp token's signature or certificate chain does not verify against the given "
           "TSA "
           "certificates (" +
           openssl_error() + ")";
  return "";
}

namespace {

std::size_t collect(char* data, std::size_t size, std::size_t n, void* user) {
  auto* out = static_cast<std::string*>(user);
  const std::size_t bytes = size * n;
  if (out->size() + bytes > (std::size_t(1) << 20)) return 0;  // aborts the transfer
  out->append(data, bytes);
  return bytes;
}

}  // namespace

std::string post_timestamp_request(const std::string& url, const std::string& request_der,
                                   long timeout_seconds) {
  static const bool initialised = curl_global_init(CURL_GLOBAL_DEFAULT) == CURLE_OK;
  if (!initialised) throw InternalError("libcurl could not be initialised");
  CURL* curl = curl_easy_init();
  if (!curl) throw InternalError("libcurl could not be initialised");
  std::string body;
  curl_slist* headers = curl_slist_append(nullptr, "Content-Type: application/timestamp-query");
  headers = curl_slist_append(headers, "Accept: application/timestamp-reply");
  curl_easy_setopt(curl, CURLOPT_URL, url.c_str());
  curl_easy_setopt(curl, CURLOPT_PROTOCOLS_STR, "http,https");
  curl_easy_setopt(curl, CURLOPT_POST, 1L);
  curl_easy_setopt(curl, CURLOPT_POSTFIELDS, request_der.data());
  curl_easy_setopt(curl, CURLOPT_POSTFIELDSIZE, static_cast<long>(request_der.size()));
  curl_easy_setopt(curl, CURLOPT_HTTPHEADER, headers);
  curl_easy_setopt(curl, CURLOPT_WRITEFUNCTION, collect);
  curl_easy_setopt(curl, CURLOPT_WRITEDATA, &body);
  curl_easy_setopt(curl, CURLOPT_TIMEOUT, timeout_seconds);
  curl_easy_setopt(curl, CURLOPT_NOSIGNAL, 1L);
  const CURLcode rc = curl_easy_perform(curl);
  long status = 0;
  curl_easy_getinfo(curl, CURLINFO_RESPONSE_CODE, &status);
  curl_slist_free_all(headers);
  curl_easy_cleanup(curl);
  if (rc != CURLE_OK)
    throw InputError("the TSA at '" + url + "' did not answer: " + curl_easy_strerror(rc));
  if (status != 200)
    throw InputError("the TSA at '" + url + "' answered HTTP " + std::to_string(status));
  return body;
}

TimestampToken fetch_timestamp(const std::string& url, const Digest& imprint) {
  const TimestampRequest req = make_timestamp_request(imprint);
  return token_from_response(post_timestamp_request(url, req.der), imprint, req.nonce_hex);
}

}  // namespace cagemark
