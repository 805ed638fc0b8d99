// End-to-end tests of the bulk features through the CLI (in-process run(), plus the real binary
// for concurrent processes): a tree of assets marked in batch with per-recipient messages into a
// registry; attacked copies (moved, relabelled, Draco, noised, tessellated) mixed with unrelated
// meshes and broken files; bulk verify naming asset and recipient; JSONL; shards; idempotent
// re-runs; two batches at once into one registry.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>  // getpid: a temporary folder per test process (ctest -j runs tests at once)

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "attacks/tessellate.h"
#include "bulk/inputs.h"
#include "cli_run.h"
#include "core/error.h"
#include "core/file_io.h"
#include "core/prf.h"
#include "formats/asset.h"
#include "mesh/mesh.h"
#include "registry/registry.h"

extern char** environ;

using namespace cagemark;
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

using test::cli;
using test::Result;

std::vector<json> lines_of(const std::string& text) {
  std::vector<json> v;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) v.push_back(json::parse(l));  // throws on a bad line
  return v;
}

const std::string kSamples = std::string(CAGEMARK_SOURCE_DIR) + "/samples";
const std::string kData = CAGEMARK_TEST_DATA;
const char* kKeyText = "bulk-test-key-0123456789abcdef";

/// One marked tree shared by the tests: in/ → out/ (--messages: alice, bob, carol) and
/// in/ → out-dave/ (--recipient dave), both into reg.db; suspects in sus/.
class Bulk : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir = fs::temp_directory_path() / ("cagemark_bulk_suite_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir / "in" / "props");
    fs::create_directories(dir / "in" / "chars");
    key = p("key");
    write_file_atomic(key, std::string(kKeyText) + "\n");
    ::chmod(key.c_str(), 0600);
    fs::copy_file(kSamples + "/vase.obj", p("in/props/vase.obj"));
    fs::copy_file(kSamples + "/blob.obj", p("in/chars/blob.obj"));
    fs::copy_file(kData + "/opensubdiv/catmark_pawn.obj", p("in/chars/pawn.obj"));
    fs::copy_file(kData + "/opensubdiv/catmark_torus.obj",
                  p("in/props/torus.obj"));  // too small for 32 bits
    write_file_atomic(p("in/README.txt"), "not an asset; copied through\n");
    write_file_atomic(p("in/props/broken.obj"), "v 1 2\nf 1 2 3\n");
    write_file_atomic(
        p("messages.csv"),
        "path,message,recipient\nprops/vase.obj,,alice\nchars/blob.obj,,bob\n"
        "chars/pawn.obj,hex:0badf00d,carol\nprops/torus.obj,,alice\nprops/broken.obj,,alice\n");
    first = cli({"embed", p("in"), p("out"), "--registry", p("reg.db"), "--messages",
                 p("messages.csv"), "--key-file", key, "--jsonl", "--no-distortion"});
    second = cli({"embed", p("in"), p("out-dave"), "--registry", p("reg.db"), "--recipient", "dave",
                  "--key-file", key, "--no-distortion", "-j", "2"});
    make_suspects();
  }
  static void TearDownTestSuite() { fs::remove_all(dir); }

  static std::string p(const std::string& rel) { return (dir / rel).string(); }
  /// The file `registry export` wrote for an asset and recipient (from its registry-index.jsonl).
  static std::string exported(const std::string& folder, const std::string& asset,
                              const std::string& recipient) {
    std::istringstream in(read_file(p(folder + "/registry-index.jsonl")));
    for (std::string l; std::getline(in, l);) {
      const json j = json::parse(l);
      if (j["asset"] == asset && j["recipient"] == recipient)
        return p(folder + "/" + j["file"].get<std::string>());
    }
    return "";
  }
  static std::string hex_for(const std::string& recipient) {
    const std::string k(kKeyText);
    return bits_to_hex(recipient_message(Bytes(k.begin(), k.end()), recipient, 32));
  }

  /// Expected answers by suspect file name: asset and recipient ("" = must not be detected).
  static void make_suspects() {
    fs::create_directories(dir / "sus" / "deep");
    auto attack = [&](const std::string& in, const std::string& out,
                      std::vector<std::string> flags) {
      std::vector<std::string> args = {"attack", p(in), p("sus/" + out)};
      args.insert(args.end(), flags.begin(), flags.end());
      ASSERT_EQ(cli(args).code, 0) << out;
    };
    attack("out/props/vase.obj", "vase_moved.obj", {"--reorder", "--similarity", "--seed", "4"});
    expected["vase_moved.obj"] = {"props/vase.obj", "alice"};
    attack("out-dave/chars/blob.obj", "deep/blob_draco.obj", {"--draco", "14", "--similarity"});
    expected["blob_draco.obj"] = {"chars/blob.obj", "dave"};
    attack("out/chars/blob.obj", "blob_noisy.ply", {"--noise-sym", "0.001", "--quantize", "14"});
    expected["blob_noisy.ply"] = {"chars/blob.obj", "bob"};
    // A tessellated copy: the marked vase subdivided twice, moved (synchronisation finds it).
    {
      std::unique_ptr<Asset> a = read_asset(p("out-dave/props/vase.obj"));
      Cage c = subdivide_mesh(a->meshes[0].cage, 2);
      for (const WrittenFile& f :
           serialize_asset({c}, AssetFormat::Obj, p("sus/vase_subdivided.obj")))
        write_file_atomic(f.path, f.bytes);
      expected["vase_subdivided.obj"] = {"props/vase.obj", "dave"};
    }
    attack("out/chars/pawn.obj", "pawn_moved.off", {"--similarity", "--noise-sym", "0.0005"});
    expected["pawn_moved.off"] = {"chars/pawn.obj", "carol"};
    for (const char* u : {"catmark_rook", "loop_icos_semisharp", "catmark_bishop"}) {
      fs::copy_file(kData + "/opensubdiv/" + u + ".obj", p(std::string("sus/") + u + ".obj"));
      expected[std::string(u) + ".obj"] = {"", ""};
    }
    // The unmarked original is unrelated to every mark.
    fs::copy_file(p("in/props/vase.obj"), p("sus/vase_original.obj"));
    expected["vase_original.obj"] = {"", ""};
    write_file_atomic(p("sus/broken.obj"), "f 1 2 3\nthis is not OBJ\n");
    write_file_atomic(p("sus/deep/empty.ply"), "");
    write_file_atomic(p("sus/notes.txt"), "ignored inside folders: not an asset extension\n");
    broken = {"broken.obj", "empty.ply"};
  }

  static fs::path dir;
  static std::string key;
  static Result first, second;
  static std::map<std::string, std::pair<std::string, std::string>> expected;
  static std::set<std::string> broken;
};

