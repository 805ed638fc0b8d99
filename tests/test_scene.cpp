// Scene-level correspondence: pieces, the signature index, assemblies, and verify of merged,
// moved, relabelled and noised multi-mesh copies (the Cesium Milk Truck of tests/data).
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "attacks/attacks.h"
#include "formats/suspect_read.h"
#include "pipeline/embed.h"
#include "pipeline/verify.h"
#include "scene/assemble.h"
#include "scene_fixtures.h"
#include "test_env.h"

using namespace cagemark;
using namespace cagemark::bench;
namespace fs = std::filesystem;

namespace {

Cage box(const Eigen::Vector3d& lo, const Eigen::Vector3d& size) {
  Cage c;
  c.topology.num_vertices = 8;
  c.positions.resize(8, 3);
  for (int i = 0; i < 8; ++i)
    c.positions.row(i) = (lo + Eigen::Vector3d((i & 1) * size.x(), ((i >> 1) & 1) * size.y(),
                                               ((i >> 2) & 1) * size.z()))
                             .transpose();
  const std::uint32_t f[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                                 {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : f) {
    c.topology.face_sizes.push_back(4);
    for (std::uint32_t v : q) c.topology.face_vertices.push_back(v);
  }
  return c;
}

Cage pyramid(const Eigen::Vector3d& base, double s) {
  Cage c;
  c.topology.num_vertices = 5;
  c.positions.resize(5, 3);
  c.positions << 0, 0, 0, s, 0, 0, s, s, 0, 0, s, 0, 0.5 * s, 0.5 * s, 1.4 * s;
  c.positions.rowwise() += base.transpose();
  c.topology.face_sizes = {4, 3, 3, 3, 3};
  c.topology.face_vertices = {0, 3, 2, 1, 0, 1, 4, 1, 2, 4, 2, 3, 4, 3, 0, 4};
  return c;
}

Bytes key() {
  const std::string k = "test-scene-key-0123456789abcdef!";
  return Bytes(k.begin(), k.end());
}

}  // namespace

TEST(Parts, SplitKeepsOrderAndReassembles) {
  const Cage two = merge({box({0, 0, 0}, {1, 2, 3}), pyramid({5, 0, 0}, 1.0)}, "two");
  const std::vector<Part> parts = split_parts(two.topology, two.positions);
  ASSERT_EQ(parts.size(), 2u);
  EXPECT_EQ(parts[0].vertices.size(), 8u);
  EXPECT_EQ(parts[1].vertices.size(), 5u);
  EXPECT_EQ(parts[1].vertices.front(), 8u);
  EXPECT_EQ(parts[0].topology, box({0, 0, 0}, {1, 2, 3}).topology);
  EXPECT_EQ(parts[1].topology, pyramid({0, 0, 0}, 1.0).topology);
  EXPECT_EQ(parts[1].faces, (std::vector<std::uint32_t>{6, 7, 8, 9, 10}));
  const PartShape s = part_shape(parts[0].topology, parts[0].positions);
  EXPECT_NEAR(s.area, 2 * (2 + 6 + 3), 1e-9);
  EXPECT_NEAR(s.centroid.x(), 0.5, 1e-9);
  EXPECT_NEAR(s.centroid.z(), 1.5, 1e-9);
  EXPECT_TRUE(s.has_signature);
}

TEST(Assemble, FindsTheReferencePiecesAmongDecoysAfterAMove) {
  // Reference: a box and a pyramid 4 units apart. Scene: a decoy pyramid first, then the
  // reference moved by a similarity, then a decoy box of the same shape 10 units away.
  const Cage ref = merge({box({0, 0, 0}, {1, 2, 3}), pyramid({4, 0, 0}, 1.0)}, "ref");
  DetRng rng(7);
  const Similarity pose = random_similarity(rng, 5.0);
  const Cage scene_mesh = merge({pyramid({-20, 0, 0}, 2.0), moved(ref, pose),
                                 moved(box({0, 0, 0}, {1, 2, 3}), random_similarity(rng, 30.0))},
                                "scene");
  const Cage lone_box = box({0, 0, 0}, {1, 2, 3});
  SceneParts scene({{&scene_mesh.topology, &scene_mesh.positions, {}}});
  ASSERT_EQ(scene.parts().size(), 4u);
  const ReferenceParts rp = reference_parts(ref);
  ASSERT_EQ(rp.parts.size(), 2u);
  EXPECT_EQ(rp.anchor, 0u);  // the box has the larger area
  const std::vector<Assembly> as = assemble(rp, scene);
  ASSERT_FALSE(as.empty());
  // The best assembly is the moved reference: pieces 1 (box) and 2 (pyramid), in order.
  EXPECT_EQ(as[0].parts, (std::vector<std::size_t>{1, 2}));
  EXPECT_DOUBLE_EQ(as[0].coverage, 1.0);
  EXPECT_EQ(as[0].topology, ref.topology);
  EXPECT_LT((as[0].positions - pose.apply(ref.positions)).cwiseAbs().maxCoeff(), 1e-9);
  // The decoy box alone cannot stand for the reference with its pyramid 4 units away: any
  // other assembly found covers the box only (8 of 13 vertices).
  for (std::size_t i = 1; i < as.size(); ++i) EXPECT_LT(as[i].coverage, 0.7);
}

TEST(Assemble, PlacementsPutSplitMeshesInOneFrame) {
  // The reference's two pieces in two meshes, each with its own placement.
  const Cage b = box({0, 0, 0}, {1, 2, 3}), p = pyramid({0, 0, 0}, 1.0);
  const Cage ref = merge({b, pyramid({4, 0, 0}, 1.0)}, "ref");
  Placement at_origin = Placement::Identity(), at_four = Placement::Identity();
  at_four(0, 3) = 4;
  SceneParts scene(
      {{&b.topology, &b.positions, {at_origin}}, {&p.topology, &p.positions, {at_four}}});
  const std::vector<Assembly> as = assemble(reference_parts(ref), scene);
  ASSERT_FALSE(as.empty());
  EXPECT_DOUBLE_EQ(as[0].coverage, 1.0);
  EXPECT_LT((as[0].positions - ref.positions).cwiseAbs().maxCoeff(), 1e-12);
}

class MergedTruck : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // One folder per process: ctest runs each test of the suite as a process of its own, in
    // parallel, and a shared folder would be removed under the others' feet.
    dir_ = new std::string(
        (fs::temp_directory_path() / ("cagemark_test_scene_" + std::to_string(getpid()))).string());
    fs::remove_all(*dir_);
    fs::create_directories(*dir_);
    EmbedOptions e;
    e.input = test::data_path("draco-testdata/CesiumMilkTruck/glTF/CesiumMilkTruck.gltf");
    e.output = *dir_ + "/marked.gltf";
    e.key = key();
    e.message = parse_message("hex:5ca1ab1e", 32);
    e.distortion = false;
    record_ = new std::string(embed_file(e).record);
    std::unique_ptr<Asset> m = read_asset(e.output);
    baked_ = new Cage(merge(placed_meshes(*m), "baked"));
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
    delete record_;
    delete baked_;
  }
  static VerifyReport verify(const Cage& suspect, const std::string& name) {
    const std::string path = *dir_ + "/" + name + ".glb";
    write_scene({suspect}, path);
    VerifyOptions o;
    o.suspect = path;
    o.record = *record_;
    o.key = key();
    o.jobs = 2;
    return verify_file(o);
  }
  static std::string* dir_;
  static std::string* record_;
  static Cage* baked_;
};
std::string* MergedTruck::dir_ = nullptr;
std::string* MergedTruck::record_ = nullptr;
Cage* MergedTruck::baked_ = nullptr;

