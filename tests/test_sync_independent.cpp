// Synchronisation against subdivision implementations we did not write: a cage is marked with
// `cagemark embed`, subdivided by OpenMesh's own uniform subdividers (CatmullClarkT, LoopT,
// Sqrt3T, ModifiedButterflyT — no crease support, their own vertex order) or by
// tests/independent_subdiv.py (a plain-Python Catmull-Clark with creases and limit-position
// projection), relabelled, rotated, scaled and moved, written as OBJ, PLY or GLB by those tools'
// own writers, and handed to `cagemark verify` with only the suspect and the record.
//
// Expected: 32/32 bits for levels 1-3 with and without triangulation,
// for simplification to ~1.3x the cage's vertex count, and for 3 subdivisions + 0.4 % noise; an
// unmarked subdivided original is not detected.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/PolyMesh_ArrayKernelT.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>
#include <OpenMesh/Tools/Subdivider/Uniform/CatmullClarkT.hh>
#include <OpenMesh/Tools/Subdivider/Uniform/LoopT.hh>
#include <OpenMesh/Tools/Subdivider/Uniform/ModifiedButterFlyT.hh>
#include <OpenMesh/Tools/Subdivider/Uniform/Sqrt3T.hh>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <tuple>

#include "attacks/attacks.h"
#include "case_subset.h"
#include "cli.h"
#include "core/file_io.h"
#include "core/prf.h"
#include "formats/cage_io.h"
#include "test_env.h"

using namespace cagemark;
namespace fs = std::filesystem;

