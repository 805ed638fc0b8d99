#include "registry/registry.h"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <unordered_set>

#include "core/error.h"
#include "core/limits.h"
#include "registry/registry_internal.h"
#include "registry/sqlite_db.h"

namespace cagemark {

namespace {

// Schema version 2 (1 had no log and heads). Every statement is idempotent so that two processes
// creating the same new registry at once both succeed. The R*Tree holds one box per surface
// signature (a point: min == max, stored as 32-bit floats rounded outwards by SQLite); `surfaces`
// keeps the exact doubles.
const char* kSchema = R"sql(
CREATE TABLE IF NOT EXISTS meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS records(
  id INTEGER PRIMARY KEY,
  asset TEXT NOT NULL, output_path TEXT NOT NULL, input_path TEXT NOT NULL,
  input_sha256 TEXT NOT NULL, output_sha256 TEXT NOT NULL,
  key_id TEXT NOT NULL, message_hex TEXT NOT NULL, recipient TEXT,
  vertices INTEGER NOT NULL, faces INTEGER NOT NULL, cages INTEGER NOT NULL,
  created_at TEXT NOT NULL, record_sha256 TEXT NOT NULL UNIQUE, record_json TEXT NOT NULL);
CREATE INDEX IF NOT EXISTS records_asset ON records(asset);
CREATE INDEX IF NOT EXISTS records_output ON records(key_id, output_sha256);
CREATE INDEX IF NOT EXISTS records_input ON records(key_id, input_sha256);
CREATE INDEX IF NOT EXISTS records_message ON records(key_id, message_hex);
CREATE INDEX IF NOT EXISTS records_recipient ON records(recipient);
CREATE INDEX IF NOT EXISTS records_created ON records(created_at);
CREATE TABLE IF NOT EXISTS cages(
  id INTEGER PRIMARY KEY,
  record_id INTEGER NOT NULL REFERENCES records(id) ON DELETE CASCADE,
  cage_index INTEGER NOT NULL, key_id TEXT NOT NULL, group_key TEXT NOT NULL,
  message_hex TEXT NOT NULL, vertices INTEGER NOT NULL, faces INTEGER NOT NULL,
  vsig_skewness REAL, vsig_kurtosis REAL);
CREATE INDEX IF NOT EXISTS cages_counts ON cages(key_id, vertices, faces, vsig_kurtosis);
CREATE INDEX IF NOT EXISTS cages_group ON cages(key_id, group_key, message_hex);
CREATE INDEX IF NOT EXISTS cages_record ON cages(record_id);
CREATE TABLE IF NOT EXISTS surfaces(
  id INTEGER PRIMARY KEY,
  cage_id INTEGER NOT NULL REFERENCES cages(id) ON DELETE CASCADE,
  level TEXT NOT NULL, f0 REAL NOT NULL, f1 REAL NOT NULL, f2 REAL NOT NULL, f3 REAL NOT NULL,
  area REAL NOT NULL);
CREATE INDEX IF NOT EXISTS surfaces_cage ON surfaces(cage_id);
CREATE VIRTUAL TABLE IF NOT EXISTS surface_index USING rtree(
  id, f0_min, f0_max, f1_min, f1_max, f2_min, f2_max, f3_min, f3_max);
CREATE TABLE IF NOT EXISTS log(
  seq INTEGER PRIMARY KEY, record_id INTEGER NOT NULL, row_json TEXT NOT NULL,
  prev_hash TEXT NOT NULL, row_hash TEXT NOT NULL, signature TEXT, signer TEXT);
CREATE TABLE IF NOT EXISTS heads(
  seq INTEGER PRIMARY KEY, head_hash TEXT NOT NULL, created_at TEXT NOT NULL,
  signature TEXT, signer TEXT, tsa_token TEXT);
)sql";

}  // namespace

const char* kEntryColumns =
    "id, asset, output_path, input_path, input_sha256, output_sha256, key_id, message_hex, "
    "recipient, vertices, faces, cages, created_at, record_sha256";

