// Tests of formats/: OBJ (OpenSubdiv tags), OFF and PLY readers, lossless rewrite, fresh
// serialisation, hostile input and format detection. Data-dependent tests skip without
// CAGEMARK_TEST_DATA; the rest run on small inline files.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "core/error.h"
#include "core/file_io.h"
#include "core/prf.h"
#include "formats/asset.h"
#include "formats/cage_io.h"
#include "mesh/manifold_split.h"
#include "mesh/mesh.h"

namespace cagemark {
namespace {

namespace fs = std::filesystem;

const fs::path kData = CAGEMARK_TEST_DATA;

#define REQUIRE_DATA() \
  ASSERT_TRUE(fs::is_directory(kData)) << "test data missing: " << kData.string()

// The message of the InputError that parsing throws ("" when it does not throw).
template <typename F>
std::string input_error_of(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

// "v0-v1:sharpness ... | v:sharpness ..." for compact comparisons of creases and corners.
std::string tag_list(const SubdivTags& t) {
  std::ostringstream o;
  for (const auto& c : t.creases) o << c.v0 << '-' << c.v1 << ':' << c.sharpness << ' ';
  o << '|';
  for (const auto& c : t.corners) o << ' ' << c.v << ':' << c.sharpness;
  return o.str();
}

// The bytes of `source` outside the coordinate slots, in order (what a rewrite must keep).
std::vector<std::string> non_coordinate_bytes(const CageDocument& d, const std::string& bytes) {
  std::vector<std::string> parts;
  std::size_t at = 0;
  for (const auto& s : d.coordinate_slots()) {
    parts.push_back(bytes.substr(at, s.offset - at));
    at = s.offset + s.length;
  }
  parts.push_back(bytes.substr(at));
  return parts;
}

// Positions moved by up to 1 % of the bounding box, deterministically.
Positions moved(const Positions& p, std::uint64_t seed) {
  DetRng rng(seed);
  const double scale = 0.01 * std::max(1.0, p.cwiseAbs().maxCoeff());
  Positions q = p;
  for (Eigen::Index i = 0; i < q.rows(); ++i)
    for (int c = 0; c < 3; ++c) q(i, c) += rng.uniform(-scale, scale);
  return q;
}

// ---- OpenSubdiv shapes -------------------------------------------------------------------------

struct ShapeRow {
  int v, f, creases, corners;
};

// V, F, creases, corners as listed in the data set's README (tests/data/README.md).
// clang-format off
const std::map<std::string, ShapeRow> kShapes = {
    {"bilinear_cube", {8, 6, 0, 0}}, {"bilinear_nonquads1", {20, 11, 0, 0}},
    {"catmark_bishop", {917, 968, 224, 0}}, {"catmark_car", {1642, 1575, 314, 0}},
    {"catmark_cube", {8, 6, 0, 0}}, {"catmark_cube_corner0", {8, 6, 0, 1}},
    {"catmark_cube_creases0", {8, 6, 2, 0}}, {"catmark_cube_creases1", {8, 6, 12, 0}},
    {"catmark_cube_creases2", {8, 6, 12, 0}}, {"catmark_cubes_infsharp", {32, 24, 18, 1}},
    {"catmark_cubes_semisharp", {32, 24, 14, 2}}, {"catmark_dart_edgecorner", {25, 16, 2, 0}},
    {"catmark_edgecorner", {52, 28, 0, 0}}, {"catmark_edgenone", {64, 36, 18, 1}},
    {"catmark_edgeonly", {40, 20, 0, 6}}, {"catmark_gregory_test8", {9, 6, 0, 0}},
    {"catmark_helmet", {72, 58, 38, 0}}, {"catmark_hole_test2", {25, 16, 1, 0}},
    {"catmark_inf_crease0", {25, 16, 12, 0}}, {"catmark_nonquads", {33, 17, 0, 0}},
    {"catmark_pawn", {601, 588, 120, 0}}, {"catmark_pole64", {129, 128, 0, 0}},
    {"catmark_pyramid", {5, 5, 0, 0}}, {"catmark_pyramid_creases0", {5, 5, 4, 0}},
    {"catmark_pyramid_creases1", {5, 5, 4, 2}}, {"catmark_righthanded", {436, 434, 0, 0}},
    {"catmark_rook", {768, 777, 280, 0}}, {"catmark_single_crease", {105, 80, 36, 0}},
    {"catmark_smoothtris0", {42, 80, 0, 0}}, {"catmark_tent", {16, 9, 0, 0}},
    {"catmark_tent_creases0", {16, 9, 2, 0}}, {"catmark_toroidal_tet", {20, 24, 0, 0}},
    {"catmark_torus", {32, 32, 0, 0}}, {"catmark_torus_creases0", {32, 32, 8, 0}},
    {"catmark_torus_creases1", {32, 32, 9, 0}}, {"catmark_xord_interior", {151, 71, 0, 0}},
    {"loop_cube", {14, 24, 0, 0}}, {"loop_cube_creases0", {8, 12, 2, 0}},
    {"loop_cube_creases1", {8, 12, 12, 0}}, {"loop_icos_semisharp", {48, 80, 15, 2}},
    {"loop_icosahedron", {12, 20, 0, 0}}, {"loop_tetrahedron", {4, 4, 0, 0}},
    {"loop_triangle_edgecorner", {48, 49, 0, 0}}, {"loop_triangle_edgeonly", {36, 34, 0, 5}},
    {"loop_xord_interior", {78, 69, 0, 0}},
};
// clang-format on

TEST(OpenSubdivShapes, EveryShapeReadsWithTheTableCountsAndRewritesIdentically) {
  REQUIRE_DATA();
  std::size_t n = 0;
  for (const auto& entry : fs::directory_iterator(kData / "opensubdiv")) {
    if (entry.path().extension() != ".obj") continue;
    const std::string stem = entry.path().stem().string();
    SCOPED_TRACE(stem);
    const CageDocument d = read_cage(entry.path().string());
    ASSERT_EQ(d.format, CageFormat::Obj);
    ASSERT_TRUE(kShapes.count(stem));
    const ShapeRow& row = kShapes.at(stem);
    EXPECT_EQ(d.cage.name, stem);
    EXPECT_EQ(d.cage.num_vertices(), std::size_t(row.v));
    EXPECT_EQ(d.cage.topology.num_faces(), std::size_t(row.f));
    EXPECT_EQ(d.cage.tags.creases.size(), std::size_t(row.creases));
    EXPECT_EQ(d.cage.tags.corners.size(), std::size_t(row.corners));
    EXPECT_TRUE(d.cage.tags.scheme_given);
    const Scheme want = stem.rfind("loop_", 0) == 0       ? Scheme::Loop
                        : stem.rfind("bilinear_", 0) == 0 ? Scheme::Bilinear
                                                          : Scheme::CatmullClark;
    EXPECT_EQ(d.cage.tags.scheme, want);
    EXPECT_EQ(rewrite_positions(d, d.cage.positions), d.source);
    ++n;
  }
  EXPECT_EQ(n, 45u);
}

TEST(OpenSubdivShapes, TagValuesOfChosenShapes) {
  REQUIRE_DATA();
  const auto hole = read_cage((kData / "opensubdiv/catmark_hole_test2.obj").string());
  // "t hole 4/0/0 5 6 9 10", "t interpolateboundary 1/0/0 1", "t crease 2/1/0 6 7 7.5"
  EXPECT_EQ(hole.cage.tags.holes, (std::vector<std::uint32_t>{5, 6, 9, 10}));
  EXPECT_EQ(hole.cage.tags.boundary, BoundaryInterpolation::EdgeAndCorner);
  EXPECT_EQ(tag_list(hole.cage.tags), "6-7:7.5 |");

  const auto inf = read_cage((kData / "opensubdiv/catmark_cubes_infsharp.obj").string());
  // "t corner 1/1/0  0  10.0", "t crease 2/1/0  24 25   0.1", "t interpolateboundary 1/0/0 2"
  EXPECT_TRUE(contains(tag_list(inf.cage.tags), " 18-20:10 24-25:0.1 25-27:10 ") &&
              contains(tag_list(inf.cage.tags), "| 0:10"))
      << tag_list(inf.cage.tags);
  EXPECT_EQ(inf.cage.tags.boundary, BoundaryInterpolation::EdgeOnly);

  EXPECT_EQ(read_cage((kData / "opensubdiv/catmark_edgenone.obj").string()).cage.tags.boundary,
            BoundaryInterpolation::None);
  // No interpolateboundary tag: SubdivTags' default (OpenSubdiv's EDGE_ONLY).
  EXPECT_EQ(read_cage((kData / "opensubdiv/catmark_bishop.obj").string()).cage.tags.boundary,
            BoundaryInterpolation::EdgeOnly);
  // "t smoothtriangles 0/0/1 catmark" keeps OpenSubdiv's TRI_SUB_CATMARK.
  EXPECT_FALSE(read_cage((kData / "opensubdiv/catmark_smoothtris0.obj").string())
                   .cage.tags.smooth_triangles);
}

TEST(OpenSubdivShapes, BrokenCagesAreRefusedWithTheReason) {
  REQUIRE_DATA();
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"opensubdiv/nonmanifold/catmark_nonman_bareverts.obj", "isolated vertex"},
      {"opensubdiv/nonmanifold/catmark_nonman_edges.obj", "degenerate"},
      {"opensubdiv/nonmanifold/loop_nonman_edges.obj", "degenerate"},
      {"draco-testdata/deg_faces.obj", "degenerate"},
      {"draco-testdata/inf_nan.obj", "non-finite"},
      {"draco-testdata/test_nm.obj", "isolated vertex"},
  };
  for (const auto& [file, reason] : cases) {
    SCOPED_TRACE(file);
    const std::string path =
        (kData / file).string();  // clang: no structured binding in lambdas (C++17)
    const std::string msg = input_error_of([&] { read_cage(path); });
    EXPECT_TRUE(contains(msg, reason)) << msg;
    EXPECT_TRUE(contains(msg, fs::path(file).stem().string() + " (OBJ)")) << msg;
  }
}

// Non-manifold but sound polygons are read as they are (embed marks their manifold split).
TEST(OpenSubdivShapes, NonManifoldCagesAreReadAsTheyAre) {
  REQUIRE_DATA();
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"opensubdiv/nonmanifold/catmark_fan.obj", "traverse edge (7, 8) in the same direction"},
      {"draco-testdata/non_manifold_wrap.obj", "traverse edge (0, 1) in the same direction"},
  };
  for (const auto& [file, defect] : cases) {
    SCOPED_TRACE(file);
    const CageDocument d = read_cage((kData / file).string());
    EXPECT_TRUE(contains(manifold_problem(d.cage.topology), defect))
        << manifold_problem(d.cage.topology);
    const ManifoldSplit s = manifold_split(d.cage.topology);
    EXPECT_FALSE(s.identity());
    EXPECT_EQ(manifold_problem(s.topology), "");
  }
}

