// The registry's append-only log: hash chain, row signatures, heads and the check (registry.h).
#include <simdjson.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_pipeline.h>

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <sstream>
#include <string_view>
#include <vector>

#include "core/error.h"
#include "evidence/timestamp.h"
#include "registry/registry.h"
#include "registry/registry_internal.h"

namespace cagemark {

namespace {

const std::string kGenesis(64, '0');

/// Canonical text of a records row: every column but the record text, which its SHA-256 stands
/// for. nlohmann's objects keep their keys sorted, so the dump is canonical.
std::string row_json(std::int64_t seq, const RegistryEntry& e) {
  nlohmann::json j;
  j["format"] = "cagemark-registry-row";
  j["seq"] = seq;
  j["record_id"] = e.id;
  j["asset"] = e.asset;
  j["output_path"] = e.output_path;
  j["input_path"] = e.input_path;
  j["input_sha256"] = e.input_sha256;
  j["output_sha256"] = e.output_sha256;
  j["key_id"] = e.key_id;
  j["message_hex"] = e.message_hex;
  j["recipient"] = e.recipient;
  j["vertices"] = e.vertices;
  j["faces"] = e.faces;
  j["cages"] = e.cages;
  j["created_at"] = e.created_at;
  j["record_sha256"] = e.record_sha256;
  return j.dump();
}

std::string chain_hash(const std::string& prev, const std::string& row) {
  return to_hex(sha256("cagemark-registry-row-v2\n" + prev + "\n" + row));
}
std::string row_message(const std::string& hash) {
  return "cagemark-registry-row-signature-v2\n" + hash;
}
std::string head_message(std::int64_t seq, const std::string& hash) {
  return "cagemark-registry-head-v2\n" + std::to_string(seq) + "\n" + hash;
}
Digest head_imprint(std::int64_t seq, const std::string& hash, const std::string& signature) {
  return sha256("cagemark-registry-head-timestamp-v2\n" + std::to_string(seq) + "\n" + hash + "\n" +
                signature);
}

std::string meta_value(Database& db, const std::string& key) {
  Statement s = db.prepare("SELECT value FROM meta WHERE key = ?1");
  s.bind(1, key);
  return s.step() ? s.text(0) : "";
}

bool signature_valid(const IdentityKey& key, const std::string& message, const std::string& hex) {
  try {
    return key.verify(message, hex_decode(hex));
  } catch (const InputError&) {
    return false;
  }
}

/// The message of each cage of a record text (false when it is not a readable record). The text
/// itself is bound to the log by its SHA-256; only these fields are read here. simdjson's DOM
/// parser validates the whole text (numbers included) as nlohmann's does, several times faster
/// on records that are mostly numbers (a 100k-record registry holds ~3 GB of them); a repeated
/// key counts by its last occurrence, as nlohmann reads it.
bool cage_messages(simdjson::dom::parser& parser, const std::string& text,
                   std::map<std::size_t, std::string>& out) {
  simdjson::dom::object root;
  if (parser.parse(text).get_object().get(root)) return false;
  std::optional<simdjson::dom::element> cages;
  for (simdjson::dom::key_value_pair field : root)
    if (field.key == "cages") cages = field.value;
  simdjson::dom::array list;
  if (!cages || cages->get_array().get(list)) return false;
  for (simdjson::dom::element c : list) {
    simdjson::dom::object o;
    if (c.get_object().get(o)) return false;
    std::optional<std::uint64_t> index;
    std::optional<std::string_view> message;
    for (simdjson::dom::key_value_pair field : o) {
      if (field.key == "index") {
        std::uint64_t i = 0;
        index = field.value.get_uint64().get(i) ? std::nullopt : std::optional<std::uint64_t>(i);
      } else if (field.key == "message_hex") {
        std::string_view m;
        message =
            field.value.get_string().get(m) ? std::nullopt : std::optional<std::string_view>(m);
      }
    }
    if (!index || !message) return false;
    out[static_cast<std::size_t>(*index)] = std::string(*message);
  }
  return true;
}

/// Every record text's SHA-256 and its cages' messages. A registry may hold gigabytes of
/// records: a pipeline reads them in batches (one thread at a time: the statement), hashes and
/// parses batches in parallel while the next are read, and reports them in id order (the
/// problems list does not depend on the threads). At most kTokens batches are in flight.
void read_record_texts(Database& db, const std::map<std::int64_t, RegistryEntry>& records,
                       std::map<std::int64_t, std::string>& text_sha,
                       std::map<std::int64_t, std::map<std::size_t, std::string>>& messages,
                       RegistryCheck& c) {
  struct Text {
    std::int64_t id = 0;
    std::string text, sha;
    std::map<std::size_t, std::string> messages;
    bool readable = false;
  };
  using Batch = std::vector<Text>;
  constexpr std::size_t kBatch = 64;
  constexpr std::size_t kTokens = 8;
  tbb::enumerable_thread_specific<simdjson::dom::parser> parsers;
  Statement s = db.prepare("SELECT id, record_json FROM records ORDER BY id");
  bool done = false;  // stepping a finished statement again would restart it
  auto read = [&](tbb::flow_control& fc) -> std::shared_ptr<Batch> {
    auto batch = std::make_shared<Batch>();
    while (!done && batch->size() < kBatch) {
      done = !s.step();
      if (!done) batch->push_back({s.int64(0), s.text(1), "", {}, false});
    }
    if (batch->empty()) fc.stop();
    return batch;
  };
  auto parse = [&](std::shared_ptr<Batch> batch) {
    simdjson::dom::parser& parser = parsers.local();
    for (Text& t : *batch) {
      t.sha = to_hex(sha256(t.text));
      t.readable = cage_messages(parser, t.text, t.messages);
      std::string().swap(t.text);
    }
    return batch;
  };
  auto report = [&](const std::shared_ptr<Batch>& batch) {
    for (Text& t : *batch) {
      text_sha[t.id] = t.sha;
      messages[t.id] = std::move(t.messages);
      if (t.readable) continue;
      const auto it = records.find(t.id);
      c.problems.push_back({0, t.id, it == records.end() ? "" : it->second.asset,
                            "the record text is not a readable record"});
    }
  };
  tbb::parallel_pipeline(
      kTokens,
      tbb::make_filter<void, std::shared_ptr<Batch>>(tbb::filter_mode::serial_in_order, read) &
          tbb::make_filter<std::shared_ptr<Batch>, std::shared_ptr<Batch>>(
              tbb::filter_mode::parallel, parse) &
          tbb::make_filter<std::shared_ptr<Batch>, void>(tbb::filter_mode::serial_in_order,
                                                         report));
}

/// Which column of a records row differs from the signed row text ("" when none).
std::string differing_fields(const std::string& signed_row, const std::string& actual_row) {
  const nlohmann::json a = nlohmann::json::parse(signed_row, nullptr, false);
  const nlohmann::json b = nlohmann::json::parse(actual_row);
  if (a.is_discarded() || !a.is_object()) return "the log's row text";
  std::string out;
  for (auto it = b.begin(); it != b.end(); ++it)
    if (!a.contains(it.key()) || a[it.key()] != it.value()) {
      if (!out.empty()) out += ", ";
      out += it.key();
      if (it.value().is_string() && a.contains(it.key()) && a[it.key()].is_string() &&
          it.key() != "record_sha256")
        out += " ('" + a[it.key()].get<std::string>() + "' in the log, '" +
               it.value().get<std::string>() + "' now)";
    }
  return out;
}

}  // namespace

void Registry::set_signer(std::shared_ptr<const IdentityKey> signer) {
  std::lock_guard<std::mutex> lock(mutex_);
  signer_ = std::move(signer);
}

void Registry::append_log(std::int64_t id) {
  RegistryEntry e;
  {
    Statement s =
        db_->prepare(std::string("SELECT ") + kEntryColumns + " FROM records WHERE id = ?1");
    s.bind(1, id);
    if (!s.step()) throw InternalError("registry: the row just added is missing");
    e = entry_of(s);
  }
  std::int64_t seq = 1;
  std::string prev = kGenesis;
  {
    Statement s = db_->prepare("SELECT seq, row_hash FROM log ORDER BY seq DESC LIMIT 1");
    if (s.step()) {
      seq = s.int64(0) + 1;
      prev = s.text(1);
    }
  }
  const std::string row = row_json(seq, e);
  const std::string hash = chain_hash(prev, row);
  std::optional<std::string> signature, signer;
  if (!signer_ && !meta_value(*db_, "signer_public_key").empty())
    throw RecordError("registry '" + path_ +
                      "' is signed: add rows with --signing-key (the owner's key), or an "
                      "unsigned row would make it fail its check");
  if (signer_) {
    const std::string registered = meta_value(*db_, "signer_public_key");
    const std::string mine = to_hex(signer_->public_bytes().data(), 32);
    if (registered.empty()) {
      Statement m = db_->prepare("INSERT INTO meta(key, value) VALUES ('signer_public_key', ?1)");
      m.bind(1, mine).run();
    } else if (registered != mine) {
      throw RecordError("registry '" + path_ + "' is signed by key " +
                        key_fingerprint(hex_decode(registered)) + ", not by this signing key (" +
                        signer_->fingerprint() + ")");
    }
    const Bytes sig = signer_->sign(row_message(hash));
    signature = to_hex(sig.data(), sig.size());
    signer = signer_->fingerprint();
  }
  Statement ins = db_->prepare(
      "INSERT INTO log(seq, record_id, row_json, prev_hash, row_hash, signature, signer) VALUES "
      "(?1, ?2, ?3, ?4, ?5, ?6, ?7)");
  ins.bind(1, seq)
      .bind(2, id)
      .bind(3, row)
      .bind(4, prev)
      .bind(5, hash)
      .bind(6, signature)
      .bind(7, signer)
      .run();
}

void Registry::write_head(const std::string& tsa_url) {
  std::int64_t seq = 0;
  std::string hash, signature_hex;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (schema_version_ < 2) throw RecordError(legacy_message(path_));
    Statement s = db_->prepare("SELECT seq, row_hash FROM log ORDER BY seq DESC LIMIT 1");
    if (!s.step()) return;  // an empty log has no head
    seq = s.int64(0);
    hash = s.text(1);
    if (signer_) {
      const Bytes sig = signer_->sign(head_message(seq, hash));
      signature_hex = to_hex(sig.data(), sig.size());
    }
  }
  // The TSA is asked outside the lock and the transaction (a network round trip).
  std::optional<std::string> token;
  if (!tsa_url.empty())
    token = base64_encode(fetch_timestamp(tsa_url, head_imprint(seq, hash, signature_hex)).der);
  std::lock_guard<std::mutex> lock(mutex_);
  db_->write_transaction([&] {
    Statement ins = db_->prepare(
        "INSERT OR REPLACE INTO heads(seq, head_hash, created_at, signature, signer, tsa_token) "
        "VALUES "
        "(?1, ?2, ?3, ?4, ?5, ?6)");
    ins.bind(1, seq).bind(2, hash).bind(3, utc_now());
    ins.bind(4, signature_hex.empty() ? std::optional<std::string>() : signature_hex);
    ins.bind(5, signer_ ? std::optional<std::string>(signer_->fingerprint()) : std::nullopt);
    ins.bind(6, token).run();
  });
}