fs::path Bulk::dir;
std::string Bulk::key;
Result Bulk::first, Bulk::second;
std::map<std::string, std::pair<std::string, std::string>> Bulk::expected;
std::set<std::string> Bulk::broken;

}  // namespace

TEST_F(Bulk, BatchEmbedMarksEveryAssetAndReportsTheRest) {
  // The broken OBJ (and, with the data, the 32-vertex torus) fail: exit 3 from the first failure.
  EXPECT_EQ(first.code, 3) << first.err;
  std::map<std::string, json> by_file;
  for (const json& l : lines_of(first.out)) by_file[l["file"].get<std::string>()] = l;
  EXPECT_EQ(by_file["props/vase.obj"]["status"], "marked");
  EXPECT_EQ(by_file["props/vase.obj"]["recipient"], "alice");
  EXPECT_EQ(by_file["props/vase.obj"]["message"], hex_for("alice"));
  EXPECT_EQ(by_file["chars/blob.obj"]["message"], hex_for("bob"));
  EXPECT_EQ(by_file["README.txt"]["status"], "copied");
  EXPECT_EQ(by_file["props/broken.obj"]["status"], "failed");
  EXPECT_EQ(by_file["props/broken.obj"]["error"]["kind"], "input");
  EXPECT_EQ(by_file["chars/pawn.obj"]["message"], "0badf00d");
  EXPECT_EQ(by_file["props/torus.obj"]["status"], "failed");
  EXPECT_EQ(by_file["props/torus.obj"]["error"]["kind"], "capacity");
  EXPECT_EQ(read_file(p("out/README.txt")), read_file(p("in/README.txt")));
  EXPECT_TRUE(fs::exists(p("out/props/vase.obj")));
  EXPECT_FALSE(fs::exists(p("out/props/vase.obj.cagemark.json")));  // registry only, no sidecar
  EXPECT_FALSE(fs::exists(p("out/props/broken.obj")));
  // The second batch: same assets for dave, into the same registry.
  EXPECT_EQ(second.code, 3) << second.err;
  Registry reg(p("reg.db"), false);
  const std::size_t marked = 3;
  ASSERT_EQ(reg.size(), 2 * marked);
  std::set<std::string> recipients;
  for (const RegistryEntry& e : reg.list()) recipients.insert(e.asset + ":" + e.recipient);
  EXPECT_TRUE(recipients.count("props/vase.obj:alice") && recipients.count("props/vase.obj:dave"));
  EXPECT_TRUE(recipients.count("chars/blob.obj:bob") && recipients.count("chars/blob.obj:dave"));
}