// ---- lossless rewrite on real files -------------------------------------------------------------

// clang-format off
// OFF, binary PLY (CR header, colours, material element), ASCII PLY and OBJ files.
const std::vector<std::string> kRewriteFiles = {
    "libigl-tutorial-data/bunny.off", "libigl-tutorial-data/cube.off",
    "libigl-tutorial-data/decimated-knight.off", "libigl-tutorial-data/fandisk.off",
    "draco-testdata/Box.ply", "draco-testdata/cube_att.ply", "draco-testdata/cube_quads.ply",
    "draco-testdata/test_pos_color.ply", "draco-testdata/test_pos_color_ascii.ply",
    "draco-testdata/cube_quads.obj", "libigl-tutorial-data/horse_quad.obj",
    "opensubdiv/catmark_bishop.obj"};
// clang-format on

// Unchanged positions give identical bytes; moved ones change only the coordinate tokens.
TEST(Rewrite, RealFilesKeepEveryByteButTheCoordinates) {
  REQUIRE_DATA();
  for (const auto& file : kRewriteFiles) {
    SCOPED_TRACE(file);
    const CageDocument d = read_cage((kData / file).string());
    EXPECT_EQ(rewrite_positions(d, d.cage.positions), d.source);
    const Positions q = moved(d.cage.positions, 17);
    const std::string out = rewrite_positions(d, q);
    EXPECT_NE(out, d.source);
    const CageDocument e = parse_cage(out, d.format, d.cage.name);
    EXPECT_EQ(e.cage.topology, d.cage.topology);
    EXPECT_TRUE(e.cage.tags == d.cage.tags);
    EXPECT_EQ(non_coordinate_bytes(e, out), non_coordinate_bytes(d, d.source));
    const bool float_binary =
        !d.coordinate_slots()[0].text && d.coordinate_slots()[0].type == ScalarType::Float32;
    // Text: shortest round-trip decimals come back exactly (so within 1e-15 relative); float
    // PLY: the float nearest to each new value (within 2^-24 relative).
    double worst = 0;
    std::size_t inexact = 0;
    for (Eigen::Index i = 0; i < q.rows(); ++i)
      for (int c = 0; c < 3; ++c) {
        const double got = e.cage.positions(i, c), want = q(i, c);
        worst = std::max(worst, std::abs(got - want) / std::max(1e-300, std::abs(want)));
        inexact += got != (float_binary ? double(float(want)) : want);
      }
    EXPECT_LE(worst, float_binary ? 6e-8 : 1e-15);
    EXPECT_EQ(inexact, 0u);
  }
}