TEST_F(MergedTruck, BakedIntoOneMeshEveryCageComesBack) {
  CAGEMARK_REQUIRE_DATA("draco-testdata/CesiumMilkTruck/glTF/CesiumMilkTruck.gltf");
  const VerifyReport r = verify(*baked_, "baked");
  ASSERT_EQ(r.cages.size(), 2u);
  for (const CageVerdict& c : r.cages) {
    EXPECT_TRUE(c.detected) << c.cage_name;
    EXPECT_EQ(c.extraction.bits_matched, 32u) << c.cage_name;
    // The merge kept each mesh's vertex order (identity) or the glTF reader's welding renumbered
    // it (registration recovers the map); either way no synchronisation.
    EXPECT_TRUE(c.correspondence == "identity" || c.correspondence == "registration")
        << c.correspondence;
    EXPECT_FALSE(c.scene.is_null()) << c.cage_name;
  }
}

TEST_F(MergedTruck, BakedMovedRelabelledNoisedStillDetected) {
  CAGEMARK_REQUIRE_DATA("draco-testdata/CesiumMilkTruck/glTF/CesiumMilkTruck.gltf");
  DetRng rng(28);
  const double side = bounding_box(baked_->positions).largest_side();
  const Cage sim = moved(*baked_, random_similarity(rng, side));
  const Reordered re = reorder(baked_->topology, baked_->positions, rng);
  Cage shuffled = *baked_;
  shuffled.topology = re.topology;
  shuffled.positions = re.positions;
  Cage noised = *baked_;
  noised.positions = noise_symmetric(baked_->positions, 0.0005, rng);
  for (const auto& [name, suspect] : {std::pair<std::string, const Cage*>{"similarity", &sim},
                                      {"shuffle", &shuffled},
                                      {"noise", &noised}}) {
    const VerifyReport r = verify(*suspect, name);
    ASSERT_EQ(r.cages.size(), 2u);
    for (const CageVerdict& c : r.cages) {
      EXPECT_TRUE(c.detected) << name << " " << c.cage_name;
      EXPECT_GE(c.extraction.bits_matched, 31u) << name << " " << c.cage_name;
    }
  }
}