TEST_F(Bulk, VerifyNamesAssetAndRecipientOfEveryAttackedCopy) {
  const Result r =
      cli({"verify", p("sus"), "--registry", p("reg.db"), "--key-file", key, "--jsonl", "-j", "2"});
  EXPECT_EQ(r.code, 3) << r.err;  // broken suspects are reported, and make the exit code 3
  const std::vector<json> lines = lines_of(r.out);
  std::set<std::string> seen;
  for (const json& l : lines) {
    ASSERT_EQ(l["schema"], "cagemark-verify-line");
    ASSERT_EQ(l["schema_version"], 1);
    const std::string name = fs::path(l["suspect"].get<std::string>()).filename().string();
    seen.insert(name);
    if (broken.count(name)) {
      EXPECT_FALSE(l["detected"].get<bool>()) << name;
      EXPECT_TRUE(l.contains("error")) << name;
      EXPECT_FALSE(l["error"]["message"].get<std::string>().empty());
      continue;
    }
    ASSERT_TRUE(expected.count(name)) << name;
    EXPECT_FALSE(l.contains("error")) << name << ": " << l.dump();
    const auto& [asset, recipient] = expected[name];
    if (asset.empty()) {
      EXPECT_FALSE(l["detected"].get<bool>()) << name << ": " << l.dump();
      EXPECT_TRUE(l["asset"].is_null());
      EXPECT_GT(l["false_alarm_probability"].get<double>(), 1e-6) << name;
      continue;
    }
    EXPECT_TRUE(l["detected"].get<bool>()) << name << ": " << l.dump();
    EXPECT_EQ(l["asset"], asset) << name;
    EXPECT_EQ(l["recipient"], recipient) << name;
    EXPECT_EQ(l["message"], recipient == "carol" ? "0badf00d" : hex_for(recipient)) << name;
    // Two records share each asset (two recipients); the probability is corrected for both.
    EXPECT_GE(l["records_tried"].get<int>(), 2) << name;
    EXPECT_LT(l["false_alarm_probability"].get<double>(), 1e-6) << name;
    EXPECT_GE(l["false_alarm_probability"].get<double>(),
              l["single_false_alarm_probability"].get<double>());
  }
  // Every asset suspect and every broken file has its line; the .txt inside the folder is skipped.
  EXPECT_EQ(seen.size(), expected.size() + broken.size());
  EXPECT_FALSE(seen.count("notes.txt"));
  EXPECT_NE(r.err.find("unreadable"), std::string::npos);
  // The tessellated copy was synchronised: its line carries the detected level.
  for (const json& l : lines)
    if (l["suspect"].get<std::string>().find("vase_subdivided") != std::string::npos) {
      EXPECT_EQ(l["correspondence"], "synchronisation");
      EXPECT_FALSE(l["level"].is_null());
    }
}

TEST_F(Bulk, ShardsPartitionTheSuspectsAndConcatenate) {
  const Result all =
      cli({"verify", p("sus"), "--registry", p("reg.db"), "--key-file", key, "--jsonl"});
  std::multiset<std::string> whole, joined;
  for (const json& l : lines_of(all.out)) whole.insert(l.dump());
  for (int i = 0; i < 3; ++i) {
    const Result s = cli({"verify", p("sus"), "--registry", p("reg.db"), "--key-file", key,
                          "--jsonl", "--shard", std::to_string(i) + "/3"});
    for (json l : lines_of(s.out)) {
      EXPECT_EQ(shard_of(l["suspect"].get<std::string>(), 3), static_cast<std::size_t>(i));
      joined.insert(l.dump());
    }
  }
  // Same lines, each exactly once (the timings differ between runs: compare without them).
  auto strip = [](const std::multiset<std::string>& in) {
    std::multiset<std::string> out;
    for (const std::string& s : in) {
      json j = json::parse(s);
      j.erase("time_ms");
      j.erase("index_ms");
      j.erase("stage_ms");
      if (j.contains("sync")) j["sync"].erase("timings_ms");
      out.insert(j.dump());
    }
    return out;
  };
  EXPECT_EQ(strip(whole), strip(joined));
  EXPECT_EQ(
      cli({"verify", p("sus"), "--registry", p("reg.db"), "--key-file", key, "--shard", "3/3"})
          .code,
      2);
  // The split is a pure function of the path: balanced over many names, the same every time.
  std::vector<std::string> names;
  for (int i = 0; i < 3000; ++i)
    names.push_back("assets/batch" + std::to_string(i % 7) + "/m" + std::to_string(i) + ".glb");
  std::size_t total = 0;
  for (std::size_t i = 0; i < 4; ++i) {
    const auto part = select_shard(names, {i, 4});
    EXPECT_NEAR(static_cast<double>(part.size()), 750.0, 90.0);
    total += part.size();
  }
  EXPECT_EQ(total, names.size());
}

