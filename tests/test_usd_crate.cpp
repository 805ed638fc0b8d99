// USD as pipelines carry it: binary crate layers read and marked in place (only points bytes
// change), USDZ packages re-packed with members and alignment kept, layer stacks followed inside
// their folder and written to another, hostile crate and zip files refused with InputError.
#include <gtest/gtest.h>
#include <unistd.h>  // getpid: a temporary folder per test process

#include <cstring>
#include <filesystem>
#include <functional>

#include "cli_run.h"
#include "core/error.h"
#include "core/file_io.h"
#include "core/limits.h"
#include "core/prf.h"
#include "crate_builder.h"
#include "formats/asset.h"
#include "formats/usd/crate.h"
#include "formats/usd/crate_file.h"
#include "formats/usd/layer_stack.h"
#include "formats/usd/usda.h"
#include "formats/usd/usdz.h"
#include "mesh/manifold_split.h"
#include "mesh/mesh.h"
#include "test_env.h"

using namespace cagemark;
using test::CrateBuilder;
namespace fs = std::filesystem;

namespace {

const char* kRook = "usd/openchessset/assets/Rook/";
const char* kPawn = "usd/openchessset/assets/Pawn/";

std::string data(const std::string& rel) { return test::data_path(rel); }

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() /
                     ("cagemark_test_crate_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string input_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

/// Deterministic moves of every point by up to `amount`.
Positions moved(const Positions& p, std::uint64_t seed, double amount) {
  DetRng rng(seed);
  Positions q = p;
  for (Eigen::Index i = 0; i < q.rows(); ++i)
    for (int k = 0; k < 3; ++k) q(i, k) += rng.uniform(-amount, amount);
  return q;
}

/// The byte ranges in which a and b differ: [first, last] offsets; empty when equal.
std::vector<std::size_t> diff_offsets(const std::string& a, const std::string& b) {
  std::vector<std::size_t> d;
  for (std::size_t i = 0; i < a.size() && i < b.size(); ++i)
    if (a[i] != b[i]) d.push_back(i);
  return d;
}

/// A cube (8 points, 6 quads) as a crate layer, with optional extras on the mesh's attributes.
struct CubeOptions {
  bool samples_only = false;               ///< points given only as time samples
  std::vector<double> sample_times;        ///< time samples of points (moved copies)
  bool second_mesh_shares_points = false;  ///< /World/Other uses the same points array
  bool flag_points_compressed = false;
  int minor = 8;
};

const std::vector<float> kCubePoints = {-1, -1, -1, 1, -1, -1, 1, 1, -1, -1, 1, -1,
                                        -1, -1, 1,  1, -1, 1,  1, 1, 1,  -1, 1, 1};
const std::vector<std::int32_t> kCubeIndices = {0, 3, 2, 1, 4, 5, 6, 7, 0, 1, 5, 4,
                                                3, 7, 6, 2, 0, 4, 7, 3, 1, 2, 6, 5};

std::string cube_crate(const CubeOptions& o = {}) {
  CrateBuilder b;
  b.spec("/", CrateBuilder::kPseudoRoot, {{"defaultPrim", b.token("World")}});
  b.spec("/World", CrateBuilder::kPrim,
         {{"specifier", CrateBuilder::specifier(0)}, {"typeName", b.token("Xform")}});
  const auto mesh = [&](const std::string& path, std::uint64_t points_rep) {
    b.spec(path, CrateBuilder::kPrim,
           {{"specifier", CrateBuilder::specifier(0)}, {"typeName", b.token("Mesh")}});
    CrateBuilder::Fields pf{{"typeName", b.token("point3f[]")}};
    if (!o.samples_only) pf.push_back({"default", points_rep});
    if (!o.sample_times.empty()) {
      std::vector<std::pair<double, std::uint64_t>> s;
      for (double t : o.sample_times) {
        std::vector<float> p = kCubePoints;
        for (float& v : p) v *= static_cast<float>(1.0 + t);
        s.push_back({t, b.points(p)});
      }
      pf.push_back({"timeSamples", b.time_samples(s)});
    }
    b.spec(path + ".points", CrateBuilder::kAttribute, pf);
    b.spec(path + ".faceVertexCounts", CrateBuilder::kAttribute,
           {{"default", b.ints({4, 4, 4, 4, 4, 4}, true)}});
    b.spec(path + ".faceVertexIndices", CrateBuilder::kAttribute,
           {{"default", b.ints(kCubeIndices, true)}});
    b.spec(path + ".subdivisionScheme", CrateBuilder::kAttribute,
           {{"default", b.token("catmullClark")}});
    b.spec(path + ".interpolateBoundary", CrateBuilder::kAttribute,
           {{"default", b.token("edgeOnly")}});
    b.spec(path + ".cornerIndices", CrateBuilder::kAttribute, {{"default", b.ints({0, 6}, false)}});
    b.spec(path + ".cornerSharpnesses", CrateBuilder::kAttribute,
           {{"default", b.floats({2.5f, 10})}});
    b.spec(path + ".xformOpOrder", CrateBuilder::kAttribute,
           {{"default", b.token_vector({"xformOp:translate"})}});
    b.spec(path + ".xformOp:translate", CrateBuilder::kAttribute,
           {{"default",
             CrateBuilder::rep(23, false, true, false, 0x00030201)}});  // (1, 2, 3) inlined as int8
  };
  std::uint64_t pts = b.points(kCubePoints);
  if (o.flag_points_compressed) pts |= 1ull << 61;
  mesh("/World/Cube", pts);
  if (o.second_mesh_shares_points) mesh("/World/Other", pts);
  return b.finish(o.minor);
}

}  // namespace

// ---- codecs ------------------------------------------------------------------------------------

TEST(CrateBytes, LZ4FramingOneBlockOrChunksAndTheIntegerCoding) {
  const std::string label = "t";
  const usd::crate::Cursor where("", 0, &label);
  std::string raw;
  for (int i = 0; i < 5000; ++i) raw += static_cast<char>('a' + (i * 7) % 13);
  const std::string one = usd::crate::lz4_compress(raw);
  EXPECT_EQ(one[0], '\0');
  EXPECT_EQ(usd::crate::lz4_decompress(one, raw.size(), where, "x"), raw);
  // Two chunks: count byte 2, then an int32 size before each raw LZ4 block.
  const std::string a = usd::crate::lz4_compress(raw.substr(0, 3000)).substr(1);
  const std::string b = usd::crate::lz4_compress(raw.substr(3000)).substr(1);
  const auto i32 = [](std::size_t n) {
    const auto v = static_cast<std::int32_t>(n);
    return std::string(reinterpret_cast<const char*>(&v), 4);
  };
  const std::string two = std::string(1, '\2') + i32(a.size()) + a + i32(b.size()) + b;
  EXPECT_EQ(usd::crate::lz4_decompress(two, raw.size(), where, "x"), raw);
  EXPECT_THROW(usd::crate::lz4_decompress(two.substr(0, two.size() - 3), raw.size(), where, "x"),
               InputError);
  EXPECT_THROW(usd::crate::lz4_decompress(std::string(1, '\x80') + a, 3000, where, "x"),
               InputError);  // 128 chunks
  EXPECT_THROW(usd::crate::lz4_decompress(one, raw.size() + 1, where, "x"),
               InputError);  // size that lies
  const std::vector<std::uint32_t> v = {0, 5, 4, 4000000000u, 7, 7, 7, 7, 7, 1u << 31, 3};
  EXPECT_EQ(usd::crate::decode_ints32(usd::crate::encode_ints32(v), v.size(), where, "x"), v);
  EXPECT_THROW(usd::crate::decode_ints32(usd::crate::encode_ints32(v), v.size() + 40, where, "x"),
               InputError);
  EXPECT_TRUE(usd::crate::decode_ints32("", 0, where, "x").empty());
}

// ---- real crate layers ------------------------------------------------------------------------

TEST(CrateData, RookGeometryIsOneLeftHandedCatmullClarkMesh) {
  CAGEMARK_REQUIRE_DATA(std::string(kRook) + "Rook_geom.usd");
  const CrateDocument d =
      parse_crate(read_file(data(std::string(kRook) + "Rook_geom.usd")), "Rook_geom.usd");
  EXPECT_EQ(d.version, "0.8.0");
  ASSERT_EQ(d.meshes.size(), 1u);
  const CrateMesh& m = d.meshes[0];
  EXPECT_EQ(m.path, "/Rook/Geom/Render");
  EXPECT_EQ(m.specifier, "def");
  ASSERT_TRUE(m.has_cage) << m.unmarkable;
  EXPECT_TRUE(m.unmarkable.empty());
  // What TinyUSDZ (an independent reader) prints for this layer: 15270 points, 15264 quads,
  // first point (-0.005555967, 0.00082215058, 0), first face 12 8574 2862 8581, last face
  // 15269 13349 15266 11669, orientation leftHanded.
  EXPECT_EQ(m.cage.num_vertices(), 15270u);
  EXPECT_EQ(m.cage.topology.num_faces(), 15264u);
  EXPECT_FLOAT_EQ(static_cast<float>(m.cage.positions(0, 0)), -0.005555967f);
  EXPECT_FLOAT_EQ(static_cast<float>(m.cage.positions(0, 1)), 0.00082215058f);
  EXPECT_EQ(m.cage.positions(0, 2), 0.0);
  EXPECT_TRUE(m.left_handed);
  const auto& fv = m.cage.topology.face_vertices;
  // Left-handed faces keep their first index and reverse the rest.
  EXPECT_EQ((std::vector<std::uint32_t>(fv.begin(), fv.begin() + 4)),
            (std::vector<std::uint32_t>{12, 8581, 2862, 8574}));
  EXPECT_EQ((std::vector<std::uint32_t>(fv.end() - 4, fv.end())),
            (std::vector<std::uint32_t>{15269, 11669, 15266, 13349}));
  EXPECT_EQ(m.cage.tags.scheme, Scheme::CatmullClark);
  EXPECT_TRUE(m.cage.tags.scheme_given);
  EXPECT_EQ(m.cage.tags.boundary, BoundaryInterpolation::EdgeAndCorner);
  ASSERT_EQ(m.points.size(), 1u);
  EXPECT_EQ(m.points[0].type, ScalarType::Float32);
  EXPECT_FALSE(m.animated);
}

TEST(CrateData, PawnReadsItsTopAndItsNonManifoldBody) {
  CAGEMARK_REQUIRE_DATA(std::string(kPawn) + "Pawn_geom.usd");
  const auto a = read_asset(data(std::string(kPawn) + "Pawn_geom.usd"));
  EXPECT_EQ(a->format, AssetFormat::Usdc);
  ASSERT_EQ(a->meshes.size(), 2u);
  EXPECT_EQ(a->meshes[0].label, "/Pawn/Geom_Body/Render");
  EXPECT_EQ(a->meshes[0].cage.num_vertices(), 21354u);
  EXPECT_EQ(a->meshes[1].label, "/Pawn/Geom_Top/Render");
  EXPECT_EQ(a->meshes[1].cage.num_vertices(), 1106u);
  EXPECT_EQ(a->meshes[1].where, (nlohmann::json{{"prim_path", "/Pawn/Geom_Top/Render"}}));
  EXPECT_TRUE(dynamic_cast<const CrateAsset&>(*a).refused.empty());
  // The body is no 2-manifold (embed marks its manifold split); the top is one.
  EXPECT_NE(manifold_problem(a->meshes[0].cage.topology)
                .find("edge (14091, 14090) is shared by more than two faces"),
            std::string::npos)
      << manifold_problem(a->meshes[0].cage.topology);
  EXPECT_EQ(manifold_problem(a->meshes[1].cage.topology), "");
  const ManifoldSplit split = manifold_split(a->meshes[0].cage.topology);
  EXPECT_GT(split.non_manifold_edges, 0u);
  EXPECT_EQ(manifold_problem(split.topology), "");
}

// ---- marking in place -------------------------------------------------------------------------

TEST(CrateWrite, MarkedRookDiffersOnlyInItsPointsBytes) {
  CAGEMARK_REQUIRE_DATA(std::string(kRook) + "Rook_geom.usd");
  const std::string src = read_file(data(std::string(kRook) + "Rook_geom.usd"));
  const CrateDocument d = parse_crate(src, "Rook_geom.usd");
  const CrateMesh& m = d.meshes[0];
  EXPECT_EQ(rewrite_crate_points(d, {0}, {Positions()}), src);
  EXPECT_EQ(rewrite_crate_points(d, {0}, {m.cage.positions}), src);
  const Positions p = moved(m.cage.positions, 7, 1e-4);
  const std::string out = rewrite_crate_points(d, {0}, {p});
  ASSERT_EQ(out.size(), src.size());
  const std::vector<std::size_t> diff = diff_offsets(src, out);
  ASSERT_GT(diff.size(), 15270u);  // nearly every x, y and z moved
  const std::uint64_t begin = m.points[0].offset, end = begin + 12 * 15270;
  EXPECT_GE(diff.front(), begin);
  EXPECT_LT(diff.back(), end);
  const CrateDocument back = parse_crate(out, "marked.usd");
  ASSERT_TRUE(back.meshes[0].has_cage);
  EXPECT_EQ(back.meshes[0].cage.topology, m.cage.topology);
  for (Eigen::Index i = 0; i < p.rows(); ++i)
    for (int k = 0; k < 3; ++k)
      ASSERT_EQ(back.meshes[0].cage.positions(i, k),
                static_cast<double>(static_cast<float>(p(i, k))));
  EXPECT_THROW(rewrite_crate_points(d, {0}, {Positions::Zero(3, 3)}), UsageError);
  Positions bad = p;
  bad(3, 1) = std::nan("");
  EXPECT_THROW(rewrite_crate_points(d, {0}, {bad}), UsageError);
  bad(3, 1) = 1e39;  // beyond float
  EXPECT_THROW(rewrite_crate_points(d, {0}, {bad}), UsageError);
}

TEST(CrateWrite, WritingAsDotUsdKeepsTheCrateAndUsdcIsTheSame) {
  CAGEMARK_REQUIRE_DATA(std::string(kPawn) + "Pawn_geom.usd");
  const auto a = read_asset(data(std::string(kPawn) + "Pawn_geom.usd"));
  const Positions p = moved(a->meshes[0].cage.positions, 3, 1e-4);
  const auto usd = write_asset_as(*a, "x/marked.usd", {p}, {});
  const auto usdc = write_asset_as(*a, "x/marked.usdc", {p}, {});
  ASSERT_EQ(usd.size(), 1u);
  EXPECT_EQ(usd[0].bytes.substr(0, 8), "PXR-USDC");
  EXPECT_EQ(usd[0].bytes, usdc[0].bytes);
  // A fresh crate is not written: another format's cages go to .usda.
  EXPECT_THROW(serialize_asset({a->meshes[0].cage}, AssetFormat::Usdc, "y.usdc"), UsageError);
}

// ---- built layers: versions, time samples, shared arrays -------------------------------------

TEST(CrateBuilt, VersionsFromSevenToTenAreReadOthersRefusedByName) {
  for (int minor : {7, 8, 9, 10}) {
    CubeOptions o;
    o.minor = minor;
    const CrateDocument d = parse_crate(cube_crate(o), "cube.usdc");
    EXPECT_EQ(d.version, "0." + std::to_string(minor) + ".0");
    ASSERT_EQ(d.meshes.size(), 1u);
    ASSERT_TRUE(d.meshes[0].has_cage) << d.meshes[0].unmarkable;
    EXPECT_EQ(d.meshes[0].cage.num_vertices(), 8u);
  }
  for (int minor : {4, 6, 11, 12}) {
    CubeOptions o;
    o.minor = minor;
    const std::string e = input_error([&] { parse_crate(cube_crate(o), "cube.usdc"); });
    EXPECT_NE(e.find("crate version 0." + std::to_string(minor) +
                     ".0 is not read by cagemark (it reads 0.7.0 to 0.10.x)"),
              std::string::npos)
        << e;
  }
  std::string major = cube_crate();
  major[8] = 1;
  EXPECT_NE(input_error([&] { parse_crate(major, "cube.usdc"); }).find("crate version 1.8.0"),
            std::string::npos);
}

TEST(CrateBuilt, TagsAndXformOpsAreRead) {
  const CrateDocument d = parse_crate(cube_crate(), "cube.usdc");
  const CrateMesh& m = d.meshes[0];
  EXPECT_EQ(m.cage.tags.boundary, BoundaryInterpolation::EdgeOnly);
  ASSERT_EQ(m.cage.tags.corners.size(), 2u);
  EXPECT_EQ(m.cage.tags.corners[1].v, 6u);
  EXPECT_DOUBLE_EQ(m.cage.tags.corners[0].sharpness, 2.5);
  ASSERT_EQ(m.xform_ops.size(), 1u);
  EXPECT_EQ(m.xform_ops[0], "xformOp:translate = (1, 2, 3)");
  EXPECT_EQ(m.cage.positions(6, 0), 1.0);
}

TEST(CrateBuilt, TimeSamplesMoveByTheCagesDisplacement) {
  CubeOptions o;
  o.sample_times = {0, 10, 20};
  const std::string src = cube_crate(o);
  const CrateDocument d = parse_crate(src, "anim.usdc");
  const CrateMesh& m = d.meshes[0];
  ASSERT_TRUE(m.unmarkable.empty()) << m.unmarkable;
  EXPECT_TRUE(m.animated);
  ASSERT_EQ(m.points.size(), 4u);  // the default, then the samples in time order
  EXPECT_TRUE(m.points[0].is_default);
  EXPECT_EQ(m.points[3].time, 20);
  Positions p = m.cage.positions;
  p(6, 0) += 0.25;
  p(0, 2) -= 0.5;
  const CrateDocument back = parse_crate(rewrite_crate_points(d, {0}, {p}), "anim.usdc");
  for (std::size_t s = 0; s < 4; ++s) {
    const double scale = s == 0 ? 1.0 : 1.0 + m.points[s].time;
    EXPECT_EQ(back.meshes[0].points[s].values[18], 1 * scale + 0.25) << s;  // point 6, x
    EXPECT_EQ(back.meshes[0].points[s].values[2], -1 * scale - 0.5) << s;   // point 0, z
    EXPECT_EQ(back.meshes[0].points[s].values[1], -1 * scale) << s;         // unmoved
  }
  // No default: the earliest sample is the cage.
  o.samples_only = true;
  o.sample_times = {5, 1};
  const CrateDocument only = parse_crate(cube_crate(o), "anim.usdc");
  ASSERT_TRUE(only.meshes[0].has_cage) << only.meshes[0].unmarkable;
  EXPECT_EQ(only.meshes[0].points[0].time, 1);
  EXPECT_EQ(only.meshes[0].cage.positions(6, 1), 2.0);
}

TEST(CrateBuilt, SharedOrCompressedPointArraysAreNotMarked) {
  CubeOptions o;
  o.second_mesh_shares_points = true;
  const CrateDocument d = parse_crate(cube_crate(o), "shared.usdc");
  ASSERT_EQ(d.meshes.size(), 2u);
  for (const CrateMesh& m : d.meshes) {
    EXPECT_NE(m.unmarkable.find("its points array is stored once for it and"), std::string::npos)
        << m.unmarkable;
    EXPECT_TRUE(m.has_cage);  // listed with its geometry, only not marked
  }
  const std::string e =
      input_error([&] { CrateAsset a(parse_crate(cube_crate(o), "shared.usdc")); });
  EXPECT_NE(e.find("no Mesh prim of this layer can be marked"), std::string::npos) << e;
  CubeOptions c;
  c.flag_points_compressed = true;
  EXPECT_NE(input_error([&] {
              parse_crate(cube_crate(c), "c.usdc");
            }).find("points is flagged compressed"),
            std::string::npos);
}

// ---- hostile crate layers ---------------------------------------------------------------------

TEST(CrateHostile, ASharedArrayCountsForEveryValueThatUsesIt) {
  // 16 meshes naming one 20,000-point array: 16 × 60,000 values decoded, over a 4 MB budget
  // (524,288 doubles) though the layer holds 240 KB of points.
  CrateBuilder b;
  std::vector<float> pts(60000);
  for (std::size_t i = 0; i < pts.size(); ++i) pts[i] = static_cast<float>(i % 977);
  const std::uint64_t shared = b.points(pts);
  for (int k = 0; k < 16; ++k) {
    const std::string path = "/M" + std::to_string(k);
    b.spec(path, CrateBuilder::kPrim,
           {{"specifier", CrateBuilder::specifier(0)}, {"typeName", b.token("Mesh")}});
    b.spec(path + ".points", CrateBuilder::kAttribute, {{"default", shared}});
  }
  const std::string layer = b.finish();
  Limits l = limits();
  l.max_buffer_bytes = std::size_t(4) << 20;
  const ScopedLimits scoped(l);
  const std::string e = input_error([&] { parse_crate(layer, "shared.usdc"); });
  EXPECT_NE(e.find("array values decoded (an array shared by several values counts for each)"),
            std::string::npos)
      << e;
  EXPECT_NE(e.find("--max-buffer-bytes"), std::string::npos) << e;
}

TEST(CrateHostile, BrokenStructureIsAnInputErrorNamingTheCause) {
  const std::string good = cube_crate();
  std::uint64_t toc;
  std::memcpy(&toc, &good[16], 8);
  const auto with = [&](std::size_t at, std::uint64_t v) {
    std::string s = good;
    std::memcpy(&s[at], &v, 8);
    return s;
  };
  struct Case {
    std::string bytes;
    const char* expect;
  };
  const Case cases[] = {
      {good.substr(0, 60), "88-byte 'PXR-USDC' header"},
      {good.substr(0, toc + 20), "sections; 0 fit in the file"},     // truncated TOC
      {with(16, good.size() + 5), "past the end"},                   // TOC offset past the end
      {with(toc, 1u << 30), "sections"},                             // section count lies
      {with(toc + 8 + 16, good.size() - 4), "past the end of the"},  // TOKENS start past the end
      {with(toc + 8 + 24, 1ull << 40), "past the end of the"},       // TOKENS size past the end
  };
  for (const Case& c : cases) {
    const std::string e = input_error([&] { parse_crate(c.bytes, "bad.usdc"); });
    EXPECT_NE(e.find(c.expect), std::string::npos) << e;
  }
  // TOKENS: count 2^31, compressed size larger than the section, uncompressed size that lies.
  std::uint64_t tokens_at;
  std::memcpy(&tokens_at, &good[toc + 8 + 16], 8);
  EXPECT_NE(input_error([&] { parse_crate(with(tokens_at, 1ull << 31), "t.usdc"); }).find("token"),
            std::string::npos);
  EXPECT_NE(input_error([&] {
              parse_crate(with(tokens_at + 16, 1u << 20), "t.usdc");
            }).find("compressed tokens needs"),
            std::string::npos);
  const std::string lie = input_error([&] { parse_crate(with(tokens_at + 8, 3), "t.usdc"); });
  EXPECT_NE(lie.find("21 tokens cannot fit in 3 bytes"), std::string::npos) << lie;
}

TEST(CrateHostile, MutatedLayersParseOrFailWithInputErrorOnly) {
  CAGEMARK_REQUIRE_DATA("usd/usdz/RoughnessTest.usdz");
  const ZipArchive z = read_zip(read_file(data("usd/usdz/RoughnessTest.usdz")), "r");
  const std::vector<std::string> seeds = {cube_crate(), z.data(z.members[0])};  // 30 KB, 6 meshes
  DetRng rng(2026);
  std::size_t refused = 0, read = 0;
  for (int round = 0; round < 300; ++round) {
    const std::string& seed = seeds[static_cast<std::size_t>(round) % seeds.size()];
    std::string s = seed;
    // Flip bytes in the structural sections (the end of the file) or anywhere.
    const std::size_t from = round % 3 == 0 ? 0 : s.size() - std::min<std::size_t>(s.size(), 1200);
    for (int k = 0; k < 1 + round % 4; ++k)
      s[from +
        static_cast<std::size_t>(rng.uniform(0, static_cast<double>(s.size() - from - 1)))] ^=
          static_cast<char>(1 + static_cast<int>(rng.uniform(0, 254)));
    try {
      parse_crate(s, "m.usdc");
      ++read;
    } catch (const InputError&) {
      ++refused;
    }
  }
  EXPECT_EQ(read + refused, 300u);
  EXPECT_GT(refused, 30u);
}

// ---- USDZ -------------------------------------------------------------------------------------

TEST(Usdz, RepackedPackageKeepsOrderAlignmentAndOtherMembers) {
  CAGEMARK_REQUIRE_DATA("usd/usdz/RoughnessTest.usdz");
  const std::string src = read_file(data("usd/usdz/RoughnessTest.usdz"));
  const auto a = read_asset(data("usd/usdz/RoughnessTest.usdz"));
  EXPECT_EQ(a->format, AssetFormat::Usdz);
  ASSERT_EQ(a->meshes.size(), 6u);
  EXPECT_EQ(a->meshes[0].where["member"], "RoughnessTest.usdc");
  EXPECT_EQ(a->write("o.usdz", {}, {}).at(0).bytes, src);
  std::vector<Positions> p;
  for (const AssetMesh& m : a->meshes) p.push_back(moved(m.cage.positions, 11, 1e-3));
  const std::string out = a->write("o.usdz", p, {}).at(0).bytes;
  ASSERT_EQ(out.size(), src.size());
  const ZipArchive in = read_zip(src, "in"), z = read_zip(out, "out");
  ASSERT_EQ(z.members.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(z.members[i].name, in.members[i].name);
    EXPECT_EQ(z.members[i].data_offset % 64, 0u);
    EXPECT_EQ(z.members[i].data_offset, in.members[i].data_offset);
    if (i > 0) {
      EXPECT_EQ(z.data(z.members[i]), in.data(in.members[i]));
    }
  }
  EXPECT_NE(z.members[0].crc, in.members[0].crc);  // read_zip checked the new CRC
  // Only the layer's points bytes and the two CRC fields changed.
  const CrateDocument layer = parse_crate(in.data(in.members[0]), "l");
  for (std::size_t off : diff_offsets(src, out)) {
    bool in_points = false;
    for (const CrateMesh& m : layer.meshes)
      for (const CratePointArray& arr : m.points)
        in_points =
            in_points || (off >= in.members[0].data_offset + arr.offset &&
                          off < in.members[0].data_offset + arr.offset + arr.values.size() * 4);
    std::uint32_t cd_at;  // the central directory's offset, from the end record
    std::memcpy(&cd_at, &src[src.size() - 22 + 16], 4);
    const bool crc = (off >= 14 && off < 18) || (off >= cd_at + 16 && off < cd_at + 20);
    EXPECT_TRUE(in_points || crc) << off;
  }
}

TEST(Usdz, ALongerUsdaMemberMovesTheNextMembersToAlignedOffsets) {
  // A package whose first member is a USDA layer: marking changes its length.
  const std::string usda =
      "#usda 1.0\ndef Mesh \"Cube\"\n{\n    int[] faceVertexCounts = [4, 4, 4, 4, 4, 4]\n"
      "    int[] faceVertexIndices = [0, 3, 2, 1, 4, 5, 6, 7, 0, 1, 5, 4, 3, 7, 6, 2, 0, 4, 7, 3, "
      "1, 2, 6, 5]\n"
      "    point3f[] points = [(-1, -1, -1), (1, -1, -1), (1, 1, -1), (-1, 1, -1), (-1, -1, 1), "
      "(1, -1, 1), (1, 1, 1), (-1, 1, 1)]\n}\n";
  CAGEMARK_REQUIRE_DATA("usd/usdz/RoughnessTest.usdz");
  ZipArchive base = read_zip(read_file(data("usd/usdz/RoughnessTest.usdz")), "base");
  std::vector<std::string> contents;
  for (const ZipMember& m : base.members) contents.push_back(base.data(m));
  contents[0] = usda;
  base.members[0].local_header.replace(30, base.members[0].name.size(), "CubeXXXXXXXXX.usda");
  base.members[0].name = "CubeXXXXXXXXX.usda";
  base.members[0].central_entry.replace(46, 18, "CubeXXXXXXXXX.usda");
  const std::string pkg = write_zip(base, contents);
  const fs::path dir = temp_dir("usdz");
  write_file_atomic((dir / "cube.usdz").string(), pkg);
  const auto a = read_asset((dir / "cube.usdz").string());
  ASSERT_EQ(a->meshes.size(), 1u);
  EXPECT_EQ(a->meshes[0].label, "CubeXXXXXXXXX.usda:/Cube");
  Positions p = a->meshes[0].cage.positions;
  p(0, 0) = -1.0123456;
  const std::string out = a->write("o.usdz", {p}, {}).at(0).bytes;
  const ZipArchive z = read_zip(out, "o");
  ASSERT_EQ(z.members.size(), 3u);
  EXPECT_GT(z.members[0].size, usda.size());
  for (std::size_t i = 0; i < 3; ++i) EXPECT_EQ(z.members[i].data_offset % 64, 0u) << i;
  EXPECT_EQ(z.data(z.members[2]), contents[2]);
  EXPECT_NE(z.data(z.members[0]).find("(-1.0123456, -1, -1)"), std::string::npos);
  fs::remove_all(dir);
}

TEST(Usdz, HostilePackagesAreRefused) {
  CAGEMARK_REQUIRE_DATA("usd/usdz/BoxAnimated.usdz");
  const std::string good = read_file(data("usd/usdz/BoxAnimated.usdz"));
  const auto err = [](const std::string& b) { return input_error([&] { read_zip(b, "bad"); }); };
  EXPECT_NE(err(good.substr(0, good.size() - 10)).find("end-of-central-directory"),
            std::string::npos);
  std::string crc = good;
  crc[200] ^= 1;  // inside the first member's data
  EXPECT_NE(err(crc).find("CRC-32"), std::string::npos);
  std::string deflated = good;
  deflated[8] = 8;  // local header method
  EXPECT_NE(err(deflated).find("disagrees"), std::string::npos);
  std::string big = good;
  const std::size_t end = good.size() - 22;
  big[end + 12] = '\xff';  // central directory size past the archive
  big[end + 13] = '\xff';
  EXPECT_NE(err(big).find("central directory"), std::string::npos);
  // BoxAnimated's meshes are no 2-manifolds (inconsistent winding): the package is read, and
  // embed would mark their manifold splits.
  const auto box = read_asset(data("usd/usdz/BoxAnimated.usdz"));
  ASSERT_FALSE(box->meshes.empty());
  const std::string problem = manifold_problem(box->meshes[0].cage.topology);
  EXPECT_NE(problem.find("inconsistently oriented"), std::string::npos) << problem;
}

// ---- layer stacks -----------------------------------------------------------------------------

TEST(UsdStack, RookStackIsFollowedAndWrittenToAnotherFolder) {
  CAGEMARK_REQUIRE_DATA(std::string(kRook) + "Rook.usd");
  const auto a = read_asset(data(std::string(kRook) + "Rook.usd"));
  EXPECT_EQ(a->format, AssetFormat::Usda);
  ASSERT_EQ(a->meshes.size(), 1u);
  EXPECT_EQ(a->meshes[0].label, "Rook_geom.usd:/Rook/Geom/Render");
  EXPECT_EQ(a->meshes[0].where,
            (nlohmann::json{{"layer", "Rook_geom.usd"}, {"prim_path", "/Rook/Geom/Render"}}));
  const UsdStackAsset* s = as_usd_stack(*a);
  ASSERT_NE(s, nullptr);
  const UsdStackReport r = usd_stack_report(*s);
  ASSERT_EQ(r.layers.size(), 4u);
  EXPECT_EQ(r.layers[1].rel, "Rook_payload.usd");
  EXPECT_EQ(r.layers[3].rel, "Rook_geom.usd");
  EXPECT_EQ(r.layers[3].format, "usdc");
  EXPECT_TRUE(r.missing.empty());
  ASSERT_EQ(r.skipped.size(), 1u);  // the MaterialX file
  EXPECT_NE(r.skipped[0].find("@./Rook_mat.mtlx@"), std::string::npos);

  const fs::path out = temp_dir("stack");
  const Positions p = moved(a->meshes[0].cage.positions, 5, 1e-4);
  const auto files = write_asset_as(*a, (out / "Rook.usd").string(), {p}, {});
  ASSERT_EQ(files.size(), 4u);
  for (const WrittenFile& f : files) {
    const std::string name = fs::path(f.path).filename().string();
    EXPECT_EQ(fs::path(f.path).parent_path(), out);
    const std::string src = read_file(data(std::string(kRook) + name));
    if (name == "Rook_geom.usd") {
      EXPECT_EQ(f.bytes.size(), src.size());
      EXPECT_NE(f.bytes, src);
    } else {
      EXPECT_EQ(f.bytes, src) << name;  // layers without a marked mesh are copied unchanged
    }
    write_file_atomic(f.path, f.bytes);
  }
  const auto back = read_asset((out / "Rook.usd").string());
  ASSERT_EQ(back->meshes.size(), 1u);
  EXPECT_EQ(back->meshes[0].cage.positions(10, 1),
            static_cast<double>(static_cast<float>(p(10, 1))));
  // Writing the stack next to its own layers would overwrite them.
  EXPECT_THROW(write_asset_as(*a, data(std::string(kRook) + "Copy.usd"), {p}, {}), UsageError);
  fs::remove_all(out);
}

TEST(UsdStack, MissingAndEscapingLayersAreReportedByName) {
  CAGEMARK_REQUIRE_DATA(std::string(kRook) + "Rook_geom.usd");
  const fs::path dir = temp_dir("confine");
  fs::create_directories(dir / "top" / "sub");
  fs::copy_file(data(std::string(kRook) + "Rook_geom.usd"), dir / "top" / "sub" / "geom.usd");
  fs::copy_file(data(std::string(kRook) + "Rook_geom.usd"), dir / "outside.usd");
  fs::create_symlink(dir / "outside.usd", dir / "top" / "link.usd");
  write_file_atomic((dir / "top" / "scene.usda").string(),
                    "#usda 1.0\n(\n    subLayers = [@./sub/geom.usd@, @./Queen.usd@, "
                    "@../outside.usd@, @/etc/passwd.usd@, "
                    "@http://example.com/a.usd@, @./link.usd@]\n)\n");
  const auto a = read_asset((dir / "top" / "scene.usda").string());
  ASSERT_EQ(a->meshes.size(), 1u);
  EXPECT_EQ(a->meshes[0].label, "sub/geom.usd:/Rook/Geom/Render");
  const UsdStackReport r = usd_stack_report(*as_usd_stack(*a));
  ASSERT_EQ(r.missing.size(), 5u);
  EXPECT_EQ(r.missing[0], "scene.usda: @./Queen.usd@ is missing (no file Queen.usd)");
  EXPECT_NE(r.missing[1].find("@../outside.usd@ leaves the folder through '..'"), std::string::npos)
      << r.missing[1];
  EXPECT_NE(r.missing[2].find("is an absolute path"), std::string::npos);
  EXPECT_NE(r.missing[3].find("has the scheme 'http:'"), std::string::npos);
  EXPECT_NE(r.missing[4].find("@./link.usd@ resolves outside the top layer's folder"),
            std::string::npos)
      << r.missing[4];
  fs::remove_all(dir);
}

// ---- the whole pipeline -----------------------------------------------------------------------

TEST(UsdPipeline, RookStackEmbedsAndVerifiesThroughTheCli) {
  CAGEMARK_REQUIRE_DATA(std::string(kRook) + "Rook.usd");
  const fs::path dir = temp_dir("pipeline");
  write_file_atomic((dir / "key").string(), "usd-pipeline-test-key-0123456789\n");
  const std::string key = (dir / "key").string();
  const auto e =
      test::cli({"embed", data(std::string(kRook) + "Rook.usd"), (dir / "Rook.usd").string(), "-m",
                 "hex:c0ffee42", "--key-file", key, "--no-distortion", "--json"});
  ASSERT_EQ(e.code, 0) << e.err;
  ASSERT_EQ(nlohmann::json::parse(e.out)["files"].size(), 4u);
  for (const char* name : {"Rook.usd", "Rook_payload.usd", "Rook_look.usd"})
    EXPECT_EQ(read_file((dir / name).string()), read_file(data(std::string(kRook) + name))) << name;
  const std::string src = read_file(data(std::string(kRook) + "Rook_geom.usd"));
  const std::string out = read_file((dir / "Rook_geom.usd").string());
  ASSERT_EQ(out.size(), src.size());
  const CrateDocument d = parse_crate(src, "Rook_geom.usd");
  const CratePointArray& pts = d.meshes.at(0).points.at(0);
  const std::vector<std::size_t> diff = diff_offsets(src, out);
  ASSERT_FALSE(diff.empty());
  for (std::size_t off : diff) {
    ASSERT_GE(off, pts.offset);
    ASSERT_LT(off, pts.offset + pts.values.size() * 4);
  }
  for (const char* suspect : {"Rook.usd", "Rook_geom.usd"}) {
    const auto v =
        test::cli({"verify", (dir / suspect).string(), "-r",
                   (dir / "Rook.usd.cagemark.json").string(), "--key-file", key, "--json"});
    ASSERT_EQ(v.code, 0) << suspect << ": " << v.out << v.err;
    const nlohmann::json j = nlohmann::json::parse(v.out);
    EXPECT_EQ((j.is_array() ? j[0] : j)["bits_matched"], 32) << suspect;
  }
  fs::remove_all(dir);
}