// What Blender's OBJ export of the truck looks like: the baked scene with its vertices split at
// seams (here at every edge: each face on vertices of its own, at the same positions, a valid
// mesh of one-face pieces). Those pieces are not the cage's; the suspect reader adds the mesh
// welded by position, whose pieces are.
TEST_F(MergedTruck, SeamSplitObjIsMatchedThroughItsWeldedView) {
  CAGEMARK_REQUIRE_DATA("draco-testdata/CesiumMilkTruck/glTF/CesiumMilkTruck.gltf");
  Cage split = *baked_;
  split.positions.resize(static_cast<Eigen::Index>(baked_->topology.face_vertices.size()), 3);
  for (std::size_t i = 0; i < baked_->topology.face_vertices.size(); ++i) {
    split.positions.row(static_cast<Eigen::Index>(i)) =
        baked_->positions.row(baked_->topology.face_vertices[i]);
    split.topology.face_vertices[i] = static_cast<std::uint32_t>(i);
  }
  split.topology.num_vertices = baked_->topology.face_vertices.size();
  const std::string path = *dir_ + "/seams.obj";
  for (const WrittenFile& w : serialize_asset({split}, AssetFormat::Obj, path))
    write_file_atomic(w.path, w.bytes);
  const std::unique_ptr<Asset> read = read_suspect_asset(path);
  ASSERT_EQ(read->meshes.size(), 2u);
  EXPECT_EQ(read->meshes[0].cage.num_vertices(), split.num_vertices());
  EXPECT_EQ(read->meshes[1].cage.num_vertices(), baked_->num_vertices());
  VerifyOptions o;
  o.suspect = path;
  o.record = *record_;
  o.key = key();
  o.jobs = 2;
  const VerifyReport r = verify_file(o);
  ASSERT_EQ(r.cages.size(), 2u);
  for (const CageVerdict& c : r.cages) {
    EXPECT_TRUE(c.detected) << c.cage_name;
    EXPECT_EQ(c.extraction.bits_matched, 32u) << c.cage_name;
    EXPECT_EQ(c.suspect_mesh, 1u) << c.cage_name;
  }
}

// The wall-clock limit bounds every stage, not only synchronisation: once passed, no whole mesh
// or assembly is tried either, and each verdict says why.
TEST_F(MergedTruck, TimeLimitEndsEveryStage) {
  CAGEMARK_REQUIRE_DATA("draco-testdata/CesiumMilkTruck/glTF/CesiumMilkTruck.gltf");
  const std::string path = *dir_ + "/limited.glb";
  write_scene({*baked_}, path);
  VerifyOptions o;
  o.suspect = path;
  o.record = *record_;
  o.key = key();
  o.jobs = 2;
  o.budget.time_limit_s = 1e-9;  // passed before the first candidate
  const VerifyReport r = verify_file(o);
  EXPECT_FALSE(r.detected);
  ASSERT_EQ(r.cages.size(), 2u);
  for (const CageVerdict& c : r.cages) {
    EXPECT_EQ(c.correspondence, "none") << c.cage_name;
    EXPECT_EQ(c.suspect_candidates, 0u) << c.cage_name;
    EXPECT_NE(c.budget.find("time limit"), std::string::npos) << c.budget;
  }
}

TEST_F(MergedTruck, UnmarkedOriginalRejectedWithoutSynchronisation) {
  CAGEMARK_REQUIRE_DATA("draco-testdata/CesiumMilkTruck/glTF/CesiumMilkTruck.gltf");
  std::unique_ptr<Asset> o =
      read_asset(test::data_path("draco-testdata/CesiumMilkTruck/glTF/CesiumMilkTruck.gltf"));
  const VerifyReport r = verify(merge(placed_meshes(*o), "original"), "original");
  EXPECT_FALSE(r.detected);
  for (const CageVerdict& c : r.cages) {
    EXPECT_TRUE(c.correspondence == "identity" || c.correspondence == "registration")
        << c.correspondence;
    EXPECT_TRUE(c.synchronisation.is_null()) << c.cage_name;
    EXPECT_GT(c.extraction.false_alarm_probability, 1e-3) << c.cage_name;
  }
}

