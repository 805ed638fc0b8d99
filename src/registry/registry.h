#pragma once
/// \file registry.h
/// The record registry: one SQLite file holding every reference record of a batch (or of many
/// batches), so bulk verification can answer "which asset, which recipient" for a suspect.
///
/// Per record: the record's JSON text exactly as `serialize_record` wrote it (HMAC included, so
/// it is authenticated again whenever it is used, and exports byte for byte as a sidecar) and
/// indexed columns — asset (relative path in the batch tree), key id, message hex, recipient,
/// input/output SHA-256, vertex/face counts, creation time. Per cage: its group key (records that
/// share the original cage and watermark plan decode a suspect identically), its affine vertex
/// signature with the counts (B-tree index), and its surface signatures of the cage and of its
/// subdivided surfaces in an R*Tree, so candidates come from a range query, never a scan.
///
/// Tamper evidence (schema 2): the records table is an append-only log. Each row's canonical
/// text (every column but the record text, plus that text's SHA-256) is hash-chained to the row
/// before it and, when the registry has a signer, signed with the owner's Ed25519 key; heads
/// (the chain hash at a row count) can carry RFC 3161 timestamp tokens. check() finds any row
/// edited, deleted, reordered or inserted with sqlite3 behind cagemark's back, and says which.
///
/// Concurrency: WAL journaling, a busy timeout and BEGIN IMMEDIATE transactions retried on
/// SQLITE_BUSY, so several processes (parallel pipeline jobs) can add records to one file at
/// once without losing or corrupting any. One Registry object serialises its own callers with a
/// mutex, so threads may share it.
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "evidence/identity.h"
#include "record/record.h"
#include "registry/signature.h"

namespace cagemark {

class Database;

constexpr const char* kRegistryFormat = "cagemark-registry";
constexpr int kRegistrySchemaVersion = 2;

/// One finding of Registry::check.
struct RegistryProblem {
  std::int64_t seq = 0;        ///< log position (0: not in the log)
  std::int64_t record_id = 0;  ///< records.id (0: none)
  std::string asset;
  std::string what;
};

/// What Registry::check found.
struct RegistryCheck {
  int schema_version = 0;
  std::size_t rows = 0, signed_rows = 0;
  std::string signer;          ///< fingerprint the rows were checked against; empty = unsigned
  bool signer_pinned = false;  ///< the key came from the caller, not from the registry itself
  std::string head_hash;       ///< chain hash after the last row
  std::size_t heads = 0, heads_timestamped = 0;
  std::string last_timestamp;  ///< time of the newest timestamped head (verified when certs given)
  std::vector<RegistryProblem> problems;
  std::vector<std::string> notes;
  bool ok() const { return problems.empty(); }
  nlohmann::json to_json() const;
  /// The first `max_items` problems, one per line, for error messages.
  std::string summary(std::size_t max_items = 5) const;
};

/// One row of the registry's record table.
struct RegistryEntry {
  std::int64_t id = 0;
  std::string asset;  ///< relative path in the batch tree (or the output path)
  std::string output_path, input_path, input_sha256, output_sha256;
  std::string key_id, message_hex;
  std::string recipient;                           ///< empty when the message was given directly
  std::size_t vertices = 0, faces = 0, cages = 0;  ///< totals over the record's cages
  std::string created_at;                          ///< UTC, ISO 8601
  std::string record_sha256;                       ///< of the record text
};

/// A cage of a record found for a suspect.
struct CageCandidate {
  std::int64_t cage_id = 0, record_id = 0;
  std::size_t cage_index = 0;
  std::string group_key;
  std::string message_hex;
  double distance = 0;       ///< signature distance in tolerance units (0 for exact matches)
  std::string via;           ///< "sha256", "surface:<level>", "counts" or "all"
  std::size_t vertices = 0;  ///< of the recorded cage (0 when not fetched)
};

struct AddResult {
  std::int64_t id = 0;
  bool inserted = false;  ///< false: the very same record text was already there
};

class Registry {
 public:
  /// Opens a registry file; `create` makes a new one when the file does not exist. InputError
  /// when the file is not a registry (or of a newer schema version), OutputError when it cannot
  /// be created.
  Registry(const std::string& path, bool create);
  ~Registry();
  Registry(const Registry&) = delete;
  Registry& operator=(const Registry&) = delete;