nlohmann::json RegistryCheck::to_json() const {
  nlohmann::json j;
  j["ok"] = ok();
  j["schema_version"] = schema_version;
  j["rows"] = rows;
  j["signed_rows"] = signed_rows;
  j["signer"] = signer.empty() ? nlohmann::json() : nlohmann::json(signer);
  j["signer_pinned"] = signer_pinned;
  j["head_hash"] = head_hash;
  j["heads"] = heads;
  j["heads_timestamped"] = heads_timestamped;
  j["last_timestamp"] = last_timestamp.empty() ? nlohmann::json() : nlohmann::json(last_timestamp);
  nlohmann::json p = nlohmann::json::array();
  for (const RegistryProblem& r : problems)
    p.push_back(
        {{"seq", r.seq}, {"record_id", r.record_id}, {"asset", r.asset}, {"problem", r.what}});
  j["problems"] = p;
  j["notes"] = notes;
  return j;
}

std::string RegistryCheck::summary(std::size_t max_items) const {
  std::ostringstream s;
  for (std::size_t i = 0; i < problems.size() && i < max_items; ++i) {
    const RegistryProblem& p = problems[i];
    s << (i ? "; " : "");
    if (p.seq) s << "row " << p.seq;
    if (p.record_id)
      s << (p.seq ? " " : "") << "(record " << p.record_id
        << (p.asset.empty() ? "" : ", " + p.asset) << ")";
    s << ": " << p.what;
  }
  if (problems.size() > max_items) s << "; and " << problems.size() - max_items << " more";
  return s.str();
}