// An engine-like scene through what gltfpack -c does to its vertices: parts of many sizes, one
// shape three times (pawns of different sizes), joined by material into two meshes whose parts
// lie all over the scene, quantised to 14 bits per axis and relabelled. Every marked part must
// come back from the joined meshes, its own copy first (the other pawns are not extracted), and
// the unmarked original treated the same way must be rejected.
TEST(EngineScene, JoinedQuantisedRelabelledPartsDetectedOriginalRejected) {
  CAGEMARK_REQUIRE_DATA("opensubdiv/catmark_pawn.obj");
  const std::string dir =
      (fs::temp_directory_path() / ("cagemark_test_engine_" + std::to_string(getpid()))).string();
  fs::remove_all(dir);
  DetRng rng(29);
  std::vector<Cage> parts;
  const struct {
    const char* name;
    double size;
  } slots[] = {{"catmark_pawn", 1.0},   {"catmark_rook", 3.0}, {"catmark_pawn", 0.4},
               {"catmark_helmet", 0.5}, {"catmark_pawn", 2.0}, {"catmark_cube", 0.05},
               {"catmark_bishop", 1.5}, {"catmark_cube", 0.05}};
  for (const auto& s : slots) {
    Cage c = load_cage(test::data_path(std::string("opensubdiv/") + s.name + ".obj"));
    const BoundingBox b = bounding_box(c.positions);
    c.positions = (c.positions.rowwise() - b.center().transpose()) * (s.size / b.largest_side());
    Similarity pose = random_similarity(rng, 4.0);
    pose.s = 1.0;
    c = moved(c, pose);
    c.name = std::string(s.name) + "_" + std::to_string(parts.size());
    parts.push_back(std::move(c));
  }
  const std::string original = dir + "/original.glb";
  write_scene(parts, original);
  EmbedOptions e;
  e.input = original;
  e.output = dir + "/marked.glb";
  e.key = key();
  e.message = parse_message("hex:5ca1ab1e", 32);
  e.distortion = false;
  e.self_check = false;
  const EmbedReport er = embed_file(e);
  ASSERT_EQ(er.cages.size(), 6u);  // the two 8-vertex bolts cannot carry 32 bits
  auto joined = [&](const std::vector<Cage>& meshes, const std::string& name) {
    std::vector<Cage> by_material(2);
    std::vector<std::vector<Cage>> groups(2);
    for (std::size_t i = 0; i < meshes.size(); ++i) groups[i % 2].push_back(meshes[i]);
    for (std::size_t g = 0; g < 2; ++g) {
      Cage m = merge(groups[g], "material " + std::to_string(g));
      m.positions = quantize(m.positions, 14);
      const Reordered r = reorder(m.topology, m.positions, rng);
      m.topology = r.topology;
      m.positions = r.positions;
      by_material[g] = std::move(m);
    }
    const std::string path = dir + "/" + name + ".glb";
    write_scene(by_material, path);
    VerifyOptions o;
    o.suspect = path;
    o.record = er.record;
    o.key = key();
    o.jobs = 2;
    return verify_file(o);
  };
  const VerifyReport marked = joined(placed_meshes(*read_asset(e.output)), "marked_joined");
  ASSERT_EQ(marked.cages.size(), 6u);
  EXPECT_TRUE(marked.detected);
  for (const CageVerdict& c : marked.cages) {
    EXPECT_TRUE(c.detected) << c.cage_name;
    EXPECT_EQ(c.extraction.bits_matched, 32u) << c.cage_name;
    EXPECT_EQ(c.correspondence, "registration") << c.cage_name;
    EXPECT_FALSE(c.scene.is_null()) << c.cage_name;
    // The part lying where the cage lies is tried before the other pawns.
    EXPECT_EQ(c.suspect_candidates, 1u) << c.cage_name;
  }
  const VerifyReport unmarked = joined(parts, "original_joined");
  EXPECT_FALSE(unmarked.detected);
  for (const CageVerdict& c : unmarked.cages)
    EXPECT_GT(c.extraction.false_alarm_probability, 1e-3) << c.cage_name;
  fs::remove_all(dir);
}