// ---- fresh serialisation ------------------------------------------------------------------------

void expect_same_cage(const Cage& a, const Cage& b, bool with_tags) {
  EXPECT_EQ(a.topology, b.topology);
  ASSERT_EQ(a.positions.rows(), b.positions.rows());
  EXPECT_TRUE(a.positions == b.positions) << "positions must survive exactly";
  if (with_tags) {
    EXPECT_TRUE(a.tags == b.tags);
    EXPECT_EQ(a.tags.scheme_given, b.tags.scheme_given);
  }
}

TEST(Serialize, RoundTripsThroughEveryFormat) {
  REQUIRE_DATA();
  for (const char* file : {"opensubdiv/catmark_bishop.obj", "opensubdiv/catmark_hole_test2.obj",
                           "opensubdiv/loop_icos_semisharp.obj", "opensubdiv/catmark_nonquads.obj",
                           "libigl-tutorial-data/decimated-knight.off"}) {
    SCOPED_TRACE(file);
    const Cage cage = read_cage((kData / file).string()).cage;
    // A neutral name: the scheme must come from our comment, not the file-name prefix.
    const auto obj =
        parse_cage(serialize_cage(cage, CageFormat::Obj), CageFormat::Obj, "roundtrip");
    expect_same_cage(cage, obj.cage, true);
    const auto off =
        parse_cage(serialize_cage(cage, CageFormat::Off), CageFormat::Off, "roundtrip");
    expect_same_cage(cage, off.cage, false);
    EXPECT_FALSE(off.cage.tags.scheme_given);
    for (bool binary : {true, false}) {
      SerializeOptions o;
      o.ply_binary = binary;
      const auto ply =
          parse_cage(serialize_cage(cage, CageFormat::Ply, o), CageFormat::Ply, "roundtrip");
      expect_same_cage(cage, ply.cage, false);
    }
  }
}

