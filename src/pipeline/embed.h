#pragma once
/// \file embed.h
/// `cagemark embed`: read an asset, mark its cage, self-check, write the asset and its record.
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "core/bits.h"
#include "core/prf.h"
#include "evidence/identity.h"
#include "formats/asset.h"
#include "record/record.h"
#include "spectral/basis.h"
#include "spectral/digest.h"
#include "watermark/options.h"

namespace cagemark {

/// Evidence attached to a record at embed time (record/record.h, format 2).
struct EvidenceOptions {
  std::shared_ptr<const IdentityKey> signer;  ///< signs the record; null = unsigned
  std::string tsa_url;  ///< RFC 3161 TSA to timestamp the record; empty = none
};

struct EmbedOptions {
  std::string input;
  std::string output;
  std::string record;  ///< empty: `<output>.cagemark.json`
  Bits message;        ///< k = watermark.bits bits
  Bytes key;
  WatermarkOptions watermark;
  SpectralOptions spectral;
  std::optional<Scheme> scheme;  ///< override the file's (or the automatic) scheme
  bool distortion = true;        ///< measure the limit-surface distortion (paper Table 2)
  int distortion_level = -1;     ///< subdivision level of the distortion sampling; -1 = 3
                                 ///< for cages up to 3k vertices, else 1
                                 ///< (keeps the measurement within the embed time budget)
  bool self_check = true;        ///< re-read the written files and verify them
  AssetWriteOptions write;       ///< Draco re-encoding settings for scene formats
  /// Per-mesh policy. A mesh of a multi-mesh asset that cannot carry the payload (too few
  /// coefficients, not a valid cage, or its mark does not survive the output's precision) is
  /// left unmarked and reported in `skipped`;
  /// with require_all the asset is refused instead (CapacityError, nothing written).
  bool require_all = false;
  /// A Draco mesh whose mark does not survive gets one more POSITION bit at a time up to this
  /// bound (the smallest value that passes the self-check): 16 bits put a vertex within 1/65535
  /// of the mesh's box, finer than pipelines ship; 0 = never raise.
  int max_draco_bits = 16;
  EvidenceOptions evidence;  ///< signature and timestamp of the record
};

/// The record text with its signature (options.signer) and, with options.tsa_url, its RFC 3161
/// token fetched from the TSA (InputError when the TSA cannot be reached or refuses).
std::string sign_and_timestamp(const Record& record, const Bytes& key,
                               const EvidenceOptions& options);

struct EmbedReport {
  std::string output, record;
  nlohmann::json cages = nlohmann::json::array();  ///< per marked cage: counts, plan, distortion
  /// Meshes left unmarked: index, label, vertices, reason ("capacity": too few coefficients;
  /// "invalid-cage": no cage even through its manifold split — degenerate faces, non-finite
  /// points; "self-check": the mark did not survive the output),
  /// detail, attempts (Draco bits tried).
  nlohmann::json skipped = nlohmann::json::array();
  std::vector<std::string> files;  ///< every file written (output first)
  std::vector<Positions> marked;   ///< marked positions per record cage (record order)
  std::map<std::string, double> timings_ms;
  /// Stable schema: record, output, distortion {l1, l2, linf} (first cage), cages[], skipped[],
  /// timings_ms.
  nlohmann::json to_json() const;
};

/// Default record path for an output: `<output>.cagemark.json`.
std::string default_record_path(const std::string& output);

EmbedReport embed_file(const EmbedOptions& options);

}  // namespace cagemark