  /// Adds one record (its text as written by serialize_record and its parsed form). Idempotent:
  /// the same text again returns the existing id. Retries while other writers hold the lock.
  /// `marked`: the marked positions of each record cage (record order), which is what copies of
  /// the asset carry: the signatures are computed from them (the mark's low frequencies move a
  /// cage's covariance ratios by up to ~0.02, most of the index box). Without them, the
  /// originals' signatures are indexed (marked_positions() in pipeline/verify.h recomputes them).
  AddResult add(const std::string& record_text, const Record& record, const std::string& asset,
                const std::string& recipient, const std::vector<Positions>* marked = nullptr);

  /// Records of `key_id` whose output (marked file) has this SHA-256 (hex).
  std::vector<RegistryEntry> find_by_output_sha256(const std::string& key_id,
                                                   const std::string& sha);
  /// Records of `key_id` made from an input with this SHA-256.
  std::vector<RegistryEntry> find_by_input_sha256(const std::string& key_id,
                                                  const std::string& sha);
  std::optional<RegistryEntry> entry(std::int64_t id);
  /// The record text (for parse_record / export).
  std::string record_text(std::int64_t id);
  /// Every record, in insertion order.
  std::vector<RegistryEntry> list();
  std::size_t size();
  std::size_t size(const std::string& key_id);  ///< records of one key

  /// Candidate groups of key `key_id` for a suspect mesh, one representative cage per group key:
  /// surface signature within `tol.cage` of a cage's own signature, or within `tol.subdivided`
  /// of one of its subdivided surfaces when the suspect (`vertices.vertices`) is denser than the
  /// cage (R*Tree range queries), or the same vertex/face counts with a matching affine vertex
  /// signature (B-tree range). The surface hits come first, sorted by distance, at most `limit`;
  /// then at most `affine_limit` count/affine hits not among them, sorted by their distance.
  std::vector<CageCandidate> candidates(const std::string& key_id, const SurfaceSignature& surface,
                                        const VertexSignature& vertices,
                                        const SignatureTolerance& tol, std::size_t limit,
                                        std::size_t affine_limit = 4);
  /// One cage per group of the records whose output has this SHA-256 (a byte copy).
  std::vector<CageCandidate> candidates_by_output(const std::string& key_id,
                                                  const std::string& sha);
  /// One cage per group key of `key_id` (exhaustive search: every record is tried).
  std::vector<CageCandidate> all_groups(const std::string& key_id);
  /// Every cage of `key_id` sharing `group_key` (all recipients of one original cage and plan).
  std::vector<CageCandidate> group(const std::string& key_id, const std::string& group_key);

  /// Group key of a record's cage: SHA-256 over the cage hash, the plan and the basis digest,
  /// i.e. everything extraction depends on except the message.
  static std::string group_key_of(const Record& r, std::size_t cage);

  /// Signs every row added from now on (the registry remembers the first signer's public key and
  /// refuses rows signed by another, or unsigned rows once it is signed). Null: rows are chained
  /// but unsigned.
  void set_signer(std::shared_ptr<const IdentityKey> signer);
  /// Checks the log: every row's chain hash, signature (against `expected`, else the key the
  /// registry names), columns and record text, the rows' order and count, the heads and the
  /// index tables' messages. `tsa_certs`: also verify the heads' timestamp tokens.
  RegistryCheck check(const IdentityKey* expected = nullptr,
                      const std::vector<std::string>& tsa_certs = {});
  /// Records a signed head over the whole log and, with a TSA URL, its RFC 3161 token.
  void write_head(const std::string& tsa_url);
  int schema_version() const { return schema_version_; }

  const std::string& path() const { return path_; }

 private:
  void create_schema();
  void check_schema();
  void check_tables();
  /// Appends records row `id` to the log (inside add's transaction).
  void append_log(std::int64_t id);
  void check_index(const std::map<std::int64_t, RegistryEntry>& records,
                   const std::map<std::int64_t, std::map<std::size_t, std::string>>& messages,
                   RegistryCheck& c);
  void check_heads(const std::map<std::int64_t, std::string>& hash_at, const IdentityKey* key,
                   const std::vector<std::string>& tsa_certs, std::int64_t last_seq,
                   RegistryCheck& c);
  int schema_version_ = kRegistrySchemaVersion;
  std::shared_ptr<const IdentityKey> signer_;
  std::string path_;
  std::unique_ptr<Database> db_;
  std::mutex mutex_;
};

}  // namespace cagemark
