// Tests of src/registry: shape signatures (invariance under the project's attacks, power to tell
// shapes apart), the SQLite registry (round trip, idempotence, refusal of foreign files,
// candidate queries, concurrent writers).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <set>
#include <thread>

#include "attacks/attacks.h"
#include "core/error.h"
#include "core/file_io.h"
#include "formats/cage_io.h"
#include "formats/draco/draco_attack.h"
#include "mesh/mesh.h"
#include "pipeline/embed.h"
#include "pipeline/verify.h"
#include "registry/registry.h"
#include "registry/signature.h"
#include "subdiv/subdivide.h"

using namespace cagemark;
namespace fs = std::filesystem;

namespace {

const std::string kData = CAGEMARK_TEST_DATA;
const std::string kSamples = std::string(CAGEMARK_SOURCE_DIR) + "/samples";

/// Cages the signature tests run on: the two samples always, OpenSubdiv's when the data is there.
std::vector<std::string> signature_cages() {
  std::vector<std::string> v = {kSamples + "/vase.obj", kSamples + "/blob.obj"};
  for (const char* n :
       {"catmark_car", "catmark_bishop", "catmark_pawn", "catmark_rook", "catmark_helmet",
        "catmark_torus", "catmark_righthanded", "loop_icos_semisharp", "catmark_single_crease",
        "catmark_toroidal_tet", "catmark_cubes_semisharp", "loop_triangle_edgecorner",
        "catmark_pole64", "catmark_xord_interior"}) {
    const std::string p = kData + "/opensubdiv/" + n + ".obj";
    v.push_back(p);
  }
  return v;
}

Cage load(const std::string& path) {
  Cage c = read_cage(path).cage;
  if (!c.tags.scheme_given) {
    bool tris = true;
    for (auto s : c.topology.face_sizes) tris = tris && s == 3;
    c.tags.scheme = tris ? Scheme::Loop : Scheme::CatmullClark;
  }
  return c;
}

/// Closest indexed version of a reference to a suspect, in tolerance units: the cage's own
/// signature with the tight box, and (for a tessellated suspect only, as Registry::candidates
/// does) the subdivided surfaces with the wide one.
double best_distance(const std::vector<LevelSignature>& ref, const SurfaceSignature& s,
                     const SignatureTolerance& tol, bool tessellated,
                     std::string* level = nullptr) {
  double best = 1e300;
  for (const LevelSignature& l : ref) {
    if (l.level != "cage" && !tessellated) continue;
    const double d =
        signature_distance(l.signature, s, l.level == "cage" ? tol.cage : tol.subdivided);
    if (d < best) {
      best = d;
      if (level) *level = l.level;
    }
  }
  return best;
}

}  // namespace

TEST(Signature, ExactInvariantsOfSimilarityAndRelabelling) {
  const Cage c = load(kSamples + "/vase.obj");
  const SurfaceSignature s0 = surface_signature(c.topology, c.positions);
  DetRng rng(5);
  const Similarity t = random_similarity(rng, 3.0);
  const Reordered r = reorder(c.topology, t.apply(c.positions), rng);
  const SurfaceSignature s1 = surface_signature(r.topology, r.positions);
  // Quads are split about their corner centroid, whichever corner reorder puts first: equal to
  // rounding (a first-corner fan picked the other diagonal of non-planar quads: up to 2e-3 here,
  // 0.02 on the helmet's cage, enough to lose the record among 10k variants).
  for (std::size_t k = 0; k < kSignatureDims; ++k) EXPECT_NEAR(s0.f[k], s1.f[k], 1e-9) << k;
  // A pure similarity without relabelling: equal to rounding.
  const SurfaceSignature s2 = surface_signature(c.topology, t.apply(c.positions));
  for (std::size_t k = 0; k < kSignatureDims; ++k) EXPECT_NEAR(s0.f[k], s2.f[k], 1e-9) << k;
  EXPECT_NEAR(s2.area, s0.area * t.s * t.s, 1e-9 * s2.area);
}

