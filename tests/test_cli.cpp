// End-to-end tests of the `cagemark` command line, run in-process through run().
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli_run.h"
#include "core/file_io.h"

using namespace cagemark;
namespace fs = std::filesystem;

namespace {

using test::cli;
using test::Result;

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = fs::temp_directory_path() /
          ("cagemark_cli_" +
           std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    key = (dir / "key").string();
    write_file_atomic(key, "cli-test-key-0123456789abcdef\n");
    ::chmod(key.c_str(), 0600);
    other_key = (dir / "other.key").string();
    write_file_atomic(other_key, "another-key-for-the-tests-42\n");
    ::chmod(other_key.c_str(), 0600);
    vase = std::string(CAGEMARK_SOURCE_DIR) + "/samples/vase.obj";
    blob = std::string(CAGEMARK_SOURCE_DIR) + "/samples/blob.obj";
  }
  void TearDown() override { fs::remove_all(dir); }
  std::string p(const std::string& name) const { return (dir / name).string(); }

  fs::path dir;
  std::string key, other_key, vase, blob;
};

nlohmann::json json_of(const Result& r) { return nlohmann::json::parse(r.out); }

}  // namespace

TEST_F(Cli, EmbedVerifyAndAttacks) {
  Result e =
      cli({"embed", vase, p("m.obj"), "--message", "hex:c0ffee42", "--key-file", key, "--json"});
  ASSERT_EQ(e.code, 0) << e.err;
  auto ej = json_of(e);
  EXPECT_EQ(ej["record"], p("m.obj") + ".cagemark.json");
  ASSERT_TRUE(fs::exists(p("m.obj.cagemark.json")));
  // Paper Table 2 range at alpha = 0.005: L2 of a few 1e-3 of the bounding box.
  EXPECT_GT(ej["distortion"]["l2"].get<double>(), 2e-4);
  EXPECT_LT(ej["distortion"]["l2"].get<double>(), 8e-3);
  EXPECT_LE(ej["distortion"]["l1"].get<double>(), ej["distortion"]["l2"].get<double>());
  EXPECT_LE(ej["distortion"]["l2"].get<double>(), ej["distortion"]["linf"].get<double>());
  const std::string rec = p("m.obj.cagemark.json");

  Result v = cli({"verify", p("m.obj"), "--record", rec, "--key-file", key, "--json"});
  ASSERT_EQ(v.code, 0) << v.err << v.out;
  auto vj = json_of(v);
  EXPECT_TRUE(vj["detected"].get<bool>());
  EXPECT_EQ(vj["message"], "c0ffee42");
  EXPECT_EQ(vj["bits_matched"], 32);
  EXPECT_EQ(vj["bits_total"], 32);
  EXPECT_DOUBLE_EQ(vj["correlation"].get<double>(), 100.0);
  EXPECT_LT(vj["false_alarm_probability"].get<double>(), 1e-9);

  // The unmarked original: not detected, probability well above 1e-3.
  Result u = cli({"verify", vase, "--record", rec, "--key-file", key, "--json"});
  EXPECT_EQ(u.code, 1) << u.err;
  EXPECT_FALSE(json_of(u)["detected"].get<bool>());
  EXPECT_GT(json_of(u)["false_alarm_probability"].get<double>(), 1e-3);

  // Chained attacks: paper noise, non-uniform scaling, random similarity, relabelling.
  Result a = cli({"attack", p("m.obj"), p("a.obj"), "--noise", "0.02", "--scale", "0.3",
                  "--similarity", "--reorder", "--seed", "3"});
  ASSERT_EQ(a.code, 0) << a.err;
  Result va = cli({"verify", p("a.obj"), "--record", rec, "--key-file", key, "--json"});
  EXPECT_EQ(va.code, 0) << va.out;
  EXPECT_EQ(json_of(va)["correspondence"], "registration");
  EXPECT_GE(json_of(va)["bits_matched"].get<int>(), 31);

  // Quantisation to 6 bits and symmetric noise, written as PLY (format change).
  ASSERT_EQ(cli({"attack", p("m.obj"), p("q.ply"), "--quantize", "6", "--noise-sym", "0.01"}).code,
            0);
  Result vq = cli({"verify", p("q.ply"), "--record", rec, "--key-file", key, "--json"});
  EXPECT_EQ(vq.code, 0) << vq.out;

  // Another key, and a tampered record: both refused (exit 4), the first naming the key ids.
  Result wk = cli({"verify", p("m.obj"), "--record", rec, "--key-file", other_key, "--json"});
  EXPECT_EQ(wk.code, 4);
  EXPECT_NE(wk.err.find("not made with this key, or tampered"), std::string::npos) << wk.err;
  std::string text = read_file(rec);
  std::size_t pos = text.find("c0ffee42");
  ASSERT_NE(pos, std::string::npos);
  text.replace(pos, 8, "c0ffee43");
  write_file_atomic(p("tampered.json"), text);
  Result t = cli({"verify", p("m.obj"), "--record", p("tampered.json"), "--key-file", key});
  EXPECT_EQ(t.code, 4);
  EXPECT_NE(t.err.find("MAC does not match"), std::string::npos);

  // A record of another asset: no correspondence, not detected.
  ASSERT_EQ(cli({"embed", blob, p("b.obj"), "--message", "x", "--key-file", key}).code, 0);
  Result wr = cli(
      {"verify", p("m.obj"), "--record", p("b.obj.cagemark.json"), "--key-file", key, "--json"});
  EXPECT_EQ(wr.code, 1);
  EXPECT_FALSE(json_of(wr)["detected"].get<bool>());
  EXPECT_NE(json_of(wr)["cages"][0]["correspondence"], "identity");  // another topology
  EXPECT_GT(json_of(wr)["false_alarm_probability"].get<double>(), 1e-4);
}