RegistryEntry entry_of(const Statement& s) {
  RegistryEntry e;
  e.id = s.int64(0);
  e.asset = s.text(1);
  e.output_path = s.text(2);
  e.input_path = s.text(3);
  e.input_sha256 = s.text(4);
  e.output_sha256 = s.text(5);
  e.key_id = s.text(6);
  e.message_hex = s.text(7);
  e.recipient = s.is_null(8) ? "" : s.text(8);
  e.vertices = static_cast<std::size_t>(s.int64(9));
  e.faces = static_cast<std::size_t>(s.int64(10));
  e.cages = static_cast<std::size_t>(s.int64(11));
  e.created_at = s.text(12);
  e.record_sha256 = s.text(13);
  return e;
}

std::string legacy_message(const std::string& path) {
  return "registry '" + path +
         "' was made by an older cagemark (schema 1) and has no tamper-evident "
         "log; move its records into a new registry: `cagemark registry export " +
         path +
         " DIR && cagemark registry import NEW.db DIR/*.cagemark.json --key-file KEY --signing-key "
         "SK` "
         "(asset and recipient are kept; the rows' times become the import time)";
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

namespace {

/// Columns 0..4 of every candidate query: cage id, record id, cage index, group key, message.
/// Fractions of the search half-widths tried in turn by the nearest-first queries (each box
/// doubles the last: the rows read stay within a small factor of those the answer needs).
constexpr double kBoxFractions[] = {1.0 / 16, 1.0 / 8, 1.0 / 4, 1.0 / 2, 1.0};

CageCandidate candidate_of(const Statement& s, const std::string& via) {
  CageCandidate c;
  c.cage_id = s.int64(0);
  c.record_id = s.int64(1);
  c.cage_index = static_cast<std::size_t>(s.int64(2));
  c.group_key = s.text(3);
  c.message_hex = s.text(4);
  c.via = via;
  return c;
}

}  // namespace

Registry::Registry(const std::string& path, bool create) : path_(path) {
  db_ = std::make_unique<Database>(path, create);
  bool has_meta = false;
  {
    Statement s =
        db_->prepare("SELECT count(*) FROM sqlite_master WHERE type='table' AND name='meta'");
    has_meta = s.step() && s.int64(0) > 0;
  }
  if (!has_meta) {
    if (!create)
      throw InputError("'" + path +
                       "' is an SQLite file but not a cagemark registry (no meta table)");
    create_schema();
  }
  try {
    check_schema();
  } catch (const InternalError& e) {
    // SQL failing on a schema this code did not make (a meta table without its columns, ...)
    // is the file's fault: an input error naming it.
    throw InputError("'" + path + "' is a damaged cagemark registry (" + e.what() + ")");
  }
}

Registry::~Registry() = default;

void Registry::create_schema() {
  db_->write_transaction([&] {
    db_->exec(kSchema);
    Statement s = db_->prepare("INSERT OR IGNORE INTO meta(key, value) VALUES (?1, ?2)");
    s.bind(1, std::string("format")).bind(2, std::string(kRegistryFormat)).run();
    s.reset();
    s.bind(1, std::string("schema_version")).bind(2, std::to_string(kRegistrySchemaVersion)).run();
  });
}

void Registry::check_schema() {
  std::string format, version;
  Statement s = db_->prepare("SELECT key, value FROM meta");
  while (s.step()) {
    if (s.text(0) == "format") format = s.text(1);
    if (s.text(0) == "schema_version") version = s.text(1);
  }
  if (format != kRegistryFormat)
    throw InputError("'" + path_ + "' is not a cagemark registry (meta format '" + format + "')");
  int v = 0;
  try {
    v = std::stoi(version);
  } catch (...) {
    throw InputError("registry '" + path_ + "' has no valid schema_version");
  }
  if (v > kRegistrySchemaVersion)
    throw InputError("registry '" + path_ + "' has schema version " + version +
                     ", newer than this cagemark supports (" +
                     std::to_string(kRegistrySchemaVersion) + "); upgrade cagemark");
  schema_version_ = v;
  check_tables();
}

void Registry::check_tables() {
  // A registry file is untrusted input: every table the queries read must be there with its
  // columns (a damaged or hand-made file is an input error, not an SQL failure that would read
  // as an internal one). The R*Tree is checked by the queries themselves (SQLITE_CORRUPT_VTAB).
  static const std::vector<std::pair<const char*, std::vector<const char*>>> kTables = {
      {"records",
       {"id", "asset", "output_path", "input_path", "input_sha256", "output_sha256", "key_id",
        "message_hex", "recipient", "vertices", "faces", "cages", "created_at", "record_sha256",
        "record_json"}},
      {"cages",
       {"id", "record_id", "cage_index", "key_id", "group_key", "message_hex", "vertices", "faces",
        "vsig_skewness", "vsig_kurtosis"}},
      {"surfaces", {"id", "cage_id", "level", "f0", "f1", "f2", "f3", "area"}},
      {"surface_index",
       {"id", "f0_min", "f0_max", "f1_min", "f1_max", "f2_min", "f2_max", "f3_min", "f3_max"}}};
  for (const auto& [table, columns] : kTables) {
    Statement t = db_->prepare("SELECT type FROM sqlite_master WHERE name = ?1");
    t.bind(1, std::string(table));
    if (!t.step() || t.text(0) != "table")
      throw InputError("'" + path_ + "' is not a complete cagemark registry: it has no table '" +
                       table + "'");
    std::unordered_set<std::string> have;
    Statement c = db_->prepare(std::string("PRAGMA table_info(") + table + ")");
    while (c.step()) have.insert(c.text(1));
    for (const char* col : columns)
      if (!have.count(col))
        throw InputError("'" + path_ + "' is not a complete cagemark registry: table '" + table +
                         "' has no column '" + col + "'");
    // And it can be read (an R*Tree needs its shadow tables): SQL errors here are the file's.
    try {
      Statement q = db_->prepare(std::string("SELECT * FROM ") + table + " LIMIT 1");
      (void)q.step();
    } catch (const InternalError& e) {
      throw InputError("'" + path_ + "' is a damaged cagemark registry: table '" + table +
                       "' cannot be read (" + e.what() + ")");
    }
  }
}

std::string Registry::group_key_of(const Record& r, std::size_t cage) {
  const nlohmann::json j = record_to_json(r).at("cages").at(cage);
  return to_hex(sha256("cagemark/group/v1\n" + j.at("cage_sha256").get<std::string>() + "\n" +
                       j.at("watermark").dump() + "\n" + j.at("basis").dump()));
}

AddResult Registry::add(const std::string& text, const Record& rec, const std::string& asset,
                        const std::string& recipient, const std::vector<Positions>* marked) {
  if (marked && marked->size() != rec.cages.size())
    throw InternalError("registry add: " + std::to_string(marked->size()) +
                        " marked cages for a record of " + std::to_string(rec.cages.size()));
  if (rec.cages.empty()) throw RecordError("cannot register a record without cages");
  if (schema_version_ < 2) throw RecordError(legacy_message(path_));
  // The expensive part (subdividing each cage for its level signatures) runs before the lock.
  struct CageRow {
    std::string group, message;
    VertexSignature vsig;
    std::vector<LevelSignature> levels;
  };
  std::vector<CageRow> rows;
  std::size_t vertices = 0, faces = 0;
  for (std::size_t i = 0; i < rec.cages.size(); ++i) {
    Cage c = rec.cages[i].original;
    if (marked) {
      if ((*marked)[i].rows() != c.positions.rows())
        throw InternalError("registry add: marked cage " + std::to_string(i) +
                            " has another vertex count");
      c.positions = (*marked)[i];
    }
    rows.push_back({group_key_of(rec, i), bits_to_hex(rec.cages[i].message),
                    vertex_signature(c.topology, c.positions), reference_signatures(c)});
    vertices += c.num_vertices();
    faces += c.topology.num_faces();
  }
  const std::string record_sha = to_hex(sha256(text));
  AddResult result;
  std::lock_guard<std::mutex> lock(mutex_);
  db_->write_transaction([&] {
    result = {};
    Statement ins = db_->prepare(
        "INSERT OR IGNORE INTO records(asset, output_path, input_path, input_sha256, "
        "output_sha256, key_id, message_hex, recipient, vertices, faces, cages, created_at, "
        "record_sha256, record_json) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, "
        "?13, ?14)");
    ins.bind(1, asset).bind(2, rec.output_path).bind(3, rec.input_path).bind(4, rec.input_sha256);
    ins.bind(5, rec.output_sha256).bind(6, rec.key_id).bind(7, rows[0].message);
    ins.bind(8, recipient.empty() ? std::optional<std::string>()
                                  : std::optional<std::string>(recipient));
    ins.bind(9, static_cast<std::int64_t>(vertices)).bind(10, static_cast<std::int64_t>(faces));
    ins.bind(11, static_cast<std::int64_t>(rec.cages.size())).bind(12, utc_now());
    ins.bind(13, record_sha).bind(14, text);
    ins.run();
    if (db_->changes() == 0) {
      Statement q = db_->prepare("SELECT id FROM records WHERE record_sha256 = ?1");
      q.bind(1, record_sha);
      if (!q.step()) throw InternalError("registry: record vanished during insert");
      result.id = q.int64(0);
      return;
    }
    result.id = db_->last_insert_rowid();
    result.inserted = true;
    append_log(result.id);
    Statement cage = db_->prepare(
        "INSERT INTO cages(record_id, cage_index, key_id, group_key, message_hex, vertices, "
        "faces, vsig_skewness, vsig_kurtosis) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9)");
    Statement surf = db_->prepare(
        "INSERT INTO surfaces(cage_id, level, f0, f1, f2, f3, area) VALUES (?1, ?2, ?3, ?4, ?5, "
        "?6, ?7)");
    Statement box = db_->prepare(
        "INSERT INTO surface_index(id, f0_min, f0_max, f1_min, f1_max, f2_min, f2_max, f3_min, "
        "f3_max) VALUES (?1, ?2, ?2, ?3, ?3, ?4, ?4, ?5, ?5)");
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const CageRow& r = rows[i];
      cage.reset();
      cage.bind(1, result.id).bind(2, static_cast<std::int64_t>(rec.cages[i].index));
      cage.bind(3, rec.key_id).bind(4, r.group).bind(5, r.message);
      cage.bind(6, static_cast<std::int64_t>(r.vsig.vertices))
          .bind(7, static_cast<std::int64_t>(r.vsig.faces));
      if (r.vsig.valid)
        cage.bind(8, r.vsig.skewness).bind(9, r.vsig.kurtosis);
      else
        cage.bind_null(8).bind_null(9);
      cage.run();
      const std::int64_t cage_id = db_->last_insert_rowid();
      for (const LevelSignature& l : r.levels) {
        surf.reset();
        surf.bind(1, cage_id).bind(2, l.level);
        for (int k = 0; k < 4; ++k) surf.bind(3 + k, l.signature.f[static_cast<std::size_t>(k)]);
        surf.bind(7, l.signature.area).run();
        const std::int64_t sid = db_->last_insert_rowid();
        box.reset();
        box.bind(1, sid);
        for (int k = 0; k < 4; ++k) box.bind(2 + k, l.signature.f[static_cast<std::size_t>(k)]);
        box.run();
      }
    }
  });
  return result;
}