namespace {

struct LogRow {
  std::int64_t seq = 0, record_id = 0;
  std::string row, prev, hash, signature;
};

/// What each log row shows on its own, independent of the other rows (so computed in
/// parallel): whether its hash is that of its stored predecessor hash and its text, whether its
/// text is what its record's row serialises to now (true when the record is gone: reported
/// apart), and with a key whether its signature verifies (false when it has none).
struct RowChecks {
  std::vector<char> hash_ok, row_ok, signature_ok;
};
RowChecks check_rows(const std::vector<LogRow>& log,
                     const std::map<std::int64_t, RegistryEntry>& records, const IdentityKey* key) {
  RowChecks r;
  r.hash_ok.assign(log.size(), 0);
  r.row_ok.assign(log.size(), 0);
  r.signature_ok.assign(log.size(), 0);
  tbb::parallel_for(std::size_t{0}, log.size(), [&](std::size_t i) {
    const LogRow& l = log[i];
    r.hash_ok[i] = chain_hash(l.prev, l.row) == l.hash;
    const auto it = records.find(l.record_id);
    r.row_ok[i] = it == records.end() || row_json(l.seq, it->second) == l.row;
    r.signature_ok[i] =
        key && !l.signature.empty() && signature_valid(*key, row_message(l.hash), l.signature);
  });
  return r;
}

/// Which key the rows are checked against: the caller's, else the one the registry names.
std::optional<IdentityKey> check_key(Database& db, const IdentityKey* expected, RegistryCheck& c) {
  const std::string registered = meta_value(db, "signer_public_key");
  if (expected) {
    c.signer = expected->fingerprint();
    c.signer_pinned = true;
    if (!registered.empty() && registered != to_hex(expected->public_bytes().data(), 32))
      c.problems.push_back({0, 0, "",
                            "the registry names signing key " +
                                key_fingerprint(hex_decode(registered)) +
                                ", not the given public key " + expected->fingerprint()});
    return IdentityKey::from_public_bytes(expected->public_bytes());
  }
  if (registered.empty()) {
    c.notes.emplace_back(
        "the registry is unsigned: its hash chain shows edits made without cagemark, but "
        "anyone with write access could rebuild the chain (mark with --signing-key)");
    return std::nullopt;
  }
  std::optional<IdentityKey> k(IdentityKey::from_public_bytes(hex_decode(registered)));
  c.signer = k->fingerprint();
  c.notes.push_back("rows checked against the signing key the registry names (" + c.signer +
                    "); pass --public-key to pin the owner's key");
  return k;
}

}  // namespace