TEST_F(Cli, EmbedIsDeterministicAndKeepsEverythingButPositions) {
  ASSERT_EQ(
      cli({"embed", vase, p("1.obj"), "-m", "abc", "--key-file", key, "--no-distortion"}).code, 0);
  ASSERT_EQ(
      cli({"embed", vase, p("2.obj"), "-m", "abc", "--key-file", key, "--no-distortion"}).code, 0);
  EXPECT_EQ(read_file(p("1.obj")), read_file(p("2.obj")));
  // Every non-vertex line is kept byte for byte.
  std::istringstream a(read_file(vase)), b(read_file(p("1.obj")));
  std::string la, lb;
  int changed = 0;
  while (std::getline(a, la) && std::getline(b, lb)) {
    if (la.rfind("v ", 0) == 0)
      changed += la != lb;
    else
      EXPECT_EQ(la, lb);
  }
  EXPECT_GT(changed, 200);
}

TEST_F(Cli, ErrorsHaveCodesAndMessages) {
  // Too small a cage for the payload.
  write_file_atomic(p("cube.obj"),
                    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
                    "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n");
  Result small =
      cli({"embed", p("cube.obj"), p("c2.obj"), "-m", "x", "--rate", "1/2", "--key-file", key});
  EXPECT_EQ(small.code, 5);
  EXPECT_NE(small.err.find("cage has 8 vertices; a 32-bit mark at rate 1/2 needs at least 69"),
            std::string::npos);
  EXPECT_FALSE(fs::exists(p("c2.obj")));
  // Output equal to input.
  EXPECT_EQ(cli({"embed", p("cube.obj"), p("cube.obj"), "-m", "x", "--key-file", key}).code, 2);
  // No key.
  ::unsetenv("CAGEMARK_KEY");
  Result nk = cli({"embed", vase, p("x.obj"), "-m", "x"});
  EXPECT_EQ(nk.code, 2);
  EXPECT_NE(nk.err.find("no key"), std::string::npos);
  // Key from the environment works.
  ::setenv("CAGEMARK_KEY", "environment-key-0123456789", 1);
  EXPECT_EQ(cli({"embed", vase, p("x.obj"), "-m", "x", "--no-distortion"}).code, 0);
  ::unsetenv("CAGEMARK_KEY");
  // Missing input, bad flag.
  EXPECT_EQ(cli({"embed", p("nope.obj"), p("y.obj"), "-m", "x", "--key-file", key}).code, 3);
  EXPECT_EQ(cli({"embed", vase, p("y.obj"), "-m", "x", "--rate", "1/5", "--key-file", key}).code,
            2);
  EXPECT_EQ(cli({"frobnicate"}).code, 2);
  // A loose key file is warned about.
  ::chmod(key.c_str(), 0644);
  Result loose = cli({"embed", vase, p("z.obj"), "-m", "x", "--key-file", key, "--no-distortion"});
  EXPECT_EQ(loose.code, 0);
  EXPECT_NE(loose.err.find("readable by group or others"), std::string::npos);
  EXPECT_EQ(loose.err.find("cli-test-key"), std::string::npos);  // never print the key
}

