// Multi-mesh glTF scenes through embed's per-mesh policy, and the compressed forms pipelines
// write: a scene of large, small and tiny meshes (some Draco at too few bits for the mark, some
// too small for the payload) is marked mesh by mesh — Draco bits raised where that suffices,
// the rest skipped and reported in the report, the record and the CLI; --require-all refuses;
// --no-draco and Draco outputs have bounds that match their data; EXT_meshopt_compression files
// (built here with libmeshoptimizer: plain, EXPONENTIAL-filtered and quantised positions,
// TRIANGLES indices) read as their plain source and are written back compressed; a folder
// batch does not copy a failed asset's buffers and textures. Every glTF written is kept in
// CAGEMARK_GLTF_OUTPUTS for the Khronos validator (ctest `gltf_validator`).
#include <gtest/gtest.h>
#include <meshoptimizer.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <sstream>

#include "bulk/batch_embed.h"
#include "cli.h"
#include "core/error.h"
#include "core/file_io.h"
#include "formats/asset.h"
#include "formats/draco/draco_codec.h"
#include "formats/gltf/gltf_accessor.h"
#include "formats/gltf/gltf_asset.h"
#include "formats/gltf/gltf_document.h"
#include "mesh/mesh.h"
#include "pipeline/embed.h"
#include "pipeline/suspect.h"
#include "pipeline/verify.h"
#include "record/record.h"
#include "test_env.h"

using namespace cagemark;
namespace fs = std::filesystem;
using gltf::Json;