std::vector<RegistryEntry> Registry::find_by_output_sha256(const std::string& key_id,
                                                           const std::string& sha) {
  std::lock_guard<std::mutex> lock(mutex_);
  Statement s = db_->prepare(std::string("SELECT ") + kEntryColumns +
                             " FROM records WHERE key_id = ?1 AND output_sha256 = ?2 ORDER BY id");
  s.bind(1, key_id).bind(2, sha);
  std::vector<RegistryEntry> out;
  while (s.step()) out.push_back(entry_of(s));
  return out;
}

std::vector<RegistryEntry> Registry::find_by_input_sha256(const std::string& key_id,
                                                          const std::string& sha) {
  std::lock_guard<std::mutex> lock(mutex_);
  Statement s = db_->prepare(std::string("SELECT ") + kEntryColumns +
                             " FROM records WHERE key_id = ?1 AND input_sha256 = ?2 ORDER BY id");
  s.bind(1, key_id).bind(2, sha);
  std::vector<RegistryEntry> out;
  while (s.step()) out.push_back(entry_of(s));
  return out;
}

std::optional<RegistryEntry> Registry::entry(std::int64_t id) {
  std::lock_guard<std::mutex> lock(mutex_);
  Statement s =
      db_->prepare(std::string("SELECT ") + kEntryColumns + " FROM records WHERE id = ?1");
  s.bind(1, id);
  if (!s.step()) return std::nullopt;
  return entry_of(s);
}

