// Hostile use of the CLI, in-process, each case with its input (the large ones generated
// here): JSON shapes that make callback parsers quadratic (a 1.2 MB glTF of 400,000 empty
// objects, 1.2 MB and 120 MB hostile records), folder embeds with links out of their tree,
// record permissions, outputs that would destroy the key or an input, and one exit code for
// records of another key.
// Behaviour only: times and memory are measured by scripts/hostile_inputs.sh (results/hardening).
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "cli_run.h"
#include "core/file_io.h"
#include "core/prf.h"
#include "record/record.h"

using namespace cagemark;
namespace fs = std::filesystem;
using test::cli;
using test::Result;

namespace {

const std::string kKey = "hardening-test-key-0123456789abcdef";
const std::string kOtherKey = "hardening-other-key-0123456789abc";

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

unsigned mode_of(const std::string& p) {
  struct stat st {};
  return ::stat(p.c_str(), &st) == 0 ? (st.st_mode & 0777u) : 0u;
}

/// Sets the umask for a scope.
struct Umask {
  explicit Umask(mode_t m) : old(::umask(m)) {}
  ~Umask() { ::umask(old); }
  mode_t old;
};

class Hardening : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = fs::temp_directory_path() /
          ("cagemark_hardening_" + std::to_string(::getpid()) + "_" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir);
    fs::create_directories(dir);
    key = p("key");
    write_file_atomic(key, kKey + "\n");
    ::chmod(key.c_str(), 0600);
    other = p("other.key");
    write_file_atomic(other, kOtherKey + "\n");
    ::chmod(other.c_str(), 0600);
    blob = std::string(CAGEMARK_SOURCE_DIR) + "/samples/blob.obj";
  }
  void TearDown() override { fs::remove_all(dir); }
  std::string p(const std::string& name) const { return (dir / name).string(); }
  /// blob.obj marked as m.obj; the record path.
  std::string embed() {
    const Result e =
        cli({"embed", blob, p("m.obj"), "-m", "hex:5eed", "--key-file", key, "--no-distortion"});
    EXPECT_EQ(e.code, 0) << e.err;
    return p("m.obj.cagemark.json");
  }
  std::string key_bytes() const { return read_file(key); }

  fs::path dir;
  std::string key, other, blob;
};

/// A record-like text of about `bytes` bytes: our key id, no valid MAC, `cages` an array of
/// empty objects (the shape that made the callback parser quadratic).
std::string empties_record(const std::string& kid, std::size_t objects) {
  std::string t = "{\"format\": \"cagemark-record\", \"format_version\": 1, \"key_id\": \"" + kid +
                  "\", \"cages\": [";
  t.reserve(t.size() + 3 * objects + 100);
  for (std::size_t i = 0; i < objects; ++i) t += i ? ",{}" : "{}";
  return t + "], \"mac\": {\"algorithm\": \"HMAC-SHA256\", \"value\": \"00\"}}";
}

}  // namespace

// ---- one rule for records of another key: exit 4 -------------------------------------------

TEST_F(Hardening, AnotherKeyAndAnEditedKeyIdAreBothRefusedWithExit4) {
  const std::string rec = embed();
  const std::string why = "record refused: not made with this key, or tampered";
  const Result wrong = cli({"verify", p("m.obj"), "--record", rec, "--key-file", other});
  EXPECT_EQ(wrong.code, 4) << wrong.err << wrong.out;
  EXPECT_TRUE(contains(wrong.err, why)) << wrong.err;
  // key_id edited in a genuine record: the same answer (the two cannot be told apart).
  nlohmann::json j = nlohmann::json::parse(read_file(rec));
  j["key_id"] = "0123456789abcdef";
  write_file_atomic(p("edited.json"), j.dump(1));
  const Result edited =
      cli({"verify", p("m.obj"), "--record", p("edited.json"), "--key-file", key});
  EXPECT_EQ(edited.code, 4) << edited.err;
  EXPECT_TRUE(contains(edited.err, why)) << edited.err;
  // The same in bulk verify with record files (one JSON line per suspect would hide it).
  const Result bulk =
      cli({"verify", p("m.obj"), blob, "--record", rec, "--key-file", other, "--jsonl"});
  EXPECT_EQ(bulk.code, 4) << bulk.err;
  EXPECT_TRUE(contains(bulk.err, why)) << bulk.err;
  // With its own key the record verifies.
  EXPECT_EQ(cli({"verify", p("m.obj"), "--record", rec, "--key-file", key}).code, 0);
}

