// glTF/GLB (plain, Draco, quantized, sparse, interleaved) and Draco .drc assets: the shared
// files read as documented, an unmarked write-back is the same asset, a moved one changes only
// POSITION bytes (seams closed, bounds updated), embed -> verify at 100% on GLB, .gltf, Draco
// and .drc, Draco-attacked copies still verify, hostile or unsupported input is an InputError.
// With CAGEMARK_GLTF_OUTPUTS set, every glTF written is kept there for the Khronos validator
// (the ctest `gltf_validator` runs scripts/validate_gltf.sh on them).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>

#include "cli.h"
#include "core/error.h"
#include "core/file_io.h"
#include "formats/asset.h"
#include "formats/draco/draco_attack.h"
#include "formats/draco/draco_codec.h"
#include "formats/gltf/gltf_accessor.h"
#include "formats/gltf/gltf_asset.h"
#include "formats/gltf/gltf_document.h"
#include "mesh/mesh.h"
#include "pipeline/embed.h"
#include "pipeline/verify.h"

using namespace cagemark;
namespace fs = std::filesystem;

namespace {

const fs::path kData = CAGEMARK_TEST_DATA;
const std::string kBox = "draco-testdata/Box/glTF/Box.gltf",
                  kBoxGlb = "draco-testdata/Box/glTF_Binary/Box.glb",
                  kBoxDraco = "draco-testdata/Box/glTF_Binary/Box_Draco.glb",
                  kBoxDraco2 = "gltf-transform/extensions/test/in/BoxDraco.gltf",
                  kEmbedded = "gltf-transform/core/test/in/Box_glTF-Embedded/Box.gltf",
                  kTextured = "assimp-gltf2/BoxTextured-glTF/BoxTextured.gltf",
                  kTexturedGlb = "assimp-gltf2/BoxTextured-glTF-Binary/BoxTextured.glb",
                  kDuck = "draco-testdata/KhronosSampleModels/Duck/glTF/Duck.gltf",
                  kDuckGlb = "draco-testdata/KhronosSampleModels/Duck/glTF_Binary/Duck.glb",
                  kTruck = "draco-testdata/CesiumMilkTruck/glTF/CesiumMilkTruck.gltf",
                  kDuckDraco = "gltf-test-2017-draco/Duck/glTF-Draco/Duck.gltf",
                  kTruckDraco =
                      "gltf-test-2017-draco/CesiumMilkTruck/glTF-Draco/CesiumMilkTruck.gltf",
                  kCar = "draco-testdata/car.drc",
                  kOctagon = "draco-testdata/octagon_preserved.drc",
                  kPointCloud = "draco-testdata/cube_pc.drc";

std::string data(const std::string& rel) { return (kData / rel).string(); }

#define NEED(rel) \
  ASSERT_TRUE(fs::exists(kData / (rel))) << "test data missing: " << (kData / (rel)).string()

std::string sample(const char* name) {
  return std::string(CAGEMARK_SOURCE_DIR) + "/samples/" + name;
}

class Gltf : public ::testing::Test {
 protected:
  void SetUp() override {
    name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    // The pid too: the ctest `gltf_validator` runs this suite while ctest runs its tests.
    dir = fs::temp_directory_path() / ("cagemark_gltf_" + name + "_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    key = Bytes{'g', 'l', 't', 'f', '-', 't', 'e', 's', 't',
                '-', 'k', 'e', 'y', '-', '0', '1', '2', '3'};
  }
  void TearDown() override {
    // Keep every glTF written (with its siblings) for the validator run.
    if (const char* keep = std::getenv("CAGEMARK_GLTF_OUTPUTS"); keep && keep_outputs) {
      std::error_code ec;
      fs::create_directories(fs::path(keep) / name, ec);
      fs::copy(dir, fs::path(keep) / name,
               fs::copy_options::recursive | fs::copy_options::overwrite_existing, ec);
    }
    fs::remove_all(dir);
  }
  std::string p(const std::string& f) const { return (dir / f).string(); }
  static void write_all(const std::vector<WrittenFile>& files) {
    for (const auto& f : files) {
      fs::create_directories(fs::path(f.path).parent_path());
      write_file_atomic(f.path, f.bytes);
    }
  }
  /// Embeds `in` as `out` (32 bits unless given), verifies `out`; returns the verify report.
  VerifyReport embed_verify(const std::string& in, const std::string& out, std::size_t bits = 32,
                            AssetWriteOptions w = {}) {
    EmbedOptions eo;
    eo.input = in;
    eo.output = out;
    eo.key = key;
    eo.watermark.bits = bits;
    eo.message = Bits(bits);
    for (std::size_t i = 0; i < bits; ++i)
      eo.message[i] = static_cast<std::uint8_t>((i * 7 + 3) % 5 < 2);
    eo.distortion = false;
    eo.write = w;
    const EmbedReport er = embed_file(eo);
    EXPECT_GE(er.cages.size(), 1u);
    VerifyOptions vo;
    vo.suspect = out;
    vo.record = er.record;
    vo.key = key;
    return verify_file(vo);
  }
  static void expect_full(const VerifyReport& r, std::size_t cages) {
    EXPECT_TRUE(r.detected);
    ASSERT_EQ(r.cages.size(), cages);
    for (const CageVerdict& c : r.cages) {
      EXPECT_EQ(c.extraction.bits_matched, c.extraction.bits_total)
          << c.cage_name << ": " << c.reason;
      EXPECT_LT(c.extraction.false_alarm_probability, 1e-6) << c.cage_name;
    }
  }
  std::string name;
  fs::path dir;
  bool keep_outputs = true;  ///< false for tests that write invalid files on purpose
  Bytes key;
};

/// A deterministic move of every vertex by up to 1 % of the bounding box side.
Positions moved(const Positions& p) {
  const double side = bounding_box(p).largest_side();
  Positions q = p;
  for (Eigen::Index i = 0; i < p.rows(); ++i)
    for (int c = 0; c < 3; ++c)
      q(i, c) += 0.01 * side * std::sin(1.7 * static_cast<double>(i) + 2.1 * c);
  return q;
}

std::vector<Positions> moved_all(const Asset& a) {
  std::vector<Positions> out;
  for (const auto& m : a.meshes) out.push_back(moved(m.cage.positions));
  return out;
}

gltf::Document load(const std::string& path) { return gltf::load_document(path, read_file(path)); }

/// Accessor indices used as POSITION.
std::set<std::size_t> position_accessors(const gltf::Json& j) {
  std::set<std::size_t> s;
  for (const auto& m : j["meshes"])
    for (const auto& pr : m["primitives"])
      s.insert(pr["attributes"]["POSITION"].get<std::size_t>());
  return s;
}

nlohmann::json plain(const gltf::Json& j) { return nlohmann::json::parse(j.dump()); }

std::string error_of(const std::string& path) {
  try {
    read_asset(path);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

int run_cli(std::vector<std::string> args) {
  args.insert(args.begin(), "cagemark");
  std::ostringstream out, err;
  return run(args, out, err);
}

}  // namespace

TEST_F(Gltf, SharedFilesReadAsCages) {
  NEED(kTruck);
  struct Want {
    std::string file;
    std::size_t cages, v0, f0;
  };
  for (const Want& w : std::vector<Want>{{kBox, 1, 8, 12},
                                         {kBoxGlb, 1, 8, 12},
                                         {kBoxDraco, 1, 8, 12},
                                         {kBoxDraco2, 1, 8, 12},
                                         {kEmbedded, 1, 8, 12},
                                         {kTextured, 1, 8, 12},
                                         {kTexturedGlb, 1, 8, 12},
                                         {kDuck, 1, 2108, 4212},
                                         {kDuckGlb, 1, 2108, 4212},
                                         {kDuckDraco, 1, 2108, 4212},
                                         {kTruck, 2, 1066, 2088},
                                         {kTruckDraco, 2, 1186, 2088},
                                         {kCar, 1, 922, 1744},
                                         {kOctagon, 1, 8, 1}}) {
    SCOPED_TRACE(w.file);
    auto a = read_asset(data(w.file));
    ASSERT_EQ(a->meshes.size(), w.cages);
    const Cage& c = a->meshes[0].cage;
    EXPECT_EQ(c.num_vertices(), w.v0);  // UV/normal seams welded: Box 24 glTF vertices -> 8
    EXPECT_EQ(c.topology.num_faces(), w.f0);
    for (const auto& m : a->meshes) EXPECT_NO_THROW(validate_cage(m.cage)) << m.label;
  }
  auto truck = read_asset(data(kTruck));
  EXPECT_EQ(truck->meshes[1].label, "mesh 1 'Wheels'");
  EXPECT_EQ(truck->meshes[1].where["nodes"], nlohmann::json::array({2, 4}));
  EXPECT_EQ(truck->meshes[1].cage.num_vertices(), 388u);
  auto oct = read_asset(data(kOctagon));
  EXPECT_EQ(oct->meshes[0].cage.topology.face_sizes,
            std::vector<std::uint32_t>{8});  // polygon kept
}

TEST_F(Gltf, RefusesWhatItCannotRead) {
  NEED(kPointCloud);
  keep_outputs = false;
  EXPECT_NE(error_of(data(kPointCloud)).find("point cloud"), std::string::npos);
  // A LINES primitive: the message names the mesh, the primitive and the mode.
  write_file_atomic(
      p("lines.gltf"),
      R"({"asset":{"version":"2.0"},"buffers":[{"byteLength":24,"uri":"data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAA"}],
                    "bufferViews":[{"buffer":0,"byteLength":24}],"accessors":[{"bufferView":0,"componentType":5126,"count":2,"type":"VEC3","min":[0,0,0],"max":[1,0,0]}],
                    "meshes":[{"name":"wire","primitives":[{"attributes":{"POSITION":0},"mode":1}]}]})");
  const std::string e = error_of(p("lines.gltf"));
  EXPECT_NE(e.find("mesh 0 'wire' primitive 0"), std::string::npos) << e;
  EXPECT_NE(e.find("mode 1 (LINES)"), std::string::npos) << e;
  write_file_atomic(p("bad.glb"), std::string("glTF\2\0\0\0\x40\0\0\0", 12));
  EXPECT_FALSE(error_of(p("bad.glb")).empty());
  // EXT_meshopt_compression is read (test_gltf_scene); its successor is not yet.
  write_file_atomic(
      p("meshopt.gltf"),
      R"({"asset":{"version":"2.0"},"extensionsRequired":["KHR_meshopt_compression"]})");
  EXPECT_NE(error_of(p("meshopt.gltf")).find("requires KHR_meshopt_compression"),
            std::string::npos);
}

TEST_F(Gltf, UnmarkedWriteBackIsTheSameAsset) {
  NEED(kTruckDraco);
  for (const std::string& f : {kBox, kBoxGlb, kBoxDraco, kBoxDraco2, kEmbedded, kTextured,
                               kTexturedGlb, kDuck, kTruck, kDuckDraco, kTruckDraco}) {
    SCOPED_TRACE(f);
    // One folder per file: siblings of different files may share a name (Duck0.bin).
    const std::string in = data(f), out = p(std::to_string(std::hash<std::string>{}(f) % 100000) +
                                            "/" + fs::path(f).filename().string());
    auto a = read_asset(in);
    const auto files = a->write(out, {}, {});
    write_all(files);
    const gltf::Document d0 = load(in), d1 = load(out);
    EXPECT_EQ(plain(d0.json), plain(d1.json));
    ASSERT_EQ(d0.buffers.size(), d1.buffers.size());
    for (std::size_t i = 0; i < d0.buffers.size(); ++i)
      EXPECT_TRUE(d0.buffers[i] == d1.buffers[i]) << "buffer " << i;
    // External images come along, byte for byte.
    for (const auto& im : d0.json.value("images", gltf::Json::array())) {
      if (!im.contains("uri")) continue;
      EXPECT_EQ(read_file((fs::path(out).parent_path() / im["uri"].get<std::string>()).string()),
                read_file((fs::path(in).parent_path() / im["uri"].get<std::string>()).string()));
    }
    auto b = read_asset(out);
    ASSERT_EQ(b->meshes.size(), a->meshes.size());
    for (std::size_t i = 0; i < a->meshes.size(); ++i) {
      EXPECT_EQ(b->meshes[i].cage.topology, a->meshes[i].cage.topology);
      EXPECT_EQ(b->meshes[i].cage.positions, a->meshes[i].cage.positions);
    }
  }
  // .drc: the very same bytes.
  auto car = read_asset(data(kCar));
  EXPECT_EQ(car->write(p("car.drc"), {}, {})[0].bytes, read_file(data(kCar)));
}

TEST_F(Gltf, MovedCagesChangeOnlyPositionBytes) {
  NEED(kTruck);
  for (const std::string& f : {kTextured, kTexturedGlb, kEmbedded, kDuckGlb, kTruck}) {
    SCOPED_TRACE(f);
    const std::string in = data(f), out = p(std::to_string(std::hash<std::string>{}(f) % 100000) +
                                            "/m_" + fs::path(f).filename().string());
    auto a = read_asset(in);
    std::vector<Positions> pos = moved_all(*a);
    if (a->meshes.size() > 1) pos[0] = Positions();  // Milk Truck: only the wheels are marked
    write_all(a->write(out, pos, {}));
    const gltf::Document d0 = load(in), d1 = load(out);
    // JSON: the same but for the bounds of the POSITION accessors written.
    nlohmann::json j0 = plain(d0.json), j1 = plain(d1.json);
    for (std::size_t acc : position_accessors(d0.json))
      for (auto* j : {&j0, &j1})
        (*j)["accessors"][acc].erase("min"), (*j)["accessors"][acc].erase("max");
    for (auto* j : {&j0, &j1})  // data: URIs hold the buffers, compared below
      for (auto& b : (*j)["buffers"])
        if (b.contains("uri") && b["uri"].get<std::string>().rfind("data:", 0) == 0) b.erase("uri");
    EXPECT_EQ(j0, j1);
    // Buffers: only bytes inside POSITION elements of moved cages differ.
    const gltf::BufferBytes bb = gltf::model_buffers(d0.model);
    std::vector<std::vector<char>> mask(d0.buffers.size());
    for (std::size_t i = 0; i < d0.buffers.size(); ++i) mask[i].assign(d0.buffers[i].size(), 0);
    for (std::size_t mi = 0; mi < d0.json["meshes"].size(); ++mi) {
      if (a->meshes.size() > 1 && mi == 0) continue;
      for (const auto& pr : d0.json["meshes"][mi]["primitives"])
        for (const gltf::Slot& s :
             gltf::element_slots(d0.model, pr["attributes"]["POSITION"].get<int>(), bb))
          std::fill_n(mask[static_cast<std::size_t>(s.buffer)].begin() +
                          static_cast<std::ptrdiff_t>(s.offset),
                      12, 1);
    }
    std::size_t changed = 0;
    for (std::size_t i = 0; i < d0.buffers.size(); ++i)
      for (std::size_t k = 0; k < d0.buffers[i].size(); ++k)
        if (d0.buffers[i][k] != d1.buffers[i][k]) {
          ASSERT_TRUE(mask[i][k]) << "buffer " << i << " byte " << k
                                  << " outside POSITION data changed";
          ++changed;
        }
    EXPECT_GT(changed, 0u);
    // Re-read: same cages (no seam opened: the same welding), the moved positions (float32).
    auto b = read_asset(out);
    for (std::size_t i = 0; i < a->meshes.size(); ++i) {
      EXPECT_EQ(b->meshes[i].cage.topology, a->meshes[i].cage.topology);
      const Positions& want = pos[i].rows() ? pos[i] : a->meshes[i].cage.positions;
      EXPECT_LT((b->meshes[i].cage.positions - want).cwiseAbs().maxCoeff(),
                1e-6 * want.cwiseAbs().maxCoeff());
    }
    // Bounds follow the data; every glTF vertex of a mesh that shared a position still does.
    const gltf::BufferBytes nb = gltf::model_buffers(d1.model);
    for (std::size_t mi = 0; mi < d1.json["meshes"].size(); ++mi) {
      std::map<std::array<double, 3>, std::array<double, 3>> after_of_before;
      for (const auto& pr : d1.json["meshes"][mi]["primitives"]) {
        const std::size_t acc = pr["attributes"]["POSITION"].get<std::size_t>();
        const std::vector<double> v0 =
            gltf::read_accessor(d0.model, static_cast<int>(acc), bb, true);
        const std::vector<double> v1 =
            gltf::read_accessor(d1.model, static_cast<int>(acc), nb, true);
        for (int c = 0; c < 3 && pos[mi].rows() > 0; ++c) {  // bounds of written accessors only
          double lo = 1e300, hi = -1e300;
          for (std::size_t k = static_cast<std::size_t>(c); k < v1.size(); k += 3)
            lo = std::min(lo, v1[k]), hi = std::max(hi, v1[k]);
          EXPECT_EQ(d1.json["accessors"][acc]["min"][c].get<double>(), lo);
          EXPECT_EQ(d1.json["accessors"][acc]["max"][c].get<double>(), hi);
        }
        for (std::size_t k = 0; k + 2 < v0.size(); k += 3) {
          const std::array<double, 3> before{v0[k], v0[k + 1], v0[k + 2]},
              now{v1[k], v1[k + 1], v1[k + 2]};
          auto [it, fresh] = after_of_before.emplace(before, now);
          EXPECT_TRUE(fresh || it->second == now) << "a seam opened at glTF vertex " << k / 3;
        }
      }
    }
  }
}

TEST_F(Gltf, OutputBesideTheInputNeverOverwritesIt) {
  NEED(kTextured);
  fs::copy(data(kTextured), p("BoxTextured.gltf"));
  fs::copy(fs::path(data(kTextured)).parent_path() / "BoxTextured0.bin", p("BoxTextured0.bin"));
  fs::copy(fs::path(data(kTextured)).parent_path() / "CesiumLogoFlat.png", p("CesiumLogoFlat.png"));
  const std::string bin = read_file(p("BoxTextured0.bin"));
  auto a = read_asset(p("BoxTextured.gltf"));
  const auto files = a->write(p("marked.gltf"), moved_all(*a), {});
  write_all(files);
  ASSERT_EQ(files.size(), 2u);  // the .gltf and its renamed .bin; the PNG is already there
  EXPECT_EQ(files[1].path, p("marked.bin"));
  EXPECT_EQ(read_file(p("BoxTextured0.bin")), bin);
  EXPECT_EQ(load(p("marked.gltf")).json["buffers"][0]["uri"], "marked.bin");
  EXPECT_EQ(read_asset(p("marked.gltf"))->meshes[0].cage.topology, a->meshes[0].cage.topology);
}

TEST_F(Gltf, DracoWrittenBackAsDracoOrUncompressed) {
  NEED(kBoxDraco);
  auto a = read_asset(data(kBoxDraco));
  const std::vector<Positions> pos = moved_all(*a);
  Cage target = a->meshes[0].cage;
  target.positions = pos[0];
  write_all(a->write(p("box_draco.glb"), pos, {}));
  AssetWriteOptions plain;
  plain.no_draco = true;
  write_all(a->write(p("box_plain.glb"), pos, plain));
  write_all(a->write(p("box_draco.gltf"), pos, {}));  // GLB -> .gltf: BIN becomes a sibling
  const gltf::Document dd = load(p("box_draco.glb")), dp = load(p("box_plain.glb"));
  EXPECT_TRUE(
      dd.json["meshes"][0]["primitives"][0]["extensions"].contains("KHR_draco_mesh_compression"));
  EXPECT_FALSE(dp.json["meshes"][0]["primitives"][0].contains("extensions"));
  EXPECT_FALSE(dp.json.contains("extensionsRequired"));
  EXPECT_TRUE(fs::exists(p("box_draco.bin")));
  for (const std::string f : {"box_draco.glb", "box_plain.glb", "box_draco.gltf"}) {
    auto b = read_asset(p(f));
    ASSERT_EQ(b->meshes[0].cage.num_vertices(), 8u) << f;
    // Re-encoded at the input's bits (Box_Draco: 14): within a quantisation step of the target.
    const Correspondence c =
        correspond(target, b->meshes[0].cage.topology, b->meshes[0].cage.positions, Align::None);
    ASSERT_TRUE(c.found) << f;
    // Plain: the moved float positions; Draco: within one step of the input's 11-bit grid.
    EXPECT_LT(c.fit_rms, f == "box_plain.glb" ? 1e-7 : 1.0 / 2047) << f;
  }
  try {
    AssetWriteOptions bits;
    bits.draco_bits = 12;
    read_asset(data(kBox))->write(p("x.glb"), {}, bits);
    ADD_FAILURE() << "--draco-bits on a plain glTF must be refused";
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("Draco"), std::string::npos);
  }
}

