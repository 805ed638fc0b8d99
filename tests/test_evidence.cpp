// Evidence a third party can check, through the CLI in-process with fresh keys and a local TSA:
// `keygen` (modes, never overwrites), signed and timestamped records checked with only the
// public key and the TSA certificate (`record check`), the offline two-step timestamp, the
// refusal of a record whose salt is not its original's digest (the inversion attack), format 1
// records read with a note, and the registry's tamper evidence (`registry check`, bulk verify).
#include <sys/stat.h>

#include <fstream>
#include <functional>

#include "core/error.h"
#include "evidence_fixture.h"
#include "formats/cage_io.h"
#include "mesh/cage.h"
#include "record/record.h"
#include "registry/sqlite_db.h"
#include "watermark/mark.h"

using namespace cagemark;
using namespace cagemark::test;
namespace fs = std::filesystem;

namespace {

bool contains(const std::string& s, const std::string& what) {
  return s.find(what) != std::string::npos;
}

unsigned mode_of(const std::string& path) {
  struct stat st {};
  ::stat(path.c_str(), &st);
  return st.st_mode & 0777;
}

/// The record text with one field changed (the MAC and signature are left as they were).
std::string edited(const std::string& text, const std::function<void(nlohmann::json&)>& edit) {
  nlohmann::json j = nlohmann::json::parse(text);
  edit(j);
  return j.dump(1);
}

class Evidence : public EvidenceTest {};

}  // namespace

TEST_F(Evidence, KeygenWritesPrivateFilesAndNeverOverwrites) {
  keygen("owner");
  EXPECT_EQ(mode_of(key("owner")), 0600u);
  EXPECT_EQ(mode_of(sk("owner")), 0600u);
  EXPECT_EQ(mode_of(pk("owner")), 0644u);
  const std::string before = read_file(sk("owner"));
  EXPECT_EQ(read_file(key("owner")).size(), 65u);  // 32 bytes as hex + newline
  const Result again = cli({"keygen", p("owner")});
  EXPECT_EQ(again.code, 6) << again.err;
  EXPECT_TRUE(contains(again.err, "never overwrites")) << again.err;
  EXPECT_EQ(read_file(sk("owner")), before);
  // Two key pairs differ.
  keygen("other");
  EXPECT_NE(read_file(pk("owner")), read_file(pk("other")));
}

