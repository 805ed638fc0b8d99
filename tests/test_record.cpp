#include <gtest/gtest.h>

#include "core/error.h"
#include "core/limits.h"
#include "record/record.h"
#include "watermark/mark.h"

using namespace cagemark;

namespace {

Cage grid_sphere() {
  // A UV-sphere-like closed cage: 10 rings x 12 + 2 poles = 122 vertices, quads and triangles.
  Cage c;
  c.name = "uvsphere";
  const int R = 10, N = 12;
  c.positions.resize(R * N + 2, 3);
  for (int j = 0; j < R; ++j)
    for (int i = 0; i < N; ++i) {
      double th = M_PI * (j + 1) / (R + 1), ph = 2 * M_PI * i / N;
      c.positions.row(j * N + i) << std::sin(th) * std::cos(ph) * (1 + 0.1 * j),
          std::sin(th) * std::sin(ph), std::cos(th);
    }
  c.positions.row(R * N) << 0, 0, 1;
  c.positions.row(R * N + 1) << 0, 0, -1;
  c.topology.num_vertices = R * N + 2;
  auto id = [&](int j, int i) { return static_cast<std::uint32_t>(j * N + (i % N)); };
  for (int j = 0; j + 1 < R; ++j)
    for (int i = 0; i < N; ++i) {
      c.topology.face_sizes.push_back(4);
      for (auto v : {id(j, i), id(j + 1, i), id(j + 1, i + 1), id(j, i + 1)})
        c.topology.face_vertices.push_back(v);
    }
  for (int i = 0; i < N; ++i) {
    c.topology.face_sizes.push_back(3);
    for (auto v : {static_cast<std::uint32_t>(R * N), id(0, i), id(0, i + 1)})
      c.topology.face_vertices.push_back(v);
    c.topology.face_sizes.push_back(3);
    for (auto v : {static_cast<std::uint32_t>(R * N + 1), id(R - 1, i + 1), id(R - 1, i)})
      c.topology.face_vertices.push_back(v);
  }
  c.tags.creases.push_back({id(4, 0), id(4, 1), 2.5});
  c.tags.scheme_given = true;
  return c;
}

const Bytes kKey(20, 0x5a);

Record make_record() {
  Cage c = grid_sphere();
  validate_cage(c);
  Prepared p = prepare_cage(c, WatermarkOptions{});
  CageRecord cr;
  cr.original = c;
  cr.normalisation = p.analysis.normalisation;
  cr.plan = p.plan;
  cr.message = parse_message("hex:c0ffee42", 32);
  cr.basis_solver = p.analysis.basis.solver;
  cr.basis_digest = basis_digest(p.analysis.basis, p.plan.used());
  Record r;
  r.tool_version = "test";
  r.key_id = key_id(kKey);
  r.asset_format = "OBJ";
  r.input_path = "in.obj";
  r.output_path = "out.obj";
  r.cages.push_back(cr);
  return r;
}

std::string refusal(const std::string& text, const Bytes& key) {
  try {
    parse_record(text, key);
  } catch (const RecordError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Record, RoundTripIsExact) {
  Record r = make_record();
  const std::string text = serialize_record(r, kKey);
  Record back = parse_record(text, kKey);
  ASSERT_EQ(back.cages.size(), 1u);
  const CageRecord& a = r.cages[0];
  const CageRecord& b = back.cages[0];
  EXPECT_EQ(b.original.topology, a.original.topology);
  EXPECT_EQ(b.original.tags, a.original.tags);
  EXPECT_EQ((b.original.positions - a.original.positions).cwiseAbs().maxCoeff(), 0.0);  // bit-exact
  EXPECT_EQ(b.message, a.message);
  EXPECT_EQ(b.plan.code_length, a.plan.code_length);
  EXPECT_EQ(b.plan.used(), a.plan.used());
  EXPECT_EQ(b.plan.conv.generators, a.plan.conv.generators);
  EXPECT_EQ(b.plan.salt, a.plan.salt);
  EXPECT_EQ(b.basis_digest.sha256, a.basis_digest.sha256);
  // Re-serialising gives the same bytes (the MAC covers a canonical dump).
  EXPECT_EQ(serialize_record(back, kKey), text);
  // The key itself never appears.
  EXPECT_EQ(text.find(std::string(kKey.begin(), kKey.end())), std::string::npos);
}

TEST(Record, TamperingIsRefused) {
  const std::string text = serialize_record(make_record(), kKey);
  // Change one digit of the first stored coordinate.
  std::string t = text;
  std::size_t pos = t.find("\"positions\"");
  pos = t.find_first_of("123456789", pos);
  t[pos] = t[pos] == '9' ? '8' : static_cast<char>(t[pos] + 1);
  EXPECT_NE(refusal(t, kKey).find("MAC does not match"), std::string::npos);
  // Change the message.
  t = text;
  pos = t.find("c0ffee42");
  t.replace(pos, 8, "c0ffee43");
  EXPECT_NE(refusal(t, kKey).find("MAC does not match"), std::string::npos);
  // Another key.
  EXPECT_NE(
      refusal(text, Bytes(20, 0x33)).find("record refused: not made with this key, or tampered"),
      std::string::npos);
  // MAC removed.
  nlohmann::json j = nlohmann::json::parse(text);
  j.erase("mac");
  EXPECT_NE(refusal(j.dump(), kKey).find("carries no MAC"), std::string::npos);
  // Newer format version.
  j = nlohmann::json::parse(text);
  j["format_version"] = 99;
  EXPECT_NE(refusal(j.dump(), kKey).find("newer than this cagemark supports"), std::string::npos);
  // Not a record / not JSON / too deep.
  EXPECT_NE(refusal("{\"hello\": 1}", kKey).find("not a cagemark record"), std::string::npos);
  EXPECT_NE(refusal("{\"format\": ", kKey).find("not valid JSON"), std::string::npos);
  EXPECT_NE(refusal(std::string(200, '[') + std::string(200, ']'), kKey).find("nests deeper"),
            std::string::npos);
  EXPECT_EQ(refusal(text, kKey), "");
}

TEST(Record, KeyIdIsStableAndPublic) {
  EXPECT_EQ(key_id(kKey), key_id(Bytes(20, 0x5a)));
  EXPECT_NE(key_id(kKey), key_id(Bytes(20, 0x5b)));
  EXPECT_EQ(key_id(kKey).size(), 16u);
}

TEST(Record, DuplicateKeysAreRefusedEvenWhenTheMacWouldMatch) {
  // A second "message_hex" after a genuine one: nlohmann keeps the last, a person or another
  // parser may read the first. Refused before the MAC, wherever the duplicate is.
  const std::string text = serialize_record(make_record(), kKey);
  std::string t = text;
  const std::size_t pos = t.find("\"message_hex\"");
  t.insert(pos, "\"message_hex\": \"00000000\",\n");
  const std::string why = refusal(t, kKey);
  EXPECT_NE(why.find("names the key \"message_hex\" twice in one object (at /cages/0)"),
            std::string::npos)
      << why;
  // At the root, in key order.
  t = text;
  t.insert(t.rfind('}'), ",\"tool\": {}");
  EXPECT_NE(refusal(t, kKey).find("names the key \"tool\" twice"), std::string::npos);
}

TEST(Record, ReorderedKeysAreNotAnEdit) {
  // Keys in another order (as an editor or another JSON library may write them) give the same
  // canonical text, so the MAC still holds; the record reads back the same.
  const std::string text = serialize_record(make_record(), kKey);
  const nlohmann::json j = nlohmann::json::parse(text);
  nlohmann::ordered_json reversed;
  std::vector<std::string> keys;
  for (const auto& [k, v] : j.items()) keys.push_back(k);
  for (auto it = keys.rbegin(); it != keys.rend(); ++it) reversed[*it] = j[*it];
  const std::string t = reversed.dump(2);
  ASSERT_NE(t.find("\"tool\""), std::string::npos);
  ASSERT_LT(t.find("\"tool\""), t.find("\"asset\""));  // really out of order
  EXPECT_EQ(refusal(t, kKey), "");
  EXPECT_EQ(record_to_json(parse_record(t, kKey)), record_to_json(parse_record(text, kKey)));
}

TEST(Record, OversizedRecordsAreRefusedBeforeParsing) {
  Limits l;
  l.max_record_bytes = 1000;
  const ScopedLimits scoped(l);
  const std::string why = refusal(std::string(1001, ' '), kKey);
  EXPECT_NE(why.find("over the limit of 1000 (raise it with --max-record-bytes)"),
            std::string::npos)
      << why;
}

TEST(Record, HostileRecordsAreRefusedByTheMacBeforeAnyDocumentIsBuilt) {
  // Hostile shapes smaller than the size limit: 400,000 empty objects in a record
  // that names our key id (1.2 MB), and a forged record with 2,000,000 numbers. Both must be
  // refused by the MAC (their sizes and timings are measured in results/hardening/).
  std::string empties = "{\"format\": \"cagemark-record\", \"format_version\": 1, \"key_id\": \"" +
                        key_id(kKey) + "\", \"cages\": [";
  for (int i = 0; i < 400'000; ++i) empties += i ? ",{}" : "{}";
  empties += "], \"mac\": {\"algorithm\": \"HMAC-SHA256\", \"value\": \"00\"}}";
  EXPECT_GT(empties.size(), 1'200'000u);
  EXPECT_NE(refusal(empties, kKey).find("record MAC does not match"), std::string::npos);
  nlohmann::json j = nlohmann::json::parse(serialize_record(make_record(), kKey));
  std::string forged = j.dump();
  std::string numbers = ",\"pad\":[0";
  for (int i = 1; i < 2'000'000; ++i) numbers += ",0";
  forged.insert(forged.rfind('}'), numbers + "]");
  EXPECT_NE(refusal(forged, kKey).find("record MAC does not match"), std::string::npos);
}
