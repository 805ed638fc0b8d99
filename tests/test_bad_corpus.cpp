// The bad-input corpus (tests/corpus/bad/, made by make_bad_corpus.py): every file must give
// the exit code and message of expected.json, through the CLI in-process, with nothing written
// — no output, no record, no staging leftovers, nothing new next to the input. Assets are
// also read as a suspect (`verify`) and by `inspect`, which must refuse them the same way.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>  // getpid: a temporary folder per test process (ctest -j runs tests at once)

#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "cli_run.h"
#include "core/file_io.h"

using namespace cagemark;
namespace fs = std::filesystem;

namespace {

const fs::path kBad = fs::path(CAGEMARK_SOURCE_DIR) / "tests" / "corpus" / "bad";
const char* kKey = "bad-corpus-test-key-0123456789";  // as in make_bad_corpus.py

using test::cli;
using test::Result;

/// Name, size and modification time of every entry of a folder (to see that nothing changed).
std::map<std::string, std::string> listing(const fs::path& dir) {
  std::map<std::string, std::string> m;
  for (const auto& e : fs::directory_iterator(dir)) {
    std::error_code ec;
    const auto size = e.is_regular_file() ? e.file_size() : 0;
    m[e.path().filename().string()] =
        std::to_string(size) + "@" +
        std::to_string(fs::last_write_time(e.path(), ec).time_since_epoch().count());
  }
  return m;
}

class BadCorpus : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    work = fs::temp_directory_path() / ("cagemark_bad_corpus_" + std::to_string(::getpid()));
    fs::remove_all(work);
    fs::create_directories(work / "out");
    key = (work / "key").string();
    write_file_atomic(key, std::string(kKey) + "\n");
    ::chmod(key.c_str(), 0600);
    // A good record, to read the bad assets as suspects against.
    const std::string blob = std::string(CAGEMARK_SOURCE_DIR) + "/samples/blob.obj";
    Result e = cli({"embed", blob, (work / "good.obj").string(), "-m", "hex:c0ffee42", "--key-file",
                    key, "--no-distortion"});
    ASSERT_EQ(e.code, 0) << e.err;
    good_record = (work / "good.obj.cagemark.json").string();
  }
  static void TearDownTestSuite() { fs::remove_all(work); }

  static fs::path work;
  static std::string key, good_record;
};
fs::path BadCorpus::work;
std::string BadCorpus::key, BadCorpus::good_record;

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

}  // namespace

TEST_F(BadCorpus, EveryFileIsInTheManifestAndBack) {
  const nlohmann::json m = nlohmann::json::parse(read_file((kBad / "expected.json").string()));
  std::set<std::string> files;
  for (const auto& e : fs::directory_iterator(kBad)) {
    const std::string name = e.path().filename().string();
    if (name == "expected.json" || name == "make_bad_corpus.py") continue;
    files.insert(name);
    EXPECT_TRUE(m.contains(name)) << name << " has no entry in expected.json";
  }
  for (const auto& [name, _] : m.items()) EXPECT_TRUE(files.count(name)) << name << " is missing";
  EXPECT_GE(files.size(), 50u);
}

TEST_F(BadCorpus, EachFileGivesItsDocumentedErrorAndWritesNothing) {
  const nlohmann::json m = nlohmann::json::parse(read_file((kBad / "expected.json").string()));
  const auto corpus_before = listing(kBad);
  const fs::path out_dir = work / "out";
  for (const auto& [name, want] : m.items()) {
    SCOPED_TRACE(name);
    const std::string file = (kBad / name).string();
    const std::string command = want.value("command", "embed");
    if (command == "none") {
      // Not an input of its own: a file another entry names (the symbolic link to
      // /etc/passwd that gltf_uri_symlink.gltf points its buffer at).
      EXPECT_TRUE(fs::is_symlink(kBad / name)) << name << " should be a symbolic link";
      continue;
    }
    const int code = want.at("exit").get<int>();
    const std::string message = want.at("message").get<std::string>();
    std::vector<std::string> extra;
    if (want.contains("args")) extra = want["args"].get<std::vector<std::string>>();

    Result r;
    if (command == "verify") {
      // A bad record against a good suspect.
      std::vector<std::string> a = {
          "verify", (work / "good.obj").string(), "--record", file, "--key-file", key, "--json"};
      a.insert(a.end(), extra.begin(), extra.end());
      r = cli(a);
      EXPECT_EQ(r.code, code) << r.err << r.out;
      // "Not detected" carries its reason in the report; errors in the message.
      const std::string text =
          r.code == 1 ? nlohmann::json::parse(r.out).value("reason", "") : r.err;
      EXPECT_TRUE(contains(text, message)) << "wanted '" << message << "' in: " << text;
    } else {
      const std::string out = (out_dir / ("marked" + fs::path(name).extension().string())).string();
      std::vector<std::string> a = {"embed", file, out, "-m", "hex:c0ffee42", "--key-file", key};
      a.insert(a.end(), extra.begin(), extra.end());
      r = cli(a);
      EXPECT_EQ(r.code, code) << r.err;
      EXPECT_TRUE(contains(r.err, message)) << "wanted '" << message << "' in: " << r.err;
      EXPECT_TRUE(fs::is_empty(out_dir)) << "embed wrote something for " << name;
      if (code == 3 && extra.empty()) {
        // The same file found in the wild: as a suspect and for inspection, the same refusal —
        // except a cage refused for its topology alone ("suspect": "read"), which verify reads
        // as a welded mesh (formats/suspect_read.h: Draco decoders write bow-ties) and judges.
        Result v = cli({"verify", file, "--record", good_record, "--key-file", key});
        if (want.value("suspect", "") == "read") {
          EXPECT_EQ(v.code, 1) << "verify of a readable suspect: " << v.err << v.out;
        } else {
          EXPECT_EQ(v.code, 3) << "verify: " << v.err;
          EXPECT_TRUE(contains(v.err, message)) << "verify: " << v.err;
        }
        EXPECT_FALSE(contains(v.err, "internal error")) << v.err;
        Result i = cli({"inspect", file});
        EXPECT_EQ(i.code, 3) << "inspect: " << i.err;
      }
    }
    // Messages never leak internal exception types.
    EXPECT_FALSE(contains(r.err, "internal error")) << r.err;
    for (const auto& e : fs::directory_iterator(out_dir)) fs::remove_all(e.path());
  }
  EXPECT_EQ(listing(kBad), corpus_before) << "a file next to the bad inputs was created or changed";
  // Only the key and the good asset and record are in the work folder.
  std::set<std::string> left;
  for (const auto& e : fs::directory_iterator(work)) left.insert(e.path().filename().string());
  EXPECT_EQ(left, (std::set<std::string>{"good.obj", "good.obj.cagemark.json", "key", "out"}));
}