TEST_F(Cli, HelpAndInspect) {
  Result h = cli({"--help"});
  EXPECT_EQ(h.code, 0);
  EXPECT_NE(h.out.find("verify"), std::string::npos);
  Result he = cli({"embed", "--help"});
  EXPECT_EQ(he.code, 0);
  EXPECT_NE(he.out.find("--strength"), std::string::npos);
  Result i = cli({"inspect", vase, "--json"});
  ASSERT_EQ(i.code, 0) << i.err;
  auto ij = json_of(i);
  EXPECT_EQ(ij["cages"][0]["vertices"], 289);
  EXPECT_EQ(ij["cages"][0]["creases"], 48);
  EXPECT_EQ(ij["cages"][0]["face_types"]["triangles"], 24);
  EXPECT_EQ(ij["cages"][0]["capacity"]["vertices_needed_32_bits_rate_1_2"], 69);
}

// An all-triangle cage with no scheme in its file (OFF) is marked as a Loop cage, and
// `subdivide` and `attack --subdivide` refine it as Loop too: one level of an octahedron (6
// vertices, 12 edges, 8 faces) is 6 + 12 = 18 vertices by Loop, 26 by Catmull-Clark. An OBJ
// named by OpenSubdiv's convention keeps its scheme when marked under another name.
TEST_F(Cli, SubdivisionUsesTheSchemeEmbedRecorded) {
  write_file_atomic(p("octa.off"),
                    "OFF\n6 8 0\n1 0 0\n-1 0 0\n0 1 0\n0 -1 0\n0 0 1\n0 0 -1\n"
                    "3 0 2 4\n3 2 1 4\n3 1 3 4\n3 3 0 4\n3 2 0 5\n3 1 2 5\n3 3 1 5\n3 0 3 5\n");
  Result s = cli({"subdivide", p("octa.off"), p("octa1.obj"), "--levels", "1", "--json"});
  ASSERT_EQ(s.code, 0) << s.err;
  EXPECT_EQ(json_of(s)["meshes"][0]["vertices"], 18);
  EXPECT_EQ(json_of(s)["meshes"][0]["scheme"], "loop");
  Result a = cli({"attack", p("octa.off"), p("octa1a.obj"), "--subdivide", "1", "--json"});
  ASSERT_EQ(a.code, 0) << a.err;
  Result i = cli({"inspect", p("octa1a.obj"), "--json"});
  ASSERT_EQ(i.code, 0) << i.err;
  EXPECT_EQ(json_of(i)["cages"][0]["vertices"], 18);
  // OpenSubdiv's name convention: loop_octa.obj (the refinement above, 18 vertices, no scheme
  // comment) is a Loop cage by its name; marked as m.obj it stays one.
  fs::copy_file(p("octa1.obj"), p("loop_octa.obj"));
  Result e = cli({"embed", p("loop_octa.obj"), p("m.obj"), "--message", "hex:5", "--bits", "4",
                  "--key-file", key});
  ASSERT_EQ(e.code, 0) << e.err << e.out;
  Result im = cli({"inspect", p("m.obj"), "--json"});
  ASSERT_EQ(im.code, 0) << im.err;
  EXPECT_EQ(json_of(im)["cages"][0]["scheme"], "loop");
  EXPECT_EQ(json_of(im)["cages"][0]["scheme_given"], true);
}