TEST_F(Bulk, FilesFromJsonDocumentAndTable) {
  // --files-from a list (with a path that does not exist: reported, not dropped).
  write_file_atomic(p("list.txt"),
                    p("sus/vase_moved.obj") + "\n\n" + p("sus/missing.obj") + "\r\n");
  const Result j = cli({"verify", "--files-from", p("list.txt"), "--registry", p("reg.db"),
                        "--key-file", key, "--json"});
  EXPECT_EQ(j.code, 3);
  const json doc = json::parse(j.out);
  EXPECT_EQ(doc["schema"], "cagemark-verify-bulk");
  EXPECT_EQ(doc["summary"]["suspects"], 2);
  EXPECT_EQ(doc["summary"]["detected"], 1);
  EXPECT_EQ(doc["summary"]["errors"], 1);
  EXPECT_EQ(doc["suspects"][0]["recipient"], "alice");
  EXPECT_EQ(doc["suspects"][1]["error"]["kind"], "input");
  // Human table: one row per suspect and the summary line; exit 0 when something is detected.
  const Result t = cli({"verify", p("sus/vase_moved.obj"), p("sus/vase_original.obj"), "--registry",
                        p("reg.db"), "--key-file", key});
  EXPECT_EQ(t.code, 0) << t.err;
  EXPECT_NE(t.out.find("DETECTED"), std::string::npos);
  EXPECT_NE(t.out.find("not detected"), std::string::npos);
  EXPECT_NE(t.out.find("2 suspects, 1 detected, 1 not detected, 0 unreadable"), std::string::npos);
  // With one record instead of a registry, many suspects: the same line schema.
  ASSERT_EQ(cli({"registry", "export", p("reg.db"), p("one")}).code, 0);
  const std::string record = exported("one", "props/vase.obj", "alice");
  ASSERT_FALSE(record.empty());
  const Result rr = cli({"verify", p("sus/vase_moved.obj"), p("sus/blob_noisy.ply"), "--record",
                         record, "--key-file", key, "--jsonl"});
  EXPECT_EQ(rr.code, 0) << rr.err;
  const auto l = lines_of(rr.out);
  ASSERT_EQ(l.size(), 2u);
  EXPECT_TRUE(l[0]["detected"].get<bool>());
  EXPECT_EQ(l[0]["records_tried"], 1);
  EXPECT_EQ(l[0]["asset"], record);
  EXPECT_FALSE(l[1]["detected"].get<bool>());
}