TEST_F(Hardening, RegistryVerifyWithAnotherKeyKeepsItsPerSuspectReport) {
  const Result e = cli({"embed", blob, p("r.obj"), "-m", "hex:5eed", "--registry", p("reg.db"),
                        "--key-file", key, "--no-distortion"});
  ASSERT_EQ(e.code, 0) << e.err;
  // Another key sees no record of its own: each suspect is reported, not detected.
  const Result v =
      cli({"verify", p("r.obj"), "--registry", p("reg.db"), "--key-file", other, "--jsonl"});
  EXPECT_EQ(v.code, 1) << v.err;
  const nlohmann::json line = nlohmann::json::parse(v.out.substr(0, v.out.find('\n')));
  EXPECT_FALSE(line["detected"].get<bool>());
}

TEST_F(Hardening, DuplicateKeysInARecordAreRefused) {
  const std::string rec = embed();
  std::string t = read_file(rec);
  t.insert(t.find("\"message_hex\""), "\"message_hex\": \"0000\",\n");
  write_file_atomic(p("dup.json"), t);
  const Result v = cli({"verify", p("m.obj"), "--record", p("dup.json"), "--key-file", key});
  EXPECT_EQ(v.code, 4);
  EXPECT_TRUE(contains(v.err, "names the key \"message_hex\" twice")) << v.err;
}

// ---- linear parsing and bounded records --------------------------------------------------

