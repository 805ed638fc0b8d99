// The HTML report of bulk verify: per-suspect verdicts, a distance heat map per detected
// suspect (SVG side files) and a glTF copy coloured by distance (COLOR_0); the page is checked
// structurally, then opened in headless Chromium with no network (skipped when Chromium is not
// installed: it is optional, scripts/install-deps.sh does not require it).
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>  // getpid: a temporary folder per test process (ctest -j runs tests at once)

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli_run.h"
#include "core/file_io.h"
#include "formats/asset.h"
#include "test_env.h"

using namespace cagemark;
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

using test::cli;
using test::Result;

const std::string kSamples = std::string(CAGEMARK_SOURCE_DIR) + "/samples";

/// Two marked samples in a registry; suspects: a moved vase, a Draco'd blob, a noised PLY copy
/// of the vase, the unmarked blob and one unreadable file.
class Report : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir = fs::temp_directory_path() / ("cagemark_report_suite_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir / "in");
    fs::create_directories(dir / "sus");
    key = p("key");
    write_file_atomic(key, "report-test-key-0123456789abcdef\n");
    ::chmod(key.c_str(), 0600);
    fs::copy_file(kSamples + "/vase.obj", p("in/vase.obj"));
    fs::copy_file(kSamples + "/blob.obj", p("in/blob.obj"));
    embed = cli({"embed", p("in"), p("out"), "--registry", p("reg.db"), "--recipient", "studio-a",
                 "--key-file", key, "--no-distortion"});
    attacks.push_back(
        cli({"attack", p("out/vase.obj"), p("sus/vase_moved.obj"), "--reorder", "--similarity"})
            .code);
    attacks.push_back(
        cli({"attack", p("out/blob.obj"), p("sus/blob_draco.obj"), "--draco", "14"}).code);
    attacks.push_back(
        cli({"attack", p("out/vase.obj"), p("sus/vase_noisy.ply"), "--noise-sym", "0.001"}).code);
    fs::copy_file(kSamples + "/blob.obj", p("sus/blob_original.obj"));
    write_file_atomic(p("sus/broken.off"), "OFF\n3 1 0\n0 0 0\n");
  }
  static void TearDownTestSuite() { fs::remove_all(dir); }
  static std::string p(const std::string& rel) { return (dir / rel).string(); }
  void SetUp() override {
    ASSERT_EQ(embed.code, 0) << embed.err;
    for (int c : attacks) ASSERT_EQ(c, 0);
  }

  static fs::path dir;
  static std::string key;
  static Result embed;
  static std::vector<int> attacks;
};

fs::path Report::dir;
std::string Report::key;
Result Report::embed;
std::vector<int> Report::attacks;

}  // namespace

namespace {

std::uint32_t u32(const std::string& b, std::size_t at) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i)
    v = (v << 8) | static_cast<unsigned char>(b.at(at + static_cast<std::size_t>(i)));
  return v;
}

/// Chromium as Debian installs it, or "" (the browser test is optional: install-deps does not
/// require it).
std::string chromium() {
  for (const char* c : {"/usr/bin/chromium", "/usr/bin/chromium-browser"})
    if (fs::exists(c)) return c;
  return "";
}

}  // namespace