TEST_F(Bulk, RerunsAreIdempotentAndMarkedInputsAreDetected) {
  Registry reg(p("reg.db"), false);
  const std::size_t before = reg.size();
  // The same stage again: nothing new.
  const Result again = cli({"embed", p("in"), p("out"), "--registry", p("reg.db"), "--messages",
                            p("messages.csv"), "--key-file", key, "--jsonl", "--no-distortion"});
  for (const json& l : lines_of(again.out)) {
    if (l["file"] == "props/vase.obj" || l["file"] == "chars/blob.obj") {
      EXPECT_EQ(l["status"], "up-to-date") << l.dump();
    }
  }
  EXPECT_EQ(reg.size(), before);
  // Marked outputs as inputs: skipped and copied through, or refused with --fail-on-marked.
  const Result skip = cli({"embed", p("out"), p("out2"), "--registry", p("reg.db"), "--recipient",
                           "erin", "--key-file", key, "--jsonl"});
  EXPECT_EQ(skip.code, 0) << skip.out << skip.err;
  for (const json& l : lines_of(skip.out)) {
    if (l["file"] == "props/vase.obj") {
      EXPECT_EQ(l["status"], "already-marked");
    }
  }
  EXPECT_EQ(read_file(p("out2/props/vase.obj")), read_file(p("out/props/vase.obj")));
  const Result refuse = cli({"embed", p("out"), p("out3"), "--registry", p("reg.db"), "--recipient",
                             "erin", "--key-file", key, "--fail-on-marked"});
  EXPECT_EQ(refuse.code, 3);
  EXPECT_NE(refuse.out.find("refused"), std::string::npos);
  // A marked asset that was converted and relabelled (other bytes): found by verification.
  fs::create_directories(dir / "in4");
  ASSERT_EQ(
      cli({"attack", p("out/props/vase.obj"), p("in4/vase.ply"), "--reorder", "--seed", "9"}).code,
      0);
  const Result conv = cli({"embed", p("in4"), p("out4"), "--registry", p("reg.db"), "--recipient",
                           "erin", "--key-file", key, "--jsonl", "--no-distortion"});
  const auto l = lines_of(conv.out);
  ASSERT_EQ(l.size(), 1u);
  EXPECT_EQ(l[0]["status"], "already-marked") << l[0].dump();
  EXPECT_NE(l[0]["detail"].get<std::string>().find("carries the mark"), std::string::npos);
  EXPECT_EQ(reg.size(), before);
}

TEST_F(Bulk, GltfBufferStaysMarkedThroughReruns) {
  // A glTF keeps its positions in a sibling .bin: the batch copies the tree's other files too,
  // and must never put the unmarked original buffer back over the marked one (a re-run that
  // found the asset up to date once did, leaving a "marked" asset that carried no mark).
  const fs::path in = dir / "gltf-in", out = dir / "gltf-out";
  fs::create_directories(in / "m");
  ASSERT_EQ(cli({"convert", kSamples + "/vase.obj", (in / "m" / "vase.gltf").string()}).code, 0);
  ASSERT_TRUE(fs::exists(in / "m" / "vase.bin"));
  const std::string reg = p("gltf.db");
  for (int run = 0; run < 2; ++run) {
    const Result r = cli({"embed", in.string(), out.string(), "--registry", reg, "--recipient",
                          "gina", "--key-file", key, "--jsonl", "--no-distortion", "-j", "2"});
    ASSERT_EQ(r.code, 0) << r.out << r.err;
    std::map<std::string, std::string> status;
    for (const json& l : lines_of(r.out))
      status[l["file"].get<std::string>()] = l["status"].get<std::string>();
    EXPECT_EQ(status["m/vase.gltf"], run == 0 ? "marked" : "up-to-date");
    EXPECT_EQ(status["m/vase.bin"], "kept");
    EXPECT_NE(read_file((out / "m" / "vase.bin").string()),
              read_file((in / "m" / "vase.bin").string()))
        << "run " << run;
    const Result v = cli({"verify", (out / "m" / "vase.gltf").string(), "--registry", reg,
                          "--key-file", key, "--jsonl"});
    ASSERT_EQ(v.code, 0) << v.out << v.err;
    const auto l = lines_of(v.out);
    ASSERT_EQ(l.size(), 1u);
    EXPECT_EQ(l[0]["recipient"], "gina");
    EXPECT_EQ(l[0]["bits_matched"], 32);
  }
  // An unmarked buffer put back, or a lost one, is not "up to date": the asset is marked again.
  fs::copy_file(in / "m" / "vase.bin", out / "m" / "vase.bin",
                fs::copy_options::overwrite_existing);
  const Result redo = cli({"embed", in.string(), out.string(), "--registry", reg, "--recipient",
                           "gina", "--key-file", key, "--jsonl", "--no-distortion"});
  EXPECT_EQ(redo.code, 0) << redo.err;
  EXPECT_NE(redo.out.find("\"marked\""), std::string::npos) << redo.out;
  EXPECT_NE(read_file((out / "m" / "vase.bin").string()),
            read_file((in / "m" / "vase.bin").string()));
  fs::remove(out / "m" / "vase.bin");
  const Result again = cli({"embed", in.string(), out.string(), "--registry", reg, "--recipient",
                            "gina", "--key-file", key, "--jsonl", "--no-distortion"});
  EXPECT_EQ(again.code, 0) << again.err;
  EXPECT_NE(again.out.find("\"marked\""), std::string::npos) << again.out;
  EXPECT_TRUE(fs::exists(out / "m" / "vase.bin"));
}