TEST(Signature, KnownValuesOfAUnitSphereApproximation) {
  // The limit surface of a subdivided cube is nearly a sphere: eigenvalue ratios near 1, the
  // radial kurtosis near 1 (all points at one radius), the dipole near 0.
  const Cage cube = load(kData + "/opensubdiv/catmark_cube.obj");
  RefinedPositions r = refine_positions(cube, {cube.positions}, 4, true);
  const SurfaceSignature s = surface_signature(r.topology, r.positions[0]);
  EXPECT_NEAR(s.f[0], 1.0, 1e-6);
  EXPECT_NEAR(s.f[1], 1.0, 1e-6);
  EXPECT_NEAR(s.f[2], 1.0, 0.01);
  EXPECT_NEAR(s.f[3], 0.0, 1e-6);
}

TEST(Signature, AttackedCopiesStayInsideTheSearchBox) {
  ASSERT_TRUE(fs::exists(kData)) << "test data missing: " << kData;
  const SignatureTolerance tol;
  double worst = 0;
  std::string worst_what;
  for (const std::string& path : signature_cages()) {
    const Cage c = load(path);
    const auto ref = reference_signatures(c);
    DetRng rng(11);
    std::vector<std::pair<std::string, std::pair<Topology, Positions>>> suspects;
    const Reordered r = reorder(c.topology, random_similarity(rng, 1.0).apply(c.positions), rng);
    suspects.push_back({"reorder+similarity", {r.topology, r.positions}});
    suspects.push_back({"noise 0.002", {c.topology, noise_symmetric(c.positions, 0.002, rng)}});
    suspects.push_back({"quantize 10", {c.topology, quantize(c.positions, 10)}});
    const DracoRoundTrip d = draco_roundtrip(c.topology, c.positions, 11);
    suspects.push_back({"draco 11", {d.topology, d.positions}});
    for (int level : {1, 2, 3}) {
      for (bool limit : {false, true}) {
        RefinedPositions rp = refine_positions(c, {c.positions}, level, limit);
        if (rp.topology.num_faces() > 300000) continue;
        suspects.push_back({"level " + std::to_string(level) + (limit ? " limit" : ""),
                            {triangulated(rp.topology), rp.positions[0]}});
      }
    }
    for (const auto& [what, mesh] : suspects) {
      std::string level;
      const bool tessellated = what.rfind("level", 0) == 0;
      const double dist =
          best_distance(ref, surface_signature(mesh.first, mesh.second), tol, tessellated, &level);
      EXPECT_LE(dist, 1.0) << path << " " << what << " (closest level " << level << ")";
      if (dist > worst) {
        worst = dist;
        worst_what = path + " " + what + " vs " + level;
      }
    }
  }
  std::printf("worst signature distance %.3f (tolerance units): %s\n", worst, worst_what.c_str());
}

TEST(Signature, DistinctCagesAreMostlyApart) {
  ASSERT_TRUE(fs::exists(kData)) << "test data missing: " << kData;
  const SignatureTolerance tol;
  std::vector<std::vector<LevelSignature>> refs;
  std::vector<std::string> names;
  for (const std::string& p : signature_cages()) {
    refs.push_back(reference_signatures(load(p)));
    names.push_back(fs::path(p).stem().string());
  }
  std::size_t close = 0, pairs = 0;
  for (std::size_t i = 0; i < refs.size(); ++i)
    for (std::size_t j = i + 1; j < refs.size(); ++j) {
      ++pairs;
      // A suspect that is cage i (any version) would make cage j a candidate.
      double d = 1e300;
      for (const LevelSignature& a : refs[i])
        d = std::min(d, best_distance(refs[j], a.signature, tol, a.level != "cage"));
      if (d <= 1.0) {
        ++close;
        std::printf("close pair: %s / %s (%.2f)\n", names[i].c_str(), names[j].c_str(), d);
      }
    }
  std::printf("%zu of %zu pairs within the search box\n", close, pairs);
  EXPECT_LE(close * 10, pairs);  // at most 10 % of the pairs would be tried in vain
}

