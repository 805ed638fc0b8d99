// What cagemark writes as USD, read by tools it did not write: TinyUSDZ (npm tinyusdz, in
// headless Chromium, scripts/usd_independent.sh) opens every marked crate layer and USDZ
// package and sees the marked points; its USDA rendering of a marked crate reads back (our USDA
// reader) to the same points and verifies; a marked piece packaged into a USDZ by Python's
// zipfile, and one exported to OBJ and tessellated into a GLB by an independent Catmull-Clark
// subdivider (tests/independent_subdiv.py), verify against the USD record.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <set>
#include <tuple>

#include "cli_run.h"
#include "core/file_io.h"
#include "formats/asset.h"
#include "formats/usd/crate.h"
#include "formats/usd/usda.h"
#include "formats/usd/usdz.h"
#include "test_env.h"

using namespace cagemark;
namespace fs = std::filesystem;

namespace {

const std::string kSource = CAGEMARK_SOURCE_DIR;
const char* kRook = "usd/openchessset/assets/Rook/";
const char* kBishop = "usd/openchessset/assets/Bishop/";
const char* kPawn = "usd/openchessset/assets/Pawn/";

struct Work {
  fs::path dir;
  std::string key;
  Work() {
    dir = fs::temp_directory_path() / ("cagemark_test_usd_indep_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    key = (dir / "key").string();
    write_file_atomic(key, "usd-independent-test-key-0123456789\n");
  }
  ~Work() { fs::remove_all(dir); }
  std::string p(const std::string& rel) const { return (dir / rel).string(); }
};

int shell(const std::string& cmd) {
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : 128;
}

bool have(const char* tool) {
  return shell(std::string("command -v ") + tool + " >/dev/null 2>&1") == 0;
}

using Triple = std::tuple<float, float, float>;

std::set<Triple> triples(const Positions& p) {
  std::set<Triple> s;
  for (Eigen::Index i = 0; i < p.rows(); ++i)
    s.insert(
        {static_cast<float>(p(i, 0)), static_cast<float>(p(i, 1)), static_cast<float>(p(i, 2))});
  return s;
}

std::set<Triple> triples(const nlohmann::json& flat) {
  std::set<Triple> s;
  for (std::size_t i = 0; i + 2 < flat.size(); i += 3)
    s.insert({flat[i].get<float>(), flat[i + 1].get<float>(), flat[i + 2].get<float>()});
  return s;
}

/// The embed of `in` as `out` (32 bits) with the test key; fails the test on a non-zero exit.
void embed(const Work& w, const std::string& in, const std::string& out) {
  const auto r =
      test::cli({"embed", in, out, "-m", "hex:c0ffee42", "--key-file", w.key, "--no-distortion"});
  ASSERT_EQ(r.code, 0) << r.err;
}

/// `cagemark verify --json`: the best cage's matched bits (-1 when not detected or unreadable).
int verified_bits(const Work& w, const std::string& suspect, const std::string& record) {
  const auto r = test::cli({"verify", suspect, "-r", record, "--key-file", w.key, "--json"});
  if (r.code != 0) {
    ADD_FAILURE() << suspect << ": exit " << r.code << "\n" << r.out << r.err;
    return -1;
  }
  const nlohmann::json j = nlohmann::json::parse(r.out);
  const nlohmann::json& v = j.is_array() ? j.at(0) : j;
  return v.at("bits_matched").get<int>();
}

/// A USDZ holding the Rook's crate layer then a texture (RoughnessTest's), written by us.
std::string rook_package() {
  ZipArchive z = read_zip(read_file(test::data_path("usd/usdz/RoughnessTest.usdz")), "base");
  std::vector<std::string> contents;
  for (const ZipMember& m : z.members) contents.push_back(z.data(m));
  contents[0] = read_file(test::data_path(std::string(kRook) + "Rook_geom.usd"));
  return write_zip(z, contents);  // member 0 keeps the name RoughnessTest.usdc
}

}  // namespace

TEST(UsdIndependent, TinyUsdzSeesTheMarkedPointsAndItsUsdaVerifies) {
  CAGEMARK_REQUIRE_DATA(std::string(kRook) + "Rook.usd");
  CAGEMARK_NEEDS_TOOL(have("node") && have("npm") && have("chromium"), "node, npm and chromium");
  Work w;
  fs::create_directories(w.p("stack"));
  fs::create_directories(w.p("pkg"));
  embed(w, test::data_path(std::string(kRook) + "Rook.usd"), w.p("stack/Rook.usd"));
  write_file_atomic(w.p("pkg/rook.usdz"), rook_package());
  embed(w, w.p("pkg/rook.usdz"), w.p("pkg/marked.usdz"));
  const std::string original = test::data_path(std::string(kRook) + "Rook_geom.usd");
  const std::vector<std::string> files = {w.p("stack/Rook_geom.usd"), w.p("pkg/marked.usdz"),
                                          original};

  std::string cmd = kSource + "/scripts/usd_independent.sh " + w.p("tinyusdz-work");
  for (const std::string& f : files) cmd += " " + f;
  const int rc = shell(cmd + " > " + w.p("tinyusdz.json") + " 2> " + w.p("tinyusdz.err"));
  if (rc == 77) CAGEMARK_NEEDS_TOOL(false, "node, npm and chromium");
  ASSERT_EQ(rc, 0) << read_file(w.p("tinyusdz.err"));
  const nlohmann::json seen = nlohmann::json::parse(read_file(w.p("tinyusdz.json")));
  ASSERT_EQ(seen.size(), files.size());

  // Each marked file: TinyUSDZ opens it, finds the mesh at the same prim path, and its points
  // (its render mesh repeats points along UV seams) are exactly the marked float values.
  const auto marked = read_asset(w.p("stack/Rook_geom.usd"));
  ASSERT_EQ(marked->meshes.size(), 1u);
  const std::set<Triple> ours = triples(marked->meshes[0].cage.positions);
  for (std::size_t f = 0; f < 2; ++f) {
    const nlohmann::json& r = seen[f];
    ASSERT_TRUE(r["ok"].get<bool>()) << files[f] << ": " << r["error"];
    const auto it =
        std::find_if(r["meshes"].begin(), r["meshes"].end(),
                     [](const nlohmann::json& m) { return m["path"] == "/Rook/Geom/Render"; });
    ASSERT_NE(it, r["meshes"].end()) << files[f];
    EXPECT_EQ(triples((*it)["points"]), ours) << files[f];
  }
  // The same mark in the package (same key, message and cage: the same marked floats).
  EXPECT_EQ(triples(read_asset(w.p("pkg/marked.usdz"))->meshes[0].cage.positions), ours);
  // The unmarked original is seen with other points: the comparison can fail.
  ASSERT_TRUE(seen[2]["ok"].get<bool>());
  EXPECT_NE(triples(seen[2]["meshes"][0]["points"]), ours);

  // TinyUSDZ's USDA rendering of the marked crate: our USDA reader gets the same points, and
  // the mark verifies from it with the stack's record.
  const std::string usda = seen[0]["usda"].get<std::string>();
  ASSERT_FALSE(usda.empty());
  write_file_atomic(w.p("tinyusdz_rook.usda"), usda);
  const UsdaDocument d = parse_usda(usda, "tinyusdz_rook.usda");
  ASSERT_EQ(d.meshes.size(), 1u);
  ASSERT_TRUE(d.meshes[0].has_cage) << d.meshes[0].unmarkable;
  EXPECT_EQ(d.meshes[0].cage.positions, marked->meshes[0].cage.positions);
  EXPECT_EQ(d.meshes[0].cage.topology, marked->meshes[0].cage.topology);  // leftHanded read alike
  EXPECT_EQ(verified_bits(w, w.p("tinyusdz_rook.usda"), w.p("stack/Rook.usd.cagemark.json")), 32);
  EXPECT_EQ(verified_bits(w, w.p("pkg/marked.usdz"), w.p("pkg/marked.usdz.cagemark.json")), 32);
}

TEST(UsdIndependent, RepackagedAndTessellatedCopiesVerifyAgainstTheUsdRecord) {
  CAGEMARK_REQUIRE_DATA(std::string(kRook) + "Rook.usd");
  CAGEMARK_NEEDS_TOOL(have("python3"), "python3");
  Work w;
  fs::create_directories(w.p("stack"));
  embed(w, test::data_path(std::string(kRook) + "Rook.usd"), w.p("stack/Rook.usd"));
  const std::string record = w.p("stack/Rook.usd.cagemark.json");
  EXPECT_EQ(verified_bits(w, w.p("stack/Rook.usd"), record), 32);
  EXPECT_EQ(verified_bits(w, w.p("stack/Rook_geom.usd"), record), 32);
  // Python's zipfile (stored, no 64-byte alignment) packages the marked crate layer.
  ASSERT_EQ(shell("cd " + w.p("stack") +
                  " && python3 -c \"import zipfile; z = zipfile.ZipFile('../py.usdz', 'w', "
                  "zipfile.ZIP_STORED); z.write('Rook_geom.usd', 'Rook.usdc'); z.close()\""),
            0);
  EXPECT_EQ(verified_bits(w, w.p("py.usdz"), record), 32);
  // Exported to OBJ, then triangulated (shorter diagonals), renumbered and written as a GLB by
  // the independent subdivider (a copy it also subdivides once is not detected: see
  // docs/formats.md, USD).
  const auto c = test::cli({"convert", w.p("stack/Rook_geom.usd"), w.p("rook.obj")});
  ASSERT_EQ(c.code, 0) << c.err;
  ASSERT_EQ(shell("python3 " + kSource + "/tests/independent_subdiv.py " + w.p("rook.obj") + " " +
                  w.p("rook_tri.glb") + " --levels 0 --triangulate --shuffle 7 > /dev/null"),
            0);
  EXPECT_EQ(verified_bits(w, w.p("rook.obj"), record), 32);
  EXPECT_EQ(verified_bits(w, w.p("rook_tri.glb"), record), 32);
}

// The Bishop's render mesh is non-manifold (80 edges on more than two faces): it is marked on
// its manifold split and verifies through every route the Rook does.
TEST(UsdIndependent, NonManifoldBishopVerifiesAsWrittenRepackagedAndExported) {
  CAGEMARK_REQUIRE_DATA(std::string(kBishop) + "Bishop.usd");
  CAGEMARK_NEEDS_TOOL(have("python3"), "python3");
  Work w;
  fs::create_directories(w.p("stack"));
  const auto e = test::cli({"embed", test::data_path(std::string(kBishop) + "Bishop.usd"),
                            w.p("stack/Bishop.usd"), "-m", "hex:c0ffee42", "--key-file", w.key,
                            "--no-distortion", "--json"});
  ASSERT_EQ(e.code, 0) << e.err;
  const nlohmann::json split = nlohmann::json::parse(e.out)["cages"][0]["non_manifold"];
  EXPECT_EQ(split["non_manifold_edges"], 80);
  EXPECT_EQ(split["split_vertices"], 80);
  EXPECT_EQ(split["bow_tie_vertices"], 0);
  EXPECT_EQ(split["added_vertices"], 240);
  // Only the points bytes of the geometry layer changed; the other layers are copies.
  for (const char* name : {"Bishop.usd", "Bishop_payload.usd", "Bishop_look.usd"})
    EXPECT_EQ(read_file(w.p(std::string("stack/") + name)),
              read_file(test::data_path(std::string(kBishop) + name)))
        << name;
  const std::string src = read_file(test::data_path(std::string(kBishop) + "Bishop_geom.usd"));
  const std::string out = read_file(w.p("stack/Bishop_geom.usd"));
  ASSERT_EQ(out.size(), src.size());
  const CrateDocument d = parse_crate(src, "Bishop_geom.usd");
  ASSERT_EQ(d.meshes.size(), 1u);
  const CratePointArray& pts = d.meshes[0].points.at(0);
  std::size_t changed = 0;
  for (std::size_t i = 0; i < src.size(); ++i)
    if (src[i] != out[i]) {
      ++changed;
      ASSERT_GE(i, pts.offset);
      ASSERT_LT(i, pts.offset + pts.values.size() * 4);
    }
  EXPECT_GT(changed, 37464u);  // nearly every point moved
  // As written, its layer alone, packaged by Python's zipfile, as USDA, as OBJ, and triangulated
  // and renumbered into a GLB by the independent tool.
  const std::string record = w.p("stack/Bishop.usd.cagemark.json");
  ASSERT_EQ(shell("cd " + w.p("stack") +
                  " && python3 -c \"import zipfile; z = zipfile.ZipFile('../py.usdz', 'w', "
                  "zipfile.ZIP_STORED); z.write('Bishop_geom.usd', 'Bishop.usdc'); z.close()\""),
            0);
  for (const char* ext : {"usda", "obj"}) {
    const auto c =
        test::cli({"convert", w.p("stack/Bishop_geom.usd"), w.p(std::string("b.") + ext)});
    ASSERT_EQ(c.code, 0) << c.err;
  }
  ASSERT_EQ(shell("python3 " + kSource + "/tests/independent_subdiv.py " + w.p("b.obj") + " " +
                  w.p("b_tri.glb") + " --levels 0 --triangulate --shuffle 7 > /dev/null"),
            0);
  for (const char* suspect :
       {"stack/Bishop.usd", "stack/Bishop_geom.usd", "py.usdz", "b.usda", "b.obj", "b_tri.glb"})
    EXPECT_EQ(verified_bits(w, w.p(suspect), record), 32) << suspect;
  // The unmarked piece is not detected.
  const auto v = test::cli({"verify", test::data_path(std::string(kBishop) + "Bishop_geom.usd"),
                            "-r", record, "--key-file", w.key, "--json"});
  EXPECT_EQ(v.code, 1) << v.out << v.err;
  EXPECT_EQ(nlohmann::json::parse(v.out)["detected"], false);
}

// The whole pipeline on a two-mesh stack whose body is non-manifold: both meshes marked in
// the one geometry layer, only their points bytes changed, the stack, the layer alone and the
// layer in a USDZ verified 32/32 per cage (a 21k-vertex body: minutes under the sanitizers, so
// here with the full tests, not in test_usd_crate).
TEST(UsdIndependent, PawnStackEmbedsVerifiesAndChangesOnlyItsGeometryLayer) {
  CAGEMARK_REQUIRE_DATA(std::string(kPawn) + "Pawn.usd");
  Work w;
  const fs::path dir = w.dir / "pawn";
  fs::create_directories(dir);
  const std::string& key = w.key;
  const auto e =
      test::cli({"embed", test::data_path(std::string(kPawn) + "Pawn.usd"),
                 (dir / "Pawn.usd").string(), "-m", "hex:c0ffee42", "--key-file", key, "--json"});
  ASSERT_EQ(e.code, 0) << e.err;
  const nlohmann::json report = nlohmann::json::parse(e.out);
  ASSERT_EQ(report["files"].size(), 4u);
  const nlohmann::json rec =
      nlohmann::json::parse(read_file((dir / "Pawn.usd.cagemark.json").string()));
  ASSERT_EQ(rec["cages"].size(), 2u);  // the non-manifold body too, on its manifold split
  EXPECT_EQ(rec["cages"][0]["where"],
            (nlohmann::json{{"layer", "Pawn_geom.usd"}, {"prim_path", "/Pawn/Geom_Body/Render"}}));
  EXPECT_EQ(rec["cages"][1]["where"],
            (nlohmann::json{{"layer", "Pawn_geom.usd"}, {"prim_path", "/Pawn/Geom_Top/Render"}}));
  const nlohmann::json& split = report["cages"][0]["non_manifold"];
  EXPECT_GT(split["non_manifold_edges"].get<int>(), 0);
  EXPECT_EQ(split["marked_vertices"].get<std::size_t>(),
            21354 + split["added_vertices"].get<std::size_t>());
  EXPECT_FALSE(report["cages"][1].contains("non_manifold"));
  for (const char* name : {"Pawn.usd", "Pawn_payload.usd", "Pawn_look.usd"})
    EXPECT_EQ(read_file((dir / name).string()),
              read_file(test::data_path(std::string(kPawn) + name)))
        << name;
  const std::string src = read_file(test::data_path(std::string(kPawn) + "Pawn_geom.usd"));
  const std::string out = read_file((dir / "Pawn_geom.usd").string());
  ASSERT_EQ(out.size(), src.size());
  const CrateDocument d = parse_crate(src, "Pawn_geom.usd");
  ASSERT_EQ(d.meshes[0].path, "/Pawn/Geom_Body/Render");
  ASSERT_EQ(d.meshes[1].path, "/Pawn/Geom_Top/Render");
  // Every changed byte lies in one of the two points arrays, and both arrays changed.
  std::size_t in_body = 0, in_top = 0;
  for (std::size_t off = 0; off < src.size(); ++off) {
    if (src[off] == out[off]) continue;
    const CratePointArray& body = d.meshes[0].points[0];
    const CratePointArray& top = d.meshes[1].points[0];
    const bool b = off >= body.offset && off < body.offset + body.values.size() * 4;
    const bool t = off >= top.offset && off < top.offset + top.values.size() * 4;
    ASSERT_TRUE(b || t) << "byte " << off << " changed outside the points";
    in_body += b;
    in_top += t;
  }
  EXPECT_GT(in_body, 21354u);
  EXPECT_GT(in_top, 1106u);
  // The stack, its crate layer alone, and the layer inside a USDZ all verify.
  write_file_atomic((dir / "pawn.usdz").string(), [&] {
    ZipArchive z = read_zip(read_file(test::data_path("usd/usdz/BoxAnimated.usdz")), "b");
    return write_zip(z, {out});
  }());
  for (const char* suspect : {"Pawn.usd", "Pawn_geom.usd", "pawn.usdz"}) {
    const auto v =
        test::cli({"verify", (dir / suspect).string(), "-r",
                   (dir / "Pawn.usd.cagemark.json").string(), "--key-file", key, "--json"});
    ASSERT_EQ(v.code, 0) << suspect << ": " << v.out << v.err;
    const nlohmann::json j = nlohmann::json::parse(v.out);
    const nlohmann::json& cages = (j.is_array() ? j[0] : j)["cages"];
    ASSERT_EQ(cages.size(), 2u) << suspect;
    for (const auto& c : cages)
      EXPECT_EQ(c["bits_matched"], 32) << suspect << " " << c["cage_name"];
  }
  const auto i = test::cli({"inspect", (dir / "Pawn.usd").string(), "--json"});
  ASSERT_EQ(i.code, 0) << i.err;
  const nlohmann::json cages = nlohmann::json::parse(i.out)["cages"];
  ASSERT_EQ(cages.size(), 2u);
  EXPECT_GT(cages[0]["non_manifold"]["non_manifold_edges"].get<int>(), 0) << cages[0];
  EXPECT_FALSE(cages[1].contains("non_manifold"));
}