TEST_F(Bulk, ManyVariantsOfOneMeshAreToldApart) {
  // A registry of many smooth deformations of one flat patch (one topology): their 4-number
  // surface signatures all fall in each other's boxes, so the index alone cannot rank them. The
  // copy in the original vertex order is ranked by its affine-fit residual, the relabelled and
  // Draco copies by their radial profile; with a budget of 2 registrations the right variant and
  // recipient must still be named.
  const fs::path in = dir / "variants-in";
  const Cage base = read_asset(kData + "/opensubdiv/catmark_single_crease.obj")->meshes.at(0).cage;
  DetRng rng(41);
  const BoundingBox b = bounding_box(base.positions);
  for (int v = 0; v < 14; ++v) {
    Cage c = base;
    const double bend = rng.uniform(-0.4, 0.4), twist = rng.uniform(-0.4, 0.4),
                 sx = std::exp(rng.uniform(-0.3, 0.3));
    for (Eigen::Index i = 0; i < c.positions.rows(); ++i) {
      Eigen::Vector3d x = (base.positions.row(i).transpose() - b.center()) / b.largest_side();
      x.z() += bend * x.x() * x.x() + twist * x.x() * x.y();
      x.x() *= sx;
      c.positions.row(i) = (x * b.largest_side()).transpose();
    }
    fs::create_directories(in);
    for (const WrittenFile& f :
         serialize_asset({c}, AssetFormat::Obj, (in / ("v" + std::to_string(v) + ".obj")).string()))
      write_file_atomic(f.path, f.bytes);
  }
  const std::string reg = p("variants.db");
  for (const char* r : {"ann", "ben"}) {
    const Result e =
        cli({"embed", in.string(), p(std::string("variants-") + r), "--registry", reg,
             "--recipient", r, "--key-file", key, "--no-distortion", "--no-mark-check", "-j", "2"});
    ASSERT_EQ(e.code, 0) << e.out << e.err;
  }
  const std::string marked = p("variants-ben/v9.obj");
  fs::create_directories(dir / "variants-sus");
  ASSERT_EQ(cli({"attack", marked, p("variants-sus/noisy.ply"), "--noise-sym", "0.001",
                 "--quantize", "14"})
                .code,
            0);
  ASSERT_EQ(cli({"attack", marked, p("variants-sus/moved.obj"), "--reorder", "--similarity",
                 "--seed", "3"})
                .code,
            0);
  ASSERT_EQ(cli({"attack", marked, p("variants-sus/draco.obj"), "--draco", "12", "--similarity",
                 "--seed", "5"})
                .code,
            0);
  const Result r = cli({"verify", p("variants-sus"), "--registry", reg, "--key-file", key,
                        "--jsonl", "--max-candidates", "2", "-j", "2"});
  EXPECT_EQ(r.code, 0) << r.err;
  const auto lines = lines_of(r.out);
  ASSERT_EQ(lines.size(), 3u);
  for (const json& l : lines) {
    EXPECT_TRUE(l["detected"].get<bool>()) << l.dump();
    EXPECT_EQ(l["asset"], "v9.obj") << l.dump();
    EXPECT_EQ(l["recipient"], "ben") << l.dump();
    EXPECT_EQ(l["bits_matched"], 32) << l.dump();
    // Found among the first candidates: at most 2 groups decoded (the budget), 28 records.
    EXPECT_LE(l["groups_tried"].get<int>(), 2) << l.dump();
  }
}