std::string Registry::record_text(std::int64_t id) {
  std::lock_guard<std::mutex> lock(mutex_);
  // The size first: a damaged or hostile registry could hold a record of any length.
  Statement n = db_->prepare("SELECT length(CAST(record_json AS BLOB)) FROM records WHERE id = ?1");
  n.bind(1, id);
  if (!n.step()) throw RecordError("registry '" + path_ + "' has no record " + std::to_string(id));
  if (n.int64(0) < 0 || static_cast<std::uint64_t>(n.int64(0)) > limits().max_record_bytes)
    throw RecordError("registry '" + path_ + "': record " + std::to_string(id) + " is " +
                      std::to_string(n.int64(0)) + " bytes, over the limit of " +
                      std::to_string(limits().max_record_bytes) +
                      " (raise it with --max-record-bytes)");
  Statement s = db_->prepare("SELECT record_json FROM records WHERE id = ?1");
  s.bind(1, id);
  if (!s.step()) throw RecordError("registry '" + path_ + "' has no record " + std::to_string(id));
  return s.text(0);
}

std::vector<RegistryEntry> Registry::list() {
  std::lock_guard<std::mutex> lock(mutex_);
  Statement s = db_->prepare(std::string("SELECT ") + kEntryColumns + " FROM records ORDER BY id");
  std::vector<RegistryEntry> out;
  while (s.step()) out.push_back(entry_of(s));
  return out;
}