TEST_F(Evidence, ThirdPartyChecksSignatureAndTimeWithoutTheWatermarkKey) {
  keygen("owner");
  keygen("other");
  ASSERT_EQ(embed(blob, p("m.obj"), "owner", "ACME", kJanuary).code, 0);
  const std::string rec = p("m.obj.cagemark.json");
  Result r = cli(
      {"record", "check", rec, "--public-key", pk("owner"), "--tsa-cert", tsa->ca_pem, "--json"});
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  nlohmann::json j = json_of(r.out);
  EXPECT_EQ(j["signed_time"], "2026-01-01T00:00:00Z");
  EXPECT_TRUE(j["signature_ok"].get<bool>());
  EXPECT_TRUE(j["digest_ok"].get<bool>());
  EXPECT_EQ(j["format_version"], 2);
  // The watermark key is nowhere in the record; its public key fingerprint is.
  const std::string text = read_file(rec);
  EXPECT_FALSE(contains(text, read_file(key("owner")).substr(0, 64)));
  EXPECT_TRUE(contains(text, j["fingerprint"].get<std::string>()));

  struct Case {
    std::string name;
    std::function<void(nlohmann::json&)> edit;
    std::string message;
  };
  const std::vector<Case> cases = {
      {"output_hash", [](nlohmann::json& x) { x["asset"]["output_sha256"] = std::string(64, '0'); },
       "signature does not verify"},
      {"message", [](nlohmann::json& x) { x["cages"][0]["message_hex"] = "41434d46"; },
       "signature does not verify"},
      {"coordinate", [](nlohmann::json& x) { x["cages"][0]["cage"]["positions"][0] = 0.125; },
       "does not match its hash"},
      {"salt", [](nlohmann::json& x) { x["cages"][0]["watermark"]["salt"] = std::string(32, 'a'); },
       "watermark.salt"},
      {"signature", [](nlohmann::json& x) { x["signature"]["value"] = std::string(128, '0'); },
       "signature does not verify"},
      {"unsigned", [](nlohmann::json& x) { x.erase("signature"); }, "not signed"},
      {"token", [](nlohmann::json& x) { x.erase("timestamp"); }, "carries no timestamp"},
  };
  for (const Case& c : cases) {
    write_file_atomic(p(c.name + ".json"), edited(text, c.edit));
    r = cli({"record", "check", p(c.name + ".json"), "--public-key", pk("owner"), "--tsa-cert",
             tsa->ca_pem});
    EXPECT_EQ(r.code, 4) << c.name << ": " << r.out;
    EXPECT_TRUE(contains(r.out, c.message)) << c.name << ": " << r.out;
    EXPECT_TRUE(contains(r.out, "RECORD REFUSED")) << c.name;
  }
  // Another party's public key, or a TSA the checker does not trust.
  r = cli({"record", "check", rec, "--public-key", pk("other"), "--tsa-cert", tsa->ca_pem});
  EXPECT_EQ(r.code, 4);
  EXPECT_TRUE(contains(r.out, "signed by key")) << r.out;
  LocalTsa rogue(dir.string(), "rogue");
  r = cli({"record", "check", rec, "--public-key", pk("owner"), "--tsa-cert", rogue.ca_pem});
  EXPECT_EQ(r.code, 4);
  EXPECT_TRUE(contains(r.out, "does not verify against the given TSA")) << r.out;
  // Without TSA certificates the time is shown but not trusted (and not required).
  r = cli({"record", "check", rec, "--public-key", pk("owner")});
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(contains(r.out, "was not checked")) << r.out;

  // verify reports the signed time and what its probability assumes.
  r = cli({"verify", p("m.obj"), "--record", rec, "--key-file", key("owner"), "--tsa-cert",
           tsa->ca_pem, "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  j = json_of(r.out);
  EXPECT_EQ(j["signed_time"]["time"], "2026-01-01T00:00:00Z");
  EXPECT_TRUE(j["signed_time"]["verified"].get<bool>());
  EXPECT_TRUE(
      contains(j["false_alarm_assumption"].get<std::string>(), "fixed before the suspect existed"));
  r = cli({"verify", p("m.obj"), "--record", rec, "--key-file", key("owner")});
  EXPECT_EQ(r.code, 0);
  EXPECT_TRUE(contains(r.out, "fixed before the suspect existed")) << r.out;
  EXPECT_TRUE(contains(r.out, "record signed time: 2026-01-01T00:00:00Z")) << r.out;
  // verify --public-key: the record must be signed by that key.
  EXPECT_EQ(cli({"verify", p("m.obj"), "--record", rec, "--key-file", key("owner"), "--public-key",
                 pk("owner")})
                .code,
            0);
  r = cli({"verify", p("m.obj"), "--record", rec, "--key-file", key("owner"), "--public-key",
           pk("other")});
  EXPECT_EQ(r.code, 4);
  EXPECT_TRUE(contains(r.err, "not signed by the given public key")) << r.err;
}

TEST_F(Evidence, OfflineTimestampRequestAndAttach) {
  keygen("owner");
  ASSERT_EQ(embed(blob, p("m.obj"), "owner", "ACME", kJanuary, /*timestamp=*/false).code, 0);
  const std::string rec = p("m.obj.cagemark.json");
  Result r = cli({"record", "check", rec, "--public-key", pk("owner"), "--tsa-cert", tsa->ca_pem});
  EXPECT_EQ(r.code, 4);
  EXPECT_TRUE(contains(r.out, "carries no timestamp")) << r.out;
  r = cli({"timestamp", "request", rec});
  ASSERT_EQ(r.code, 0) << r.err;
  tsa->set_time(kMarch);
  write_file_atomic(p("resp.tsr"), tsa->respond(r.out));
  // A response for another record is refused.
  ASSERT_EQ(embed(blob, p("n.obj"), "owner", "OTHR", kJanuary, false).code, 0);
  r = cli({"timestamp", "attach", p("n.obj.cagemark.json"), p("resp.tsr")});
  EXPECT_EQ(r.code, 4);
  EXPECT_TRUE(contains(r.err, "covers another digest")) << r.err;
  r = cli({"timestamp", "attach", rec, p("resp.tsr"), "--tsa-cert", tsa->ca_pem});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "2026-03-01T00:00:00Z")) << r.out;
  r = cli(
      {"record", "check", rec, "--public-key", pk("owner"), "--tsa-cert", tsa->ca_pem, "--json"});
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(json_of(r.out)["signed_time"], "2026-03-01T00:00:00Z");
  // The MAC does not cover the token: the record still verifies with the watermark key.
  EXPECT_EQ(cli({"verify", p("m.obj"), "--record", rec, "--key-file", key("owner")}).code, 0);
}

