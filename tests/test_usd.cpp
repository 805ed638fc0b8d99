// USD ASCII: the shared .usda files read (or are refused) as documented, write-back changes only
// the bytes of `points` numbers, fresh layers round-trip, hostile input is an InputError, and a
// cage converted to .usda is embedded and verified at 100%.
#include <gtest/gtest.h>
#include <unistd.h>  // getpid: a temporary folder per test process (ctest -j runs tests at once)

#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>

#include "core/error.h"
#include "core/file_io.h"
#include "core/prf.h"
#include "formats/asset.h"
#include "formats/cage_io.h"
#include "formats/text/text_scan.h"
#include "formats/usd/usda.h"
#include "formats/usd/usda_lexer.h"
#include "pipeline/embed.h"
#include "pipeline/verify.h"

using namespace cagemark;
namespace fs = std::filesystem;

namespace {

const fs::path kUsd = fs::path(CAGEMARK_TEST_DATA) / "usd";

#define NEED_DATA() ASSERT_TRUE(fs::is_directory(kUsd)) << "test data missing: " << kUsd.string()

std::string data(const std::string& rel) { return (kUsd / rel).string(); }
const char* kTags =
    "openusd/pxr/usdImaging/usdImagingGL/testenv/testUsdImagingGLBasicDrawing/subdivTags.usda";
const char* kSmoothTris =
    "openusd/pxr/usdImaging/usdImagingGL/testenv/testUsdImagingGLTriangleSubdivisionRuleOsd3/"
    "catmark_and_smooth_tris.usda";
const char* kRefinement =
    "openusd/pxr/usdImaging/usdImagingGL/testenv/testUsdImagingGLPrimvarRefinement/"
    "testUsdImagingGLPrimvarRefinement.usda";
const char* kRing =
    "openusd/pxr/usdImaging/usdImagingGL/testenv/testUsdImagingGLSubdivisionSchemeNone/ring.usda";
const char* kOriginal =
    "openusd/pxr/usd/plugin/usdAbc/testenv/testUsdAbcConversionSubdiv/original.usda";
const char* kMeshes = "usd-wg-assets/test_assets/schemaTests/usdGeom/meshes/";
const char* kPyramids = "usd-wg-assets/full_assets/SubdivisionSurfaces/";

/// InputError's message, or "" when parsing succeeded.
std::string input_error(const std::string& text) {
  try {
    UsdaAsset a(parse_usda(text, "t.usda"));
    return "";
  } catch (const InputError& e) {
    return e.what();
  }
}

std::string read_error(const std::string& path) {
  try {
    read_asset(path);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

const UsdaAsset& usda(const Asset& a) { return dynamic_cast<const UsdaAsset&>(a); }

/// The source with every `points` number cut out: equal for two layers exactly when they differ
/// at most inside the recorded number ranges.
std::vector<std::string> outside_points(const UsdaDocument& d) {
  std::vector<std::string> parts;
  std::size_t at = 0;
  for (const UsdaMesh& m : d.meshes)
    for (const CoordinateSlot& s : m.slots) {
      parts.push_back(d.source.substr(at, s.offset - at));
      at = s.offset + s.length;
    }
  parts.push_back(d.source.substr(at));
  return parts;
}

/// Deterministic small moves of every point (about 1e-3 of a unit cube's side).
Positions moved(const Positions& p, std::uint64_t seed) {
  DetRng rng(seed);
  Positions q = p;
  for (Eigen::Index i = 0; i < q.rows(); ++i)
    for (int k = 0; k < 3; ++k) q(i, k) += rng.uniform(-1e-3, 1e-3);
  return q;
}

const char* kCube =
    "#usda 1.0\n"
    "def Mesh \"Cube\"\n{\n"
    "    int[] faceVertexCounts = [4, 4, 4, 4, 4, 4]\n"
    "    int[] faceVertexIndices = [0, 3, 2, 1, 4, 5, 6, 7, 0, 1, 5, 4, 3, 7, 6, 2, 0, 4, 7, 3, 1, "
    "2, 6, 5]\n"
    "    point3f[] points = [(-1, -1, -1), (1, -1, -1), (1, 1, -1), (-1, 1, -1), (-1, -1, 1), (1, "
    "-1, 1), "
    "(1, 1, 1), (-1, 1, 1)]\n"
    "}\n";

std::string cube_with(const std::string& extra) {
  std::string s = kCube;
  s.insert(s.rfind('}'), "    " + extra + "\n");
  return s;
}

}  // namespace

// ---- the shared files -------------------------------------------------------------------------

TEST(UsdData, SubdivTagsHasSixMeshesWithTheirBoundaryRulesCreasesAndCorners) {
  NEED_DATA();
  const auto a = read_asset(data(kTags));
  ASSERT_EQ(a->format, AssetFormat::Usda);
  ASSERT_EQ(a->meshes.size(), 6u);
  const std::vector<std::string> labels = {"/Geom/xform1/cube1",  "/Geom/xform2/cube2",
                                           "/Geom/xform3/cube3",  "/Geom/xform4/plane1",
                                           "/Geom/xform5/plane2", "/Geom/xform6/plane3"};
  // interpolateBoundary: unauthored on the cubes (USD fallback edgeAndCorner), then the planes'.
  const std::vector<BoundaryInterpolation> boundary = {
      BoundaryInterpolation::EdgeAndCorner, BoundaryInterpolation::EdgeAndCorner,
      BoundaryInterpolation::EdgeAndCorner, BoundaryInterpolation::EdgeOnly,
      BoundaryInterpolation::EdgeAndCorner, BoundaryInterpolation::None};
  for (std::size_t i = 0; i < 6; ++i) {
    const Cage& c = a->meshes[i].cage;
    EXPECT_EQ(a->meshes[i].label, labels[i]);
    EXPECT_EQ(a->meshes[i].where["prim_path"], labels[i]);
    EXPECT_EQ(c.tags.boundary, boundary[i]) << labels[i];
    EXPECT_EQ(c.tags.scheme, Scheme::CatmullClark);
    EXPECT_TRUE(c.tags.scheme_given);
    EXPECT_EQ(c.num_vertices(), i < 3 ? 8u : 16u);
    EXPECT_EQ(c.topology.num_faces(), i < 3 ? 6u : 9u);
  }
  const auto& cr =
      a->meshes[1].cage.tags.creases;  // chains [0 1][1 2][2 3][3 0], one sharpness each
  ASSERT_EQ(cr.size(), 4u);
  const double sharp[] = {2, 2, 5, 5};
  for (std::size_t k = 0; k < 4; ++k) {
    EXPECT_EQ(cr[k].v0, k);
    EXPECT_EQ(cr[k].v1, (k + 1) % 4);
    EXPECT_EQ(cr[k].sharpness, sharp[k]);
  }
  const auto& co = a->meshes[2].cage.tags.corners;
  ASSERT_EQ(co.size(), 4u);
  EXPECT_EQ(co[0].v, 0u);
  EXPECT_EQ(co[3].v, 3u);
  EXPECT_EQ(co[0].sharpness, 5.0);
  EXPECT_EQ(co[3].sharpness, 3.0);
  // point3f values as USD holds them: the float nearest to the text.
  EXPECT_EQ(a->meshes[3].cage.positions(1, 0), static_cast<double>(-0.3333333f));
  EXPECT_EQ(a->meshes[3].cage.positions(5, 2), static_cast<double>(0.53879875f));
}

TEST(UsdData, TriangleSubdivisionRuleAndSchemes) {
  NEED_DATA();
  const auto a = read_asset(data(kSmoothTris));
  ASSERT_EQ(a->meshes.size(), 2u);
  for (const auto& m : a->meshes) {
    EXPECT_EQ(m.cage.num_vertices(), 42u);
    EXPECT_EQ(m.cage.topology.num_faces(), 80u);
    EXPECT_EQ(m.cage.tags.scheme, Scheme::CatmullClark);
  }
  EXPECT_FALSE(a->meshes[0].cage.tags.smooth_triangles);
  EXPECT_TRUE(a->meshes[1].cage.tags.smooth_triangles);

  const std::map<std::string, Scheme> schemes = {
      {"subdiv_catmullClark/subdiv_catmullClark.usda", Scheme::CatmullClark},
      {"subdiv_loop_triangles/subdiv_loop_triangles.usda", Scheme::Loop},
      {"subdiv_loop_quads/subdiv_loop_quads.usda", Scheme::Loop},
      {"subdiv_bilinear/subdiv_bilinear.usda", Scheme::Bilinear},
      {"subdiv_none/subdiv_none.usda", Scheme::Bilinear},
      {"mixed_faceVertexCounts/mixed.usda", Scheme::CatmullClark}};
  for (const auto& [file, scheme] : schemes) {
    const auto m = read_asset(data(std::string(kMeshes) + file));
    ASSERT_EQ(m->meshes.size(), 1u) << file;
    EXPECT_EQ(m->meshes[0].label, "/mesh");
    EXPECT_EQ(m->meshes[0].cage.tags.scheme, scheme) << file;
    EXPECT_EQ(m->meshes[0].cage.num_vertices(), 8u);
  }
  const auto mixed = read_asset(data(std::string(kMeshes) + "mixed_faceVertexCounts/mixed.usda"));
  EXPECT_EQ(mixed->meshes[0].cage.topology.num_faces(), 11u);
  EXPECT_EQ(mixed->meshes[0].cage.topology.face_sizes[0], 4u);

  const auto ring =
      read_asset(data(kRing));  // subdivisionScheme "none": a polygonal cage, bilinear
  ASSERT_EQ(ring->meshes.size(), 1u);
  EXPECT_EQ(ring->meshes[0].cage.tags.scheme, Scheme::Bilinear);
  EXPECT_EQ(ring->meshes[0].cage.num_vertices(), 32u);
  EXPECT_EQ(ring->meshes[0].cage.topology.num_faces(), 16u);
}

TEST(UsdData, OriginalHas42MeshesWithCreaseChainsAndCorners) {
  NEED_DATA();
  const auto a = read_asset(data(kOriginal));
  ASSERT_EQ(a->meshes.size(), 42u);
  EXPECT_TRUE(usda(*a).refused.empty());
  for (const auto& m : a->meshes) {
    const SubdivTags& t = m.cage.tags;
    // creaseLengths 5,5,2,2,2,2 → 4 + 4 + 1 + 1 + 1 + 1 edges, one sharpness per chain (6 values).
    ASSERT_EQ(t.creases.size(), 12u) << m.label;
    ASSERT_EQ(t.corners.size(), 8u);
    for (const auto& c : t.creases) EXPECT_EQ(c.sharpness, 1000.0);
    for (const auto& c : t.corners) EXPECT_EQ(c.sharpness, 1000.0);
  }
  const auto& c =
      a->meshes[0].cage.tags.creases;  // creaseIndices [0, 1, 3, 2, 0, 4, 5, 7, 6, 4, 1, 5, ...]
  const std::uint32_t chain[][2] = {{0, 1}, {1, 3}, {3, 2}, {2, 0}, {4, 5},
                                    {5, 7}, {7, 6}, {6, 4}, {1, 5}};
  for (std::size_t k = 0; k < 9; ++k) {
    EXPECT_EQ(c[k].v0, chain[k][0]) << k;
    EXPECT_EQ(c[k].v1, chain[k][1]) << k;
  }
  EXPECT_EQ(a->meshes[0].label, "/World/geom/CenterCross/UpLeft");
  EXPECT_EQ(a->meshes[0].cage.tags.boundary, BoundaryInterpolation::EdgeOnly);
  EXPECT_EQ(a->meshes[2].cage.tags.boundary, BoundaryInterpolation::None);
}

TEST(UsdData, ComposedMeshesAreRefusedWithTheReason) {
  NEED_DATA();
  // Internal references to class prims: nothing plain to mark; the protos still parse (holes).
  const std::string ref = read_error(data(kRefinement));
  EXPECT_NE(ref.find("no Mesh prim of this layer can be marked"), std::string::npos) << ref;
  EXPECT_NE(
      ref.find("/Scene/Geom/QuadMeshVertexColor (line 126): mesh geometry comes from a reference "
               "(</QuadMeshProto>)"),
      std::string::npos)
      << ref;
  EXPECT_NE(ref.find("usdcat --flatten"), std::string::npos);
  const UsdaDocument d = parse_usda(read_file(data(kRefinement)), "r");
  ASSERT_EQ(d.meshes.size(), 6u);
  EXPECT_EQ(d.meshes[0].specifier, "class");
  ASSERT_TRUE(d.meshes[0].has_cage);
  EXPECT_EQ(d.meshes[0].cage.tags.holes, std::vector<std::uint32_t>{4});
  ASSERT_TRUE(d.meshes[1].has_cage);
  EXPECT_EQ(d.meshes[1].cage.tags.scheme, Scheme::Loop);
  EXPECT_EQ(d.meshes[1].cage.tags.holes, (std::vector<std::uint32_t>{8, 9}));
  EXPECT_FALSE(d.meshes[2].has_cage);

  // Layers that name other layers are read as layer stacks (layer_stack.h): every layer is
  // followed and the refusal names the meshes of each and why they are not marked.
  const std::string pyr = read_error(data(std::string(kPyramids) + "Pyramid/Pyramid.usd"));
  EXPECT_NE(pyr.find("Pyramid.usd: no Mesh prim of the layer stack (4 layers) can be marked"),
            std::string::npos)
      << pyr;
  EXPECT_NE(pyr.find("geo.usda:/ASSET_geo_variant_0/ASSET{geo=quad_creases}geo/shape: mesh "
                     "geometry comes from "
                     "variant set \"geo\""),
            std::string::npos)
      << pyr;
  EXPECT_NE(pyr.find("usdcat --flatten"), std::string::npos);
  const std::string spin =
      read_error(data(std::string(kPyramids) + "Creases_SpinningPyramids.usda"));
  EXPECT_NE(spin.find("layer stack (5 layers)"), std::string::npos) << spin;
  EXPECT_NE(spin.find("Pyramid/geo.usda:/ASSET_geo_variant_1/ASSET{geo=quad_holes}geo/shape"),
            std::string::npos)
      << spin;
  const std::string payload = read_error(data(std::string(kPyramids) + "Pyramid/payload.usda"));
  EXPECT_NE(payload.find("layer stack (3 layers)"), std::string::npos) << payload;
  const std::string geo = read_error(data(std::string(kPyramids) + "Pyramid/geo.usda"));
  EXPECT_NE(geo.find("/ASSET_geo_variant_0/ASSET{geo=quad_creases}geo/shape (line 36): mesh "
                     "geometry comes from "
                     "variant set \"geo\""),
            std::string::npos)
      << geo;
  EXPECT_NE(geo.find("variant {geo=quad_creases} of /ASSET_geo_variant_0/ASSET"),
            std::string::npos);
  const UsdaDocument g =
      parse_usda(read_file(data(std::string(kPyramids) + "Pyramid/geo.usda")), "g");
  ASSERT_EQ(g.meshes.size(), 4u);
  ASSERT_TRUE(g.meshes[3].has_cage);  // the quad_holes variant: 16 points, 16 faces, 4 holes
  EXPECT_EQ(g.meshes[3].cage.num_vertices(), 16u);
  EXPECT_EQ(g.meshes[3].cage.tags.holes.size(), 4u);
}

TEST(UsdData, EveryFileIsReadOrRefusedAndRewritesToTheSameBytes) {
  NEED_DATA();
  std::size_t read = 0, refused = 0;
  for (const auto& e : fs::recursive_directory_iterator(kUsd)) {
    const std::string ext = e.path().extension().string();
    if (ext != ".usda" && ext != ".usd") continue;
    if (e.path().string().find("openchessset") != std::string::npos)
      continue;  // test_usd_crate.cpp
    std::unique_ptr<Asset> a;
    try {
      a = read_asset(e.path().string());
    } catch (const InputError& err) {
      ++refused;
      EXPECT_NE(std::string(err.what()).find("flatten the stage first"), std::string::npos)
          << err.what();
      continue;
    }
    ++read;
    const std::string src = read_file(e.path().string());
    EXPECT_EQ(a->write("x.usda", {}, {}).at(0).bytes, src) << e.path();
    std::vector<Positions> same;
    for (const auto& m : a->meshes) same.push_back(m.cage.positions);
    EXPECT_EQ(a->write("x.usda", same, {}).at(0).bytes, src) << e.path();
  }
  EXPECT_EQ(read, 10u);
  EXPECT_EQ(refused, 6u);
}

TEST(UsdGrammar, EverythingButTheMeshAttributesIsSkipped) {
  // One plain mesh amid the syntax pipelines write around cages.
  const std::string layer = R"USDA(#usda 1.0
(
    doc = """A layer with "quotes",
    two lines and a } brace"""
    customLayerData = { string note = "x; y"  dictionary d = { int n = 3 } }
    subLayersOffsets = []; startTimeCode = 1
)

/* a block comment with def Mesh "NotAMesh" { } inside */
def Xform "World" (kind = "assembly"; hidden = false)
{
    // line comment
    reorder nameChildren = ["Geo", "Looks"]
    custom string userNote = 'single \'quoted\''
    asset tex = @@@odd@name.png@@@
    rel proxyPrim = </World/Proxy>
    def Scope "Looks" { def Material "M" { token outputs:surface.connect = </World/Looks/M/S.outputs:surface> } }
    def Xform "Geo"
    {
        matrix4d xformOp:transform = ( (1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1) ) (doc = "m")
        uniform token[] xformOpOrder = ["xformOp:transform"]
        def Mesh "Cage" (
            prepend apiSchemas = ["MaterialBindingAPI"]
        )
        {
            int[] faceVertexCounts = [4, 4, 4, 4, 4, 4,]
            int[] faceVertexIndices = [0, 3, 2, 1, 4, 5, 6, 7, 0, 1, 5, 4,
                                       3, 7, 6, 2, 0, 4, 7, 3, 1, 2, 6, 5]
            point3f[] points = [(-1, -1, -1), (1, -1, -1), (1, 1, -1), (-1, 1, -1),
                                (-1, -1, 1), (1, -1, 1), (1, 1, 1), (-1, 1, 1),]
            point3f[] points.timeSamples = { 1: [(0, 0, 0)], 2.5: [(1, 1, 1)], }
            normal3f[] normals = [(0, 0, 1)] ( interpolation = "faceVarying" )
            texCoord2f[] primvars:st = [(0, 0), (1, 0)] ( interpolation = "faceVarying" )
            int[] primvars:st:indices = None
            int[] holeIndices = None
            color3f[] primvars:displayColor
            uniform token subdivisionScheme = "loop"
            uniform token subdivisionScheme.timeSamples = { 0: "bilinear" }
            uniform token interpolateBoundary = "edgeOnly"
            int[] cornerIndices = [6]
            double[] cornerSharpnesses = [2.5]
            int[] creaseIndices = [0, 1, 2, 3]
            int[] creaseLengths = [4]
            float[] creaseSharpnesses = [1, 2, 3]
            prepend rel material:binding = </World/Looks/M>
            custom rel extra
            float inputs:x.spline = { 1: 0.5 }
        }
    }
}
)USDA";
  UsdaAsset a(parse_usda(layer, "rich"));
  ASSERT_EQ(a.meshes.size(), 1u);
  EXPECT_TRUE(a.refused.empty());
  const Cage& c = a.meshes[0].cage;
  EXPECT_EQ(a.meshes[0].label, "/World/Geo/Cage");
  EXPECT_EQ(c.num_vertices(), 8u);
  EXPECT_EQ(c.topology.num_faces(), 6u);
  EXPECT_EQ(c.positions(6, 0), 1.0);  // the default value, not a time sample
  EXPECT_EQ(c.tags.scheme, Scheme::Loop);
  EXPECT_EQ(c.tags.boundary, BoundaryInterpolation::EdgeOnly);
  EXPECT_TRUE(c.tags.holes.empty());
  ASSERT_EQ(c.tags.corners.size(), 1u);
  EXPECT_EQ(c.tags.corners[0].sharpness, 2.5);
  ASSERT_EQ(c.tags.creases.size(), 3u);  // one chain of 4 points, one sharpness per edge
  EXPECT_EQ(c.tags.creases[2].v0, 2u);
  EXPECT_EQ(c.tags.creases[2].v1, 3u);
  EXPECT_EQ(c.tags.creases[2].sharpness, 3.0);
  EXPECT_EQ(a.write("x.usda", {c.positions}, {}).at(0).bytes, layer);
}

TEST(UsdGrammar, NumbersAreWrittenSoThatUsdReadsBackTheSameFloat) {
  // USD parses a number as double and casts it to float: the written text must survive that.
  DetRng rng(99);
  for (int i = 0; i < 20000; ++i) {
    std::uint32_t bits = static_cast<std::uint32_t>(rng.next_u64());
    float f;
    std::memcpy(&f, &bits, sizeof f);
    if (!std::isfinite(f)) continue;
    std::string text;
    usd::append_number(text, f, true);
    const double back = *detail::parse_double(text);
    ASSERT_EQ(static_cast<float>(back), f) << text;
  }
  std::string t;
  usd::append_number(t, 0.1f, true);
  EXPECT_EQ(t, "0.1");
}

TEST(UsdGrammar, TruncatedBinaryUsdIsRefusedAndTextUsdIsRead) {
  const fs::path dir =
      fs::temp_directory_path() / ("cagemark_test_usd_ext_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  write_file_atomic((dir / "b.usd").string(), std::string("PXR-USDC") + std::string(64, '\0'));
  EXPECT_NE(read_error((dir / "b.usd").string()).find("88-byte 'PXR-USDC' header"),
            std::string::npos);
  write_file_atomic((dir / "t.usd").string(), kCube);
  const auto a = read_asset((dir / "t.usd").string());
  EXPECT_EQ(a->format, AssetFormat::Usda);
  EXPECT_EQ(a->meshes.size(), 1u);
  // A marked text .usd is written as .usd again by the layer's own writer.
  const auto files =
      write_asset_as(*a, (dir / "o.usd").string(), {moved(a->meshes[0].cage.positions, 5)}, {});
  EXPECT_EQ(parse_usda(files.at(0).bytes, "o").meshes.size(), 1u);
  fs::remove_all(dir);
}

// ---- write-back -------------------------------------------------------------------------------

TEST(UsdWrite, MovedPointsChangeOnlyTheirNumbers) {
  NEED_DATA();
  for (const char* file : {kOriginal, kTags}) {
    const std::string src = read_file(data(file));
    const auto a = read_asset(data(file));
    std::vector<Positions> p;
    for (std::size_t i = 0; i < a->meshes.size(); ++i)
      p.push_back(moved(a->meshes[i].cage.positions, i + 1));
    const std::string out = a->write("x.usda", p, {}).at(0).bytes;
    ASSERT_NE(out, src);
    const UsdaDocument before = parse_usda(src, "before"), after = parse_usda(out, "after");
    EXPECT_EQ(outside_points(before), outside_points(after)) << file;
    ASSERT_EQ(after.meshes.size(), a->meshes.size());
    for (std::size_t i = 0; i < p.size(); ++i) {
      const Positions want = p[i].cast<float>().cast<double>();  // point3f: USD keeps floats
      EXPECT_EQ(after.meshes[i].cage.positions, want) << i;
      EXPECT_EQ(after.meshes[i].cage.topology, a->meshes[i].cage.topology);
      EXPECT_EQ(after.meshes[i].cage.tags, a->meshes[i].cage.tags);
    }
  }
}

TEST(UsdWrite, OnlyTheMarkedMeshChangesAndFloatEqualValuesKeepTheirText) {
  NEED_DATA();
  const std::string src = read_file(data(kTags));
  const auto a = read_asset(data(kTags));
  std::vector<Positions> p(a->meshes.size());
  p[4] = moved(a->meshes[4].cage.positions, 7);
  const UsdaDocument after = parse_usda(a->write("x.usda", p, {}).at(0).bytes, "after");
  const UsdaDocument before = parse_usda(src, "before");
  for (std::size_t i = 0; i < 6; ++i)
    if (i != 4) {
      EXPECT_EQ(after.meshes[i].cage.positions, before.meshes[i].cage.positions);
    }
  // A change below float resolution is no change for USD: the text stays "0.53879875".
  std::vector<Positions> tiny(a->meshes.size());
  tiny[3] = a->meshes[3].cage.positions;
  tiny[3](5, 2) += 1e-12;
  EXPECT_EQ(a->write("x.usda", tiny, {}).at(0).bytes, src);
  std::vector<Positions> wrong(a->meshes.size());
  wrong[0] = Positions::Zero(3, 3);
  EXPECT_THROW(a->write("x.usda", wrong, {}), UsageError);
  wrong[0] = a->meshes[0].cage.positions;
  wrong[0](0, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(a->write("x.usda", wrong, {}), UsageError);
}

TEST(UsdWrite, LeftHandedFacesAreReversedOnReadAndTheFileKeepsItsIndices) {
  std::string left = cube_with("uniform token orientation = \"leftHanded\"");
  // Flip the winding in the file so that, read left-handed, the cube faces outwards again.
  const std::string rh = "[0, 3, 2, 1, 4, 5, 6, 7, 0, 1, 5, 4, 3, 7, 6, 2, 0, 4, 7, 3, 1, 2, 6, 5]";
  const std::string lh = "[0, 1, 2, 3, 4, 7, 6, 5, 0, 4, 5, 1, 3, 2, 6, 7, 0, 3, 7, 4, 1, 5, 6, 2]";
  left.replace(left.find(rh), rh.size(), lh);
  const UsdaDocument l = parse_usda(left, "l"), r = parse_usda(kCube, "r");
  ASSERT_TRUE(l.meshes[0].left_handed);
  EXPECT_EQ(l.meshes[0].cage.topology, r.meshes[0].cage.topology);
  UsdaAsset a(parse_usda(left, "l"));
  const std::string out = a.write("x.usda", {moved(a.meshes[0].cage.positions, 3)}, {}).at(0).bytes;
  EXPECT_NE(out.find("int[] faceVertexIndices = " + lh), std::string::npos);
  EXPECT_NE(out.find("uniform token orientation = \"leftHanded\""), std::string::npos);
}

TEST(UsdWrite, TimeSamplesUseTheDefaultOrRefuseTheMesh) {
  const std::string both =
      cube_with("point3f[] points.timeSamples = { 1: [(0, 0, 0)], 2: [(1, 1, 1)] }");
  UsdaAsset a(parse_usda(both, "t"));
  ASSERT_EQ(a.meshes.size(), 1u);
  EXPECT_EQ(a.meshes[0].cage.num_vertices(), 8u);
  std::string only = kCube;
  only.replace(only.find("points = ["), 10, "points.timeSamples = { 1: [");
  only.insert(only.find("]\n}") + 1, " }");
  const std::string msg = input_error(only);
  EXPECT_NE(msg.find("/Cube (line 2): 'points' has only time samples (line 6)"), std::string::npos)
      << msg;
}

TEST(UsdWrite, PlainMeshesAreMarkedAndComposedOnesReported) {
  std::string s = kCube;
  s += "def Mesh \"Referenced\" ( prepend references = @./other.usda@</Geo> )\n{\n}\n";
  UsdaAsset a(parse_usda(s, "mix"));
  ASSERT_EQ(a.meshes.size(), 1u);
  EXPECT_EQ(a.meshes[0].label, "/Cube");
  ASSERT_EQ(a.refused.size(), 1u);
  EXPECT_EQ(a.refused[0],
            "/Referenced (line 8): mesh geometry comes from a reference (@./other.usda@, </Geo>) "
            "on /Referenced");
}

// ---- fresh layers -----------------------------------------------------------------------------

TEST(UsdSerialize, FreshLayerRoundTripsTopologyTagsAndFloatPositions) {
  NEED_DATA();
  const auto tags = read_asset(data(kTags));
  std::vector<Cage> cages;
  for (const auto& m : tags->meshes) cages.push_back(m.cage);
  cages[5].tags.holes = {4};
  cages[0].tags.scheme = Scheme::Bilinear;
  cages[1].positions = moved(cages[1].positions, 11);  // not float-representable any more
  cages[1].name = cages[0].name;                       // prim names are made unique
  const std::string text = serialize_usda(cages);
  const UsdaDocument d = parse_usda(text, "fresh");
  ASSERT_EQ(d.meshes.size(), 6u);
  EXPECT_EQ(d.meshes[0].path, "/Cages/cube1");
  EXPECT_EQ(d.meshes[1].path, "/Cages/cube1_2");
  for (std::size_t i = 0; i < 6; ++i) {
    EXPECT_EQ(d.meshes[i].cage.topology, cages[i].topology) << i;
    EXPECT_EQ(d.meshes[i].cage.tags, cages[i].tags) << i;
    EXPECT_EQ(d.meshes[i].cage.positions,
              Positions(cages[i].positions.cast<float>().cast<double>()))
        << i;
  }
  // Written by serialize_asset when the output is .usda, with loop chosen for an all-triangle
  // cage that does not name its scheme (the embed default).
  Cage tri =
      read_asset(data(std::string(kMeshes) + "subdiv_loop_triangles/subdiv_loop_triangles.usda"))
          ->meshes[0]
          .cage;
  tri.tags.scheme = Scheme::CatmullClark;
  tri.tags.scheme_given = false;
  const auto files = serialize_asset({tri}, AssetFormat::Usda, "x.usda");
  ASSERT_EQ(files.size(), 1u);
  EXPECT_NE(files[0].bytes.find("uniform token subdivisionScheme = \"loop\""), std::string::npos);
  EXPECT_EQ(parse_usda(files[0].bytes, "t").meshes[0].cage.tags.scheme, Scheme::Loop);
}

// ---- hostile input ----------------------------------------------------------------------------

TEST(UsdHostile, MalformedLayersAreInputErrorsWithLines) {
  const auto edit = [](const std::string& from, const std::string& to) {
    std::string s = kCube;
    s.replace(s.find(from), from.size(), to);
    return s;
  };
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"t.usda (USDA), line 1: a USD ASCII layer must start with the line '#usda 1.0'",
       "def Mesh \"m\" {}\n"},
      {"line 1: a USD ASCII layer must start", "#sdf 1.0\n"},
      {"line 3: '[' is never closed", "#usda 1.0\ndef Xform \"a\" {\n  float[] x = [1, 2,\n"},
      {"line 4: expected ']' to close the '[' opened on line 3, found '}'",
       "#usda 1.0\ndef Xform \"a\" {\n  float[] x = [1, 2,\n}\n"},
      {"expected '(' to open a point (x, y, z) in 'points', found the end of the file",
       "#usda 1.0\ndef Mesh \"m\" {\n point3f[] points = [(1, 2, 3),\n"},
      {"line 2: unterminated string", "#usda 1.0\ndef Xform \"a {\n}\n"},
      {"line 2: unterminated /* comment", "#usda 1.0\n/* def Xform \"a\" {}\n"},
      {"line 3: byte '\\x01' is not text", "#usda 1.0\n\n\x01garbage"},
      {"line 2: expected a prim ('def', 'over' or 'class') at the top level of the layer, found "
       "'foo'",
       "#usda 1.0\nfoo\n"},
      {"line 2: unexpected character '!'", "#usda 1.0\ndef \"a\" { ! }\n"},
      {"line 3: the '{' of /a/b is never closed ('}' missing)",
       "#usda 1.0\ndef Xform \"a\" {\n def Mesh \"b\" {\n"},
      {"prim name '1a' is not a valid identifier", "#usda 1.0\ndef Xform \"1a\" {}\n"},
      {"faceVertexCounts add up to 20 but faceVertexIndices has 24 entries",
       edit("[4, 4, 4, 4, 4, 4]", "[4, 4, 4, 4, 4]")},
      {"faceVertexCounts add up to more than 23 but faceVertexIndices has 23 entries",
       edit(", 6, 5]", ", 6]")},
      {"faceVertexCounts[0] = 2; every face needs at least 3 vertices",
       edit("[4, 4, 4", "[2, 6, 4")},
      {"faceVertexIndices[3] = 8 is outside [0, 8), the range of points",
       edit("[0, 3, 2, 1,", "[0, 3, 2, 8,")},
      {"Mesh attribute 'faceVertexCounts' of /Cube is declared 'float[]'; UsdGeomMesh needs "
       "'int[]'",
       edit("int[] faceVertexCounts", "float[] faceVertexCounts")},
      {"creaseSharpnesses has 3 values; it needs one per crease (1) or one per crease edge (2)",
       cube_with("int[] creaseIndices = [0, 1, 2]\nint[] creaseLengths = [3]\nfloat[] "
                 "creaseSharpnesses = [1, 2, 3]")},
      {"creaseLengths[0] = 1; a crease chain needs at least 2 points",
       cube_with("int[] creaseIndices = [0]\nint[] creaseLengths = [1]\nfloat[] creaseSharpnesses "
                 "= [1]")},
      {"creaseLengths add up to 2 but creaseIndices has 3 entries",
       cube_with("int[] creaseIndices = [0, 1, 2]\nint[] creaseLengths = [2]\nfloat[] "
                 "creaseSharpnesses = [1]")},
      {"attribute 'faceVertexIndices' of /Cube is authored twice (first on line 5)",
       cube_with("int[] faceVertexIndices = [0]")},
      {"subdivisionScheme = 'catmark' is not one of catmullClark, loop, bilinear, none",
       cube_with("uniform token subdivisionScheme = \"catmark\"")},
      {"cornerIndices has 2 entries but cornerSharpnesses has 1",
       cube_with("int[] cornerIndices = [0, 1]\nfloat[] cornerSharpnesses = [3]")},
      {"Mesh /Cube: crease (0, 6) is not an edge of the cage",
       cube_with("int[] creaseIndices = [0, 6]\nint[] creaseLengths = [2]\nfloat[] "
                 "creaseSharpnesses = [1]")},
      {"expected an integer in 'faceVertexCounts', found '4.5'", edit("[4, 4, 4", "[4.5, 4, 4")},
      {"holeIndices[0] = 6 is outside [0, 6), the range of faces",
       cube_with("int[] holeIndices = [6]")},
      {"point 8 belongs to no face", edit("(-1, 1, 1)]", "(-1, 1, 1), (5, 5, 5)]")},
  };
  for (const auto& [want, text] : cases) {
    const std::string msg = input_error(text);
    EXPECT_NE(msg.find(want), std::string::npos) << "want: " << want << "\ngot: " << msg;
  }
}

TEST(UsdHostile, DeepNestingIsRefusedWithoutExhaustingTheStack) {
  std::string prims = "#usda 1.0\n";
  for (int i = 0; i < 100000; ++i) prims += "def \"a\" {\n";
  EXPECT_NE(input_error(prims).find("prims nested deeper than 128 levels"), std::string::npos);
  std::string brackets = "#usda 1.0\ndef Xform \"a\" {\n float[] x = " + std::string(100000, '[');
  EXPECT_NE(input_error(brackets).find("brackets nested deeper than 256 levels"),
            std::string::npos);
  std::string parens = "#usda 1.0\n" + std::string(100000, '(');
  EXPECT_NE(input_error(parens).find("line 2:"), std::string::npos);
}

TEST(UsdHostile, MutatedLayersParseOrFailWithInputErrorOnly) {
  // Random byte edits of a real layer: every outcome is a parse or an InputError, never a crash
  // or another exception type (a few hundred mutants keep this well under a second).
  const std::string base = cube_with(
      "int[] creaseIndices = [0, 1, 2]\nint[] creaseLengths = [3]\nfloat[] creaseSharpnesses = "
      "[2]\n"
      "int[] holeIndices = [1]\nint[] cornerIndices = [4]\nfloat[] cornerSharpnesses = [3]");
  ASSERT_EQ(input_error(base), "");
  DetRng rng(2024);
  const std::string alphabet = "#\"'@<>()[]{},;:=.-0123456789eE \n/*\\abcdefxyz";
  std::size_t parsed = 0, refused = 0;
  for (int trial = 0; trial < 600; ++trial) {
    std::string s = base;
    const int edits = 1 + static_cast<int>(rng.below(4));
    for (int e = 0; e < edits; ++e) {
      const std::size_t at = rng.below(s.size());
      switch (rng.below(3)) {
        case 0:
          s[at] = alphabet[rng.below(alphabet.size())];
          break;
        case 1:
          s.erase(at, 1 + rng.below(8));
          break;
        default:
          s.insert(at, 1, alphabet[rng.below(alphabet.size())]);
          break;
      }
    }
    try {
      UsdaAsset a(parse_usda(s, "m"));
      ++parsed;
    } catch (const InputError&) {
      ++refused;
    }
  }
  EXPECT_EQ(parsed + refused, 600u);
  EXPECT_GT(refused, 100u);
  EXPECT_GT(parsed, 10u);
}

// ---- end to end -------------------------------------------------------------------------------

TEST(UsdPipeline, SampleCageConvertedToUsdaEmbedsAndVerifiesAtFullStrength) {
  const fs::path dir =
      fs::temp_directory_path() / ("cagemark_test_usd_e2e_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string in = (dir / "vase.usda").string(), out = (dir / "vase_marked.usda").string();
  const CageDocument obj = read_cage(std::string(CAGEMARK_SOURCE_DIR) + "/samples/vase.obj");
  write_file_atomic(in, serialize_asset({obj.cage}, AssetFormat::Usda, in).at(0).bytes);

  EmbedOptions eo;
  eo.input = in;
  eo.output = out;
  eo.watermark.bits = 32;
  eo.message = parse_message("hex:c0ffee42", 32);
  eo.key = Bytes{'u', 's', 'd', '-', 't', 'e', 's', 't', '-', 'k', 'e', 'y'};
  eo.distortion = false;
  const EmbedReport er = embed_file(eo);  // includes the self-check on the float-quantised output
  ASSERT_EQ(er.cages.size(), 1u);

  VerifyOptions vo;
  vo.suspect = out;
  vo.record = er.record;
  vo.key = eo.key;
  const VerifyReport vr = verify_file(vo);
  EXPECT_TRUE(vr.detected);
  ASSERT_EQ(vr.cages.size(), 1u);
  EXPECT_EQ(vr.cages[0].extraction.bits_matched, 32u);
  EXPECT_EQ(vr.cages[0].extraction.decoded, eo.message);

  // The marked layer differs from its input only inside `points` numbers.
  const UsdaDocument before = parse_usda(read_file(in), "in"),
                     after = parse_usda(read_file(out), "out");
  EXPECT_EQ(outside_points(before), outside_points(after));
  EXPECT_NE(before.meshes[0].cage.positions, after.meshes[0].cage.positions);
  fs::remove_all(dir);
}