std::size_t Registry::size() {
  std::lock_guard<std::mutex> lock(mutex_);
  Statement s = db_->prepare("SELECT count(*) FROM records");
  s.step();
  return static_cast<std::size_t>(s.int64(0));
}

std::size_t Registry::size(const std::string& key_id) {
  std::lock_guard<std::mutex> lock(mutex_);
  Statement s = db_->prepare("SELECT count(*) FROM records WHERE key_id = ?1");
  s.bind(1, key_id);
  s.step();
  return static_cast<std::size_t>(s.int64(0));
}

std::vector<CageCandidate> Registry::candidates(const std::string& key_id,
                                                const SurfaceSignature& sig,
                                                const VertexSignature& vsig,
                                                const SignatureTolerance& tol, std::size_t limit,
                                                std::size_t affine_limit) {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<CageCandidate> out;
  // Group keys already listed (a set: a registry of many variants of one mesh returns thousands
  // of rows from the counts query below, and a linear search per row was quadratic: 100 ms).
  std::unordered_set<std::string> seen;
  // Surface signatures: R*Tree box queries — the cage's own signature with the tight box, its
  // subdivided surfaces with the wide one but only for suspects denser than the cage. The exact
  // distance (max over the dimensions, in tolerance units) ranks the hits; the best row of each
  // group represents it. CROSS JOIN fixes the join order so that the R*Tree drives the query
  // (SQLite's planner otherwise scans every cage of the key and probes the tree per row: linear
  // in the registry size, 150 ms per query at 10k records instead of about 1 ms).
  const char* sql =
      "SELECT c.id, c.record_id, c.cage_index, c.group_key, c.message_hex, s.level, "
      "min(max(abs(s.f0 - ?1) / ?5, abs(s.f1 - ?2) / ?6, abs(s.f2 - ?3) / ?7, abs(s.f3 - ?4) / "
      "?8)) AS d, "
      "c.vertices FROM surface_index AS b CROSS JOIN surfaces AS s ON s.id = b.id CROSS JOIN cages "
      "AS c ON c.id = s.cage_id "
      "WHERE b.f0_max >= ?1 - ?14 AND b.f0_min <= ?1 + ?14 AND b.f1_max >= ?2 - ?15 AND b.f1_min "
      "<= ?2 + ?15 AND b.f2_max >= ?3 - ?16 AND b.f2_min <= ?3 + ?16 AND b.f3_max >= ?4 - ?17 "
      "AND b.f3_min <= ?4 + ?17 "
      "AND c.key_id = ?9 AND (?11 = (s.level = 'cage')) AND (?11 OR c.vertices * ?12 <= ?13) "
      "GROUP BY c.group_key ORDER BY d, c.id LIMIT ?10";
  // Nearest first by growing boxes (k nearest by the max norm, exactly): a box of `f` times the
  // half-widths holds every group whose distance is <= f, so once it holds `limit` of them no
  // group outside can rank among the first `limit`. The cost then follows the rows near the
  // suspect, not the rows of the whole box: a registry flooded with look-alikes of one shape
  // fills the full box with thousands of rows, which the first small box never reads.
  for (int cage_level = 1; cage_level >= 0; --cage_level) {
    const auto& half = cage_level ? tol.cage : tol.subdivided;
    std::vector<CageCandidate> level;
    for (double f : kBoxFractions) {
      level.clear();
      Statement s = db_->prepare(sql);
      for (int k = 0; k < 4; ++k) {
        s.bind(1 + k, sig.f[static_cast<std::size_t>(k)]);
        s.bind(5 + k, half[static_cast<std::size_t>(k)]);
        s.bind(14 + k, f * half[static_cast<std::size_t>(k)]);
      }
      s.bind(9, key_id)
          .bind(10, static_cast<std::int64_t>(limit))
          .bind(11, static_cast<std::int64_t>(cage_level));
      s.bind(12, tol.subdivided_vertex_ratio).bind(13, static_cast<std::int64_t>(vsig.vertices));
      std::size_t certain = 0;  // rows within f (the R*Tree's float boxes may hold a few more)
      while (s.step()) {
        CageCandidate c = candidate_of(s, "surface:" + s.text(5));
        c.distance = s.real(6);
        c.vertices = static_cast<std::size_t>(s.int64(7));
        certain += c.distance <= f ? 1 : 0;
        level.push_back(c);
      }
      if (certain >= limit) break;
    }
    for (CageCandidate& c : level)
      if (seen.insert(c.group_key).second) out.push_back(std::move(c));
  }
  std::stable_sort(out.begin(), out.end(), [](const CageCandidate& a, const CageCandidate& b) {
    return a.distance < b.distance;
  });
  if (out.size() > limit) out.resize(limit);
  seen.clear();
  for (const CageCandidate& c : out) seen.insert(c.group_key);
  // Same counts and affine vertex moments: copies that were scaled non-uniformly. A second tier
  // after the surface hits: these moments cannot tell apart shapes that differ by an affine map,
  // so in a registry of many variants of one mesh they match many records.
  std::vector<CageCandidate> affine;
  // Nearest first by a growing kurtosis band, as above: a band of `f` times the tolerance holds
  // every cage whose distance is <= f.
  for (double f : kBoxFractions) {
    if (!vsig.valid || affine_limit == 0) break;
    affine.clear();
    std::unordered_set<std::string> listed;
    Statement v = db_->prepare(
        "SELECT id, record_id, cage_index, group_key, message_hex, vsig_skewness, vsig_kurtosis, "
        "vertices "
        "FROM cages WHERE key_id = ?1 AND vertices = ?2 AND faces = ?3 AND vsig_kurtosis "
        "BETWEEN ?4 AND ?5 ORDER BY id");
    v.bind(1, key_id).bind(2, static_cast<std::int64_t>(vsig.vertices));
    v.bind(3, static_cast<std::int64_t>(vsig.faces));
    v.bind(4, vsig.kurtosis * (1 - f * tol.kurtosis_relative));
    v.bind(5, vsig.kurtosis * (1 + f * tol.kurtosis_relative));
    std::size_t certain = 0;
    while (v.step()) {
      const double skew = v.real(5), kurt = v.real(6);
      const double skew_tol = tol.skewness_absolute + 0.03 * std::max(skew, vsig.skewness);
      if (std::abs(skew - vsig.skewness) > skew_tol) continue;
      if (seen.count(v.text(3)) || !listed.insert(v.text(3)).second) continue;
      CageCandidate c = candidate_of(v, "counts");
      c.vertices = static_cast<std::size_t>(v.int64(7));
      c.distance =
          std::max(std::abs(kurt - vsig.kurtosis) / (tol.kurtosis_relative * vsig.kurtosis),
                   std::abs(skew - vsig.skewness) / skew_tol);
      certain += c.distance <= f ? 1 : 0;
      affine.push_back(c);
    }
    if (certain >= affine_limit) break;
  }
  std::stable_sort(
      affine.begin(), affine.end(),
      [](const CageCandidate& a, const CageCandidate& b) { return a.distance < b.distance; });
  if (affine.size() > affine_limit) affine.resize(affine_limit);
  out.insert(out.end(), affine.begin(), affine.end());
  return out;
}