// Attack 2 (forged original): a record whose keyed pattern was chosen for a fabricated original
// (the published asset minus the forger's own pattern). Its salt cannot be the fabricated cage's
// digest, so every reader refuses it, naming the field.
TEST_F(Evidence, ForgedOriginalWithChosenSaltIsRefused) {
  keygen("owner");
  keygen("forger");
  ASSERT_EQ(embed(blob, p("published.obj"), "owner", "ACME", kJanuary).code, 0);
  // The forger marks the published asset, then swaps in the fabricated original F = P - W.
  ASSERT_EQ(embed(p("published.obj"), p("f.obj"), "forger", "MINE", kMarch, false).code, 0);
  const Bytes fkey = [&] {
    std::string t = read_file(key("forger"));
    while (!t.empty() && t.back() == '\n') t.pop_back();
    return Bytes(t.begin(), t.end());
  }();
  Record rec = parse_record(read_file(p("f.obj.cagemark.json")), fkey);
  const Positions published = read_cage(p("published.obj")).cage.positions;
  const Positions forger_marked = read_cage(p("f.obj")).cage.positions;
  rec.cages[0].original.positions = 2 * published - forger_marked;  // the fabricated original
  write_file_atomic(p("forged.json"),
                    serialize_record(rec, fkey));  // a valid MAC under the forger's key
  // The owner's unmarked original, which the forger claims carries their mark.
  Result r = cli({"verify", blob, "--record", p("forged.json"), "--key-file", key("forger")});
  EXPECT_EQ(r.code, 4) << r.out << r.err;
  EXPECT_TRUE(contains(r.err, "cages[0].watermark.salt")) << r.err;
  EXPECT_TRUE(contains(r.err, "is not the digest of the recorded cage")) << r.err;
  r = cli({"record", "check", p("forged.json"), "--public-key", pk("forger")});
  EXPECT_EQ(r.code, 4);
  // With the salt (and the LFF gradient) recomputed for the fabricated cage, the pattern no
  // longer fits: no mark.
  const Prepared fabricated = prepare_cage(rec.cages[0].original, WatermarkOptions{});
  rec.cages[0].plan.salt = fabricated.plan.salt;
  EXPECT_EQ(fabricated.plan.salt, cage_salt(rec.cages[0].original));
  rec.cages[0].plan.lff_gradient = fabricated.plan.lff_gradient;
  rec.cages[0].normalisation = fabricated.analysis.normalisation;
  write_file_atomic(p("resalted.json"), serialize_record(rec, fkey));
  r = cli({"verify", blob, "--record", p("resalted.json"), "--key-file", key("forger"), "--json"});
  EXPECT_EQ(r.code, 1) << r.out << r.err;
  EXPECT_LT(json_of(r.out)["bits_matched"].get<int>(), 27);
}