TEST(Signature, VertexMomentsAreAffineInvariant) {
  const Cage c = load(kSamples + "/blob.obj");
  const VertexSignature a = vertex_signature(c.topology, c.positions);
  ASSERT_TRUE(a.valid);
  Affine m;
  m.A << 1.3, 0.2, 0.0, -0.1, 0.7, 0.3, 0.05, 0.0, 1.9;
  m.t << 4, -2, 7;
  DetRng rng(3);
  const Reordered r = reorder(c.topology, m.apply(c.positions), rng);
  const VertexSignature b = vertex_signature(r.topology, r.positions);
  ASSERT_TRUE(b.valid);
  EXPECT_NEAR(a.kurtosis, b.kurtosis, 1e-9 * a.kurtosis);
  EXPECT_NEAR(a.skewness, b.skewness, 1e-9 * (1 + a.skewness));
  EXPECT_EQ(b.vertices, c.num_vertices());
  EXPECT_EQ(b.faces, c.topology.num_faces());
  // Non-uniform scaling plus noise (the attacks verify --align affine undoes) stays in tolerance.
  const SignatureTolerance tol;
  const Positions p = noise_symmetric(scale_axes(c.positions, 0.2, rng), 0.002, rng);
  const VertexSignature n = vertex_signature(c.topology, p);
  EXPECT_LE(std::abs(n.kurtosis - a.kurtosis), tol.kurtosis_relative * a.kurtosis);
  EXPECT_LE(std::abs(n.skewness - a.skewness), tol.skewness_absolute + 0.03 * a.skewness);
  // A flat grid has no affine frame.
  Topology flat;
  flat.num_vertices = 4;
  flat.face_sizes = {4};
  flat.face_vertices = {0, 1, 2, 3};
  Positions fp(4, 3);
  fp << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
  EXPECT_FALSE(vertex_signature(flat, fp).valid);
}

namespace {

const Bytes kKey = {'r', 'e', 'g', 'i', 's', 't', 'r', 'y', '-',
                    't', 'e', 's', 't', '-', 'k', 'e', 'y', '!'};

class RegistryTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = fs::temp_directory_path() /
          ("cagemark_registry_" +
           std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  void TearDown() override { fs::remove_all(dir); }
  std::string p(const std::string& n) const { return (dir / n).string(); }

  /// Marks a sample and returns its record text.
  std::string marked(const std::string& sample, const std::string& out,
                     const std::string& message) {
    EmbedOptions o;
    o.input = kSamples + "/" + sample;
    o.output = p(out);
    o.key = kKey;
    o.message = parse_message(message, 32);
    o.distortion = false;
    const EmbedReport r = embed_file(o);
    return read_file(r.record);
  }
  fs::path dir;
};

}  // namespace

TEST_F(RegistryTest, AddListFindAndIdempotence) {
  const std::string t1 = marked("vase.obj", "v1.obj", "hex:00000001");
  const std::string t2 = marked("vase.obj", "v2.obj", "hex:00000002");
  const std::string t3 = marked("blob.obj", "b.obj", "hex:00000003");
  Registry reg(p("reg.db"), true);
  const Record r1 = parse_record(t1, kKey), r2 = parse_record(t2, kKey),
               r3 = parse_record(t3, kKey);
  const AddResult a1 = reg.add(t1, r1, "props/vase.obj", "alice");
  const AddResult a2 = reg.add(t2, r2, "props/vase.obj", "bob");
  const AddResult a3 = reg.add(t3, r3, "chars/blob.obj", "");
  EXPECT_TRUE(a1.inserted && a2.inserted && a3.inserted);
  EXPECT_EQ(reg.size(), 3u);
  // The same text again: the same id, nothing added.
  const AddResult again = reg.add(t1, r1, "props/vase.obj", "alice");
  EXPECT_FALSE(again.inserted);
  EXPECT_EQ(again.id, a1.id);
  EXPECT_EQ(reg.size(), 3u);
  // The stored text is the record, byte for byte, and still authenticates.
  EXPECT_EQ(reg.record_text(a2.id), t2);
  EXPECT_EQ(parse_record(reg.record_text(a3.id), kKey).output_sha256, r3.output_sha256);
  const auto all = reg.list();
  ASSERT_EQ(all.size(), 3u);
  EXPECT_EQ(all[0].asset, "props/vase.obj");
  EXPECT_EQ(all[0].recipient, "alice");
  EXPECT_EQ(all[1].message_hex, "00000002");
  EXPECT_EQ(all[2].recipient, "");
  EXPECT_EQ(all[2].vertices, 162u);
  EXPECT_EQ(all[0].key_id, key_id(kKey));
  ASSERT_EQ(reg.find_by_output_sha256(key_id(kKey), r3.output_sha256).size(), 1u);
  EXPECT_EQ(reg.find_by_input_sha256(key_id(kKey), r1.input_sha256).size(),
            2u);  // both vase records
  EXPECT_TRUE(reg.find_by_output_sha256("0000000000000000", r3.output_sha256).empty());
  // Both vase records share one group (same original cage and plan); the blob has its own.
  EXPECT_EQ(Registry::group_key_of(r1, 0), Registry::group_key_of(r2, 0));
  EXPECT_NE(Registry::group_key_of(r1, 0), Registry::group_key_of(r3, 0));
  EXPECT_EQ(reg.group(key_id(kKey), Registry::group_key_of(r1, 0)).size(), 2u);
  EXPECT_EQ(reg.all_groups(key_id(kKey)).size(), 2u);
}