std::vector<CageCandidate> Registry::candidates_by_output(const std::string& key_id,
                                                          const std::string& sha) {
  std::lock_guard<std::mutex> lock(mutex_);
  Statement s = db_->prepare(
      "SELECT min(c.id), c.record_id, c.cage_index, c.group_key, c.message_hex, c.vertices FROM "
      "cages AS c "
      "JOIN records AS r ON r.id = c.record_id WHERE r.key_id = ?1 AND r.output_sha256 = ?2 "
      "GROUP BY c.group_key ORDER BY 1");
  s.bind(1, key_id).bind(2, sha);
  std::vector<CageCandidate> out;
  while (s.step()) {
    out.push_back(candidate_of(s, "sha256"));
    out.back().vertices = static_cast<std::size_t>(s.int64(5));
  }
  return out;
}

std::vector<CageCandidate> Registry::all_groups(const std::string& key_id) {
  std::lock_guard<std::mutex> lock(mutex_);
  Statement s = db_->prepare(
      "SELECT min(id), record_id, cage_index, group_key, message_hex, vertices FROM cages WHERE "
      "key_id = ?1 "
      "GROUP BY group_key ORDER BY 1");
  s.bind(1, key_id);
  std::vector<CageCandidate> out;
  while (s.step()) {
    out.push_back(candidate_of(s, "all"));
    out.back().vertices = static_cast<std::size_t>(s.int64(5));
  }
  return out;
}

std::vector<CageCandidate> Registry::group(const std::string& key_id,
                                           const std::string& group_key) {
  std::lock_guard<std::mutex> lock(mutex_);
  Statement s = db_->prepare(
      "SELECT id, record_id, cage_index, group_key, message_hex FROM cages WHERE key_id = ?1 AND "
      "group_key = ?2 ORDER BY id");
  s.bind(1, key_id).bind(2, group_key);
  std::vector<CageCandidate> out;
  while (s.step()) out.push_back(candidate_of(s, "group"));
  return out;
}

}  // namespace cagemark