TEST_F(Report, ReportHasPicturesAndColouredGltfCopies) {
  const Result r = cli({"verify", p("sus"), "--registry", p("reg.db"), "--key-file", key,
                        "--report", p("rep/report.html"), "--json"});
  ASSERT_EQ(r.code, 3) << r.err;
  const json doc = json::parse(r.out);
  const std::string html = read_file(p("rep/report.html"));
  std::size_t detected = 0;
  for (const json& l : doc["suspects"]) {
    EXPECT_NE(html.find(fs::path(l["suspect"].get<std::string>()).filename().string()),
              std::string::npos);
    if (!l["detected"].get<bool>()) continue;
    ++detected;
    ASSERT_TRUE(l.contains("evidence")) << l.dump();
    const std::string svg = read_file(p("rep/" + l["evidence"]["svg"].get<std::string>()));
    EXPECT_EQ(svg.rfind("<svg ", 0), 0u);
    EXPECT_GT(std::count(svg.begin(), svg.end(), 'M'), 100);  // one path per triangle
    EXPECT_NE(html.find("src=\"" + l["evidence"]["svg"].get<std::string>() + "\""),
              std::string::npos);
    // The mark displaces the surface by about alpha = 0.005 of the box: the distances say so.
    EXPECT_GT(l["evidence"]["max_distance"].get<double>(), 1e-4);
    EXPECT_LT(l["evidence"]["max_distance"].get<double>(), 0.1);
    // GLB: header, JSON chunk, BIN chunk; COLOR_0 has one colour per position.
    const std::string glb = read_file(p("rep/" + l["evidence"]["glb"].get<std::string>()));
    ASSERT_GE(glb.size(), 28u);
    EXPECT_EQ(u32(glb, 0), 0x46546C67u);
    EXPECT_EQ(u32(glb, 4), 2u);
    EXPECT_EQ(u32(glb, 8), glb.size());
    const std::uint32_t jlen = u32(glb, 12);
    EXPECT_EQ(u32(glb, 16), 0x4E4F534Au);
    EXPECT_EQ(jlen % 4, 0u);
    const json g = json::parse(glb.substr(20, jlen));
    EXPECT_EQ(u32(glb, 20 + jlen + 4), 0x004E4942u);
    EXPECT_EQ(u32(glb, 20 + jlen), g["buffers"][0]["byteLength"].get<std::uint32_t>());
    const json& attr = g["meshes"][0]["primitives"][0]["attributes"];
    const json& acc = g["accessors"];
    EXPECT_EQ(acc[attr["COLOR_0"].get<int>()]["count"], acc[attr["POSITION"].get<int>()]["count"]);
    EXPECT_EQ(acc[attr["COLOR_0"].get<int>()]["type"], "VEC3");
    EXPECT_TRUE(acc[attr["POSITION"].get<int>()].contains("min"));
    // Our own glTF reader takes it back (positions only).
    write_file_atomic(p("rep/copy.glb"), glb);
    std::unique_ptr<Asset> back;
    EXPECT_NO_THROW(back = read_asset(p("rep/copy.glb")));
    if (back) {
      EXPECT_EQ(back->meshes.size(), 1u);
    }
  }
  EXPECT_EQ(detected, doc["summary"]["detected"].get<std::size_t>());
  EXPECT_EQ(detected, 3u);
  // Static and offline: no network address anywhere in the page.
  EXPECT_EQ(html.find("http://"), std::string::npos);
  EXPECT_EQ(html.find("https://"), std::string::npos);
  EXPECT_NE(html.find("Content-Security-Policy"), std::string::npos);
}

TEST_F(Report, ReportShowsItsPicturesInHeadlessChromium) {
  const std::string browser = chromium();
  CAGEMARK_NEEDS_TOOL(!browser.empty(), "chromium");
  const Result r = cli({"verify", p("sus"), "--registry", p("reg.db"), "--key-file", key,
                        "--report", p("web/report.html")});
  ASSERT_EQ(r.code, 3) << r.err;
  std::size_t detected = 0;
  for (const auto& e : fs::directory_iterator(p("web/report_files")))
    detected += e.path().extension() == ".svg";
  ASSERT_EQ(detected, 3u);
  // Flags from the machine notes: headless, no sandbox (root), nothing in the background that
  // would reach for the network; a fresh profile.
  const std::string cmd =
      "timeout 90 " + browser +
      " --headless --no-sandbox --disable-gpu --disable-quic --no-first-run"
      " --disable-background-networking --disable-component-update --disable-sync"
      " --user-data-dir=" +
      p("chromium-profile") + " --virtual-time-budget=3000 --dump-dom file://" +
      p("web/report.html") + " 2>/dev/null";
  FILE* f = ::popen(cmd.c_str(), "r");
  ASSERT_NE(f, nullptr);
  std::string dom;
  char buf[4096];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, f)) > 0;) dom.append(buf, n);
  ::pclose(f);
  ASSERT_FALSE(dom.empty()) << "chromium printed nothing";
  // The page's load handler counts decoded pictures: every heat map must have decoded.
  const std::string want =
      "data-images=\"" + std::to_string(detected) + "/" + std::to_string(detected) + "\"";
  EXPECT_NE(dom.find(want), std::string::npos) << dom.substr(0, 300);
}