TEST_F(Bulk, ExportImportRoundTrip) {
  ASSERT_EQ(cli({"registry", "export", p("reg.db"), p("exported")}).code, 0);
  Registry reg(p("reg.db"), false);
  const auto all = reg.list();
  std::size_t files = 0;
  std::vector<std::string> paths;
  for (const auto& e : fs::directory_iterator(p("exported")))
    if (e.path().filename().string().find(".cagemark.json") != std::string::npos) {
      ++files;
      paths.push_back(e.path().string());
    }
  EXPECT_EQ(files, all.size());
  // An exported file is a sidecar record: single verify accepts it.
  const Result v =
      cli({"verify", p("sus/vase_moved.obj"), "--record",
           exported("exported", "props/vase.obj", "alice"), "--key-file", key, "--json"});
  EXPECT_EQ(v.code, 0) << v.err;
  EXPECT_TRUE(json::parse(v.out)["detected"].get<bool>());
  // Import into a new registry: same records, assets and recipients; a tampered file fails alone.
  std::string t = read_file(paths[0]);
  t.replace(t.find("\"message_hex\": \"") + 16, 1,
            t[t.find("\"message_hex\": \"") + 16] == '0' ? "1" : "0");
  write_file_atomic(p("tampered.cagemark.json"), t);
  std::vector<std::string> args = {"registry", "import", p("copy.db")};
  args.insert(args.end(), paths.begin(), paths.end());
  args.push_back(p("tampered.cagemark.json"));
  args.insert(args.end(), {"--key-file", key, "--json"});
  const Result imp = cli(args);
  EXPECT_EQ(imp.code, 4) << imp.out;  // the tampered record: a record error
  EXPECT_EQ(json::parse(imp.out)["added"], all.size());
  Registry copy(p("copy.db"), false);
  std::set<std::string> a, b;
  for (const auto& e : all) a.insert(e.asset + "|" + e.recipient + "|" + e.record_sha256);
  for (const auto& e : copy.list()) b.insert(e.asset + "|" + e.recipient + "|" + e.record_sha256);
  EXPECT_EQ(a, b);
  const Result list = cli({"registry", "list", p("copy.db"), "--json"});
  EXPECT_EQ(json::parse(list.out)["records"].size(), all.size());
}

TEST_F(Bulk, OneFileIntoTheRegistry) {
  const Result r =
      cli({"embed", kSamples + "/blob.obj", p("single_blob.obj"), "--registry", p("single.db"),
           "--recipient", "zed", "--key-file", key, "--no-distortion", "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(json::parse(r.out)["registry"]["inserted"].get<bool>());
  EXPECT_FALSE(fs::exists(p("single_blob.obj.cagemark.json")));  // the registry holds the record
  Registry reg(p("single.db"), false);
  const auto all = reg.list();
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].asset, p("single_blob.obj"));
  EXPECT_EQ(all[0].recipient, "zed");
  EXPECT_EQ(all[0].message_hex, hex_for("zed"));
  EXPECT_EQ(all[0].output_sha256, to_hex(sha256(read_file(p("single_blob.obj")))));
  // Without any message source a single embed is a usage error, as before.
  EXPECT_EQ(cli({"embed", kSamples + "/blob.obj", p("single_b2.obj"), "--key-file", key}).code, 2);
}