TEST_F(Gltf, QuantizedSparseInterleavedAccessors) {
  // Mesh 0: a tetrahedron, positions normalized SHORT (KHR_mesh_quantization) interleaved with
  // a normalized UBYTE COLOR_0 (stride 12). Mesh 1: the same as float with a sparse accessor
  // whose base view is absent (zeros) and two substitutions.
  const short q[4][3] = {{0, 0, 0}, {32767, 0, 0}, {0, 32767, 0}, {0, 0, 32767}};
  std::string buf;
  for (int v = 0; v < 4; ++v) {
    for (int c = 0; c < 3; ++c) buf.append(reinterpret_cast<const char*>(&q[v][c]), 2);
    buf.append(2, '\0');
    buf += std::string{char(10 * v), char(20), char(30), char(40)};
  }
  const std::uint16_t idx[12] = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
  buf.append(reinterpret_cast<const char*>(idx), 24);  // offset 48
  const std::uint8_t sidx[2] = {1, 3};
  buf.append(reinterpret_cast<const char*>(sidx), 2);  // offset 72
  buf.append(2, '\0');
  const float sval[6] = {2, 0, 0, 0, 0, 2};
  buf.append(reinterpret_cast<const char*>(sval), 24);  // offset 76
  gltf::Json j =
      gltf::Json::parse(R"({"asset":{"version":"2.0"},"extensionsUsed":["KHR_mesh_quantization"],
    "extensionsRequired":["KHR_mesh_quantization"],"buffers":[{"byteLength":100}],
    "bufferViews":[{"buffer":0,"byteLength":48,"byteStride":12,"target":34962},{"buffer":0,"byteOffset":48,"byteLength":24,"target":34963},
                   {"buffer":0,"byteOffset":72,"byteLength":2},{"buffer":0,"byteOffset":76,"byteLength":24}],
    "accessors":[{"bufferView":0,"componentType":5122,"normalized":true,"count":4,"type":"VEC3","min":[0,0,0],"max":[32767,32767,32767]},
                 {"bufferView":0,"byteOffset":8,"componentType":5121,"normalized":true,"count":4,"type":"VEC4"},
                 {"bufferView":1,"componentType":5123,"count":12,"type":"SCALAR"},
                 {"componentType":5126,"count":4,"type":"VEC3","min":[0,0,0],"max":[2,0,2],
                  "sparse":{"count":2,"indices":{"bufferView":2,"componentType":5121},"values":{"bufferView":3}}}],
    "meshes":[{"primitives":[{"attributes":{"POSITION":0,"COLOR_0":1},"indices":2}]},{"primitives":[{"attributes":{"POSITION":3},"indices":2}]}],
    "nodes":[{"mesh":0,"scale":[3,3,3]},{"mesh":1}],"scenes":[{"nodes":[0,1]}],"scene":0})");
  std::string glb = "glTF";
  const std::string js = j.dump() + std::string((4 - j.dump().size() % 4) % 4, ' ');
  auto le = [](std::string& s, std::uint32_t v) {
    for (int i = 0; i < 4; ++i) s.push_back(char(v >> (8 * i)));
  };
  le(glb, 2), le(glb, static_cast<std::uint32_t>(28 + js.size() + buf.size())),
      le(glb, static_cast<std::uint32_t>(js.size()));
  glb += "JSON" + js;
  le(glb, static_cast<std::uint32_t>(buf.size())), glb += std::string("BIN\0", 4) + buf;
  write_file_atomic(p("q.glb"), glb);
  auto a = read_asset(p("q.glb"));
  ASSERT_EQ(a->meshes.size(), 2u);
  Eigen::Index r = 0;  // the cage vertex of glTF vertex 1: 32767 / 32767, node scale not applied
  EXPECT_EQ(a->meshes[0].cage.positions.col(0).maxCoeff(&r), 1.0);
  // Sparse: vertices 1 and 3 substituted, 0 and 2 zero (no base view): both at the origin,
  // welded, so mesh 1's cage has 3 vertices.
  EXPECT_EQ(a->meshes[1].cage.num_vertices(), 3u);
  EXPECT_EQ(a->meshes[1].cage.positions.colwise().maxCoeff(), Eigen::RowVector3d(2, 0, 2));
  std::vector<Positions> pos = {a->meshes[0].cage.positions, a->meshes[1].cage.positions};
  pos[0](r, 0) = 0.5;      // -> round(0.5 * 32767) = 16384
  pos[1].array() += 0.25;  // moves the zero vertices too: the accessor is densified
  write_all(a->write(p("q_moved.glb"), pos, {}));
  const gltf::Document d = load(p("q_moved.glb"));
  EXPECT_EQ(d.json["accessors"][0]["max"], gltf::Json::parse("[16384, 32767, 32767]"));
  EXPECT_EQ(d.json["accessors"][1], j["accessors"][1]);    // COLOR_0 untouched
  EXPECT_EQ(d.buffers[0].substr(8, 4), buf.substr(8, 4));  // interleaved colour bytes kept
  EXPECT_FALSE(d.json["accessors"][3].contains("sparse"));
  auto b = read_asset(p("q_moved.glb"));
  EXPECT_DOUBLE_EQ(b->meshes[0].cage.positions(r, 0), 16384.0 / 32767.0);
  EXPECT_LT((b->meshes[1].cage.positions - pos[1]).cwiseAbs().maxCoeff(), 1e-7);
}