TEST_F(Evidence, FormatOneRecordsAreReadWithANoteAndTheirSaltChecked) {
  // A format 1 mark and record, made as the previous cagemark made them.
  const Bytes k(24, 0x42);
  write_file_atomic(p("k.key"), std::string(k.begin(), k.end()) + "\n");
  ::chmod(p("k.key").c_str(), 0600);
  const CageDocument doc = read_cage(blob);
  Cage cage = doc.cage;
  resolve_default_scheme(cage);
  Prepared prep = prepare_cage(cage, WatermarkOptions{});
  prep.plan.bind_message = false;
  const Bits message = parse_message("OLD1", 32);
  write_file_atomic(p("old.obj"), rewrite_positions(doc, embed_positions(cage, prep, message, k)));
  CageRecord cr;
  cr.original = cage;
  cr.normalisation = prep.analysis.normalisation;
  cr.plan = prep.plan;
  cr.message = message;
  cr.basis_solver = prep.analysis.basis.solver;
  cr.basis_digest = basis_digest(prep.analysis.basis, prep.plan.used());
  Record rec;
  rec.format_version = 1;
  rec.tool_version = "0.9";
  rec.key_id = key_id(k);
  rec.asset_format = "obj";
  rec.cages.push_back(cr);
  write_file_atomic(p("old.json"), serialize_record(rec, k));
  Result r = cli({"verify", p("old.obj"), "--record", p("old.json"), "--key-file", p("k.key")});
  EXPECT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_TRUE(contains(r.out, "record format 1")) << r.out;
  EXPECT_TRUE(contains(r.out, "32/32")) << r.out;
  // Its salt is still checked against the format 1 derivation.
  rec.cages[0].plan.salt = std::string(32, 'b');
  write_file_atomic(p("old_salt.json"), serialize_record(rec, k));
  r = cli({"verify", p("old.obj"), "--record", p("old_salt.json"), "--key-file", p("k.key")});
  EXPECT_EQ(r.code, 4);
  EXPECT_TRUE(contains(r.err, "watermark.salt")) << r.err;
  // It cannot be signed later: a format 1 record has no place for a timestamp.
  r = cli({"timestamp", "request", p("old.json")});
  EXPECT_EQ(r.code, 4);
}

// ---- the registry --------------------------------------------------------------------------

namespace {

class RegistryLog : public EvidenceTest {
 protected:
  void SetUp() override {
    EvidenceTest::SetUp();
    keygen("owner");
    fs::create_directories(p("in"));
    for (const char* n : {"a.obj", "b.obj", "c.obj"}) fs::copy_file(blob, p("in/") + n);
    write_file_atomic(
        p("messages.csv"),
        "a.obj,hex:0a0a0a0a,alice\nb.obj,hex:0b0b0b0b,bob\nc.obj,hex:0c0c0c0c,carol\n");
    tsa->set_time(kJanuary);
    const Result r = cli({"embed", p("in"), p("out"), "--registry", p("reg.db"), "--messages",
                          p("messages.csv"), "--key-file", key("owner"), "--signing-key",
                          sk("owner"), "--tsa-url", tsa_url, "--no-distortion", "--jobs", "1"});
    ASSERT_EQ(r.code, 0) << r.out << r.err;
  }
  /// A copy of the registry with `sql` run on it by sqlite (no cagemark involved).
  std::string tampered(const std::string& name, const std::string& sql) {
    const std::string path = p(name + ".db");
    fs::copy_file(p("reg.db"), path);
    Database db(path, false);
    db.exec("PRAGMA foreign_keys = OFF");
    db.exec(sql);
    return path;
  }
  Result check(const std::string& db) {
    return cli({"registry", "check", db, "--public-key", pk("owner"), "--tsa-cert", tsa->ca_pem});
  }
};

}  // namespace