TEST(BulkInputs, TreeWalkSkipsTheOutputInsideTheInputAndSidecars) {
  const fs::path d =
      fs::temp_directory_path() / ("cagemark_bulk_walk_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d / "a" / "b");
  fs::create_directories(d / "out" / "a");
  fs::create_directories(d / ".cagemark-stage-XYZ");
  for (const char* f : {"a/b/m.OBJ", "a/t.png", "z.glb", "a/m.obj.cagemark.json", "out/a/old.obj",
                        ".cagemark-stage-XYZ/s.obj"})
    write_file_atomic((d / f).string(), "x");
  const auto files = walk_tree(d.string(), (d / "out").string());
  std::vector<std::string> rel;
  for (const TreeFile& f : files) rel.push_back(f.relative + (f.asset ? "*" : ""));
  EXPECT_EQ(rel, (std::vector<std::string>{"a/b/m.OBJ*", "a/t.png", "z.glb*"}));
  EXPECT_THROW(listed_files(d.string(), {"../elsewhere.obj"}), UsageError);
  EXPECT_EQ(listed_files(d.string(), {"a/b/m.OBJ"}).at(0).relative, "a/b/m.OBJ");
  const auto sus = expand_suspects({(d / "a").string(), (d / "nope.obj").string()});
  EXPECT_EQ(sus, (std::vector<std::string>{(d / "a" / "b" / "m.OBJ").string(),
                                           (d / "nope.obj").string()}));
  fs::remove_all(d);
}

TEST(BulkInputs, RecipientMessagesAndCsv) {
  const Bytes k1 = {'k', 'e', 'y', '-', 'o', 'n', 'e', '-', '0', '1', '2', '3', '4', '5', '6', '7'};
  const Bytes k2 = {'k', 'e', 'y', '-', 't', 'w', 'o', '-', '0', '1', '2', '3', '4', '5', '6', '7'};
  EXPECT_EQ(recipient_message(k1, "alice", 32), recipient_message(k1, "alice", 32));
  EXPECT_NE(recipient_message(k1, "alice", 32), recipient_message(k1, "bob", 32));
  EXPECT_NE(recipient_message(k1, "alice", 32), recipient_message(k2, "alice", 32));
  EXPECT_EQ(recipient_message(k1, "alice", 20).size(), 20u);
  // The first bits are those of the HMAC: a 20-bit message is the 32-bit one's prefix.
  const Bits b32 = recipient_message(k1, "alice", 32), b20 = recipient_message(k1, "alice", 20);
  EXPECT_TRUE(std::equal(b20.begin(), b20.end(), b32.begin()));
  const auto m = parse_messages_csv(
      "path,message\n\"a, b/c.obj\",\"say \"\"hi\"\"\"\nd/e.glb,,r1\r\n./f.ply,hex:ff\n");
  ASSERT_EQ(m.size(), 3u);
  EXPECT_EQ(m.at("a, b/c.obj").message, "say \"hi\"");
  EXPECT_EQ(m.at("d/e.glb").recipient, "r1");
  EXPECT_EQ(m.at("f.ply").message, "hex:ff");
  EXPECT_THROW(parse_messages_csv("a.obj\n"), UsageError);
  EXPECT_THROW(parse_messages_csv("a.obj,x\na.obj,y\n"), UsageError);
  EXPECT_THROW(parse_shard("2/2"), UsageError);
  EXPECT_THROW(parse_shard("1"), UsageError);
  EXPECT_EQ(parse_shard("3/8").index, 3u);
}

namespace {

/// Runs the real binary with `args`; returns its pid.
pid_t spawn(const std::string& exe, const std::vector<std::string>& args, const std::string& log) {
  std::vector<std::string> all = {exe};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&fa, 2, (log + ".err").c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                   0644);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, exe.c_str(), &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  return rc == 0 ? pid : -1;
}

}  // namespace

TEST(BulkConcurrency, TwoEmbedProcessesIntoOneRegistryLoseNothing) {
  const std::string exe = std::string(CAGEMARK_BINARY_DIR) + "/tools/cagemark";
  ASSERT_TRUE(fs::exists(exe)) << "the cagemark binary " << exe << " is not built";
  const fs::path d =
      fs::temp_directory_path() / ("cagemark_bulk_concurrent_" + std::to_string(::getpid()));
  fs::remove_all(d);
  // Two trees of 6 assets each (the samples under other names, so every record differs).
  for (const char* t : {"a", "b"})
    for (int i = 0; i < 3; ++i) {
      fs::create_directories(d / t / ("set" + std::to_string(i)));
      fs::copy_file(kSamples + "/vase.obj", d / t / ("set" + std::to_string(i)) / "vase.obj");
      fs::copy_file(kSamples + "/blob.obj", d / t / ("set" + std::to_string(i)) / "blob.obj");
    }
  const std::string key = (d / "key").string();
  write_file_atomic(key, std::string(kKeyText) + "\n");
  ::chmod(key.c_str(), 0600);
  const std::string reg = (d / "reg.db").string();
  std::vector<pid_t> pids;
  for (const char* t : {"a", "b"})
    pids.push_back(spawn(
        exe,
        {"embed", (d / t).string(), (d / (std::string(t) + "-out")).string(), "--registry", reg,
         "--recipient", std::string("r-") + t, "--key-file", key, "--no-distortion", "-j", "2"},
        (d / (std::string(t) + ".log")).string()));
  for (pid_t pid : pids) {
    ASSERT_GT(pid, 0);
    int status = 0;
    ASSERT_EQ(waitpid(pid, &status, 0), pid);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0)
        << read_file((d / "a.log.err").string()) << read_file((d / "b.log.err").string());
  }
  Registry r(reg, false);
  const auto all = r.list();
  EXPECT_EQ(all.size(), 12u);
  std::set<std::string> assets;
  for (const RegistryEntry& e : all) {
    assets.insert(e.recipient + ":" + e.asset);
    EXPECT_NO_THROW(
        parse_record(r.record_text(e.id), Bytes(kKeyText, kKeyText + std::strlen(kKeyText))));
  }
  EXPECT_EQ(assets.size(), 12u);
  fs::remove_all(d);
}