TEST_F(RegistryTest, CandidatesComeFromTheSignatureIndex) {
  const std::string tv = marked("vase.obj", "v.obj", "hex:0000000a");
  const std::string tb = marked("blob.obj", "b.obj", "hex:0000000b");
  Registry reg(p("reg.db"), true);
  const Record rv = parse_record(tv, kKey), rb = parse_record(tb, kKey);
  reg.add(tv, rv, "vase", "");
  reg.add(tb, rb, "blob", "");
  const SignatureTolerance tol;
  DetRng rng(9);
  // A moved, relabelled, noised copy of the vase finds the vase first (and not the blob).
  const Cage& vase = rv.cages[0].original;
  const Reordered r =
      reorder(vase.topology,
              random_similarity(rng, 1).apply(noise_symmetric(vase.positions, 0.001, rng)), rng);
  const auto c = reg.candidates(key_id(kKey), surface_signature(r.topology, r.positions),
                                vertex_signature(r.topology, r.positions), tol, 8);
  ASSERT_FALSE(c.empty());
  EXPECT_EQ(c[0].group_key, Registry::group_key_of(rv, 0));
  EXPECT_LT(c[0].distance, 0.5);
  for (const CageCandidate& x : c) EXPECT_NE(x.group_key, Registry::group_key_of(rb, 0));
  // A level-2 subdivision of the blob (Loop): found through the blob's subdivided signatures.
  const Cage& blob = rb.cages[0].original;
  RefinedPositions d = refine_positions(blob, {blob.positions}, 2);
  const auto cb = reg.candidates(key_id(kKey), surface_signature(d.topology, d.positions[0]),
                                 vertex_signature(d.topology, d.positions[0]), tol, 8);
  ASSERT_FALSE(cb.empty());
  EXPECT_EQ(cb[0].group_key, Registry::group_key_of(rb, 0));
  EXPECT_EQ(cb[0].via.rfind("surface:", 0), 0u);
  // Non-uniform scaling changes the surface ratios; the counts + affine moments still find it.
  const Positions scaled = scale_axes(vase.positions, 0.3, rng);
  const auto cs = reg.candidates(key_id(kKey), surface_signature(vase.topology, scaled),
                                 vertex_signature(vase.topology, scaled), tol, 8);
  bool found = false;
  for (const CageCandidate& x : cs) found = found || x.group_key == Registry::group_key_of(rv, 0);
  EXPECT_TRUE(found);
  // Another key sees nothing.
  EXPECT_TRUE(reg.candidates("ffffffffffffffff", surface_signature(r.topology, r.positions),
                             vertex_signature(r.topology, r.positions), tol, 8)
                  .empty());
}