TEST(Serialize, ObjWritesEveryTagKind) {
  Cage c;
  c.name = "t";
  c.topology.num_vertices = 4;
  c.topology.face_sizes = {3, 3, 3, 3};
  c.topology.face_vertices = {0, 2, 1, 0, 1, 3, 1, 2, 3, 0, 3, 2};
  c.positions.resize(4, 3);
  c.positions << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0.1, 0.2, 1.0 / 3.0;
  c.tags.scheme = Scheme::Loop;
  c.tags.scheme_given = true;
  c.tags.boundary = BoundaryInterpolation::None;
  c.tags.smooth_triangles = true;
  c.tags.creases = {{0, 1, 2.5}, {1, 3, 10}};
  c.tags.corners = {{2, 0.25}};
  c.tags.holes = {3};
  const std::string text = serialize_cage(c, CageFormat::Obj);
  EXPECT_TRUE(contains(text, "# cagemark scheme: loop\n")) << text;
  EXPECT_TRUE(contains(text, "v 0.1 0.2 0.3333333333333333\nf 1 3 2\n")) << text;
  EXPECT_TRUE(contains(text,
                       "t interpolateboundary 1/0/0 0\nt smoothtriangles 0/0/1 smooth\n"
                       "t crease 2/1/0 0 1 2.5\nt crease 2/1/0 1 3 10\n"
                       "t corner 1/1/0 2 0.25\nt hole 1/0/0 3\n"))
      << text;
  expect_same_cage(c, parse_cage(text, CageFormat::Obj, "any").cage, true);
  EXPECT_TRUE(format_keeps_tags(CageFormat::Obj));
  EXPECT_FALSE(format_keeps_tags(CageFormat::Ply));
}

// ---- inline OBJ ---------------------------------------------------------------------------------

const char* kTetObj =
    "# a tetrahedron with every face-corner form\r\nmtllib tet.mtl\r\no tet\r\nv 0 0 0\r\n"
    "v 1.0000 0 0 1.0\r\nv 0 1 0 0.5 0.5 0.5\r\n"
    "v +0 0 1e0   # trailing comment\r\n"
    "vt 0 0\r\nvt 1 0\r\nvt 0 1\r\nvn 0 0 1\r\ng side\r\ns 1\r\nusemtl red\r\n"
    "f 1/1/1 3/3/1 2/2/1\r\nf 1//1 2//1 4//1\r\n"
    "f -3/-2 -2/-1 -1/-3\r\n"  // 2 3 4
    "f 1 4 3\r\n"
    "t crease 3/2/0 0 1 2 1.5 2.5\r\n"  // a chain: edges (0,1) (1,2)
    "t crease 4/2/0 0 3 2 3 4 -1\r\n"   // two pairs: (0,3) s4, (2,3) s clamped to 0
    "t corner 2/2/0 1 3 3 5\r\n"
    "t creasemethod 0/0/1 chaikin\r\nt facevaryinginterpolateboundary 1/0/0 1\r\n"
    "t interpolateboundary 1/0/0 1\r\n"
    "# cagemark scheme: bilinear\r\n";

