// Levels of detail made by meshoptimizer itself (the simplifier of `gltf-transform simplify` and
// gltfpack -si), in-process through its C API, on real cages of tests/data: the marked copy
// simplified to 75 % must be detected, with and without gltfpack's 14-bit requantisation and a
// move; the unmarked original simplified the same way must not be.
#include <gtest/gtest.h>

#include <filesystem>

#include "attacks/attacks.h"
#include "lod_fixtures.h"
#include "pipeline/embed.h"
#include "pipeline/verify.h"
#include "scene_fixtures.h"
#include "test_env.h"

using namespace cagemark;
using namespace cagemark::bench;
namespace fs = std::filesystem;

namespace {

Bytes key() {
  const std::string k = "test-lod-meshopt-key-0123456789ab";
  return Bytes(k.begin(), k.end());
}

struct Suspect {
  std::string name;
  Cage lod;
};

/// The asset's first cage simplified to 75 % as it is, and requantised to 14 bits over its box
/// (gltfpack's default) then moved by a similarity.
std::vector<Suspect> lods_of(const std::string& path, std::uint64_t seed) {
  Cage c = load_cage(path);
  Cage lod = meshopt_simplified(c, 0.75);
  Cage moved_lod = lod;
  DetRng rng(seed);
  moved_lod.positions = random_similarity(rng, 1.0).apply(quantize(lod.positions, 14));
  return {{"meshopt 0.75", lod}, {"meshopt 0.75, 14 bits, moved", moved_lod}};
}

VerifyReport verified(const Cage& lod, const std::string& suspect, const std::string& record) {
  write_scene({lod}, suspect);
  VerifyOptions o;
  o.suspect = suspect;
  o.record = record;
  o.key = key();
  return verify_file(o);
}

class LodMeshopt : public ::testing::TestWithParam<const char*> {};

TEST_P(LodMeshopt, SimplifiedMarkedCopyDetectedUnmarkedCopyNot) {
  const std::string rel = GetParam();
  CAGEMARK_REQUIRE_DATA(rel);
  const std::string input = test::data_path(rel);
  const std::string dir =
      (fs::temp_directory_path() / ("cagemark_test_lod_meshopt_" + fs::path(rel).stem().string()))
          .string();
  fs::remove_all(dir);
  fs::create_directories(dir);
  EmbedOptions e;
  e.input = input;
  e.output = dir + "/marked" + fs::path(rel).extension().string();
  e.key = key();
  e.message = parse_message("hex:5eed1e55", 32);
  e.distortion = false;
  const std::string record = embed_file(e).record;
  const Cage marked = load_cage(e.output);
  const std::vector<Suspect> marked_lods = lods_of(e.output, 11);
  const std::vector<Suspect> unmarked_lods = lods_of(input, 11);
  for (std::size_t i = 0; i < marked_lods.size(); ++i) {
    const Cage& lod = marked_lods[i].lod;
    SCOPED_TRACE(rel + ", " + marked_lods[i].name);
    // A real level of detail: about three quarters of the cage's vertices.
    ASSERT_LT(lod.num_vertices(), marked.num_vertices() * 4 / 5);
    const VerifyReport r = verified(lod, dir + "/marked_lod.glb", record);
    ASSERT_EQ(r.cages.size(), 1u);
    EXPECT_EQ(r.cages[0].correspondence, "resampled");
    EXPECT_GE(r.cages[0].extraction.bits_matched, 30u);
    EXPECT_TRUE(r.detected);
    const VerifyReport u = verified(unmarked_lods[i].lod, dir + "/unmarked_lod.glb", record);
    ASSERT_EQ(u.cages.size(), 1u);
    EXPECT_FALSE(u.detected) << u.cages[0].extraction.bits_matched << "/32, p "
                             << u.cages[0].extraction.false_alarm_probability;
    EXPECT_GT(u.cages[0].extraction.false_alarm_probability, 1e-3);
  }
  fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(
    RealCages, LodMeshopt,
    ::testing::Values("draco-testdata/KhronosSampleModels/Duck/glTF_Binary/Duck.glb",
                      "opensubdiv/catmark_pawn.obj", "libigl-tutorial-data/decimated-knight.off"));

}  // namespace