TEST_F(Gltf, PolygonsSurviveGltfAndDrc) {
  const std::string vase = sample("vase.obj");
  auto a = read_asset(vase);
  const Cage& c = a->meshes[0].cage;
  write_all(serialize_asset({c}, AssetFormat::Glb, p("vase.glb")));
  write_all(serialize_asset({c}, AssetFormat::Gltf, p("vase.gltf")));
  write_all(serialize_asset({c}, AssetFormat::Drc, p("vase.drc")));
  for (const char* f : {"vase.glb", "vase.gltf", "vase.drc"}) {
    const Cage back = read_asset(p(f))->meshes[0].cage;
    EXPECT_EQ(back.num_vertices(), c.num_vertices()) << f;
    std::map<std::uint32_t, int> h0, h1;
    for (auto s : c.topology.face_sizes) h0[s]++;
    for (auto s : back.topology.face_sizes) h1[s]++;
    EXPECT_EQ(h0, h1) << f;  // FB_ngon_encoding / Draco added_edges: quads come back as quads
    const Correspondence k = correspond(c, back.topology, back.positions, Align::None);
    EXPECT_TRUE(k.found) << f;
    EXPECT_LT(k.fit_rms, 1e-7) << f;  // float32 only
  }
}

TEST_F(Gltf, EmbedVerifyGlbGltfDracoDrc) {
  NEED(kTruck);
  write_all(serialize_asset({read_asset(sample("vase.obj"))->meshes[0].cage}, AssetFormat::Glb,
                            p("vase.glb")));
  expect_full(embed_verify(p("vase.glb"), p("vase_marked.glb")), 1);
  expect_full(embed_verify(data(kDuck), p("duck_marked.gltf")), 1);
  EXPECT_TRUE(fs::exists(p("Duck0.bin")) && fs::exists(p("DuckCM.png")));
  // Draco in, Draco out (input's bits), as a GLB.
  auto dd = read_asset(data(kDuckDraco));
  write_all(write_asset_as(*dd, p("duck_draco.glb"), {}, {}));
  expect_full(embed_verify(p("duck_draco.glb"), p("duck_draco_marked.glb")), 1);
  EXPECT_TRUE(load(p("duck_draco_marked.glb"))
                  .json["meshes"][0]["primitives"][0]["extensions"]
                  .contains("KHR_draco_mesh_compression"));
  expect_full(embed_verify(data(kCar), p("car_marked.drc")), 1);
  // Several meshes: a mark in each cage, the record lists them all.
  expect_full(embed_verify(data(kTruck), p("truck_marked.glb")), 2);
}