TEST(Obj, EveryStatementFormAndTagForm) {
  const CageDocument d = parse_cage(kTetObj, CageFormat::Obj, "catmark_tet");
  EXPECT_EQ(d.cage.num_vertices(), 4u);
  EXPECT_EQ(d.cage.topology.face_vertices,
            (std::vector<std::uint32_t>{0, 2, 1, 0, 1, 3, 1, 2, 3, 0, 3, 2}));
  EXPECT_EQ(d.cage.positions(1, 0), 1.0);
  EXPECT_EQ(d.cage.positions(3, 2), 1.0);
  const auto& t = d.cage.tags;
  EXPECT_EQ(t.scheme, Scheme::Bilinear) << "our comment wins over the file-name prefix";
  EXPECT_TRUE(t.scheme_given);
  EXPECT_EQ(t.boundary, BoundaryInterpolation::EdgeAndCorner);
  EXPECT_EQ(tag_list(t), "0-1:1.5 1-2:2.5 0-3:4 2-3:0 | 1:3 3:5");
  EXPECT_EQ(rewrite_positions(d, d.cage.positions), d.source);

  Positions q = d.cage.positions;
  q(1, 0) = 0.125;
  q(3, 2) = -2.75;
  const std::string out = rewrite_positions(d, q);
  EXPECT_TRUE(contains(out, "v 0.125 0 0 1.0\r\n"));
  EXPECT_TRUE(contains(out, "v +0 0 -2.75   # trailing comment\r\n"));
  EXPECT_EQ(out.size(), d.source.size() - 6 + 5 - 3 + 5);
  // Without our comment the file-name prefix decides; without either, nothing is given.
  const std::string plain = out.substr(0, out.find("# cagemark scheme"));
  EXPECT_EQ(parse_cage(plain, CageFormat::Obj, "loop_tet").cage.tags.scheme, Scheme::Loop);
  EXPECT_FALSE(parse_cage(plain, CageFormat::Obj, "tet").cage.tags.scheme_given);
  // Rewrites need one finite row per vertex.
  EXPECT_THROW(rewrite_positions(d, Positions::Zero(3, 3)), UsageError);
  q(0, 0) = std::nan("");
  EXPECT_THROW(rewrite_positions(d, q), UsageError);
}

TEST(Obj, MalformedInputNamesTheLine) {
  const std::string head = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {head + "f 1 2 9\n", "line 4: face references vertex 9"},
      {head + "f 1 2 0\n", "line 4: face uses vertex index 0"},
      {head + "f -4 -2 -1\n", "line 4: relative face index -4"},
      {head + "f 1 2\n", "line 4: face has 2 vertices"},
      {head + "f 1 2 3/x\n", "line 4: face corner '3/x'"},
      {"v 0 0\n", "line 1: vertex line needs"},
      {"v 0 zero 0\n", "line 1: vertex value 'zero'"},
      {head + "t crease 2/1/0 0 1\n", "line 4: 'crease' tag declares"},
      {head + "t crease 3/1/0 0 1 2 1\n", "line 4: 'crease' tag has 3 vertex indices"},
      {head + "t crease 2/1/0 0 -1 1\n", "line 4: 'crease' tag index -1"},
      {head + "t crease 2/1/0 0 1 nan\n", "line 4: 'crease' tag sharpness is not finite"},
      {head + "t hole 1000000000/0/0 1\n", "line 4: 'hole' tag declares"},
      {head + "t interpolateboundary 1/0/0 7\n", "line 4: 'interpolateboundary'"},
      {head + "t smoothtriangles 0/0/1 wobbly\n", "line 4: 'smoothtriangles'"},
      {head + "t corner x 1\n", "line 4: 'corner' tag needs its argument counts"},
      {head + "f 1 2 3 \\\n", "line 4: ends with '\\'"},
      {head + "# cagemark scheme: butterfly\nf 1 2 3\n", "line 4: unknown scheme 'butterfly'"},
      {head + "42 is not a keyword\n", "line 4: '42' is not an OBJ statement"},
      {head + std::string("f 1 2 3\n\x01\x02", 10), "line 5: contains the control byte '\\x01'"},
      {head + "f 1 2 3\nt crease 2/1/0 0 5 1\n", "crease (0, 5) references a vertex beyond"},
  };
  for (const auto& [text, expected] : cases) {
    SCOPED_TRACE(text);
    const std::string& input = text;  // clang: no structured binding in lambdas (C++17)
    const std::string msg = input_error_of([&] { parse_cage(input, CageFormat::Obj, "bad"); });
    EXPECT_TRUE(contains(msg, "bad (OBJ)")) << msg;
    EXPECT_TRUE(contains(msg, expected)) << msg;
  }
}

// ---- inline OFF ---------------------------------------------------------------------------------