TEST_F(RegistryTest, IndexesTheMarkedCageWhatCopiesCarry) {
  // The watermark's low frequencies move a cage's covariance ratios: a copy of the marked output
  // must sit at the centre of its record's box, not up to most of the box away.
  const std::string tv = marked("vase.obj", "v.obj", "hex:5a5a0f0f");
  const Record rv = parse_record(tv, kKey);
  const std::vector<Positions> m = marked_positions(rv, kKey);
  ASSERT_EQ(m.size(), 1u);
  // What marked_positions recomputes is what the embed wrote (the output file), to 1e-9.
  const Cage out = read_cage(p("v.obj")).cage;
  ASSERT_EQ(out.positions.rows(), m[0].rows());
  EXPECT_LT((out.positions - m[0]).cwiseAbs().maxCoeff(), 1e-9 * bounding_box(m[0]).largest_side());
  const Cage& vase = rv.cages[0].original;
  const SurfaceSignature copy = surface_signature(vase.topology, m[0]);
  const SignatureTolerance tol;
  Registry with(p("marked.db"), true), without(p("original.db"), true);
  with.add(tv, rv, "vase", "", &m);
  without.add(tv, rv, "vase", "");
  const auto a = with.candidates(key_id(kKey), copy, vertex_signature(vase.topology, m[0]), tol, 8);
  const auto b =
      without.candidates(key_id(kKey), copy, vertex_signature(vase.topology, m[0]), tol, 8);
  ASSERT_FALSE(a.empty());
  ASSERT_FALSE(b.empty());
  EXPECT_LT(a[0].distance, 1e-6);  // float32 R*Tree boxes; the exact columns give ~0
  EXPECT_GT(b[0].distance, 10 * a[0].distance + 1e-4);  // the mark moved the original's signature
  // A record whose marked cages do not match it is a programming error, not silently indexed.
  const std::vector<Positions> none;
  EXPECT_THROW(with.add(tv, rv, "vase", "", &none), InternalError);
}

TEST_F(RegistryTest, RefusesFilesThatAreNotRegistries) {
  write_file_atomic(p("text.db"), "this is not sqlite at all, just some text long enough\n");
  EXPECT_THROW(Registry(p("text.db"), true), InputError);
  EXPECT_THROW(Registry(p("missing.db"), false), InputError);
  {
    Registry reg(p("new.db"), true);
    EXPECT_EQ(reg.size(), 0u);
  }
  // Reopening an existing registry without `create` works.
  Registry again(p("new.db"), false);
  EXPECT_EQ(again.size(), 0u);
}

TEST_F(RegistryTest, ConcurrentWritersLoseNothing) {
  const std::string base = marked("blob.obj", "b.obj", "hex:12345678");
  Record rec = parse_record(base, kKey);
  // Distinct record texts (another input path each), written by 4 connections at once.
  constexpr int kWriters = 4, kEach = 25;
  std::vector<std::vector<std::string>> texts(kWriters);
  for (int w = 0; w < kWriters; ++w)
    for (int i = 0; i < kEach; ++i) {
      rec.input_path = "in/w" + std::to_string(w) + "/" + std::to_string(i) + ".obj";
      texts[w].push_back(serialize_record(rec, kKey));
    }
  { Registry create(p("reg.db"), true); }
  std::vector<std::thread> threads;
  std::vector<int> inserted(kWriters, 0);
  for (int w = 0; w < kWriters; ++w)
    threads.emplace_back([&, w] {
      Registry reg(p("reg.db"), false);  // its own connection, as another process would have
      for (const std::string& t : texts[w])
        inserted[w] += reg.add(t, parse_record(t, kKey), "a" + std::to_string(w), "").inserted;
    });
  for (auto& t : threads) t.join();
  Registry reg(p("reg.db"), false);
  EXPECT_EQ(reg.size(), static_cast<std::size_t>(kWriters * kEach));
  for (int w = 0; w < kWriters; ++w) EXPECT_EQ(inserted[w], kEach);
  std::set<std::string> seen;
  for (const RegistryEntry& e : reg.list()) {
    seen.insert(e.input_path);
    EXPECT_NO_THROW(parse_record(reg.record_text(e.id), kKey));
  }
  EXPECT_EQ(seen.size(), static_cast<std::size_t>(kWriters * kEach));
  // Every record kept its signatures: one group, all members.
  EXPECT_EQ(reg.group(key_id(kKey), Registry::group_key_of(rec, 0)).size(),
            static_cast<std::size_t>(kWriters * kEach));
  // Concurrent appends keep one unbroken hash chain.
  const RegistryCheck check = reg.check();
  EXPECT_TRUE(check.ok()) << check.summary();
  EXPECT_EQ(check.rows, static_cast<std::size_t>(kWriters * kEach));
}