TEST_F(RegistryLog, IntactRegistryChecksAndIdentifies) {
  Result r = cli({"registry", "check", p("reg.db"), "--public-key", pk("owner"), "--tsa-cert",
                  tsa->ca_pem, "--json"});
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  const nlohmann::json j = json_of(r.out);
  EXPECT_EQ(j["rows"], 3);
  EXPECT_EQ(j["signed_rows"], 3);
  EXPECT_EQ(j["heads"], 1);
  EXPECT_EQ(j["heads_timestamped"], 1);
  EXPECT_EQ(j["last_timestamp"], "2026-01-01T00:00:00Z");
  // Every record in the registry is signed and timestamped too.
  r = cli({"registry", "export", p("reg.db"), p("export")});
  ASSERT_EQ(r.code, 0) << r.err;
  std::size_t checked = 0;
  for (const auto& e : fs::directory_iterator(p("export")))
    if (e.path().extension() == ".json") {
      EXPECT_EQ(cli({"record", "check", e.path().string(), "--public-key", pk("owner"),
                     "--tsa-cert", tsa->ca_pem})
                    .code,
                0)
          << e.path();
      ++checked;
    }
  EXPECT_EQ(checked, 3u);
  r = cli({"verify", p("out/b.obj"), "--registry", p("reg.db"), "--key-file", key("owner"),
           "--public-key", pk("owner"), "--json"});
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_TRUE(contains(r.out, "\"bob\"")) << r.out;
}

TEST_F(RegistryLog, EverySqliteEditIsFoundAndBulkVerifyRefuses) {
  struct Case {
    std::string name, sql, expect;
  };
  const std::vector<Case> cases = {
      {"time", "UPDATE records SET created_at = '2020-01-01T00:00:00Z' WHERE id = 2",
       "edited: created_at"},
      {"recipient", "UPDATE records SET recipient = 'mallory' WHERE id = 2",
       "recipient ('bob' in the log, 'mallory' now)"},
      {"asset", "UPDATE records SET asset = 'z.obj' WHERE id = 2", "edited: asset"},
      {"record_text", "UPDATE records SET record_json = record_json || ' ' WHERE id = 2",
       "the record text was edited"},
      {"deleted", "DELETE FROM records WHERE id = 2", "deleted from the records table"},
      {"deleted_with_log", "DELETE FROM records WHERE id = 2; DELETE FROM log WHERE seq = 2",
       "are missing (deleted)"},
      {"inserted",
       "INSERT INTO records(asset, output_path, input_path, input_sha256, output_sha256, key_id, "
       "message_hex, "
       "recipient, vertices, faces, cages, created_at, record_sha256, record_json) SELECT "
       "'evil.obj', output_path, "
       "input_path, input_sha256, output_sha256, key_id, message_hex, 'mallory', vertices, faces, "
       "cages, created_at, "
       "'x' || record_sha256, record_json FROM records WHERE id = 1",
       "not in the log (inserted without cagemark)"},
      {"reordered",
       "UPDATE records SET id = 100 WHERE id = 1; UPDATE records SET id = 1 WHERE id = 3; "
       "UPDATE records SET id = 3 WHERE id = 100",
       "edited: "},
      {"log_rewritten", "UPDATE log SET row_json = replace(row_json, 'bob', 'eve') WHERE seq = 2",
       "the log's row text or hash was edited"},
      {"signature_swapped",
       "UPDATE log SET signature = (SELECT signature FROM log WHERE seq = 1) WHERE seq = 2",
       "the row's signature does not verify"},
      {"signature_removed", "UPDATE log SET signature = NULL WHERE seq = 2",
       "the row is not signed"},
      {"index", "UPDATE cages SET message_hex = '0a0a0a0a' WHERE record_id = 2",
       "index table's cage row differs"},
      // Well-formed but for one number deep in the text: the check validates every value.
      {"unreadable_text",
       "UPDATE records SET record_json = '{\"cages\": [{\"index\": 0, \"message_hex\": "
       "\"0a\", \"basis\": [1.5e]}]}' WHERE id = 2",
       "the record text is not a readable record"},
      {"truncated", "DELETE FROM records WHERE id = 3; DELETE FROM log WHERE seq = 3",
       "rows were deleted from its end"},
  };
  for (const Case& c : cases) {
    const std::string db = tampered(c.name, c.sql);
    Result r = check(db);
    EXPECT_EQ(r.code, 4) << c.name << ": " << r.out << r.err;
    EXPECT_TRUE(contains(r.out, c.expect)) << c.name << ": " << r.out;
    EXPECT_TRUE(contains(r.out, "REGISTRY TAMPERED")) << c.name;
    r = cli({"verify", p("out/b.obj"), "--registry", db, "--key-file", key("owner")});
    EXPECT_EQ(r.code, 4) << c.name << ": " << r.out << r.err;
    EXPECT_TRUE(contains(r.err, "fails its integrity check")) << c.name << ": " << r.err;
  }
  // A signed registry checked against someone else's key.
  keygen("other");
  Result r = cli({"registry", "check", p("reg.db"), "--public-key", pk("other")});
  EXPECT_EQ(r.code, 4);
  EXPECT_TRUE(contains(r.out, "not the given public key")) << r.out;
  // Unsigned rows are refused once the registry is signed.
  r = cli({"embed", blob, p("u.obj"), "--registry", p("reg.db"), "--message", "U", "--key-file",
           key("owner"), "--no-distortion"});
  EXPECT_EQ(r.code, 4) << r.err;
  EXPECT_TRUE(contains(r.err, "is signed: add rows with --signing-key")) << r.err;
  // Adding rows with another signing key is refused.
  r = cli({"embed", blob, p("d.obj"), "--registry", p("reg.db"), "--message", "D", "--key-file",
           key("owner"), "--signing-key", sk("other"), "--no-distortion"});
  EXPECT_EQ(r.code, 4) << r.err;
  EXPECT_TRUE(contains(r.err, "is signed by key")) << r.err;
}

