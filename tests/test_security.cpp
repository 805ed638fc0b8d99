// Security of the key and the records, through the CLI in-process: the key never shows up in
// any output, record or message; a record of another key is refused (exit 4), as a tampered one;
// every edit or forgery of a record is refused (exit 4); reformatting it is not an edit.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli.h"
#include "core/file_io.h"
#include "core/prf.h"

using namespace cagemark;
namespace fs = std::filesystem;

namespace {

// A key with a recognisable text; its bytes, a prefix of them and their hex are searched for.
const std::string kKey = "SECRET-key-7f3a9c-must-never-appear";
const std::string kOtherKey = "attacker-key-0123456789abcdef";

struct Result {
  int code;
  std::string out, err;
};

class Security : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = fs::temp_directory_path() /
          ("cagemark_security_" +
           std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    key = p("key");
    write_file_atomic(key, kKey + "\n");
    ::chmod(key.c_str(), 0600);
    other = p("other.key");
    write_file_atomic(other, kOtherKey + "\n");
    ::chmod(other.c_str(), 0600);
    blob = std::string(CAGEMARK_SOURCE_DIR) + "/samples/blob.obj";
    ::unsetenv("CAGEMARK_KEY");
  }
  void TearDown() override {
    ::unsetenv("CAGEMARK_KEY");
    fs::remove_all(dir);
  }
  std::string p(const std::string& name) const { return (dir / name).string(); }

  Result cli(std::vector<std::string> args) {
    args.insert(args.begin(), "cagemark");
    std::ostringstream out, err;
    const int code = run(args, out, err);
    transcript += out.str() + err.str();
    return {code, out.str(), err.str()};
  }
  /// Embeds blob.obj as m.obj with kKey; returns the record path.
  std::string embed() {
    Result e =
        cli({"embed", blob, p("m.obj"), "-m", "hex:5eed", "--key-file", key, "--no-distortion"});
    EXPECT_EQ(e.code, 0) << e.err;
    return p("m.obj.cagemark.json");
  }
  /// Verify exit code and stderr for a record file.
  Result verify(const std::string& record, const std::string& with_key) {
    return cli({"verify", p("m.obj"), "--record", record, "--key-file", with_key, "--json"});
  }
  /// The record with `edit` applied to its JSON, written as `name`.
  std::string edited(const std::string& record, const std::string& name,
                     const std::function<void(nlohmann::json&)>& edit) {
    nlohmann::json j = nlohmann::json::parse(read_file(record));
    edit(j);
    write_file_atomic(p(name), j.dump(1));
    return p(name);
  }

  fs::path dir;
  std::string key, other, blob, transcript;
};

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

}  // namespace

TEST_F(Security, KeyNeverInOutputsRecordsOrMessages) {
  const std::string rec = embed();
  verify(rec, key);
  verify(rec, other);
  cli({"verify", blob, "--record", rec, "--key-file", key});  // unmarked: not detected
  cli({"embed", p("nope.obj"), p("x.obj"), "-m", "x", "--key-file", key});  // input error
  cli({"embed", blob, p("x.obj"), "-m", "x", "--bits", "64", "--rate", "1/3", "--no-spread",
       "--key-file", key, "-K", "9", "--generators", "561,753,711"});  // usage/capacity error
  write_file_atomic(p("bad.json"), "{\"format\": \"cagemark-record\"");
  cli({"verify", p("m.obj"), "--record", p("bad.json"), "--key-file", key});
  ::setenv("CAGEMARK_KEY", kKey.c_str(), 1);  // key from the environment
  cli({"embed", blob, p("e.obj"), "-m", "x", "--no-distortion", "--json"});
  cli({"verify", p("e.obj"), "--record", p("e.obj.cagemark.json"), "--json"});
  ::unsetenv("CAGEMARK_KEY");
  ::chmod(key.c_str(), 0644);  // loose: warned about
  Result loose = cli({"verify", p("m.obj"), "--record", rec, "--key-file", key});
  EXPECT_TRUE(contains(loose.err, "readable by group or others")) << loose.err;

  const Bytes kb(kKey.begin(), kKey.end());
  const std::string hex = to_hex(kb.data(), kb.size());
  std::vector<std::string> texts = {transcript};
  for (const auto& f : fs::directory_iterator(dir))
    if (f.path().filename() != "key") texts.push_back(read_file(f.path().string()));
  ASSERT_GE(texts.size(), 6u);  // transcript, other.key, m.obj, its record, e.obj, its record
  for (const std::string& t : texts) {
    EXPECT_FALSE(contains(t, kKey)) << "the key's bytes appear in an output";
    EXPECT_FALSE(contains(t, hex)) << "the key's hex appears in an output";
    EXPECT_FALSE(contains(t, kKey.substr(0, 16))) << "a prefix of the key appears in an output";
  }
  // What a record does carry: the public key id, never the key.
  const nlohmann::json r = nlohmann::json::parse(read_file(rec));
  EXPECT_EQ(r["key_id"].get<std::string>().size(), 16u);
}

TEST_F(Security, ARecordOfAnotherKeyIsRefusedWithExit4) {
  // One rule with an edited key id (tests/test_hardening.cpp): the two cannot be told apart.
  const std::string rec = embed();
  Result v = verify(rec, other);
  EXPECT_EQ(v.code, 4) << v.err;
  EXPECT_TRUE(contains(v.err, "record refused: not made with this key, or tampered")) << v.err;
  // With its own key the same record verifies.
  EXPECT_EQ(verify(rec, key).code, 0);
}