TEST_F(Gltf, SelfCheckRefusesTooCoarseDraco) {
  NEED(kDuckDraco);
  EmbedOptions eo;
  eo.input = data(kDuckDraco);
  eo.output = p("coarse.glb");
  eo.key = key;
  eo.message = Bits(32, 1);
  eo.distortion = false;
  eo.write.draco_bits = 3;
  eo.max_draco_bits = 3;  // no raise: 3 bits destroy the mark
  EXPECT_THROW(embed_file(eo), CapacityError);
  EXPECT_FALSE(fs::exists(p("coarse.glb")));
  EXPECT_FALSE(fs::exists(p("coarse.glb.cagemark.json")));
  // With raising (the default bound), the single mesh gets the smallest bits that keep the mark.
  eo.max_draco_bits = 16;
  const EmbedReport r = embed_file(eo);
  ASSERT_EQ(r.cages.size(), 1u);
  EXPECT_GT(r.cages[0]["draco"]["position_bits"].get<int>(), 3);
  EXPECT_EQ(r.cages[0]["draco_bits_attempts"].size(),
            static_cast<std::size_t>(r.cages[0]["draco"]["position_bits"].get<int>() - 3 + 1));
}

TEST_F(Gltf, DracoAttackedCopiesVerify) {
  NEED(kDuckGlb);
  write_all(serialize_asset({read_asset(sample("vase.obj"))->meshes[0].cage}, AssetFormat::Glb,
                            p("vase.glb")));
  EmbedOptions eo;
  eo.input = p("vase.glb");
  eo.output = p("vase_marked.glb");
  eo.key = key;
  eo.message = Bits(32, 1);
  eo.distortion = false;
  const EmbedReport er = embed_file(eo);
  const Topology marked = read_asset(eo.output)->meshes[0].cage.topology;
  for (int q : {14, 12, 10}) {
    SCOPED_TRACE(q);
    const std::string out = p("vase_draco" + std::to_string(q) + ".glb");
    // The CLI's attack, chained after a tiny noise: Draco triangulates, relabels, re-quantises.
    ASSERT_EQ(
        run_cli({"attack", eo.output, out, "--noise-sym", "0.0002", "--draco", std::to_string(q)}),
        0);
    EXPECT_NE(read_asset(out)->meshes[0].cage.topology, marked);
    VerifyOptions vo;
    vo.suspect = out;
    vo.record = er.record;
    vo.key = key;
    const VerifyReport r = verify_file(vo);
    expect_full(r, 1);
    EXPECT_EQ(r.cages[0].correspondence, "nearest");  // quads became triangles: no bijection
  }
  // Draco at 8 bits on the Duck: vertices collapse onto one grid point, so the copy, welded
  // again, has fewer vertices (2104 of 2108). The nearest-vertex order reads each collapsed
  // vertex at its neighbour; the resampling treats it as missing and fills the mark's band from
  // the others (lod/band_fill.h), which the judge finds the clearer.
  eo.input = data(kDuckGlb);
  eo.output = p("duck_marked.glb");
  const EmbedReport ed = embed_file(eo);
  const Cage duck = read_asset(eo.output)->meshes[0].cage;
  DracoRoundTrip r = draco_roundtrip(duck.topology, duck.positions, 8);
  write_all(serialize_asset({Cage{"duck", r.topology, r.positions, {}}}, AssetFormat::Glb,
                            p("duck_q8.glb")));
  EXPECT_LT(read_asset(p("duck_q8.glb"))->meshes[0].cage.num_vertices(), duck.num_vertices());
  VerifyOptions vo;
  vo.suspect = p("duck_q8.glb");
  vo.record = ed.record;
  vo.key = key;
  const VerifyReport v8 = verify_file(vo);
  expect_full(v8, 1);
  // 2104 of 2108 vertices survive: above the share below which a coarser copy is resampled, the
  // nearest-vertex order is read as it is (the few neighbours read are noise the code absorbs).
  EXPECT_EQ(v8.cages[0].correspondence, "nearest");
}

