#pragma once
/// \file timestamp.h
/// RFC 3161 trusted timestamps through OpenSSL 3's TS API: a request over a SHA-256 imprint, the
/// TSA's response reduced to its token (the CMS SignedData the TSA signed), and the token's check
/// against the TSA certificate chain a verifier trusts. A token proves that the imprint — and so
/// the record or registry head it is the digest of — existed at the token's time; it cannot be
/// back-dated without the TSA's private key.
#include <string>
#include <vector>

#include "core/prf.h"

namespace cagemark {

/// A DER TimeStampReq for a SHA-256 imprint, with a random 64-bit nonce and certReq set (the
/// TSA then embeds its certificate, so a verifier needs only the trust anchor).
struct TimestampRequest {
  std::string der;
  std::string nonce_hex;
};
TimestampRequest make_timestamp_request(const Digest& imprint);

/// What a token says. Parsing does not trust it: verify_token does.
struct TimestampToken {
  std::string der;     ///< the TimeStampToken (CMS ContentInfo), DER
  std::string time;    ///< genTime, ISO 8601 UTC (YYYY-MM-DDThh:mm:ssZ)
  std::string serial;  ///< hex
  std::string policy;  ///< the TSA policy OID
  std::string tsa;     ///< the signer certificate's subject, when the token embeds it
};

/// The token of a TimeStampResp (DER, as a TSA answers) — or of a bare token file. RecordError
/// naming the cause unless its status is granted, its imprint is SHA-256 `imprint` and, when
/// `nonce_hex` is given, its nonce is that one.
TimestampToken token_from_response(const std::string& response_der, const Digest& imprint,
                                   const std::string& nonce_hex = "");

/// Parses a stored token without trusting it; RecordError when it is not a timestamp token.
TimestampToken parse_token(const std::string& token_der);

/// Checks a token: its CMS signature, the signer's certificate chain up to one of the
/// certificates in `trust_pem_files` (a CA, or the TSA's own certificate; partial chains are
/// accepted), the timeStamping key usage, and that its imprint is SHA-256 `imprint`. Returns ""
/// when valid, else the reason; `info` gets the parsed token either way when it parses.
std::string verify_token(const std::string& token_der, const Digest& imprint,
                         const std::vector<std::string>& trust_pem_files,
                         TimestampToken* info = nullptr);

/// POSTs a request to a TSA over HTTP(S) (libcurl; Content-Type application/timestamp-query)
/// and returns the response body. InputError naming the URL on a network error, an HTTP status
/// other than 200 or a response over 1 MiB.
std::string post_timestamp_request(const std::string& url, const std::string& request_der,
                                   long timeout_seconds = 30);

/// Asks `url` for a token over `imprint` (request, POST, response checked with its nonce).
TimestampToken fetch_timestamp(const std::string& url, const Digest& imprint);

}  // namespace cagemark