TEST_F(Security, EditedAndForgedRecordsAreRefused) {
  const std::string rec = embed();
  struct Case {
    const char* name;
    std::function<void(nlohmann::json&)> edit;
    int code;
    const char* message;
  };
  const Bytes other_key(kOtherKey.begin(), kOtherKey.end());
  const std::vector<Case> cases = {
      {"coordinate.json",
       [](nlohmann::json& j) {
         nlohmann::json& x = j["cages"][0]["cage"]["positions"][0];
         x = x.get<double>() + 1e-6;
       },
       4, "record MAC does not match"},
      {"strength.json", [](nlohmann::json& j) { j["cages"][0]["watermark"]["alpha"] = 0.05; }, 4,
       "record MAC does not match"},
      {"message.json", [](nlohmann::json& j) { j["cages"][0]["message_hex"] = "5eee"; }, 4,
       "record MAC does not match"},
      {"output_hash.json",
       [](nlohmann::json& j) { j["asset"]["output_sha256"] = std::string(64, '0'); }, 4,
       "record MAC does not match"},
      {"extra_field.json", [](nlohmann::json& j) { j["note"] = "added"; }, 4,
       "record MAC does not match"},
      {"mac_removed.json", [](nlohmann::json& j) { j.erase("mac"); }, 4, "record carries no MAC"},
      {"mac_not_hex.json", [](nlohmann::json& j) { j["mac"]["value"] = 42; }, 4,
       "record carries no MAC"},
      {"key_id_removed.json", [](nlohmann::json& j) { j.erase("key_id"); }, 4,
       "record MAC does not match"},
      // The attacker's own key: a valid MAC under that key, with our key id kept.
      {"forged_mac.json",
       [&](nlohmann::json& j) {
         j["cages"][0]["message_hex"] = "beef";
         j.erase("mac");
         j["mac"] = {
             {"algorithm", "HMAC-SHA256"},
             {"value", to_hex(hmac_sha256(other_key, "cagemark-record-mac-v1\n" + j.dump()))}};
       },
       4, "record MAC does not match"},
      {"newer.json", [](nlohmann::json& j) { j["format_version"] = 99; }, 4,
       "record format version 99 is newer than this cagemark supports (2); upgrade cagemark"},
      {"version_zero.json", [](nlohmann::json& j) { j["format_version"] = 0; }, 4,
       "record format version 0 is invalid"},
      {"not_a_record.json", [](nlohmann::json& j) { j["format"] = "something-else"; }, 4,
       "file is not a cagemark record"},
  };
  for (const Case& c : cases) {
    Result v = verify(edited(rec, c.name, c.edit), key);
    EXPECT_EQ(v.code, c.code) << c.name << ": " << v.err << v.out;
    EXPECT_TRUE(contains(v.err, c.message)) << c.name << ": " << v.err;
  }
  // Reformatting is not an edit: the MAC covers the content, not the layout.
  write_file_atomic(p("compact.json"), nlohmann::json::parse(read_file(rec)).dump());
  EXPECT_EQ(verify(p("compact.json"), key).code, 0);
}

TEST_F(Security, GltfReadsNothingOutsideItsFolder) {
  // An octahedron glTF whose buffer is an external file: 6 float32 VEC3 + 24 uint16 indices.
  const float v[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  const std::uint16_t f[24] = {0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4,
                               2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5};
  std::string bin(reinterpret_cast<const char*>(v), sizeof v);
  bin.append(reinterpret_cast<const char*>(f), sizeof f);
  auto gltf = [&](const std::string& uri) {
    nlohmann::json j = {
        {"asset", {{"version", "2.0"}}},
        {"meshes", {{{"primitives", {{{"attributes", {{"POSITION", 0}}}, {"indices", 1}}}}}}},
        {"buffers", {{{"byteLength", bin.size()}, {"uri", uri}}}},
        {"bufferViews",
         {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 72}},
          {{"buffer", 0}, {"byteOffset", 72}, {"byteLength", 48}}}},
        {"accessors",
         {{{"bufferView", 0},
           {"componentType", 5126},
           {"count", 6},
           {"type", "VEC3"},
           {"min", {-1, -1, -1}},
           {"max", {1, 1, 1}}},
          {{"bufferView", 1}, {"componentType", 5123}, {"count", 24}, {"type", "SCALAR"}}}}};
    return j.dump();
  };
  fs::create_directories(dir / "asset" / "sub");
  fs::create_directories(dir / "outside");
  write_file_atomic(p("outside/secret.bin"), bin);
  const std::string asset = p("asset/octa.gltf");
  auto inspect = [&](const std::string& uri) {
    write_file_atomic(asset, gltf(uri));
    return cli({"inspect", asset});
  };
  // A symbolic link inside the folder that leads out of it is refused, as are '..' escapes.
  fs::create_symlink(fs::path("..") / "outside" / "secret.bin", dir / "asset" / "octa.bin");
  Result link = inspect("octa.bin");
  EXPECT_EQ(link.code, 3) << link.err;
  EXPECT_TRUE(contains(link.err, "resolves outside the asset's folder")) << link.err;
  Result up = inspect("sub/../../outside/secret.bin");
  EXPECT_EQ(up.code, 3);
  EXPECT_TRUE(contains(up.err, "leaves the asset's folder through '..'")) << up.err;
  // The same bytes as a real file inside the folder (also in a subfolder) are read.
  fs::remove(dir / "asset" / "octa.bin");
  write_file_atomic(p("asset/octa.bin"), bin);
  Result ok = inspect("octa.bin");
  EXPECT_EQ(ok.code, 0) << ok.err;
  EXPECT_TRUE(contains(ok.out, "6 vertices")) << ok.out;
  write_file_atomic(p("asset/sub/octa.bin"), bin);
  EXPECT_EQ(inspect("sub/octa.bin").code, 0);
  EXPECT_EQ(inspect("sub%2Focta.bin").code, 0);  // percent-encoded '/' stays inside too
}