TEST(Off, VariantsCommentsAndColoursAreKept) {
  const std::string coff =
      "COFF # coloured\n4 4 6\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 255\n"
      "# the apex\n0 0 1 9 9 9 255\n"
      "3 0 2 1 0.5 0.5 0.5\n3 0 1 3\n3 1 2 3\n3 0 3 2\n";
  const CageDocument d = parse_cage(coff, CageFormat::Off, "tet");
  EXPECT_EQ(d.cage.num_vertices(), 4u);
  EXPECT_EQ(d.cage.topology.face_vertices[1], 2u);
  EXPECT_FALSE(d.cage.tags.scheme_given);
  EXPECT_EQ(rewrite_positions(d, d.cage.positions), coff);
  Positions q = d.cage.positions;
  q(3, 2) = 1.5;
  EXPECT_TRUE(contains(rewrite_positions(d, q), "\n0 0 1.5 9 9 9 255\n"));
  // Counts on the header line.
  const std::string inline_counts =
      "OFF 4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 2\n";
  EXPECT_EQ(parse_cage(inline_counts, CageFormat::Off, "t").cage.topology, d.cage.topology);
}

TEST(Off, MalformedInputIsRefused) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"4OFF\n1 1 0\n", "4D or n-dimensional"},
      {"OFF BINARY\n", "binary OFF is not supported"},
      {"PFF\n", "not 'OFF'"},
      {"OFF\n1000000000 1 0\n0 0 0\n", "declares 1000000000 vertices"},
      {"OFF\n3 1 0\n0 0 0\n1 0 0\n", "ends after 2 of the 3 declared vertices"},
      {"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n",
       "line 6: face vertex '3' is not an index in [0, 3)"},
      {"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1\n", "line 6: face declares 3 vertices but lists 2"},
      {"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 x\n3 0 1 2\n", "line 5: vertex coordinate 'x'"},
      {"OFF\n-3 1 0\n", "line 2: the vertex count '-3'"},
  };
  for (const auto& [text, expected] : cases) {
    SCOPED_TRACE(text);
    const std::string& input = text;  // clang: no structured binding in lambdas (C++17)
    const std::string msg = input_error_of([&] { parse_cage(input, CageFormat::Off, "bad"); });
    EXPECT_TRUE(contains(msg, expected)) << msg;
  }
}

// ---- inline PLY ---------------------------------------------------------------------------------

// Big-endian tetrahedron with mixed coordinate types, an extra vertex property, an extra face
// list and an unknown element, written by hand.
std::string big_endian_tet() {
  std::string h =
      "ply\rformat binary_big_endian 1.0\rcomment hand made, CR line ends\r"
      "element vertex 4\rproperty uchar flag\rproperty float x\rproperty double y\r"
      "property short z\r"
      "element face 4\rproperty list uchar ushort vertex_index\rproperty list uchar float uv\r"
      "element edge 1\rproperty int a\rproperty int b\rend_header\r";
  auto be = [&](const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i)
      h += static_cast<char>(b[n - 1 - i]);  // host is little-endian
  };
  for (int i = 0; i < 4; ++i) {
    const float x = i == 1;
    const double y = i == 2;
    const std::int16_t z = i == 3 ? 3 : 0;
    h += '\x0a';  // flag: a '\n' byte right after "end_header\r" must not be taken as a line end
    be(&x, 4), be(&y, 8), be(&z, 2);
  }
  const std::uint16_t f[4][3] = {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}};
  for (auto& face : f) {
    h += '\x03';
    for (auto v : face) be(&v, 2);
    h += '\x01';
    const float uv = 0.5f;
    be(&uv, 4);
  }
  const std::int32_t ab[2] = {0, 1};
  be(&ab[0], 4), be(&ab[1], 4);
  return h;
}

TEST(Ply, BigEndianMixedTypesRoundTripInPlace) {
  const std::uint16_t probe = 1;
  unsigned char first;
  std::memcpy(&first, &probe, 1);
  if (first != 1) GTEST_SKIP() << "the hand-made file assumes a little-endian host";
  const std::string bytes = big_endian_tet();
  const CageDocument d = parse_cage(bytes, CageFormat::Ply, "tet");
  EXPECT_EQ(d.cage.topology.face_vertices,
            (std::vector<std::uint32_t>{0, 2, 1, 0, 1, 3, 1, 2, 3, 0, 3, 2}));
  EXPECT_EQ(d.cage.positions(1, 0), 1.0);
  EXPECT_EQ(d.cage.positions(2, 1), 1.0);
  EXPECT_EQ(d.cage.positions(3, 2), 3.0);
  EXPECT_EQ(d.coordinate_slots()[2].type, ScalarType::Int16);
  EXPECT_EQ(d.coordinate_slots()[0].offset, bytes.find("end_header\r") + 12);
  EXPECT_EQ(rewrite_positions(d, d.cage.positions), bytes);
  Positions q = d.cage.positions;
  q(1, 0) = 0.1;  // float
  q(2, 1) = 0.1;  // double
  q(3, 2) = 7.4;  // short: rounded to 7
  const std::string out = rewrite_positions(d, q);
  ASSERT_EQ(out.size(), bytes.size());
  const CageDocument e = parse_cage(out, CageFormat::Ply, "tet");
  EXPECT_EQ(e.cage.positions(1, 0), double(0.1f));
  EXPECT_EQ(e.cage.positions(2, 1), 0.1);
  EXPECT_EQ(e.cage.positions(3, 2), 7.0);
  q(3, 2) = 1e6;
  EXPECT_THROW(rewrite_positions(d, q), UsageError);
}