namespace {

const std::string kDuckGlb = "draco-testdata/KhronosSampleModels/Duck/glTF_Binary/Duck.glb",
                  kDuck = "draco-testdata/KhronosSampleModels/Duck/glTF/Duck.gltf",
                  kTruck = "draco-testdata/CesiumMilkTruck/glTF/CesiumMilkTruck.gltf",
                  kTruckDraco =
                      "gltf-test-2017-draco/CesiumMilkTruck/glTF-Draco/CesiumMilkTruck.gltf",
                  kTextured = "assimp-gltf2/BoxTextured-glTF/BoxTextured.gltf";

Cage obj(const std::string& name) {
  return read_asset(test::data_path("opensubdiv/" + name + ".obj"))->meshes[0].cage;
}

/// One mesh of a test scene: a cage, shifted, stored as float (draco_bits 0) or Draco.
struct Part {
  Cage cage;
  int draco_bits = 0;
  double shift = 0;
};

void pad4(std::string& s) {
  while (s.size() % 4) s.push_back('\0');
}

Json bounds(const Positions& p, bool max) {
  Json a = Json::array();
  for (int c = 0; c < 3; ++c)
    a.push_back(static_cast<float>(max ? p.col(c).maxCoeff() : p.col(c).minCoeff()));
  return a;
}

/// A GLB with one node and one mesh per part (one TRIANGLES primitive each, fanned polygons).
void write_scene(const std::vector<Part>& parts, const std::string& path) {
  std::string bin;
  Json views = Json::array(), accs = Json::array(), meshes = Json::array(), nodes = Json::array(),
       roots = Json::array();
  bool draco = false;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    const Part& part = parts[i];
    Positions pos = part.cage.positions;
    pos.col(0).array() += part.shift;
    const auto tris = fan_triangulate(part.cage.topology);
    Json prim = {{"mode", 4}};
    if (part.draco_bits > 0) {
      draco = true;
      const auto mesh = detail::make_draco_mesh(pos, tris);
      detail::DracoSettings st;
      st.bits[mesh->attribute(0)->unique_id()] = part.draco_bits;
      const std::string stream = detail::encode_draco_mesh(*mesh, st, 0);
      const auto back = detail::decode_draco_mesh(stream, "part");
      const Positions pts = detail::draco_point_positions(*back);
      views.push_back({{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", stream.size()}});
      bin += stream;
      pad4(bin);
      accs.push_back(
          {{"componentType", 5125}, {"count", 3 * back->num_faces()}, {"type", "SCALAR"}});
      accs.push_back({{"componentType", 5126},
                      {"count", back->num_points()},
                      {"type", "VEC3"},
                      {"min", bounds(pts, false)},
                      {"max", bounds(pts, true)}});
      prim["extensions"] = {
          {"KHR_draco_mesh_compression",
           {{"bufferView", views.size() - 1}, {"attributes", {{"POSITION", 0}}}}}};
    } else {
      std::vector<double> p(static_cast<std::size_t>(pos.size())), idx;
      for (Eigen::Index v = 0; v < pos.rows(); ++v)
        for (int c = 0; c < 3; ++c) p[static_cast<std::size_t>(3 * v + c)] = pos(v, c);
      for (const auto& t : tris) idx.insert(idx.end(), t.begin(), t.end());
      views.push_back({{"buffer", 0},
                       {"byteOffset", bin.size()},
                       {"byteLength", 4 * idx.size()},
                       {"target", 34963}});
      bin += gltf::pack(idx, 5125);
      views.push_back({{"buffer", 0},
                       {"byteOffset", bin.size()},
                       {"byteLength", 4 * p.size()},
                       {"target", 34962}});
      bin += gltf::pack(p, 5126);
      accs.push_back({{"bufferView", views.size() - 2},
                      {"componentType", 5125},
                      {"count", idx.size()},
                      {"type", "SCALAR"}});
      accs.push_back({{"bufferView", views.size() - 1},
                      {"componentType", 5126},
                      {"count", pos.rows()},
                      {"type", "VEC3"},
                      {"min", bounds(pos, false)},
                      {"max", bounds(pos, true)}});
    }
    prim["indices"] = accs.size() - 2;
    prim["attributes"] = {{"POSITION", accs.size() - 1}};
    meshes.push_back({{"name", part.cage.name}, {"primitives", {prim}}});
    nodes.push_back({{"mesh", i}, {"name", part.cage.name}});
    roots.push_back(i);
  }
  Json j = {{"asset", {{"version", "2.0"}}},
            {"buffers", {{{"byteLength", bin.size()}}}},
            {"bufferViews", views},
            {"accessors", accs},
            {"meshes", meshes},
            {"nodes", nodes},
            {"scenes", {{{"nodes", roots}}}},
            {"scene", 0}};
  if (draco) {
    j["extensionsUsed"] = {"KHR_draco_mesh_compression"};
    j["extensionsRequired"] = {"KHR_draco_mesh_compression"};
  }
  gltf::Document none;
  for (const WrittenFile& f : gltf::write_container(none, j, {bin}, {true}, path))
    write_file_atomic(f.path, f.bytes);
}

/// Every accessor with min/max declares the bounds of its data (what the validator checks).
void expect_bounds_match(const std::string& path) {
  const gltf::Document d = gltf::load_document(path, read_file(path));
  const gltf::BufferBytes bufs = gltf::model_buffers(d.model);
  for (std::size_t a = 0; a < d.model.accessors.size(); ++a) {
    const Json& aj = d.json["accessors"][a];
    if (!aj.contains("min") || d.model.accessors[a].bufferView < 0) continue;
    const std::vector<double> v = gltf::read_accessor(d.model, static_cast<int>(a), bufs, false);
    const std::size_t nc = aj["min"].size();
    for (std::size_t c = 0; c < nc; ++c) {
      double lo = 1e300, hi = -1e300;
      for (std::size_t i = c; i < v.size(); i += nc)
        lo = std::min(lo, v[i]), hi = std::max(hi, v[i]);
      EXPECT_EQ(static_cast<float>(aj["min"][c].get<double>()), static_cast<float>(lo))
          << path << " accessor " << a;
      EXPECT_EQ(static_cast<float>(aj["max"][c].get<double>()), static_cast<float>(hi))
          << path << " accessor " << a;
    }
  }
}

class GltfScene : public ::testing::Test {
 protected:
  void SetUp() override {
    name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    dir = fs::temp_directory_path() /
          ("cagemark_gltf_scene_" + name + "_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    key =
        Bytes{'s', 'c', 'e', 'n', 'e', '-', 't', 'e', 's', 't', '-', 'k', 'e', 'y', '-', '0', '1'};
  }
  void TearDown() override {
    if (const char* keep = std::getenv("CAGEMARK_GLTF_OUTPUTS")) {
      std::error_code ec;
      const fs::path to = fs::path(keep) / ("scene_" + name);
      fs::create_directories(to, ec);
      fs::copy(dir, to, fs::copy_options::recursive | fs::copy_options::overwrite_existing, ec);
    }
    fs::remove_all(dir);
  }
  std::string p(const std::string& f) const { return (dir / f).string(); }
  EmbedOptions options(const std::string& in, const std::string& out) const {
    EmbedOptions eo;
    eo.input = in;
    eo.output = out;
    eo.key = key;
    eo.message = Bits(32);
    for (std::size_t i = 0; i < 32; ++i)
      eo.message[i] = static_cast<std::uint8_t>((i * 5 + 1) % 3 == 0);
    eo.distortion = false;
    return eo;
  }
  VerifyReport verify(const std::string& suspect, const std::string& record) const {
    VerifyOptions vo;
    vo.suspect = suspect;
    vo.record = record;
    vo.key = key;
    return verify_file(vo);
  }
  /// The engine-like scene: a plain float mesh, Draco meshes at the pipeline's 11 bits (one of
  /// them small: 72 vertices, just enough for 32 bits at rate 1/2), a non-manifold "fin" (its
  /// manifold split has 7 vertices) and two meshes too small for a 32-bit payload.
  std::vector<Part> engine() const {
    Cage fin;  // a tetrahedron with a third face on one edge: not a 2-manifold
    fin.name = "fin";
    fin.topology.num_vertices = 5;
    fin.topology.face_sizes = {3, 3, 3, 3, 3};
    fin.topology.face_vertices = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3, 0, 1, 4};
    fin.positions.resize(5, 3);
    fin.positions << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0.5, -1, 0.5;
    return {{obj("catmark_pawn"), 0, 0},    {obj("catmark_bishop"), 11, 3},
            {obj("catmark_helmet"), 11, 6}, {fin, 11, 9},
            {obj("catmark_torus"), 11, 12}, {obj("loop_icosahedron"), 11, 15}};
  }
  std::string name;
  fs::path dir;
  Bytes key;
};

}  // namespace

TEST_F(GltfScene, PerMeshPolicyMarksWhatItCanAndReportsTheRest) {
  CAGEMARK_REQUIRE_DATA("opensubdiv/catmark_helmet.obj");
  write_scene(engine(), p("engine.glb"));
  const EmbedReport r = embed_file(options(p("engine.glb"), p("engine_marked.glb")));
  // Marked: pawn, bishop, helmet; skipped as too small: the fin (a non-manifold mesh is marked
  // on its manifold split, 7 vertices here), torus and icosahedron.
  ASSERT_EQ(r.cages.size(), 3u);
  ASSERT_EQ(r.skipped.size(), 3u);
  EXPECT_EQ(r.cages[2]["index"], 2);
  EXPECT_EQ(r.cages[2]["vertices"], 72);
  EXPECT_EQ(r.skipped[0]["index"], 3);
  EXPECT_EQ(r.skipped[0]["reason"], "capacity");
  EXPECT_EQ(r.skipped[0]["vertices"], 5);
  EXPECT_EQ(r.skipped[1]["index"], 4);
  EXPECT_EQ(r.skipped[1]["reason"], "capacity");
  EXPECT_EQ(r.skipped[2]["index"], 5);
  EXPECT_EQ(r.skipped[2]["vertices"], 12);
  EXPECT_EQ(r.cages[1]["draco"]["position_bits"], 11);  // the input's bits were enough
  EXPECT_FALSE(r.cages[1].contains("draco_bits_attempts"));
  EXPECT_FALSE(r.cages[0].contains("draco"));  // plain float
  // The record lists the skipped meshes; verify finds every marked mesh whole.
  const Record rec = parse_record(read_file(r.record), key);
  ASSERT_EQ(rec.skipped.size(), 3u);
  EXPECT_EQ(rec.skipped[2]["label"], "mesh 5 'loop_icosahedron'");
  const VerifyReport v = verify(p("engine_marked.glb"), r.record);
  EXPECT_TRUE(v.detected);
  ASSERT_EQ(v.cages.size(), 3u);
  for (const CageVerdict& c : v.cages) EXPECT_EQ(c.extraction.bits_matched, 32u) << c.cage_name;
  // The skipped meshes are written as they were: the same Draco stream.
  const gltf::Document in = gltf::load_document(p("engine.glb"), read_file(p("engine.glb")));
  const gltf::Document out =
      gltf::load_document(p("engine_marked.glb"), read_file(p("engine_marked.glb")));
  auto stream = [](const gltf::Document& d, int mesh) {
    const Json& v = d.json["bufferViews"][d.json["meshes"][mesh]["primitives"][0]["extensions"]
                                                ["KHR_draco_mesh_compression"]["bufferView"]
                                                    .get<std::size_t>()];
    return d.buffers[0].substr(v.value("byteOffset", std::size_t(0)),
                               v["byteLength"].get<std::size_t>());
  };
  for (int m : {3, 4, 5}) EXPECT_EQ(stream(in, m), stream(out, m)) << m;
  EXPECT_NE(stream(in, 1), stream(out, 1));
  expect_bounds_match(p("engine_marked.glb"));
}

TEST_F(GltfScene, DracoBitsRaisedPerMeshToTheSmallestThatPasses) {
  CAGEMARK_REQUIRE_DATA("opensubdiv/catmark_helmet.obj");
  write_scene(engine(), p("engine.glb"));
  EmbedOptions eo = options(p("engine.glb"), p("raised.glb"));
  eo.write.draco_bits = 4;  // 1/15 of each mesh's box: no mark survives
  const EmbedReport r = embed_file(eo);
  ASSERT_EQ(r.cages.size(), 3u);
  for (std::size_t c : {1u, 2u}) {  // the Draco meshes, each raised one bit at a time on its own
    SCOPED_TRACE(c);
    const int final_bits = r.cages[c]["draco"]["position_bits"];
    EXPECT_GT(final_bits, 4);
    EXPECT_LE(final_bits, 16);
    const auto& attempts = r.cages[c]["draco_bits_attempts"];
    ASSERT_EQ(attempts.size(), static_cast<std::size_t>(final_bits - 4 + 1));
    for (std::size_t k = 0; k < attempts.size(); ++k) {
      EXPECT_EQ(attempts[k]["draco_bits"], 4 + static_cast<int>(k));
      EXPECT_EQ(attempts[k]["bits_matched"] == 32, k + 1 == attempts.size()) << k;
    }
  }
  const VerifyReport v = verify(p("raised.glb"), r.record);
  ASSERT_EQ(v.cages.size(), 3u);
  for (const CageVerdict& c : v.cages) EXPECT_EQ(c.extraction.bits_matched, 32u) << c.cage_name;
  expect_bounds_match(p("raised.glb"));
}

TEST_F(GltfScene, BoundedRaiseSkipsAndRequireAllRefuses) {
  CAGEMARK_REQUIRE_DATA("opensubdiv/catmark_helmet.obj");
  write_scene(engine(), p("engine.glb"));
  EmbedOptions eo = options(p("engine.glb"), p("capped.glb"));
  eo.write.draco_bits = 4;
  eo.max_draco_bits = 4;  // no raise: the Draco meshes lose their marks, the float one keeps it
  const EmbedReport r = embed_file(eo);
  ASSERT_EQ(r.cages.size(), 1u);
  EXPECT_EQ(r.cages[0]["index"], 0);
  ASSERT_EQ(r.skipped.size(), 5u);
  EXPECT_EQ(r.skipped[3]["index"], 1);
  EXPECT_EQ(r.skipped[3]["reason"], "self-check");
  EXPECT_LT(r.skipped[3]["attempts"][0]["bits_matched"].get<int>(), 32);
  EXPECT_NE(r.skipped[3]["detail"].get<std::string>().find("Draco POSITION bits 4..4"),
            std::string::npos);
  EXPECT_TRUE(verify(p("capped.glb"), r.record).detected);
  // --require-all: the asset is refused, nothing is written.
  eo.output = p("strict.glb");
  eo.require_all = true;
  eo.write.draco_bits = 0;
  eo.max_draco_bits = 16;
  try {
    embed_file(eo);
    ADD_FAILURE() << "--require-all must refuse a scene with meshes that cannot carry the mark";
  } catch (const Error& e) {
    // The fin, first to fail: its manifold split (7 vertices) is too small for 32 bits.
    EXPECT_NE(
        std::string(e.what()).find("non-manifold 5-vertex cage, marked on its manifold split"),
        std::string::npos)
        << e.what();
  }
  write_scene({engine()[0], engine()[1], engine()[4]}, p("small.glb"));
  eo.input = p("small.glb");
  try {
    embed_file(eo);
    ADD_FAILURE() << "--require-all must refuse a scene with a mesh too small for the payload";
  } catch (const CapacityError& e) {
    EXPECT_NE(std::string(e.what()).find("cage has 32 vertices"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(p("strict.glb")));
  EXPECT_FALSE(fs::exists(p("strict.glb.cagemark.json")));
}

TEST_F(GltfScene, CliReportsEveryMeshAndExitCodes) {
  CAGEMARK_REQUIRE_DATA("opensubdiv/catmark_helmet.obj");
  write_scene(engine(), p("engine.glb"));
  const std::string keyfile = p("k.key");
  write_file_atomic(keyfile, "scene-cli-key-0123456789abcdef\n");
  ::chmod(keyfile.c_str(), 0600);
  auto cli = [&](std::vector<std::string> args, std::string* text = nullptr) {
    args.insert(args.begin(), "cagemark");
    std::ostringstream out, err;
    const int rc = run(args, out, err);
    if (text) *text = out.str() + err.str();
    return rc;
  };
  std::string text;
  ASSERT_EQ(cli({"embed", p("engine.glb"), p("m.glb"), "-m", "hex:c0ffee42", "--no-distortion",
                 "--key-file", keyfile},
                &text),
            0)
      << text;
  EXPECT_NE(text.find("skipped mesh 4 'catmark_torus' (32 vertices, left unmarked)"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("skipped mesh 3 'fin' (5 vertices, left unmarked): non-manifold 5-vertex"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("Draco: re-encoded at 11 POSITION bits"), std::string::npos) << text;
  ASSERT_EQ(cli({"embed", p("engine.glb"), p("r.glb"), "-m", "hex:c0ffee42", "--no-distortion",
                 "--key-file", keyfile, "--draco-bits", "4"},
                &text),
            0)
      << text;
  EXPECT_NE(text.find("(raised for the mark to survive)"), std::string::npos) << text;
  ASSERT_EQ(cli({"embed", p("engine.glb"), p("j.glb"), "-m", "hex:c0ffee42", "--no-distortion",
                 "--key-file", keyfile, "--json"},
                &text),
            0);
  const nlohmann::json j = nlohmann::json::parse(text.substr(0, text.rfind('}') + 1));
  EXPECT_EQ(j["skipped"].size(), 3u);
  EXPECT_EQ(j["cages"].size(), 3u);
  EXPECT_EQ(cli({"embed", p("engine.glb"), p("s.glb"), "-m", "hex:c0ffee42", "--no-distortion",
                 "--key-file", keyfile, "--require-all"},
                &text),
            static_cast<int>(ExitCode::Capacity))
      << text;  // the fin: its split is too small
  EXPECT_FALSE(fs::exists(p("s.glb")));
  // inspect names the scheme embed uses: Loop for the all-triangle glTF meshes.
  ASSERT_EQ(cli({"inspect", test::data_path(kDuckGlb), "--json"}, &text), 0);
  EXPECT_EQ(nlohmann::json::parse(text)["cages"][0]["scheme"], "loop");
  // registry list takes the registry positionally and as --registry.
  ASSERT_EQ(
      cli({"registry", "import", p("reg.db"), p("m.glb.cagemark.json"), "--key-file", keyfile},
          &text),
      0)
      << text;
  std::string a, b;
  ASSERT_EQ(cli({"registry", "list", p("reg.db")}, &a), 0) << a;
  ASSERT_EQ(cli({"registry", "list", "--registry", p("reg.db")}, &b), 0) << b;
  EXPECT_EQ(a, b);
  EXPECT_NE(a.find("m.glb"), std::string::npos) << a;
  ASSERT_EQ(cli({"registry", "export", "--registry", p("reg.db"), p("exported")}, &text), 0)
      << text;
  EXPECT_TRUE(fs::exists(p("exported/registry-index.jsonl")));
  EXPECT_EQ(cli({"registry", "list", p("reg.db"), "--registry", p("other.db")}, &text),
            static_cast<int>(ExitCode::Usage));
}

TEST_F(GltfScene, NoDracoAndDracoOutputsDeclareTheirBounds) {
  CAGEMARK_REQUIRE_DATA(kTruckDraco);
  for (const bool no_draco : {true, false}) {
    EmbedOptions eo =
        options(test::data_path(kTruckDraco), p(no_draco ? "plain.glb" : "draco.glb"));
    eo.write.no_draco = no_draco;
    const EmbedReport r = embed_file(eo);
    ASSERT_EQ(r.cages.size(), 2u);
    expect_bounds_match(eo.output);
    EXPECT_TRUE(verify(eo.output, r.record).detected);
    const gltf::Document d = gltf::load_document(eo.output, read_file(eo.output));
    EXPECT_EQ(d.json.contains("extensionsRequired"), !no_draco);
    if (!no_draco) {
      // Draco's own points, not the input's: the report says how many and which attributes
      // were quantised again (the input's bits).
      const auto& dj = r.cages[0]["draco"];
      EXPECT_GT(dj["points_in"].get<std::size_t>(), 0u);
      EXPECT_GT(dj["points_out"].get<std::size_t>(), 0u);
      EXPECT_TRUE(dj["requantised"].contains("NORMAL")) << dj.dump();
    }
  }
}

namespace {

/// `src` rewritten with EXT_meshopt_compression, as gltfpack -c lays it out: every vertex view
/// (stride a multiple of 4) and index view compressed into buffer 0, the decoded data in a
/// fallback buffer 1 without bytes. POSITION views get `position_filter` ("NONE" or
/// "EXPONENTIAL" with 15 mantissa bits).
void write_meshopt(const std::string& src, const std::string& out,
                   const std::string& position_filter) {
  const gltf::Document d = gltf::load_document(src, read_file(src));
  Json j = d.json;
  std::set<std::size_t> position_views, index_views;
  for (const Json& m : j["meshes"])
    for (const Json& pr : m["primitives"]) {
      position_views.insert(
          j["accessors"][pr["attributes"]["POSITION"].get<std::size_t>()]["bufferView"]
              .get<std::size_t>());
      if (pr.contains("indices"))
        index_views.insert(
            j["accessors"][pr["indices"].get<std::size_t>()]["bufferView"].get<std::size_t>());
    }
  std::string compressed, fallback;
  for (std::size_t v = 0; v < j["bufferViews"].size(); ++v) {
    Json& bv = j["bufferViews"][v];
    const std::string bytes = d.buffers[bv["buffer"].get<std::size_t>()].substr(
        bv.value("byteOffset", std::size_t(0)), bv["byteLength"].get<std::size_t>());
    std::size_t stride = bv.value("byteStride", std::size_t(0));
    const bool indices = index_views.count(v) > 0;
    if (indices) stride = 2;                        // the samples' indices are UNSIGNED_SHORT
    if (!indices && (stride == 0 || stride % 4)) {  // not vertex data (an image): stays in buffer 0
      pad4(compressed);
      bv["buffer"] = 0;
      bv["byteOffset"] = compressed.size();
      compressed += bytes;
      continue;
    }
    const std::size_t count = bytes.size() / stride;
    std::string encoded;
    std::string filter = "NONE";
    if (indices) {
      std::vector<unsigned int> idx(count);
      for (std::size_t i = 0; i < count; ++i)
        idx[i] = static_cast<unsigned char>(bytes[2 * i]) |
                 static_cast<unsigned char>(bytes[2 * i + 1]) << 8;
      encoded.resize(meshopt_encodeIndexBufferBound(count, 65536));
      encoded.resize(meshopt_encodeIndexBuffer(reinterpret_cast<unsigned char*>(encoded.data()),
                                               encoded.size(), idx.data(), count));
    } else {
      std::string data = bytes;
      if (position_views.count(v) && position_filter == "EXPONENTIAL") {
        filter = position_filter;
        std::vector<float> f(bytes.size() / 4);
        std::memcpy(f.data(), bytes.data(), bytes.size());
        meshopt_encodeFilterExp(data.data(), count, stride, 15, f.data());
        // The accessors' bounds must be those of the values a decoder reads.
        std::string decoded = data;
        meshopt_decodeFilterExp(decoded.data(), count, stride);
        for (Json& aj : j["accessors"]) {
          if (aj.value("bufferView", std::size_t(-1)) != v || !aj.contains("min")) continue;
          const std::size_t off = aj.value("byteOffset", std::size_t(0)), nc = aj["min"].size();
          for (std::size_t c = 0; c < nc; ++c) {
            float lo = 1e30f, hi = -1e30f;
            for (std::size_t e = 0; e < aj["count"].get<std::size_t>(); ++e) {
              float x;
              std::memcpy(&x, decoded.data() + off + e * stride + 4 * c, 4);
              lo = std::min(lo, x), hi = std::max(hi, x);
            }
            aj["min"][c] = lo;
            aj["max"][c] = hi;
          }
        }
      }
      encoded.resize(meshopt_encodeVertexBufferBound(count, stride));
      encoded.resize(meshopt_encodeVertexBuffer(reinterpret_cast<unsigned char*>(encoded.data()),
                                                encoded.size(), data.data(), count, stride));
    }
    pad4(compressed);
    pad4(fallback);
    Json ext = {{"buffer", 0},
                {"byteOffset", compressed.size()},
                {"byteLength", encoded.size()},
                {"byteStride", stride},
                {"mode", indices ? "TRIANGLES" : "ATTRIBUTES"},
                {"count", count}};
    if (filter != "NONE") ext["filter"] = filter;
    compressed += encoded;
    bv["buffer"] = 1;
    bv["byteOffset"] = fallback.size();
    bv["byteLength"] = bytes.size();
    bv["extensions"] = {{"EXT_meshopt_compression", ext}};
    fallback += bytes;
  }
  pad4(compressed);
  pad4(fallback);
  j["buffers"] = {{{"byteLength", compressed.size()}},
                  {{"byteLength", fallback.size()},
                   {"extensions", {{"EXT_meshopt_compression", {{"fallback", true}}}}}}};
  j["extensionsUsed"].push_back("EXT_meshopt_compression");
  j["extensionsRequired"].push_back("EXT_meshopt_compression");
  gltf::Document none;
  none.path = src;
  for (const WrittenFile& f : gltf::write_container(none, j, {compressed, ""}, {true, true}, out))
    write_file_atomic(f.path, f.bytes);
}

}  // namespace

TEST_F(GltfScene, MeshoptReadsAsItsSourceAndIsWrittenBackCompressed) {
  CAGEMARK_REQUIRE_DATA(kTruck);
  for (const std::string filter : {"NONE", "EXPONENTIAL"}) {
    SCOPED_TRACE(filter);
    const std::string in = p("truck_meshopt_" + filter + ".glb"),
                      out = p("truck_meshopt_" + filter + "_marked.glb");
    write_meshopt(test::data_path(kTruck), in, filter);
    const auto plain = read_asset(test::data_path(kTruck)), packed = read_asset(in);
    ASSERT_EQ(packed->meshes.size(), plain->meshes.size());
    for (std::size_t m = 0; m < plain->meshes.size(); ++m) {
      // The index codec may rotate a triangle's corners, so the welded vertex order differs:
      // compared through a correspondence. 15 mantissa bits: within 2^-14 of each magnitude.
      const Cage& a = plain->meshes[m].cage;
      const Cage& b = packed->meshes[m].cage;
      ASSERT_EQ(b.num_vertices(), a.num_vertices());
      EXPECT_EQ(b.topology.num_faces(), a.topology.num_faces());
      const Correspondence c = correspond(a, b.topology, b.positions, Align::None, false);
      ASSERT_TRUE(c.found);
      EXPECT_LE(c.fit_rms, filter == "NONE" ? 1e-12 : 3e-4);
    }
    const EmbedReport r = embed_file(options(in, out));
    ASSERT_EQ(r.cages.size(), 2u);
    const gltf::Document d = gltf::load_document(out, read_file(out));
    EXPECT_TRUE(d.json["extensionsRequired"].dump().find("EXT_meshopt_compression") !=
                std::string::npos);
    EXPECT_FALSE(d.json["buffers"][1].contains("uri"));  // the fallback stays without bytes
    EXPECT_EQ(r.files.size(), 1u);                       // ... and without a file
    // Still compressed: the output is about the size of the input (not the 3x of decoded data).
    EXPECT_LT(read_file(out).size(), read_file(in).size() * 11 / 10);
    expect_bounds_match(out);
    const VerifyReport v = verify(out, r.record);
    EXPECT_TRUE(v.detected);
    for (const CageVerdict& c : v.cages) EXPECT_EQ(c.extraction.bits_matched, 32u) << c.cage_name;
    // Unmarked write-back: the very same bytes.
    for (const WrittenFile& f : packed->write(p("same.glb"), {}, {}))
      EXPECT_EQ(f.bytes, read_file(in));
  }
}

TEST_F(GltfScene, MeshoptRefusesWhatItCannotDecode) {
  CAGEMARK_REQUIRE_DATA(kTruck);
  write_meshopt(test::data_path(kTruck), p("ok.glb"), "NONE");
  gltf::Document d = gltf::load_document(p("ok.glb"), read_file(p("ok.glb")));
  auto variant = [&](const std::string& file,
                     const std::function<void(Json&, std::string&)>& edit) {
    Json j = d.json;
    std::string bin = d.buffers[0];
    edit(j, bin);
    gltf::Document none;
    for (const WrittenFile& f : gltf::write_container(none, j, {bin, ""}, {true, true}, p(file)))
      write_file_atomic(f.path, f.bytes);
    try {
      read_asset(p(file));
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  std::size_t pos_view = 0;
  for (std::size_t v = 0; v < d.json["bufferViews"].size(); ++v)
    if (d.json["bufferViews"][v].contains("extensions")) pos_view = v;
  const auto ext = [&](Json& j) -> Json& {
    return j["bufferViews"][pos_view]["extensions"]["EXT_meshopt_compression"];
  };
  EXPECT_NE(variant("mode.glb", [&](Json& j, std::string&) { ext(j)["mode"] = "STRIPS"; })
                .find("has mode 'STRIPS'"),
            std::string::npos);
  EXPECT_NE(variant("stride.glb", [&](Json& j, std::string&) { ext(j)["byteStride"] = 6; })
                .find("byteStride 6"),
            std::string::npos);
  EXPECT_NE(variant("range.glb", [&](Json& j, std::string&) { ext(j)["byteOffset"] = 1 << 30; })
                .find("reaches past the end"),
            std::string::npos);
  EXPECT_NE(variant("count.glb", [&](Json& j, std::string&) { ext(j)["count"] = 1 << 24; })
                .find("exceeds the view's byteLength"),
            std::string::npos);
  EXPECT_NE(variant("corrupt.glb",
                    [&](Json& j, std::string& bin) {
                      const std::size_t off = ext(j)["byteOffset"], len = ext(j)["byteLength"];
                      for (std::size_t i = off; i < off + len; ++i)
                        bin[i] = static_cast<char>(0xff);
                    })
                .find("does not decode"),
            std::string::npos);
}

TEST_F(GltfScene, BatchWithholdsTheFilesOfAFailedAsset) {
  CAGEMARK_REQUIRE_DATA(kTextured);
  CAGEMARK_REQUIRE_DATA(kDuck);
  const fs::path in = dir / "in";
  fs::create_directories(in / "box");
  fs::create_directories(in / "duck");
  for (const char* f : {"BoxTextured.gltf", "BoxTextured0.bin", "CesiumLogoFlat.png"})
    fs::copy(fs::path(test::data_path(kTextured)).parent_path() / f, in / "box" / f);
  for (const char* f : {"Duck.gltf", "Duck0.bin", "DuckCM.png"})
    fs::copy(fs::path(test::data_path(kDuck)).parent_path() / f, in / "duck" / f);
  write_file_atomic((in / "readme.txt").string(), "not an asset\n");
  BatchEmbedOptions o;
  o.input_root = in.string();
  o.output_root = (dir / "out").string();
  o.sidecars = true;
  o.embed = options("", "");
  o.message = "hex:c0ffee42";
  o.jobs = 1;
  const BatchEmbedResult r = run_batch_embed(o, {});
  std::map<std::string, std::string> status;
  for (const BatchFile& f : r.files) status[f.relative] = f.status;
  EXPECT_EQ(status["box/BoxTextured.gltf"], "failed");  // 8 vertices: too small for 32 bits
  EXPECT_EQ(status["box/BoxTextured0.bin"], "withheld");
  EXPECT_EQ(status["box/CesiumLogoFlat.png"], "withheld");
  EXPECT_EQ(status["duck/Duck.gltf"], "marked");
  EXPECT_EQ(status["readme.txt"], "copied");
  EXPECT_FALSE(fs::exists(dir / "out/box/BoxTextured0.bin"));
  EXPECT_FALSE(fs::exists(dir / "out/box/CesiumLogoFlat.png"));
  EXPECT_TRUE(fs::exists(dir / "out/duck/Duck0.bin"));
  EXPECT_TRUE(fs::exists(dir / "out/duck/DuckCM.png"));
  EXPECT_EQ(r.exit_code(), static_cast<int>(ExitCode::Capacity));
}