RegistryCheck Registry::check(const IdentityKey* expected,
                              const std::vector<std::string>& tsa_certs) {
  std::lock_guard<std::mutex> lock(mutex_);
  RegistryCheck c;
  c.schema_version = schema_version_;
  if (schema_version_ < 2) {
    c.problems.push_back({0, 0, "", legacy_message(path_)});
    return c;
  }
  db_->read_transaction([&] {
    const std::optional<IdentityKey> key = check_key(*db_, expected, c);
    std::map<std::int64_t, RegistryEntry> records;
    {
      Statement s =
          db_->prepare(std::string("SELECT ") + kEntryColumns + " FROM records ORDER BY id");
      while (s.step()) {
        RegistryEntry e = entry_of(s);
        records[e.id] = e;
      }
    }
    std::map<std::int64_t, std::string> text_sha;
    std::map<std::int64_t, std::map<std::size_t, std::string>> messages;
    read_record_texts(*db_, records, text_sha, messages, c);
    std::vector<LogRow> log;
    {
      Statement s = db_->prepare(
          "SELECT seq, record_id, row_json, prev_hash, row_hash, signature FROM log ORDER BY seq");
      while (s.step())
        log.push_back({s.int64(0), s.int64(1), s.text(2), s.text(3), s.text(4),
                       s.is_null(5) ? "" : s.text(5)});
    }
    c.rows = log.size();
    const RowChecks row_checks = check_rows(log, records, key ? &*key : nullptr);
    std::string prev = kGenesis;
    std::set<std::int64_t> logged;
    std::map<std::int64_t, std::string> hash_at;
    std::int64_t expected_seq = 1, last_record = 0;
    for (std::size_t i = 0; i < log.size(); ++i) {
      const LogRow& l = log[i];
      auto add = [&](const std::string& what) {
        const auto it = records.find(l.record_id);
        c.problems.push_back(
            {l.seq, l.record_id, it == records.end() ? "" : it->second.asset, what});
      };
      if (l.seq != expected_seq)
        add("log rows " + std::to_string(expected_seq) +
            (l.seq - 1 > expected_seq ? ".." + std::to_string(l.seq - 1) : "") +
            " are missing (deleted)");
      expected_seq = l.seq + 1;
      if (l.prev != prev)
        add("the chain is broken before this row (a row before it was deleted, inserted or "
            "rewritten)");
      if (!row_checks.hash_ok[i]) add("the log's row text or hash was edited");
      if (key) {
        if (l.signature.empty())
          add("the row is not signed");
        else if (!row_checks.signature_ok[i])
          add("the row's signature does not verify");
        else
          ++c.signed_rows;
      }
      if (l.record_id <= last_record) add("the row is out of order (records were reordered)");
      last_record = std::max(last_record, l.record_id);
      prev = l.hash;
      hash_at[l.seq] = l.hash;
      logged.insert(l.record_id);
      const auto it = records.find(l.record_id);
      if (it == records.end()) {
        const nlohmann::json r = nlohmann::json::parse(l.row, nullptr, false);
        const std::string asset = r.is_object() && r.contains("asset") && r["asset"].is_string()
                                      ? r["asset"].get<std::string>()
                                      : "";
        c.problems.push_back(
            {l.seq, l.record_id, asset, "the record was deleted from the records table"});
        continue;
      }
      if (!row_checks.row_ok[i])
        add("edited: " + differing_fields(l.row, row_json(l.seq, it->second)));
      if (text_sha[l.record_id] != it->second.record_sha256) add("the record text was edited");
    }
    c.head_hash = prev;
    for (const auto& [id, e] : records)
      if (!logged.count(id))
        c.problems.push_back(
            {0, id, e.asset, "the row is not in the log (inserted without cagemark)"});
    check_index(records, messages, c);
    check_heads(hash_at, key ? &*key : nullptr, tsa_certs,
                static_cast<std::int64_t>(log.size() ? log.back().seq : 0), c);
  });
  return c;
}