TEST_F(Gltf, DracoPrimitivesShareOneGrid) {
  // One mesh, two Draco primitives (the two halves of the vase, seam vertices in both), encoded
  // on one grid so that the seam is welded. Re-encoded after a move, the primitives must again
  // share a grid: Draco's own grid per primitive would put the seam vertices apart (a crack).
  const Cage vase = read_asset(sample("vase.obj"))->meshes[0].cage;
  const auto tris = fan_triangulate(vase.topology);
  std::string bin;
  gltf::Json prims = gltf::Json::array(), views = gltf::Json::array(), accs = gltf::Json::array();
  const BoundingBox bb = bounding_box(vase.positions);
  detail::DracoGrid grid;
  for (int c = 0; c < 3; ++c) grid.origin[c] = static_cast<float>(bb.min(c));
  grid.range = static_cast<float>(bb.largest_side() * 1.0001);
  for (int half = 0; half < 2; ++half) {
    std::vector<std::array<std::uint32_t, 3>> part(
        tris.begin() + (half ? tris.size() / 2 : 0),
        half ? tris.end() : tris.begin() + tris.size() / 2);
    const auto mesh = detail::make_draco_mesh(vase.positions, part);
    detail::DracoSettings st;
    st.bits[mesh->attribute(0)->unique_id()] = 12;
    const std::string stream = detail::encode_draco_mesh(*mesh, st, 0, &grid);
    views.push_back({{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", stream.size()}});
    bin += stream;
    while (bin.size() % 4) bin.push_back('\0');
    const auto back = detail::decode_draco_mesh(stream, "half");
    const std::size_t a = accs.size();
    accs.push_back({{"componentType", 5125}, {"count", 3 * back->num_faces()}, {"type", "SCALAR"}});
    const Positions pts = detail::draco_point_positions(*back);
    gltf::Json mn = gltf::Json::array(), mx = gltf::Json::array();
    for (int c = 0; c < 3; ++c)
      mn.push_back(pts.col(c).minCoeff()), mx.push_back(pts.col(c).maxCoeff());
    accs.push_back({{"componentType", 5126},
                    {"count", back->num_points()},
                    {"type", "VEC3"},
                    {"min", mn},
                    {"max", mx}});
    prims.push_back({{"attributes", {{"POSITION", a + 1}}},
                     {"indices", a},
                     {"mode", 4},
                     {"extensions",
                      {{"KHR_draco_mesh_compression",
                        {{"bufferView", half}, {"attributes", {{"POSITION", 0}}}}}}}});
  }
  gltf::Json j = {{"asset", {{"version", "2.0"}}},
                  {"extensionsUsed", {"KHR_draco_mesh_compression"}},
                  {"extensionsRequired", {"KHR_draco_mesh_compression"}},
                  {"buffers", {{{"byteLength", bin.size()}}}},
                  {"bufferViews", views},
                  {"accessors", accs},
                  {"meshes", {{{"primitives", prims}}}},
                  {"nodes", {{{"mesh", 0}}}},
                  {"scenes", {{{"nodes", {0}}}}},
                  {"scene", 0}};
  gltf::Document none;
  write_all(gltf::write_container(none, j, {bin}, {true}, p("halves.glb")));
  auto a = read_asset(p("halves.glb"));
  ASSERT_EQ(a->meshes.size(), 1u);
  const std::size_t welded = a->meshes[0].cage.num_vertices();
  EXPECT_EQ(welded, vase.num_vertices());  // the seam is welded in the input
  write_all(a->write(p("halves_moved.glb"), moved_all(*a), {}));
  EXPECT_EQ(read_asset(p("halves_moved.glb"))->meshes[0].cage.num_vertices(),
            welded);  // and stays so
}
