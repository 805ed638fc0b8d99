#pragma once
/// \file bulk_verify.h
/// `cagemark verify` over many suspects against a registry (1:N identification) or record
/// files: parallel (oneTBB), results delivered in input order as they complete, one JSON line
/// per suspect in a versioned schema, and optional report evidence per detected suspect.
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "bulk/evidence.h"
#include "bulk/identify.h"
#include "core/error.h"

namespace cagemark {

constexpr const char* kVerifyLineSchema = "cagemark-verify-line";
/// Version 1 fields: schema, schema_version, suspect, detected, asset, record_id, recipient,
/// message (hex, when detected), decoded_message, expected_message, false_alarm_probability
/// (corrected for records_searched), single_false_alarm_probability, threshold, records_tried,
/// records_searched (added in 0.1.1; readers of version 1 ignore unknown fields), groups_tried,
/// bits_matched, bits_total, correlation, correspondence, fit_rms, cage{index, label},
/// suspect_mesh, via, reason, collusion{tested, members, screened, records_searched, colluders[]}
/// (bulk/collusion.h; when a group of 2+ records was decoded; added in 0.1.2), error{kind, message}
/// (only when the suspect could not be read; `detected` is then false), index_ms (finding
/// candidates), stage_ms{load, fit, register, sync, decode} (Identification::stage_ms; the
/// stages that ran), time_ms (the whole suspect).
constexpr int kVerifyLineSchemaVersion = 1;

struct BulkVerifyOptions {
  std::vector<std::string> suspects;  ///< paths, in output order (already expanded and sharded)
  std::string registry;               ///< registry file, or
  std::vector<std::string> records;   ///< record files (every suspect is tried against each)
  IdentifyOptions identify;
  int jobs = 0;              ///< worker threads; 0 = all cores
  std::string evidence_dir;  ///< when set: heat-map SVG + GLB per detected suspect here
  std::string
      public_key;  ///< the owner's public key (PEM): the registry's rows must be signed by it
  std::vector<std::string> tsa_certs;  ///< TSA certificates for the registry heads' tokens
};

/// Evidence files of a detected suspect (paths relative to evidence_dir's parent).
struct EvidenceFiles {
  std::string svg, glb;
  int level = 0;
  double max = 0, mean = 0, p95 = 0;
  std::string error;  ///< when the pictures could not be made (the verdict stands)
};

struct SuspectResult {
  std::size_t index = 0;
  std::string suspect;
  bool failed = false;  ///< the suspect could not be read
  ExitCode error_code = ExitCode::Ok;
  std::string error;
  Identification id;  ///< reference/fitted are released after the evidence is made
  EvidenceFiles evidence;
  double time_ms = 0;
  nlohmann::json to_json(double threshold) const;  ///< one JSONL line (schema above)
};

struct BulkVerifySummary {
  std::size_t suspects = 0, detected = 0, not_detected = 0, errors = 0, records = 0;
  double elapsed_s = 0;
  nlohmann::json to_json() const;  ///< {suspects, detected, not_detected, errors, records,
                                   ///< elapsed_s, suspects_per_second}
};

/// Called once per suspect in input order (streaming; from one thread at a time).
using ResultSink = std::function<void(const SuspectResult&)>;
/// Called after each suspect completes, in completion order: (done, total, running summary).
using VerifyProgress = std::function<void(std::size_t, std::size_t, const BulkVerifySummary&)>;

/// Runs bulk verification. UsageError without a key or without a registry/record; RecordError
/// for a tampered record file; a suspect that cannot be read is a result with `failed`.
BulkVerifySummary run_bulk_verify(const BulkVerifyOptions& options, const ResultSink& sink,
                                  const VerifyProgress& progress = {});

/// Bulk exit code: 3 when some suspect could not be read, else 0 when at least one suspect was
/// detected, else 1 (as single verify: 0 = detected, 1 = not detected).
int bulk_exit_code(const BulkVerifySummary& s);

}  // namespace cagemark