const char* kAsciiPly =
    "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float "
    "z\n"
    "element face 4\nproperty list uchar int vertex_indices\nend_header\n"
    "0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 2\n";

TEST(Ply, HostileInputIsAnInputError) {
  const std::string tet(kAsciiPly);
  auto with = [&](const std::string& from, const std::string& to) {
    std::string s = tet;
    s.replace(s.find(from), from.size(), to);
    return s;
  };
  const std::vector<std::pair<std::string, std::string>> cases = {
      {with("vertex 4", "vertex 1000000000000"), "declares 1000000000000 'vertex' elements"},
      {with("3 0 3 2", "3 0 3 9"), "face 3 references vertex 9"},
      {with("3 0 3 2", "3 0 3 -2"), "invalid vertex index -2"},
      {with("3 0 3 2", "3 0 3"), "ends early"},
      {with("0 0 1\n", "0 0 q\n"), "line 13: 'q' is not a number"},
      {with("0 0 1\n", "0 0 nan\n"), "non-finite"},
      {with("3 0 3 2\n", "3 0 3 2\n7 7\n"), "unexpected data"},
      {with("format ascii", "format morse"), "unknown PLY format 'morse'"},
      {with("property float z", "property quad z"), "unknown PLY property type 'quad'"},
      {with("property float z", "property float w"), "needs a scalar 'z' property"},
      {with("vertex_indices", "corners"), "needs an integer list property 'vertex_indices'"},
      {with("end_header", "end_of_it"), "unknown PLY header line"},
      {"ply\nformat ascii 1.0\n", "no 'end_header'"},
      {"plyformat", "does not start with the PLY magic"},
  };
  for (const auto& [text, expected] : cases) {
    SCOPED_TRACE(text);
    const std::string& input = text;  // clang: no structured binding in lambdas (C++17)
    const std::string msg = input_error_of([&] { parse_cage(input, CageFormat::Ply, "bad"); });
    EXPECT_TRUE(contains(msg, expected)) << msg;
  }
  // Binary with a list length of 2^32-1 in a tiny file.
  std::string bin =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\nproperty list uint int vertex_indices\n"
      "end_header\n";
  bin += std::string(36, '\0') + "\xff\xff\xff\xff" + std::string(12, '\0');
  EXPECT_TRUE(contains(input_error_of([&] { parse_cage(bin, CageFormat::Ply, "bad"); }),
                       "declares 4294967295 vertices but the file ends first"));
}

TEST(Ply, EveryTruncationOfABinaryFileIsRefused) {
  REQUIRE_DATA();
  const std::string bytes = read_file((kData / "draco-testdata/test_pos_color.ply").string());
  std::size_t refused = 0;
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    const std::string cut =
        input_error_of([&] { parse_cage(bytes.substr(0, n), CageFormat::Ply, "cut"); });
    refused += !cut.empty();
  }
  EXPECT_EQ(refused, bytes.size());
}

// Random and mutated bytes: any outcome but a crash or a non-cagemark exception.
TEST(Hostile, GarbageAndMutationsNeverEscapeAsOtherErrors) {
  DetRng rng(2024);
  const std::string seeds[] = {
      kTetObj, kAsciiPly, big_endian_tet(),
      "OFF\n4 4 6\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 2\n"};
  const CageFormat formats[] = {CageFormat::Obj, CageFormat::Ply, CageFormat::Ply, CageFormat::Off};
  std::size_t parsed = 0, refused = 0;
  for (int trial = 0; trial < 1600; ++trial) {
    const int k = trial % 4;
    std::string s = seeds[k];
    if (trial % 8 < 4) {
      for (int m = 0; m < 1 + int(rng.below(4)); ++m) s[rng.below(s.size())] = char(rng.below(256));
    } else {
      s = std::string(1 + rng.below(300), '\0');
      for (auto& ch : s) ch = char(rng.below(256));
    }
    try {
      const CageDocument d = parse_cage(s, formats[k], "fuzz");
      EXPECT_EQ(rewrite_positions(d, d.cage.positions), s);
      ++parsed;
    } catch (const InputError&) {
      ++refused;
    }
  }
  EXPECT_EQ(parsed + refused, 1600u);
  EXPECT_GT(refused, 800u);
}

// ---- detection ----------------------------------------------------------------------------------