TEST_F(RegistryLog, OlderRegistriesAreRefusedWithHowToMoveThem) {
  const std::string db =
      tampered("legacy", "UPDATE meta SET value = '1' WHERE key = 'schema_version'");
  Result r = check(db);
  EXPECT_EQ(r.code, 4);
  EXPECT_TRUE(contains(r.out, "schema 1")) << r.out;
  EXPECT_TRUE(contains(r.out, "cagemark registry export")) << r.out;
  r = cli({"verify", p("out/a.obj"), "--registry", db, "--key-file", key("owner")});
  EXPECT_EQ(r.code, 4);
  r = cli({"embed", blob, p("e.obj"), "--registry", db, "--message", "E", "--key-file",
           key("owner"), "--no-distortion"});
  EXPECT_EQ(r.code, 4) << r.err;
  EXPECT_TRUE(contains(r.err, "registry import")) << r.err;
  // Listing and export still work, which is the way out: export, import signed, check.
  EXPECT_EQ(cli({"registry", "export", db, p("moved")}).code, 0);
  std::vector<std::string> import = {"registry",   "import",        p("new.db"), "--key-file",
                                     key("owner"), "--signing-key", sk("owner")};
  for (const auto& e : fs::directory_iterator(p("moved")))
    if (e.path().extension() == ".json") import.push_back(e.path().string());
  r = cli(import);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "imported 3 records")) << r.out;
  r = cli({"registry", "check", p("new.db"), "--public-key", pk("owner"), "--json"});
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(json_of(r.out)["signed_rows"], 3);
  r = cli({"verify", p("out/c.obj"), "--registry", p("new.db"), "--key-file", key("owner"),
           "--public-key", pk("owner"), "--json"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "\"carol\"")) << r.out;
}