void Registry::check_index(
    const std::map<std::int64_t, RegistryEntry>& records,
    const std::map<std::int64_t, std::map<std::size_t, std::string>>& messages, RegistryCheck& c) {
  // The cages table steers identification (its message_hex is compared with decoded bits): every
  // row must say what its record says.
  Statement s =
      db_->prepare("SELECT record_id, cage_index, message_hex, key_id FROM cages ORDER BY id");
  while (s.step()) {
    const std::int64_t id = s.int64(0);
    const auto rec = records.find(id);
    const auto m = messages.find(id);
    if (rec == records.end() || m == messages.end()) continue;  // reported above
    const auto cage = m->second.find(static_cast<std::size_t>(s.int64(1)));
    if (cage == m->second.end() || cage->second != s.text(2) || s.text(3) != rec->second.key_id)
      c.problems.push_back(
          {0, id, rec->second.asset,
           "the index table's cage row differs from the record (message or key edited)"});
  }
}

void Registry::check_heads(const std::map<std::int64_t, std::string>& hash_at,
                           const IdentityKey* key, const std::vector<std::string>& tsa_certs,
                           std::int64_t last_seq, RegistryCheck& c) {
  Statement s = db_->prepare("SELECT seq, head_hash, signature, tsa_token FROM heads ORDER BY seq");
  while (s.step()) {
    ++c.heads;
    const std::int64_t seq = s.int64(0);
    const std::string hash = s.text(1), sig = s.is_null(2) ? "" : s.text(2);
    auto add = [&](const std::string& what) {
      c.problems.push_back({seq, 0, "", "head: " + what});
    };
    if (seq > last_seq) {
      add("it covers " + std::to_string(seq) + " rows but the log ends at row " +
          std::to_string(last_seq) + ": rows were deleted from its end");
      continue;
    }
    const auto at = hash_at.find(seq);
    if (at == hash_at.end() || at->second != hash)
      add("it does not match the log at row " + std::to_string(seq) + " (the log was rewritten)");
    if (key && (sig.empty() || !signature_valid(*key, head_message(seq, hash), sig)))
      add("its signature does not verify");
    if (s.is_null(3)) continue;
    ++c.heads_timestamped;
    std::string der;
    try {
      der = base64_decode(s.text(3));
    } catch (const InputError&) {
      add("its timestamp token is not base64");
      continue;
    }
    TimestampToken info;
    if (tsa_certs.empty()) {
      try {
        c.last_timestamp = parse_token(der).time + " (not verified: no --tsa-cert)";
      } catch (const RecordError& e) {
        add(std::string("its timestamp token is invalid: ") + e.what());
      }
      continue;
    }
    const std::string why = verify_token(der, head_imprint(seq, hash, sig), tsa_certs, &info);
    if (!why.empty())
      add("its timestamp: " + why);
    else
      c.last_timestamp = info.time;
  }
}

}  // namespace cagemark
