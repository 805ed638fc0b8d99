#pragma once
/// \file record.h
/// The reference record: a versioned JSON sidecar (`<output>.cagemark.json`) with everything
/// verification needs — the original cage in full precision, normalisation, every parameter,
/// the message, a key identifier (never the key), the basis digest, file hashes — and an
/// HMAC-SHA256 over all of it, so a tampered record, or one made with another key, is refused.
/// It holds the original geometry: keep it private (docs/threat-model.md).
///
/// Format 2 adds evidence that others can check without the watermark key: the keyed tables'
/// salt is a digest of the recorded original (checked on every read), an Ed25519 signature by
/// the owner's identity key over the record's canonical digest (the record names the key's
/// fingerprint), and an RFC 3161 timestamp token over that digest and signature. The signature
/// and the token sit outside the MAC'd body (a token is attached after the record is written).
/// Format 1 records are still read, with a note: their salt is checked the same way, but their
/// mask is not bound to the message and they carry no signature or time.
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/bits.h"
#include "core/prf.h"
#include "evidence/identity.h"
#include "mesh/mesh.h"
#include "spectral/basis.h"
#include "spectral/digest.h"
#include "watermark/options.h"

namespace cagemark {

constexpr const char* kRecordFormat = "cagemark-record";
constexpr int kRecordFormatVersion = 2;

/// One marked cage inside an asset.
struct CageRecord {
  std::size_t index = 0;  ///< position of the cage in the asset (formats/asset.h meshes)
  std::string label;      ///< where it is, for people ("mesh 0 'Duck'", "/World/Cube")
  nlohmann::json where =
      nlohmann::json::object();  ///< format-specific location (mesh/node indices...)
  Cage original;                 ///< topology, full-precision positions, tags
  Normalisation normalisation;
  Plan plan;
  Bits message;
  std::string basis_solver;  ///< "dense" / "sparse" (informative)
  BasisDigest basis_digest;
  nlohmann::json embed_report;  ///< distortion and other figures measured at embed time
};

struct Record {
  int format_version = kRecordFormatVersion;
  std::string tool_version;
  std::string key_id;
  std::string asset_format;  ///< "obj", "off", "ply", ...
  std::string input_path, input_sha256;
  std::string output_path, output_sha256;
  std::vector<CageRecord> cages;
  /// Meshes of the asset left unmarked (embed's per-mesh policy): index, label, vertices,
  /// reason, detail — as EmbedReport::skipped. Written only when non-empty.
  nlohmann::json skipped = nlohmann::json::array();
  // Format 2: identity, time and signature (empty when unsigned / not timestamped). A record
  // states no time of its own: the same inputs give the same bytes, and the token is the time.
  std::string signer_public_key;   ///< hex of the 32 raw Ed25519 public key bytes
  std::string signer_fingerprint;  ///< hex SHA-256 of those bytes
  std::string signature;           ///< hex Ed25519 signature of record_digest (outside the MAC)
  std::string
      timestamp_token;  ///< base64 DER RFC 3161 token over timestamp_imprint (outside the MAC)
  std::vector<std::string> notes;  ///< what a reader should know (e.g. an older format)
  std::string digest;  ///< hex record_digest of the body as read (empty for a new record)
};

/// Public identifier of a key: hex of the first 8 bytes of HMAC-SHA256(key, "cagemark/key-id/v1").
std::string key_id(const Bytes& key);

/// Record → JSON without the MAC (the MAC covers exactly this document's compact dump).
nlohmann::json record_to_json(const Record& r);
/// JSON (MAC already checked or absent) → Record. RecordError on a missing/invalid field.
Record record_from_json(const nlohmann::json& j);

/// Pretty JSON text with "mac": {"algorithm": "HMAC-SHA256", "value": hex}; with a signer, also
/// "identity" (in the body) and "signature"; r.timestamp_token, when set, as "timestamp".
std::string serialize_record(const Record& r, const Bytes& key,
                             const IdentityKey* signer = nullptr);

/// Canonical digest of a record: SHA-256("cagemark-record-v2\n" || compact body), the body being
/// the record JSON without "mac", "signature" and "timestamp". What the signature signs.
Digest record_digest(const Record& r);
/// What a record's RFC 3161 token is over: SHA-256 of the record digest and the signature, so
/// the token dates the signed record.
Digest timestamp_imprint(const Record& r);
/// The text of a record with `token_der` attached as its timestamp (replacing any other); the
/// MAC and the signature stay valid (they do not cover the token). RecordError when `text` is
/// not a format-2 record or the token is not over its imprint.
std::string attach_timestamp(const std::string& text, const std::string& token_der);

/// A record read without the watermark key — for `record check`, disputes and registries:
/// structure, the digests (cage hash, salt) and the fields, but not the MAC. RecordError naming
/// the field when one is invalid.
Record parse_record_unauthenticated(const std::string& text, std::size_t max_depth = 64);

/// What a third party can check in a record with the owner's public key and the TSA's
/// certificates, without the watermark key.
struct RecordCheck {
  int format_version = 0;
  bool digest_ok = false;                    ///< structure, cage hash and salt derivation
  bool signature_ok = false;                 ///< Ed25519 signature by the expected key
  bool timestamp_ok = false;                 ///< token verified against the TSA certificates
  bool timestamp_checked = false;            ///< TSA certificates were given
  std::string digest, signature, timestamp;  ///< "ok" or the reason
  std::string fingerprint;                   ///< the record's signer
  std::string signed_time;                   ///< the token's time, when it verified
  std::string record_digest;                 ///< hex
  bool ok() const { return digest_ok && signature_ok && (!timestamp_checked || timestamp_ok); }
  nlohmann::json to_json() const;
};
/// Checks a record's digests, its signature by `signer` (the key the verifier trusts: the
/// record's own key field is never trusted) and, when `tsa_certs` is not empty, its timestamp.
RecordCheck check_record(const std::string& text, const IdentityKey& signer,
                         const std::vector<std::string>& tsa_certs, std::size_t max_depth = 64);

/// Parses and authenticates a record. RecordError (exit code 4) when the text is over
/// --max-record-bytes, not valid JSON, nested deeper than `max_depth`, names a key twice in one
/// object, is not a record, is of an unknown/newer format version, names another key id
/// (ForeignKeyError: "not made with this key, or tampered") or its MAC fails. Linear in the
/// text, and nothing larger than the text is built before the MAC has been checked.
Record parse_record(const std::string& text, const Bytes& key, std::size_t max_depth = 64);

/// A record file's text, refused (RecordError) without reading it when it is over
/// --max-record-bytes.
std::string read_record_file(const std::string& path);

}  // namespace cagemark