TEST_F(Hardening, HostileRecordsAreRefusedBySizeOrMac) {
  embed();
  const std::string kid = key_id(Bytes(kKey.begin(), kKey.end()));
  // 1.2 MB, 400,000 empty objects, our key id, no valid MAC: refused by the MAC.
  write_file_atomic(p("empties.json"), empties_record(kid, 400'000));
  EXPECT_GT(fs::file_size(p("empties.json")), 1'200'000u);
  const Result a = cli({"verify", p("m.obj"), "--record", p("empties.json"), "--key-file", key});
  EXPECT_EQ(a.code, 4);
  EXPECT_TRUE(contains(a.err, "record MAC does not match")) << a.err;
  // 120 MB: refused by its size before it is read.
  {
    std::ofstream f(p("huge.json"), std::ios::binary);
    const std::string head = "{\"format\": \"cagemark-record\", \"cages\": [{}";
    f << head;
    const std::string chunk = [] {
      std::string c;
      for (int i = 0; i < (1 << 18); ++i) c += ",{}";
      return c;
    }();
    while (static_cast<std::size_t>(f.tellp()) < 120'000'000u) f << chunk;
    f << "]}";
  }
  const Result b = cli({"verify", p("m.obj"), "--record", p("huge.json"), "--key-file", key});
  EXPECT_EQ(b.code, 4);
  EXPECT_TRUE(contains(b.err, "raise it with --max-record-bytes")) << b.err;
  fs::remove(p("huge.json"));
}

TEST_F(Hardening, AGltfOfManyEmptyObjectsIsReadAndDuplicateKeysAreRefused) {
  // The octahedron as a glTF with 400,000 empty objects in its extras (1.2 MB).
  const float v[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  const std::uint16_t f[24] = {0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4,
                               2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5};
  std::string bin(reinterpret_cast<const char*>(v), sizeof v);
  bin.append(reinterpret_cast<const char*>(f), sizeof f);
  write_file_atomic(p("octa.bin"), bin);
  nlohmann::ordered_json j = {
      {"asset", {{"version", "2.0"}}},
      {"meshes", {{{"primitives", {{{"attributes", {{"POSITION", 0}}}, {"indices", 1}}}}}}},
      {"buffers", {{{"byteLength", bin.size()}, {"uri", "octa.bin"}}}},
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
  std::string text = j.dump();
  std::string extras = ",\"extras\":{\"x\":[{}";
  for (int i = 1; i < 400'000; ++i) extras += ",{}";
  text.insert(text.size() - 1, extras + "]}");
  write_file_atomic(p("octa.gltf"), text);
  EXPECT_GT(text.size(), 1'200'000u);
  const Result r = cli({"inspect", p("octa.gltf")});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "6 vertices")) << r.out;
  // Over --max-json-values: an input error naming the flag.
  const Result lim = cli({"inspect", p("octa.gltf"), "--max-json-values", "100000"});
  EXPECT_EQ(lim.code, 3);
  EXPECT_TRUE(contains(lim.err, "raise it with --max-json-values")) << lim.err;
  // The same document with "asset" twice.
  text.insert(1, "\"asset\":{\"version\":\"2.0\"},");
  write_file_atomic(p("dup.gltf"), text);
  const Result d = cli({"inspect", p("dup.gltf")});
  EXPECT_EQ(d.code, 3);
  EXPECT_TRUE(contains(d.err, "names the key \"asset\" twice; glTF 2.0 requires unique keys"))
      << d.err;
}

// ---- no output is the key or an input ---------------------------------------------------

TEST_F(Hardening, NoOutputReplacesTheKeyOrAnInput) {
  const std::string rec = embed();
  const std::string k = key_bytes();
  fs::create_hard_link(key, p("key.hardlink"));
  fs::create_symlink(key, p("key.symlink"));
  fs::copy_file(blob, p("in.obj"));
  fs::create_hard_link(p("in.obj"), p("in.hardlink.obj"));
  struct Case {
    std::vector<std::string> args;
    const char* what;
  };
  const std::vector<Case> cases = {
      {{"embed", blob, p("x.obj"), "-m", "x", "--record", key}, "is the key file"},
      {{"embed", blob, p("key.hardlink"), "-m", "x"}, "is the key file"},
      {{"embed", p("in.obj"), p("in.hardlink.obj"), "-m", "x"}, "is the input file"},
      {{"verify", p("m.obj"), blob, "--record", rec, "--report", key}, "is the key file"},
      {{"verify", p("m.obj"), blob, "--record", rec, "--report", p("key.hardlink")},
       "is the key file"},
      {{"verify", p("m.obj"), blob, "--record", rec, "--report", p("key.symlink")},
       "is the key file"},
      {{"verify", p("m.obj"), blob, "--record", rec, "--report", rec}, "is an input"},
      {{"verify", p("m.obj"), blob, "--record", rec, "--report", p("m.obj")}, "is an input"},
      {{"embed", blob, p("y.obj"), "-m", "x", "--registry", p("key.symlink")}, "is the key file"},
      {{"registry", "import", p("key.hardlink"), rec}, "is the key file"},
      {{"attack", p("in.obj"), p("in.hardlink.obj"), "--noise", "0.001"}, "is the input file"},
      {{"convert", p("in.obj"), p("in.hardlink.obj")}, "is the input file"},
  };
  for (const Case& c : cases) {
    std::vector<std::string> a = c.args;
    if (c.args[0] != "attack" && c.args[0] != "convert") a.insert(a.end(), {"--key-file", key});
    const Result r = cli(a);
    std::string line;
    for (const auto& s : c.args) line += s + " ";
    EXPECT_EQ(r.code, 2) << line << r.err;
    EXPECT_TRUE(contains(r.err, c.what)) << line << r.err;
    EXPECT_EQ(key_bytes(), k) << "the key changed: " << line;
    EXPECT_TRUE(fs::is_symlink(p("key.symlink"))) << line;
    EXPECT_EQ(read_file(p("key.hardlink")), k) << line;
    EXPECT_EQ(read_file(p("in.obj")), read_file(blob)) << line;
  }
}

// ---- records private, other outputs as the umask says ------------------------------------

TEST_F(Hardening, RecordsAndNewRegistriesAreOwnerOnlyOtherOutputsFollowTheUmask) {
  {
    const Umask u(022);
    const std::string rec = embed();
    EXPECT_EQ(mode_of(rec), 0600u);
    EXPECT_EQ(mode_of(p("m.obj")), 0644u);
    ASSERT_EQ(cli({"embed", blob, p("r.obj"), "-m", "x", "--registry", p("reg.db"), "--key-file",
                   key, "--no-distortion"})
                  .code,
              0);
    EXPECT_EQ(mode_of(p("reg.db")), 0600u);
    ASSERT_EQ(cli({"verify", p("m.obj"), blob, "--record", rec, "--report", p("report.html"),
                   "--key-file", key})
                  .code,
              0);
    EXPECT_EQ(mode_of(p("report.html")), 0644u);
    ASSERT_EQ(cli({"registry", "export", p("reg.db"), p("export")}).code, 0);
    for (const auto& e : fs::directory_iterator(p("export")))
      if (e.path().extension() == ".json") {
        EXPECT_EQ(mode_of(e.path().string()), 0600u) << e.path();
      }
  }
  {
    const Umask u(077);  // never widened
    ASSERT_EQ(
        cli({"embed", blob, p("n.obj"), "-m", "x", "--key-file", key, "--no-distortion"}).code, 0);
    EXPECT_EQ(mode_of(p("n.obj")), 0600u);
    EXPECT_EQ(mode_of(p("n.obj.cagemark.json")), 0600u);
  }
  {
    const Umask u(027);
    ASSERT_EQ(
        cli({"embed", blob, p("g.obj"), "-m", "x", "--key-file", key, "--no-distortion"}).code, 0);
    EXPECT_EQ(mode_of(p("g.obj")), 0640u);
    EXPECT_EQ(mode_of(p("g.obj.cagemark.json")), 0600u);
  }
}

// ---- folder embed: nothing from outside the tree, never the key --------------------------

TEST_F(Hardening, FolderEmbedRefusesLinksOutOfItsTreeAndNeverCopiesTheKey) {
  fs::create_directories(dir / "in" / "textures");
  fs::create_directories(dir / "in" / "keys");
  fs::create_directories(dir / "outside");
  write_file_atomic(p("outside/secret.txt"), "OUTSIDE-SECRET");
  write_file_atomic(p("in/textures/wood.txt"), "wood");
  fs::create_symlink("../../outside/secret.txt",
                     dir / "in" / "textures" / "stolen.png");                 // relative
  fs::create_symlink("/etc/passwd", dir / "in" / "textures" / "passwd.png");  // absolute
  fs::create_symlink(key, dir / "in" / "textures" / "key.png");               // the key
  fs::create_symlink("wood.txt", dir / "in" / "textures" / "alias.txt");      // inside
  fs::create_symlink("../outside", dir / "in" / "outside_folder");            // a folder out
  fs::create_symlink("textures", dir / "in" / "textures_again");              // a folder in
  write_file_atomic(p("in/keys/k"), kKey + "\n");                             // a key kept inside
  ::chmod(p("in/keys/k").c_str(), 0600);
  ::mkfifo(p("in/textures/pipe").c_str(), 0600);
  auto run = [&](const std::string& out, bool copy_links) {
    std::vector<std::string> a = {"embed",      p("in"),  p(out),       "-m",          "x",
                                  "--sidecars", "--json", "--key-file", p("in/keys/k")};
    if (copy_links) a.push_back("--copy-links");
    return cli(a);
  };
  for (bool copy_links : {false, true}) {
    const std::string out = copy_links ? "out_links" : "out";
    const Result r = run(out, copy_links);
    EXPECT_EQ(r.code, 3) << r.err;  // refused entries make the batch fail, each reported
    const nlohmann::json j = nlohmann::json::parse(r.out);
    std::map<std::string, nlohmann::json> by;
    for (const auto& f : j["files"]) by[f["file"].get<std::string>()] = f;
    auto status = [&](const std::string& f) {
      return by.count(f) ? by[f]["status"].get<std::string>() : "missing";
    };
    EXPECT_EQ(status("textures/wood.txt"), "copied");
    EXPECT_EQ(status("textures/stolen.png"), "refused");
    EXPECT_TRUE(
        contains(by["textures/stolen.png"].value("detail", ""), "outside the input folder"));
    EXPECT_EQ(status("textures/passwd.png"), "refused");
    EXPECT_EQ(status("textures/key.png"), "refused");
    EXPECT_EQ(status("outside_folder"), "refused");
    EXPECT_EQ(status("textures_again"), "skipped");
    EXPECT_EQ(status("keys/k"), "refused");
    EXPECT_TRUE(contains(by["keys/k"].value("detail", ""), "key file")) << by["keys/k"].dump();
    EXPECT_EQ(status("textures/pipe"), "skipped");
    EXPECT_EQ(status("textures/alias.txt"), copy_links ? "copied" : "skipped");
    // What the output holds: regular files only, nothing from outside, never the key.
    std::set<std::string> files;
    for (const auto& e : fs::recursive_directory_iterator(dir / out)) {
      EXPECT_FALSE(e.is_symlink()) << e.path();
      if (!e.is_regular_file()) continue;
      files.insert(e.path().lexically_relative(dir / out).generic_string());
      const std::string bytes = read_file(e.path().string());
      EXPECT_FALSE(contains(bytes, "OUTSIDE-SECRET")) << e.path();
      EXPECT_FALSE(contains(bytes, kKey)) << e.path();
    }
    std::set<std::string> want = {"textures/wood.txt"};
    if (copy_links) want.insert("textures/alias.txt");
    EXPECT_EQ(files, want);
  }
}

TEST_F(Hardening, FolderEmbedNeverWritesThroughHardLinksToItsInputs) {
  fs::create_directories(dir / "in");
  fs::create_directories(dir / "out");
  write_file_atomic(p("in/a.txt"), "alpha");
  write_file_atomic(p("in/b.txt"), "beta");
  fs::create_hard_link(p("in/a.txt"), p("out/b.txt"));  // out/b.txt IS in/a.txt
  fs::create_hard_link(key, p("out/a.txt"));            // out/a.txt IS the key
  const Result r = cli({"embed", p("in"), p("out"), "-m", "x", "--sidecars", "--key-file", key});
  EXPECT_EQ(r.code, 2) << r.out << r.err;
  EXPECT_TRUE(contains(r.out, "is the key file")) << r.out;
  EXPECT_TRUE(contains(r.out, "is an input")) << r.out;
  EXPECT_EQ(read_file(p("in/a.txt")), "alpha");
  EXPECT_EQ(read_file(p("in/b.txt")), "beta");
  EXPECT_EQ(read_file(key), kKey + "\n");
}
