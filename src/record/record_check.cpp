#include <optional>
#include <string>
#include <vector>

#include "core/error.h"
#include "evidence/identity.h"
#include "evidence/timestamp.h"
#include "record/record.h"
#include "record/record_detail.h"

namespace cagemark {

using json = nlohmann::json;
using record_detail::body_of;
using record_detail::digest_hex;
using record_detail::parse_document;
using record_detail::record_of;
using record_detail::signed_message;
using record_detail::timestamp_json_time;

nlohmann::json RecordCheck::to_json() const {
  json j;
  j["ok"] = ok();
  j["format_version"] = format_version;
  j["digest_ok"] = digest_ok;
  j["digest"] = digest;
  j["signature_ok"] = signature_ok;
  j["signature"] = signature;
  j["timestamp_checked"] = timestamp_checked;
  j["timestamp_ok"] = timestamp_ok;
  j["timestamp"] = timestamp;
  j["signed_time"] = signed_time.empty() ? json() : json(signed_time);
  j["fingerprint"] = fingerprint;
  j["record_digest"] = record_digest;
  return j;
}

namespace {

std::string check_signature(const json& j, const Record* r, const IdentityKey& signer) {
  if (j["format_version"].get<int>() < 2) return "a format 1 record is not signed";
  if (!r) return "the record cannot be read, so its signature cannot be checked";
  if (r->signature.empty() || r->signer_public_key.empty())
    return "the record is not signed (embed with --signing-key)";
  if (r->signer_fingerprint != signer.fingerprint())
    return "the record is signed by key " + r->signer_fingerprint +
           ", not by the given public key " + signer.fingerprint();
  Bytes sig;
  try {
    sig = hex_decode(r->signature);
  } catch (const InputError&) {
    return "the signature is not hex";
  }
  if (!signer.verify(signed_message(r->digest), sig))
    return "the signature does not verify: the record was changed after it was signed";
  return "ok";
}

}  // namespace

RecordCheck check_record(const std::string& text, const IdentityKey& signer,
                         const std::vector<std::string>& tsa_certs, std::size_t max_depth) {
  RecordCheck c;
  c.timestamp_checked = !tsa_certs.empty();
  json j;
  try {
    j = parse_document(text, max_depth);
  } catch (const RecordError& e) {
    c.digest = c.signature = c.timestamp = e.what();
    return c;
  }
  c.format_version = j["format_version"].get<int>();
  std::optional<Record> r;
  try {
    r = record_of(j);
    c.digest_ok = true;
    c.digest = "ok";
  } catch (const RecordError& e) {
    c.digest = e.what();
  }
  c.record_digest = digest_hex(body_of(j));
  if (r) {
    c.fingerprint = r->signer_fingerprint;
  }
  c.signature = check_signature(j, r ? &*r : nullptr, signer);
  c.signature_ok = c.signature == "ok";
  if (!r || r->timestamp_token.empty()) {
    c.timestamp =
        "the record carries no timestamp (embed with --tsa-url, or `cagemark timestamp "
        "request|attach`)";
    return c;
  }
  std::string der;
  try {
    der = base64_decode(r->timestamp_token);
  } catch (const InputError&) {
    c.timestamp = "the timestamp token is not base64";
    return c;
  }
  if (!c.timestamp_checked) {
    const std::string t = timestamp_json_time(der);
    c.timestamp = "a token dated " + (t.empty() ? std::string("?") : t) +
                  " is present but was not checked (give --tsa-cert)";
    return c;
  }
  TimestampToken info;
  c.timestamp = verify_token(der, timestamp_imprint(*r), tsa_certs, &info);
  c.timestamp_ok = c.timestamp.empty();
  if (c.timestamp_ok) {
    c.timestamp = "ok";
    c.signed_time = info.time;
  }
  return c;
}

}  // namespace cagemark