namespace {

struct DoubleTraits : public OpenMesh::DefaultTraits {
  typedef OpenMesh::Vec3d Point;
  typedef OpenMesh::Vec3d Normal;
};
using PolyMesh = OpenMesh::PolyMesh_ArrayKernelT<DoubleTraits>;
using TriMesh = OpenMesh::TriMesh_ArrayKernelT<DoubleTraits>;

const std::string kData = std::string(CAGEMARK_TEST_DATA) + "/opensubdiv";
const std::string kScript = std::string(CAGEMARK_SOURCE_DIR) + "/tests/independent_subdiv.py";

int cli(std::vector<std::string> args, std::string* out_text = nullptr) {
  args.insert(args.begin(), "cagemark");
  std::ostringstream out, err;
  const int code = run(args, out, err);
  if (out_text) *out_text = out.str();
  if (code != 0 && code != 1) ADD_FAILURE() << "cagemark exit " << code << ": " << err.str();
  return code;
}

// A mesh (any polygons) read with our reader, as plain lists.
struct Mesh {
  Topology topology;
  Positions positions;
};

template <class M>
M to_openmesh(const Mesh& m) {
  M om;
  std::vector<typename M::VertexHandle> vh;
  for (Eigen::Index i = 0; i < m.positions.rows(); ++i)
    vh.push_back(
        om.add_vertex(typename M::Point(m.positions(i, 0), m.positions(i, 1), m.positions(i, 2))));
  std::size_t at = 0;
  for (std::uint32_t n : m.topology.face_sizes) {
    std::vector<typename M::VertexHandle> f;
    for (std::uint32_t k = 0; k < n; ++k) f.push_back(vh[m.topology.face_vertices[at + k]]);
    at += n;
    om.add_face(f);
  }
  return om;
}

template <class M>
Mesh from_openmesh(const M& om) {
  Mesh m;
  m.topology.num_vertices = om.n_vertices();
  m.positions.resize(static_cast<Eigen::Index>(om.n_vertices()), 3);
  for (auto v : om.vertices()) {
    const auto p = om.point(v);
    m.positions.row(v.idx()) << p[0], p[1], p[2];
  }
  for (auto f : om.faces()) {
    std::uint32_t n = 0;
    for (auto v : om.fv_range(f)) {
      m.topology.face_vertices.push_back(static_cast<std::uint32_t>(v.idx()));
      ++n;
    }
    m.topology.face_sizes.push_back(n);
  }
  return m;
}

// Relabel (vertex and face order, face rotation), then rotate, scale (0.5-2x) and move.
Mesh shuffle_and_move(const Mesh& m, std::uint64_t seed) {
  DetRng rng(seed);
  const Reordered r = reorder(m.topology, m.positions, rng);
  const double side =
      (m.positions.colwise().maxCoeff() - m.positions.colwise().minCoeff()).maxCoeff();
  return {r.topology, random_similarity(rng, 3 * side).apply(r.positions)};
}

// Written by OpenMesh's own writers (OBJ text, PLY binary).
void write_openmesh(const Mesh& m, const std::string& path) {
  PolyMesh om = to_openmesh<PolyMesh>(m);
  OpenMesh::IO::Options opt;
  if (path.size() > 4 && path.substr(path.size() - 4) == ".ply")
    opt += OpenMesh::IO::Options::Binary;
  ASSERT_TRUE(OpenMesh::IO::write_mesh(om, path, opt, 10)) << path;
}

class IndependentSync : public ::testing::Test {
 public:
  void SetUp() override {
    ASSERT_TRUE(fs::exists(kData)) << "test data missing: " << kData;
    dir = fs::temp_directory_path() /
          ("cagemark_syncind_" +
           std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
           std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    key = (dir / "key").string();
    write_file_atomic(key, "independent-subdivision-test-key-0001\n");
    ::chmod(key.c_str(), 0600);
  }
  void TearDown() override {
    // CAGEMARK_KEEP_TEST_FILES=1 keeps the suspects and records for a look by hand.
    if (!dir.empty() && !std::getenv("CAGEMARK_KEEP_TEST_FILES")) fs::remove_all(dir);
  }
  std::string p(const std::string& name) const { return (dir / name).string(); }

  // Marks `source` (32 bits unless the cage holds fewer); returns the marked OBJ's path.
  std::string embed(const std::string& source, const std::string& name, int bits = 32) {
    const std::string out = p(name + ".marked.obj");
    EXPECT_EQ(cli({"embed", source, out, "--message", bits == 32 ? "hex:5ca1ab1e" : "hex:ca1ab",
                   "--bits", std::to_string(bits), "--record", p(name + ".rec"), "--key-file", key,
                   "--no-distortion"}),
              0);
    return out;
  }
  Mesh read(const std::string& path) {
    const CageDocument d = read_cage(path);
    return {d.cage.topology, d.cage.positions};
  }
  // `cagemark verify SUSPECT --record` with nothing else; the JSON report.
  nlohmann::json verify(const std::string& suspect, const std::string& name) {
    std::string out;
    cli({"verify", suspect, "--record", p(name + ".rec"), "--key-file", key, "--json"}, &out);
    return out.empty() ? nlohmann::json::object() : nlohmann::json::parse(out);
  }
  // Whether the test's next case runs: all of them, except in the sanitizer build, where every
  // 4th runs, the first included (case_subset.h).
  bool next_case(const std::string& what) {
    if (cases.next()) return true;
    std::printf("sanitizer build: case %zu skipped (every %zuth runs): %s\n", cases.seen() - 1,
                cagemark_test::case_stride(), what.c_str());
    return false;
  }
  void expect_detected(const std::string& suspect, const std::string& name, int bits,
                       const std::string& what, int at_least = -1) {
    if (!next_case(what)) return;
    const nlohmann::json j = verify(suspect, name);
    ASSERT_TRUE(j.contains("cages")) << what << ": " << j.dump();
    const auto& c = j["cages"][0];
    const nlohmann::json sync = c.value("synchronisation", nlohmann::json::object());
    EXPECT_TRUE(j["detected"].get<bool>()) << what << ": " << c.dump();
    if (at_least < 0)
      EXPECT_EQ(c["bits_matched"].get<int>(), bits)
          << what << " (level " << sync.value("level", "?") << ", " << sync.value("mode", "?")
          << ")";
    else
      EXPECT_GE(c["bits_matched"].get<int>(), at_least)
          << what << " (level " << sync.value("level", "?") << ", " << sync.value("mode", "?")
          << ")";
    EXPECT_LT(c["false_alarm_probability"].get<double>(), 1e-5) << what;
  }
  bool python() { return std::system("python3 -c 'import sys' > /dev/null 2>&1") == 0; }
  void py(const std::string& in, const std::string& out, const std::string& flags) {
    const std::string cmd =
        "python3 '" + kScript + "' '" + in + "' '" + out + "' " + flags + " > /dev/null";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  }

  fs::path dir;
  std::string key;
  cagemark_test::CaseCounter cases;
};

PolyMesh catmull_clark(const Mesh& cage, int levels) {
  PolyMesh om = to_openmesh<PolyMesh>(cage);
  OpenMesh::Subdivider::Uniform::CatmullClarkT<PolyMesh> cc;
  cc.attach(om);
  cc(static_cast<std::size_t>(levels));
  cc.detach();
  return om;
}

template <class Subdivider>
Mesh subdivide_tri(const Mesh& cage, int levels) {
  TriMesh om = to_openmesh<TriMesh>(cage);
  om.triangulate();
  Subdivider s;
  s.attach(om);
  s(static_cast<std::size_t>(levels));
  s.detach();
  return from_openmesh(om);
}

Mesh triangulated(PolyMesh om) {
  om.triangulate();
  return from_openmesh(om);
}

// OpenMesh quadric decimation of a triangle mesh to `vertices` vertices.
Mesh decimate(const Mesh& m, std::size_t vertices) {
  TriMesh om = to_openmesh<TriMesh>(m);
  OpenMesh::Decimater::DecimaterT<TriMesh> dec(om);
  OpenMesh::Decimater::ModQuadricT<TriMesh>::Handle quadric;
  dec.add(quadric);
  dec.initialize();
  dec.decimate_to(vertices);
  om.garbage_collection();
  return from_openmesh(om);
}

}  // namespace

// OpenMesh Catmull-Clark (smooth rules only: the cages' creases are ignored; boundary vertices
// at (4v + a + b) / 6, no corners), relabelled and moved, OBJ (quads) and PLY (triangulated).
void openmesh_cc_case(IndependentSync& t, const std::string& name, int level, bool tri,
                      const Mesh& cage) {
  const PolyMesh sub = catmull_clark(cage, level);
  const Mesh s = shuffle_and_move(tri ? triangulated(sub) : from_openmesh(sub),
                                  100 + static_cast<std::uint64_t>(level));
  const std::string file = t.p(name + "_cc" + std::to_string(level) + (tri ? "t.ply" : ".obj"));
  write_openmesh(s, file);
  t.expect_detected(file, name, 32, file);
}

TEST_F(IndependentSync, OpenMeshCatmullClarkLevelsOneToThree) {
  const Mesh cage = read(embed(kData + "/catmark_helmet.obj", "catmark_helmet"));
  for (int level = 1; level <= 3; ++level)
    for (bool tri : {false, true}) openmesh_cc_case(*this, "catmark_helmet", level, tri, cage);
}

TEST_F(IndependentSync, OpenMeshCatmullClarkTwoLevelsOfRookAndBishop) {
  const Mesh rook = read(embed(kData + "/catmark_rook.obj", "catmark_rook"));
  openmesh_cc_case(*this, "catmark_rook", 2, false, rook);
  openmesh_cc_case(*this, "catmark_rook", 2, true, rook);
  const Mesh bishop = read(embed(kData + "/catmark_bishop.obj", "catmark_bishop"));
  openmesh_cc_case(*this, "catmark_bishop", 2, false, bishop);
  openmesh_cc_case(*this, "catmark_bishop", 2, true, bishop);  // was 17/32 before the pose trials
}

// One level of OpenMesh Catmull-Clark of the creased rook: the crease-free refinement matches
// 98 % of the vertices; before the reweighted refits (vertex_match.cpp) and the turned starts
// (synchronise.cpp) 20/32 (quads) and 15/32 (triangulated): the registration's pose was a
// segment turn of this near surface of revolution, and the hard-trimmed refit stranded the
// vertices whose rows all started off.
TEST_F(IndependentSync, OpenMeshCatmullClarkOneLevelOfTheRook) {
  const Mesh rook = read(embed(kData + "/catmark_rook.obj", "catmark_rook"));
  openmesh_cc_case(*this, "catmark_rook", 1, false, rook);
  openmesh_cc_case(*this, "catmark_rook", 1, true, rook);
}

// The same for the bishop: its vertex match does not close (89 % matched), and the surface fit
// (level 3) alone can fall a bit short on the quads, so the close match is judged against the
// fit: the quads' match 0.89 against the fit's 0.60, 32/32; triangulated 0.67 against 0.65,
// 32/32 either way. The quads also need ICP's own poses next to the swept turns.
TEST_F(IndependentSync, OpenMeshCatmullClarkOneLevelOfTheBishop) {
  const Mesh bishop = read(embed(kData + "/catmark_bishop.obj", "catmark_bishop"));
  openmesh_cc_case(*this, "catmark_bishop", 1, false, bishop);
  openmesh_cc_case(*this, "catmark_bishop", 1, true, bishop);
}

TEST_F(IndependentSync, OpenMeshCatmullClarkThreeLevelsOfALargeCage) {
  const Mesh cage = read(embed(kData + "/catmark_bishop.obj", "bishop"));
  const Mesh s = shuffle_and_move(triangulated(catmull_clark(cage, 3)), 7);
  write_openmesh(s, p("bishop_cc3t.obj"));
  expect_detected(p("bishop_cc3t.obj"), "bishop", 32, "bishop, OpenMesh CC x3, triangulated");
}

// The repository's own samples (no tags at all): the closed blob.
TEST_F(IndependentSync, OpenMeshCatmullClarkOfTheBlob) {
  const Mesh cage = read(embed(std::string(CAGEMARK_SOURCE_DIR) + "/samples/blob.obj", "blob"));
  for (int level : {1, 2}) {
    const Mesh s = shuffle_and_move(triangulated(catmull_clark(cage, level)),
                                    200 + static_cast<std::uint64_t>(level));
    const std::string file = p("blob_cc" + std::to_string(level) + ".obj");
    write_openmesh(s, file);
    expect_detected(file, "blob", 32, file);
  }
}

// The vase (an open surface of revolution) through OpenMesh Catmull-Clark, two levels: 32/32
// (30/32 before the pose trials and the untagged-twin fit).
void openmesh_vase_case(IndependentSync& t, int level) {
  const Mesh cage = t.read(t.embed(std::string(CAGEMARK_SOURCE_DIR) + "/samples/vase.obj", "vase"));
  const Mesh s = shuffle_and_move(triangulated(catmull_clark(cage, level)),
                                  200 + static_cast<std::uint64_t>(level));
  const std::string file = t.p("vase_cc" + std::to_string(level) + ".obj");
  write_openmesh(s, file);
  t.expect_detected(file, "vase", 32, file);
}

TEST_F(IndependentSync, OpenMeshCatmullClarkTwoLevelsOfTheVase) { openmesh_vase_case(*this, 2); }

// One level: 20/32 before the turned starts (vertex match accepted on a turned correspondence
// that the 8 candidate maps did not undo).
TEST_F(IndependentSync, OpenMeshCatmullClarkOneLevelOfTheVase) { openmesh_vase_case(*this, 1); }

// A Loop cage (48 vertices: 20 bits, all it holds) through OpenMesh's LoopT, which ignores its
// semi-sharp creases: two and three levels give 20/20.
void openmesh_loop_case(IndependentSync& t, int level) {
  const Mesh cage = t.read(t.embed(kData + "/loop_icos_semisharp.obj", "loop", 20));
  const Mesh s =
      shuffle_and_move(subdivide_tri<OpenMesh::Subdivider::Uniform::LoopT<TriMesh>>(cage, level),
                       300 + static_cast<std::uint64_t>(level));
  const std::string file = t.p("loop" + std::to_string(level) + ".ply");
  write_openmesh(s, file);
  t.expect_detected(file, "loop", 20, file);
}

TEST_F(IndependentSync, OpenMeshLoopOfALoopCageTwoAndThreeLevels) {
  openmesh_loop_case(*this, 2);
  openmesh_loop_case(*this, 3);
}

// The same, one level: the cage is four equal icosahedra in a square, and without its creases
// the refinement is symmetric under three half turns that swap them; registration took one, the
// vertex match was exact (RMS 4e-8) and 11 of the 20 bits were right. The whole-cage symmetries
// are now judged by the mark (suspect.cpp, component_symmetries): 20/20.
TEST_F(IndependentSync, OpenMeshLoopOfALoopCageOneLevel) { openmesh_loop_case(*this, 1); }

// Simplification of an OpenMesh (crease-ignoring) refinement, relabelled and moved, to ~3x and
// ~1.3x the cage's vertex count (paper 4.4.1: 270 and 110 from 86), and three OpenMesh
// subdivisions + uniform noise of ±0.4 % of the bounding box (paper 4.4.2). The surface fit
// also fits the winner's untagged twin (the smooth rules OpenMesh uses) and keeps the lower
// residual: the helmet decimated to 3x went from 23/32 bits to 32/32.
void openmesh_decimation_case(IndependentSync& t, const char* name, double factor) {
  const Mesh cage = t.read(t.embed(kData + "/" + name + ".obj", name));
  const Mesh dense = triangulated(catmull_clark(cage, 2));
  const auto target =
      static_cast<std::size_t>(factor * static_cast<double>(cage.positions.rows()) + 0.5);
  const Mesh s = shuffle_and_move(decimate(dense, target), 400);
  EXPECT_NEAR(static_cast<double>(s.positions.rows()), static_cast<double>(target), 2.0);
  const std::string file = t.p(std::string(name) + "_dec" + std::to_string(target) + ".obj");
  write_openmesh(s, file);
  t.expect_detected(file, name, 32, file);
}

void openmesh_noise_case(IndependentSync& t, const char* name) {
  const Mesh cage = t.read(t.embed(kData + "/" + name + ".obj", name));
  Mesh s = from_openmesh(catmull_clark(cage, 3));
  DetRng rng(500);
  s.positions = noise_symmetric(s.positions, 0.004, rng);
  s = shuffle_and_move(s, 501);
  const std::string file = t.p(std::string(name) + "_cc3_noise.ply");
  write_openmesh(s, file);
  t.expect_detected(file, name, 32, file);
}

TEST_F(IndependentSync, OpenMeshCatmullClarkThenQuadricDecimationOfTheHelmetTo3x) {
  openmesh_decimation_case(*this, "catmark_helmet", 3.0);
}

// The helmet decimated to 1.3x (94 vertices): 18/32 before the untagged-twin fit, 31/32 by the
// surface fit after it (its refined vertices slid 0.2-0.75 of their spacing along the 184
// facets: the surface cannot pin them), 32/32 since the vertex subset (step 5b): the decimater
// kept its survivors where OpenMesh's level 2 put them, and all 94 pair with level-2 untagged
// vertices (58 exactly; the rest carry OpenMesh's boundary rule, (4v + a + b) / 6).
TEST_F(IndependentSync, OpenMeshCatmullClarkThenQuadricDecimationOfTheHelmetTo1_3x) {
  openmesh_decimation_case(*this, "catmark_helmet", 1.3);
}

// The rook (a near surface of revolution whose 8 crenels are turns of its surface but not of its
// cage) decimated to 3x and 1.3x (2304, 998 vertices): every bit. Registration alone keeps turns
// 45 degrees apart that all fit within 2-6 % of each other; the turn sweep (step 2) and the
// mark's judge (step 5) pick the right one (without them 12 and 15/32).
TEST_F(IndependentSync, OpenMeshCatmullClarkThenQuadricDecimationOfTheRook) {
  openmesh_decimation_case(*this, "catmark_rook", 3.0);
  openmesh_decimation_case(*this, "catmark_rook", 1.3);
}

// Three levels + 0.4 % noise of the helmet: 31/32 by the surface fit (30/32 before the
// untagged-twin fit); the untagged level-3 vertex match pairs 95 % of the rows at the noise's
// residual, and judged against the fit (0.91 against 0.51) decodes every bit: 32/32.
TEST_F(IndependentSync, OpenMeshThreeLevelsPlusNoiseOfTheHelmet) {
  openmesh_noise_case(*this, "catmark_helmet");
}

// The rook's three levels + 0.4 % noise: 32/32 (18/32 without the turn sweep and judge).
TEST_F(IndependentSync, OpenMeshThreeLevelsPlusNoiseOfTheRook) {
  openmesh_noise_case(*this, "catmark_rook");
}

// Other schemes on the triangulated marked rook, interpolating (modified butterfly) and sqrt(3),
// two levels each, relabelled and moved. Neither surface is the cage's Catmull-Clark surface,
// yet the fit of the Catmull-Clark cage recovers every bit: what the turn sweep and judge win
// back here (18/32 without them) is the rook's turn, not the scheme.
TEST_F(IndependentSync, OtherSchemesOnTheTriangulatedCage) {
  const Mesh cage = read(embed(kData + "/catmark_rook.obj", "rook"));
  const Mesh bf =
      subdivide_tri<OpenMesh::Subdivider::Uniform::ModifiedButterflyT<TriMesh>>(cage, 2);
  const Mesh s3 = subdivide_tri<OpenMesh::Subdivider::Uniform::Sqrt3T<TriMesh>>(cage, 2);
  write_openmesh(shuffle_and_move(bf, 600), p("rook_butterfly.obj"));
  write_openmesh(shuffle_and_move(s3, 601), p("rook_sqrt3.obj"));
  expect_detected(p("rook_butterfly.obj"), "rook", 32, "rook, modified butterfly x2");
  expect_detected(p("rook_sqrt3.obj"), "rook", 32, "rook, sqrt3 x2");
}

// The plain-Python Catmull-Clark (creases honoured or ignored, refined or limit positions, its
// own vertex order, shuffled, moved), exported as OBJ, PLY and GLB.
TEST_F(IndependentSync, PythonCatmullClarkWithLimitPositions) {
  CAGEMARK_NEEDS_TOOL(python(), "python3");
  struct Case {
    const char* cage;
    int level;
    const char* flags;
    const char* ext;
    int seed;  // --shuffle seed; --similarity seed + 50
  };
  const std::vector<Case> cases = {
      {"catmark_helmet", 1, "--limit", "obj", 0},
      {"catmark_helmet", 2, "--limit --triangulate", "ply", 1},
      {"catmark_helmet", 3, "", "glb", 2},
      {"catmark_helmet", 2, "--ignore-creases --limit", "obj", 3},
      {"catmark_rook", 2, "--limit", "ply", 5},
      {"catmark_rook", 2, "--ignore-creases", "obj", 6},
      {"catmark_bishop", 2, "--limit --triangulate", "glb", 7},
  };
  std::map<std::string, bool> marked;
  for (const Case& c : cases) {
    if (!marked[c.cage]) embed(kData + "/" + c.cage + ".obj", c.cage);
    marked[c.cage] = true;
    const std::string file = p(std::string(c.cage) + "_py" + std::to_string(c.seed) + "." + c.ext);
    py(p(std::string(c.cage) + ".marked.obj"), file,
       "--levels " + std::to_string(c.level) + " " + c.flags + " --shuffle " +
           std::to_string(c.seed) + " --similarity " + std::to_string(c.seed + 50));
    expect_detected(file, c.cage, 32, file + " (" + c.flags + ")");
  }
}

// The rook through the Python subdivider (whose crease rules differ from OpenSubdiv's on some
// rook vertices, so the exact vertex fit does not apply): once, triangulated, GLB; twice with
// limit positions in another pose (seed 4 instead of seed 5 above). 13/32 and 16/32 bits before
// the reweighted refits and the turned starts of the vertex match (the surface fit of the rook
// depends on the registration's turn).
TEST_F(IndependentSync, PythonRookOtherCases) {
  CAGEMARK_NEEDS_TOOL(python(), "python3");
  embed(kData + "/catmark_rook.obj", "rook");
  py(p("rook.marked.obj"), p("rook1.glb"), "--levels 1 --triangulate --shuffle 4 --similarity 54");
  expect_detected(p("rook1.glb"), "rook", 32, "rook, Python CC x1, triangulated, GLB");
  py(p("rook.marked.obj"), p("rook2.ply"), "--levels 2 --limit --shuffle 4 --similarity 54");
  expect_detected(p("rook2.ply"), "rook", 32, "rook, Python CC x2 limit, PLY, seed 4");
}

// Three Python subdivisions with limit positions + 0.4 % noise, relabelled and moved: 31/32 bits
// by the surface fit (detected, false-alarm 7.7e-9, but not every bit). The vertex match pairs
// 89 % of the rows at the noise's residual (not accepted); judged against the fit (0.95 against
// 0.56) it decodes every bit: 32/32, as our own refinement + the same noise does through the
// vertex fit in order (results/sync/experiments.csv).
TEST_F(IndependentSync, PythonThreeLevelsPlusNoise) {
  CAGEMARK_NEEDS_TOOL(python(), "python3");
  embed(kData + "/catmark_helmet.obj", "helmet");
  py(p("helmet.marked.obj"), p("helmet_noise.obj"),
     "--levels 3 --limit --noise 0.004 --seed 9 --shuffle 1 --similarity 2");
  expect_detected(p("helmet_noise.obj"), "helmet", 32, "helmet, Python limit x3 + 0.4 % noise");
}

// The ORIGINAL cage subdivided by the same independent tools: never detected.
TEST_F(IndependentSync, UnmarkedSubdividedOriginalIsNotDetected) {
  for (const char* name : {"catmark_helmet", "catmark_rook"}) {
    embed(kData + "/" + name + ".obj", name);
    const Mesh original = read(kData + "/" + name + ".obj");
    const Mesh s = shuffle_and_move(triangulated(catmull_clark(original, 2)), 700);
    write_openmesh(s, p(std::string(name) + "_unmarked.obj"));
    std::vector<std::string> files = {p(std::string(name) + "_unmarked.obj")};
    if (python()) {
      py(kData + "/" + name + ".obj", p(std::string(name) + "_unmarked.glb"),
         "--levels 2 --limit --shuffle 4 --similarity 5");
      files.push_back(p(std::string(name) + "_unmarked.glb"));
    }
    for (const std::string& f : files) {
      if (!next_case(f)) continue;
      const nlohmann::json j = verify(f, name);
      ASSERT_TRUE(j.contains("cages")) << j.dump();
      EXPECT_FALSE(j["detected"].get<bool>()) << f;
      EXPECT_GT(j["cages"][0]["false_alarm_probability"].get<double>(), 1e-3) << f;
      EXPECT_LT(j["cages"][0]["bits_matched"].get<int>(), 28) << f;
    }
  }
}

// ---- other tools' other subdivision rules -----------------------------------------------------
// A DCC tool's "simple" subdivision is bilinear; another tool's Loop runs on the cage
// triangulated; a smoothing modifier after the subdivision moves every vertex. The suspects below
// are made by tests/independent_subdiv.py (its own bilinear and Loop code, shorter-diagonal
// triangulation, own vertex order, shuffled and moved) and OpenMesh's LoopT and
// ModifiedButterflyT (fan triangulation), then verified with the suspect and the record only.

namespace {

// The rook's cage (quads and triangles) with `pairs` triangles merged with a neighbouring quad
// into pentagons: a cage with triangles, quads and pentagons. Creases on a merged edge dropped.
std::string pentagon_rook(const std::string& out, std::size_t pairs) {
  CageDocument d = read_cage(kData + "/catmark_rook.obj");
  Cage c = d.cage;
  const Topology& t = c.topology;
  const auto off = t.face_offsets();
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::vector<std::size_t>> edge_faces;
  for (std::size_t f = 0; f < t.num_faces(); ++f)
    for (std::size_t k = off[f]; k < off[f + 1]; ++k) {
      std::uint32_t a = t.face_vertices[k],
                    b = t.face_vertices[k + 1 == off[f + 1] ? off[f] : k + 1];
      edge_faces[{std::min(a, b), std::max(a, b)}].push_back(f);
    }
  std::vector<int> used(t.num_faces(), 0);
  std::vector<std::vector<std::uint32_t>> faces;
  std::set<std::pair<std::uint32_t, std::uint32_t>> removed;
  std::size_t merged = 0;
  auto face = [&](std::size_t f) {
    return std::vector<std::uint32_t>(
        t.face_vertices.begin() + static_cast<std::ptrdiff_t>(off[f]),
        t.face_vertices.begin() + static_cast<std::ptrdiff_t>(off[f + 1]));
  };
  for (std::size_t f = 0; f < t.num_faces() && merged < pairs; ++f) {
    if (used[f] || t.face_sizes[f] != 3) continue;
    const std::vector<std::uint32_t> tri = face(f);
    for (int k = 0; k < 3 && !used[f]; ++k) {
      const std::uint32_t a = tri[static_cast<std::size_t>(k)],
                          b = tri[static_cast<std::size_t>((k + 1) % 3)];
      for (std::size_t g : edge_faces[{std::min(a, b), std::max(a, b)}]) {
        if (g == f || used[g] || t.face_sizes[g] != 4) continue;
        // Consistently oriented, the quad walks b -> a: rotated to [a, x, y, b], then the
        // triangle's apex c closes the pentagon a x y b c (the edge a-b is gone).
        std::vector<std::uint32_t> q = face(g);
        int turns = 0;
        while (!(q[0] == a && q[3] == b) && turns++ < 4)
          std::rotate(q.begin(), q.begin() + 1, q.end());
        if (!(q[0] == a && q[3] == b)) continue;
        const std::uint32_t apex = tri[static_cast<std::size_t>((k + 2) % 3)];
        if (std::find(q.begin(), q.end(), apex) != q.end()) continue;  // would repeat a vertex
        std::vector<std::uint32_t> pent = q;
        pent.push_back(apex);
        faces.push_back(pent);
        used[f] = used[g] = 1;
        removed.insert({std::min(a, b), std::max(a, b)});
        ++merged;
        break;
      }
    }
  }
  for (std::size_t f = 0; f < t.num_faces(); ++f)
    if (!used[f]) faces.push_back(face(f));
  Topology merged_topology;
  merged_topology.num_vertices = t.num_vertices;
  for (const auto& f : faces) {
    merged_topology.face_sizes.push_back(static_cast<std::uint32_t>(f.size()));
    merged_topology.face_vertices.insert(merged_topology.face_vertices.end(), f.begin(), f.end());
  }
  c.topology = merged_topology;
  std::vector<Crease> kept;
  for (const Crease& cr : c.tags.creases)
    if (!removed.count({std::min(cr.v0, cr.v1), std::max(cr.v0, cr.v1)})) kept.push_back(cr);
  c.tags.creases = kept;
  c.tags.scheme_given = true;
  write_file_atomic(out, serialize_cage(c, CageFormat::Obj));
  EXPECT_EQ(merged, pairs);
  return out;
}

}  // namespace

// Bilinear ("simple") subdivision keeps every marked cage vertex exactly and puts the others on
// the cage's flat facets: neither the Catmull-Clark surface nor its vertices. The rook with 12
// triangle-quad pairs merged into pentagons (triangles, quads and pentagons), two levels
// relabelled and moved (OBJ, quads) and one level (GLB, triangulated); the all-quad helmet two
// levels (GLB).
TEST_F(IndependentSync, BilinearSubdivisionOfMixedCages) {
  CAGEMARK_NEEDS_TOOL(python(), "python3");
  embed(pentagon_rook(p("catmark_rookpent.obj"), 12), "rookpent");
  py(p("rookpent.marked.obj"), p("rookpent_bil2.obj"),
     "--levels 2 --scheme bilinear --shuffle 11 --similarity 61");
  expect_detected(p("rookpent_bil2.obj"), "rookpent", 32, "rook with pentagons, bilinear x2");
  py(p("rookpent.marked.obj"), p("rookpent_bil1.glb"),
     "--levels 1 --scheme bilinear --shuffle 12 --similarity 62");
  expect_detected(p("rookpent_bil1.glb"), "rookpent", 32, "rook with pentagons, bilinear x1, GLB");
  embed(kData + "/catmark_helmet.obj", "helmet");
  py(p("helmet.marked.obj"), p("helmet_bil2.glb"),
     "--levels 2 --scheme bilinear --shuffle 13 --similarity 63");
  expect_detected(p("helmet_bil2.glb"), "helmet", 32, "helmet, bilinear x2, GLB");
}

// Loop subdivision of the cage triangulated: the Python Loop (shorter diagonal) of the helmet
// and of the rook, two levels; OpenMesh's LoopT (fan triangulation) of the helmet, two levels.
TEST_F(IndependentSync, LoopSubdivisionOfTheTriangulatedCage) {
  CAGEMARK_NEEDS_TOOL(python(), "python3");
  const Mesh helmet = read(embed(kData + "/catmark_helmet.obj", "helmet"));
  py(p("helmet.marked.obj"), p("helmet_loop2.obj"),
     "--levels 2 --scheme loop --shuffle 21 --similarity 71");
  expect_detected(p("helmet_loop2.obj"), "helmet", 32, "helmet, Python Loop x2");
  write_openmesh(
      shuffle_and_move(subdivide_tri<OpenMesh::Subdivider::Uniform::LoopT<TriMesh>>(helmet, 2), 72),
      p("helmet_omloop2.ply"));
  expect_detected(p("helmet_omloop2.ply"), "helmet", 32, "helmet, OpenMesh LoopT x2");
  embed(kData + "/catmark_rook.obj", "rook");
  py(p("rook.marked.obj"), p("rook_loop2.ply"),
     "--levels 2 --scheme loop --shuffle 22 --similarity 73");
  expect_detected(p("rook_loop2.ply"), "rook", 32, "rook, Python Loop x2");
}

// Ten passes of Laplacian smoothing (each vertex half-way to its neighbours' mean) after two
// Catmull-Clark levels, relabelled and moved: no rule family makes this surface; the close
// vertex match judged against the surface fit decodes 30-31 of the 32 bits (the bar:
// at least 30, detected).
TEST_F(IndependentSync, TenSmoothingPassesAfterTwoLevels) {
  CAGEMARK_NEEDS_TOOL(python(), "python3");
  embed(kData + "/catmark_helmet.obj", "helmet");
  py(p("helmet.marked.obj"), p("helmet_smooth10.obj"),
     "--levels 2 --smooth 10 --shuffle 31 --similarity 81");
  expect_detected(p("helmet_smooth10.obj"), "helmet", 32, "helmet, CC x2 + 10 smoothing passes",
                  30);
}

// An interpolating scheme keeps the cage's vertices: OpenMesh's modified butterfly of the
// triangulated helmet, one and two levels.
TEST_F(IndependentSync, ButterflyOfTheTriangulatedHelmet) {
  const Mesh helmet = read(embed(kData + "/catmark_helmet.obj", "helmet"));
  for (int level : {1, 2}) {
    const std::string file = p("helmet_bf" + std::to_string(level) + ".obj");
    write_openmesh(
        shuffle_and_move(subdivide_tri<OpenMesh::Subdivider::Uniform::ModifiedButterflyT<TriMesh>>(
                             helmet, level),
                         90 + static_cast<std::uint64_t>(level)),
        file);
    expect_detected(file, "helmet", 32, "helmet, OpenMesh butterfly x" + std::to_string(level));
  }
}

// The ORIGINALS through the same rules: never detected.
TEST_F(IndependentSync, UnmarkedOriginalsUnderOtherRulesAreNotDetected) {
  CAGEMARK_NEEDS_TOOL(python(), "python3");
  embed(pentagon_rook(p("catmark_rookpent.obj"), 12), "rookpent");
  embed(kData + "/catmark_helmet.obj", "helmet");
  const std::vector<std::tuple<std::string, std::string, std::string>> cases = {
      {p("catmark_rookpent.obj"), "rookpent",
       "--levels 2 --scheme bilinear --shuffle 41 --similarity 91"},
      {kData + "/catmark_helmet.obj", "helmet",
       "--levels 2 --scheme loop --shuffle 42 --similarity 92"},
      {kData + "/catmark_helmet.obj", "helmet",
       "--levels 2 --smooth 10 --shuffle 43 --similarity 93"},
  };
  int k = 0;
  for (const auto& [source, name, flags] : cases) {
    const std::string file = p("unmarked" + std::to_string(k++) + ".obj");
    py(source, file, flags);
    if (!next_case(file)) continue;
    const nlohmann::json j = verify(file, name);
    ASSERT_TRUE(j.contains("cages")) << j.dump();
    EXPECT_FALSE(j["detected"].get<bool>()) << file << " " << flags;
    EXPECT_GT(j["cages"][0]["false_alarm_probability"].get<double>(), 1e-3) << file << " " << flags;
  }
}
