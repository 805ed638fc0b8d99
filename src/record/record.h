#pragma once
/// \file record.h
/// The reference record: a versioned JSON sidecar (`<output>.cagemark.json`) with everything
/// verification needs — the original cage in full precision, normalisation, every parameter,
/// the message, a key identifier (never the key), the basis digest, file hashes — and an
/// HMAC-SHA256 over all of it, so a tampered record, or one made with another key, is refused.
/// It holds the original geometry: keep it private (see the README's threat model).
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/bits.h"
#include "core/prf.h"
#include "mesh/mesh.h"
#include "spectral/basis.h"
#include "spectral/digest.h"
#include "watermark/options.h"

namespace cagemark {

constexpr const char* kRecordFormat = "cagemark-record";
constexpr int kRecordFormatVersion = 1;

/// One marked cage inside an asset.
struct CageRecord {
  std::size_t index = 0;           ///< position of the cage in the asset (formats/asset.h meshes)
  std::string label;               ///< where it is, for people ("mesh 0 'Duck'", "/World/Cube")
  nlohmann::json where = nlohmann::json::object();  ///< format-specific location (mesh/node indices...)
  Cage original;                   ///< topology, full-precision positions, tags
  Normalisation normalisation;
  Plan plan;
  Bits message;
  std::string basis_solver;        ///< "dense" / "sparse" (informative)
  BasisDigest basis_digest;
  nlohmann::json embed_report;     ///< distortion and other figures measured at embed time
};

struct Record {
  int format_version = kRecordFormatVersion;
  std::string tool_version;
  std::string key_id;
  std::string asset_format;        ///< "obj", "off", "ply", ...
  std::string input_path, input_sha256;
  std::string output_path, output_sha256;
  std::vector<CageRecord> cages;
  /// Meshes of the asset left unmarked (embed's per-mesh policy): index, label, vertices,
  /// reason, detail — as EmbedReport::skipped. Written only when non-empty.
  nlohmann::json skipped = nlohmann::json::array();
};

/// Public identifier of a key: hex of the first 8 bytes of HMAC-SHA256(key, "cagemark/key-id/v1").
std::string key_id(const Bytes& key);

/// Record → JSON without the MAC (the MAC covers exactly this document's compact dump).
nlohmann::json record_to_json(const Record& r);
/// JSON (MAC already checked or absent) → Record. RecordError on a missing/invalid field.
Record record_from_json(const nlohmann::json& j);

/// Pretty JSON text with "mac": {"algorithm": "HMAC-SHA256", "value": hex}.
std::string serialize_record(const Record& r, const Bytes& key);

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