TEST(Detect, MagicCorrectsALyingExtension) {
  EXPECT_EQ(format_from_path("a.obj", kAsciiPly), CageFormat::Ply);
  EXPECT_EQ(format_from_path("a.obj", "ply\rformat binary_little_endian 1.0\r"), CageFormat::Ply);
  EXPECT_EQ(format_from_path("a.ply", "# comment\nOFF\n8 6 12\n"), CageFormat::Off);
  EXPECT_EQ(format_from_path("a.PLY", "COFF\n"), CageFormat::Off);
  EXPECT_EQ(format_from_path("a.off", "# exported\nv 0 0 0\n"), CageFormat::Obj);
  EXPECT_EQ(format_from_path("a.bin", "mtllib x.mtl\nv 0 0 0\n"), CageFormat::Obj);
  EXPECT_EQ(format_from_path("A.OBJ", ""), CageFormat::Obj);
  EXPECT_EQ(format_from_path("a.off", "garbage"), CageFormat::Off)
      << "no magic: the extension stands";
  EXPECT_THROW(format_from_path("a.obj", std::string("glTF\x02\0\0\0", 8)), InputError);
  EXPECT_THROW(format_from_path("a.ply", "DRACO\x02\x02"), InputError);
  EXPECT_THROW(format_from_path("a.obj", "#usda 1.0\n"), InputError);
  try {
    format_from_path("model.xyz", "hello");
    FAIL() << "an unknown extension with unknown content must be refused";
  } catch (const UsageError& e) {
    EXPECT_TRUE(contains(e.what(), ".obj, .off, .ply")) << e.what();
  }
}

TEST(Detect, ReadCageFollowsTheMagicOfAFileOnDisk) {
  const fs::path dir = fs::path(CAGEMARK_BINARY_DIR) / "test_formats_tmp";
  fs::create_directories(dir);
  const fs::path lying = dir / "tet.obj";
  write_file_atomic(lying.string(), kAsciiPly);
  const CageDocument d = read_cage(lying.string());
  EXPECT_EQ(d.format, CageFormat::Ply);
  EXPECT_EQ(d.cage.name, "tet");
  EXPECT_EQ(d.cage.num_vertices(), 4u);
  fs::remove_all(dir);
  EXPECT_THROW(read_cage(lying.string()), InputError) << "a missing file is an input error";
}

// OpenSubdiv names its OBJ cages by scheme (`loop_...`, `catmark_...`) and has no scheme field:
// a copy written under another name (`marked.obj` would read as Catmull-Clark) starts with the
// scheme comment; under a name with the same prefix, or when a comment gave the scheme, the
// bytes are the source's but for the coordinates.
TEST(Rewrite, AnObjWhoseNameGaveTheSchemeKeepsItUnderAnyName) {
  const fs::path dir = fs::path(CAGEMARK_BINARY_DIR) / "test_formats_scheme_tmp";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string obj =
      "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n";
  write_file_atomic((dir / "loop_tet.obj").string(), obj);
  write_file_atomic((dir / "said.obj").string(), "# cagemark scheme: loop\n" + obj);
  const std::unique_ptr<Asset> named = read_asset((dir / "loop_tet.obj").string());
  ASSERT_EQ(named->meshes.at(0).cage.tags.scheme, Scheme::Loop);
  Positions moved = named->meshes[0].cage.positions;
  moved(3, 2) = 2;
  const auto out = named->write((dir / "marked.obj").string(), {moved}, AssetWriteOptions{});
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].bytes.rfind("# cagemark scheme: loop\n", 0), 0u) << out[0].bytes;
  write_file_atomic(out[0].path, out[0].bytes);
  const CageDocument back = read_cage(out[0].path);
  EXPECT_EQ(back.cage.tags.scheme, Scheme::Loop);
  EXPECT_FALSE(back.scheme_from_name);
  EXPECT_EQ(back.cage.positions(3, 2), 2.0);
  // Same prefix: nothing added (the bytes differ from the source in the one coordinate only).
  const auto same = named->write((dir / "loop_marked.obj").string(), {moved}, AssetWriteOptions{});
  EXPECT_EQ(same[0].bytes,
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 2\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n");
  // The scheme from a comment: already in the bytes, nothing added.
  const std::unique_ptr<Asset> said = read_asset((dir / "said.obj").string());
  EXPECT_EQ(said->meshes.at(0).cage.tags.scheme, Scheme::Loop);
  EXPECT_EQ(said->write((dir / "copy.obj").string(), {}, AssetWriteOptions{})[0].bytes,
            "# cagemark scheme: loop\n" + obj);
  // No scheme at all (Catmull-Clark by default): nothing added either.
  write_file_atomic((dir / "plain.obj").string(), obj);
  EXPECT_EQ(read_asset((dir / "plain.obj").string())
                ->write((dir / "copy2.obj").string(), {}, AssetWriteOptions{})[0]
                .bytes,
            obj);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace cagemark
