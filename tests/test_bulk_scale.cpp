// Tests of what keeps 1:N identification's cost flat in the registry size: the Laplacian bases
// shared by every reference cage of one topology (bulk/basis_cache.h), the registry's
// nearest-first candidate queries (growing boxes, exact), and a flood of look-alike records of
// one asset that must neither hide the true recipient nor cost one eigen-decomposition each.
#include <gtest/gtest.h>
#include <unistd.h>  // getpid: a folder per test process

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>

#include "attacks/attacks.h"
#include "attacks/tessellate.h"
#include "bulk/basis_cache.h"
#include "bulk/identify.h"
#include "bulk/inputs.h"
#include "core/prf.h"
#include "core/version.h"
#include "formats/asset.h"
#include "mesh/mesh.h"
#include "pipeline/verify.h"
#include "registry/registry.h"
#include "spectral/digest.h"
#include "watermark/mark.h"

using namespace cagemark;
namespace fs = std::filesystem;

namespace {

const std::string kSamples = std::string(CAGEMARK_SOURCE_DIR) + "/samples";
const Bytes kKey = {'s', 'c', 'a', 'l', 'e', '-', 't', 'e', 's', 't', '-', 'k', 'e', 'y'};

Cage blob() { return read_asset(kSamples + "/blob.obj")->meshes.at(0).cage; }

/// A smooth look-alike of `p`: anisotropic scale and a bend, both of about `strength`.
Positions look_alike(const Positions& p, DetRng& rng, double strength) {
  const BoundingBox b = bounding_box(p);
  const double side = b.largest_side();
  const Eigen::Vector3d s(std::exp(rng.uniform(-strength, strength)),
                          std::exp(rng.uniform(-strength, strength)), 1.0);
  const double bend = rng.uniform(-strength, strength);
  Positions out(p.rows(), 3);
  for (Eigen::Index i = 0; i < p.rows(); ++i) {
    Eigen::Vector3d x = (p.row(i).transpose() - b.center()) / side;
    x.x() += bend * x.y() * x.y();
    out.row(i) = (s.cwiseProduct(x) * side).transpose();
  }
  return out;
}

/// An authenticated record of `c` marked with `message`, as batch embed writes it.
struct Made {
  std::string text;
  Record record;
  Positions marked;
};
Made make_record(const Cage& c, const Bits& message, const std::string& name) {
  const Prepared pr = prepare_cage(c, WatermarkOptions{});
  Made m;
  Record& rec = m.record;
  rec.tool_version = tool_version();
  rec.key_id = key_id(kKey);
  rec.asset_format = "obj";
  rec.input_path = name;
  rec.input_sha256 = to_hex(sha256("input " + name));
  rec.output_path = "out/" + name;
  CageRecord cr;
  cr.original = c;
  cr.normalisation = pr.analysis.normalisation;
  cr.plan = pr.plan;
  cr.message = message;
  cr.basis_solver = pr.analysis.basis.solver;
  cr.basis_digest = basis_digest(pr.analysis.basis, pr.plan.used());
  m.marked = embed_positions(c, pr, message, kKey);
  rec.output_sha256 = to_hex(sha256("output " + name));
  rec.cages.push_back(std::move(cr));
  m.text = serialize_record(rec, kKey);
  return m;
}

/// Adds `count` marked look-alikes of `base` to `reg`: look-alike v at strength first + step·v,
/// named and keyed as prefix + v (also its recipient when `named_recipients`).
void add_look_alikes(Registry& reg, const Cage& base, DetRng& rng, int count, double first,
                     double step, const std::string& prefix, bool named_recipients) {
  for (int v = 0; v < count; ++v) {
    Cage c = base;
    c.positions = look_alike(base.positions, rng, first + step * v);
    const std::string name = prefix + std::to_string(v);
    const Made m = make_record(c, recipient_message(kKey, name, 32), name);
    const std::vector<Positions> marked{m.marked};
    reg.add(m.text, m.record, m.record.input_path, named_recipients ? name : "", &marked);
  }
}

/// Records of `base` as "blob.obj" for each recipient (their own messages), added to `reg`.
std::vector<Made> add_recipients(Registry& reg, const Cage& base,
                                 const std::vector<std::string>& names) {
  std::vector<Made> made;
  for (const std::string& r : names) {
    made.push_back(make_record(base, recipient_message(kKey, r, 32), "blob.obj"));
    const std::vector<Positions> marked{made.back().marked};
    reg.add(made.back().text, made.back().record, "blob.obj", r, &marked);
  }
  return made;
}

class Scale : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = fs::temp_directory_path() /
          ("cagemark_scale_" + std::to_string(::getpid()) + "_" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  void TearDown() override { fs::remove_all(dir); }
  fs::path dir;
};

}  // namespace

// Cages of one topology share one eigen-decomposition, and the analysis built on the shared
// basis is the one checked_analysis computes on its own (same coefficients, same β).
TEST(BasisCache, OneDecompositionPerTopology) {
  const Cage base = blob();
  BasisCache cache(SpectralOptions{}, std::size_t(64) << 20);
  DetRng rng(3);
  for (int v = 0; v < 4; ++v) {
    Cage c = base;
    if (v > 0) c.positions = look_alike(base.positions, rng, 0.3);
    const Made m = make_record(c, recipient_message(kKey, "r" + std::to_string(v), 32), "b");
    CageRecord alone = m.record.cages[0], shared = m.record.cages[0];
    const CageAnalysis a = checked_analysis(alone, SpectralOptions{});
    const CageAnalysis b = checked_analysis(shared, SpectralOptions{}, cache.source());
    ASSERT_EQ(a.coefficients.rows(), b.coefficients.rows());
    EXPECT_LT((a.coefficients - b.coefficients).cwiseAbs().maxCoeff(), 1e-12) << v;
    ASSERT_EQ(alone.plan.beta.size(), shared.plan.beta.size());
    for (std::size_t i = 0; i < alone.plan.beta.size(); ++i)
      EXPECT_NEAR(alone.plan.beta[i], shared.plan.beta[i], 1e-12);
  }
  EXPECT_EQ(cache.computed(), 1u);
  EXPECT_EQ(cache.hits(), 3u);
  // Another topology is another decomposition.
  const Cage vase = read_asset(kSamples + "/vase.obj")->meshes.at(0).cage;
  CageRecord v = make_record(vase, Bits(32, 1), "v").record.cages[0];
  checked_analysis(v, SpectralOptions{}, cache.source());
  EXPECT_EQ(cache.computed(), 2u);
}

// The nearest-first queries (growing boxes) return exactly the nearest groups the whole box
// would rank first, in a registry crowded with look-alikes.
TEST_F(Scale, NearestFirstQueriesMatchTheFullBox) {
  Registry reg((dir / "reg.db").string(), true);
  const Cage base = blob();
  DetRng rng(5);
  add_look_alikes(reg, base, rng, 40, 0.01, 0.004, "d", false);
  const SignatureTolerance tol;
  for (int q = 0; q < 3; ++q) {
    const Positions p = look_alike(base.positions, rng, 0.05);
    const SurfaceSignature s = surface_signature(base.topology, p);
    const VertexSignature vs = vertex_signature(base.topology, p);
    // limit 1000 never fills a small box, so it reads the whole box: the reference ranking.
    const auto all = reg.candidates(key_id(kKey), s, vs, tol, 1000, 1000);
    const auto few = reg.candidates(key_id(kKey), s, vs, tol, 3, 2);
    ASSERT_GE(all.size(), 5u) << "the look-alikes must crowd the box";
    std::vector<CageCandidate> surface_all, counts_all, surface_few, counts_few;
    for (const auto& c : all) (c.via == "counts" ? counts_all : surface_all).push_back(c);
    for (const auto& c : few) (c.via == "counts" ? counts_few : surface_few).push_back(c);
    ASSERT_EQ(surface_few.size(), std::min<std::size_t>(3, surface_all.size()));
    for (std::size_t i = 0; i < surface_few.size(); ++i) {
      EXPECT_EQ(surface_few[i].group_key, surface_all[i].group_key) << q << " " << i;
      EXPECT_DOUBLE_EQ(surface_few[i].distance, surface_all[i].distance);
    }
    // The counts tier leaves out the surface hits and comes nearest first.
    for (const auto& c : counts_few)
      for (const auto& f : surface_few) EXPECT_NE(c.group_key, f.group_key);
    for (std::size_t i = 1; i < counts_few.size(); ++i)
      EXPECT_LE(counts_few[i - 1].distance, counts_few[i].distance);
  }
}

// A registry writer floods the index with unmarked look-alikes of one asset (the same topology,
// shapes within the signature box, their own messages). The true recipient of a noised copy and
// of a moved, relabelled copy is still named; the asset's recipients are one group, decoded once
// and compared with every member's message; and every look-alike reuses one eigen-decomposition.
TEST_F(Scale, LookAlikeFloodDoesNotHideTheTrueRecipient) {
  Registry reg((dir / "reg.db").string(), true);
  const Cage base = blob();
  const std::vector<Made> recipients = add_recipients(reg, base, {"ann", "ben", "cat"});
  DetRng rng(17);
  add_look_alikes(reg, base, rng, 60, 0.004, 0.002, "decoy", true);
  IdentifyOptions o;
  o.key = kKey;
  Identifier id(reg, o);
  auto identify = [&](const Topology& t, const Positions& p) {
    std::unique_ptr<Asset> a = read_asset(kSamples + "/blob.obj");  // a suspect of that shape
    a->meshes.at(0).cage.topology = t;
    a->meshes.at(0).cage.positions = p;
    return id.identify(*a, "");
  };
  const Positions& ben = recipients[1].marked;
  const Positions noisy = quantize(noise_symmetric(ben, 0.001, rng), 14);
  const Identification n = identify(base.topology, noisy);
  EXPECT_TRUE(n.detected) << n.reason;
  EXPECT_EQ(n.asset, "blob.obj");
  EXPECT_EQ(n.recipient, "ben");
  EXPECT_EQ(n.verdict.extraction.bits_matched, 32u);
  // The recipients' group was decoded and all three of its records tested.
  EXPECT_GE(n.records_tried, 3u);
  EXPECT_GE(n.records_searched, n.records_tried);
  const Reordered moved = reorder(
      base.topology, random_similarity(rng, bounding_box(ben).largest_side()).apply(ben), rng);
  const Identification m = identify(moved.topology, moved.positions);
  EXPECT_TRUE(m.detected) << m.reason;
  EXPECT_EQ(m.recipient, "ben");
  // The unmarked original is unrelated to every mark, flood or not.
  const Identification u = identify(base.topology, base.positions);
  EXPECT_FALSE(u.detected);
  EXPECT_GE(u.groups_tried, 2u) << "the flood's look-alikes must have been tried";
  // One topology: one eigen-decomposition for every reference decoded (each reference is
  // analysed once and kept for later suspects, so the bases served are the distinct references).
  EXPECT_EQ(id.bases().computed(), 1u);
  EXPECT_GE(id.bases().computed() + id.bases().hits(),
            std::max({n.groups_tried, m.groups_tried, u.groups_tried}));
}

// A tessellated copy: one synchronisation serves the whole group of an asset's recipients (they
// share the original cage and plan), yet every recipient's message is tested and the true one
// named. The group's marked cage is passed to the synchronisation (SyncOptions::marked), whose
// early check rejects the unmarked original, tessellated the same way, before any full fit.
TEST_F(Scale, TessellatedCopySynchronisedOnceForEveryRecipient) {
  Registry reg((dir / "reg.db").string(), true);
  const Cage base = blob();
  const std::vector<Made> recipients = add_recipients(reg, base, {"ann", "ben", "cat", "dan"});
  IdentifyOptions o;
  o.key = kKey;
  Identifier id(reg, o);
  DetRng rng(29);
  auto identify = [&](const Positions& cage_positions) {
    Cage c = base;
    c.positions = cage_positions;
    Cage s = subdivide_mesh(c, 1);
    // Relabelled and moved: no vertex-order shortcut, the synchronisation fits the surface.
    const Reordered r = reorder(
        s.topology,
        random_similarity(rng, bounding_box(s.positions).largest_side()).apply(s.positions), rng);
    s.topology = r.topology;
    s.positions = r.positions;
    s.tags = SubdivTags{};
    std::unique_ptr<Asset> a = read_asset(kSamples + "/blob.obj");
    a->meshes.at(0).cage = s;
    return id.identify(*a, "");
  };
  const Identification t = identify(recipients[2].marked);
  EXPECT_TRUE(t.detected) << t.reason;
  EXPECT_EQ(t.recipient, "cat");
  EXPECT_EQ(t.verdict.correspondence, "synchronisation");
  EXPECT_EQ(t.groups_tried, 1u) << "one group, one synchronisation";
  EXPECT_EQ(t.records_tried, 4u) << "every recipient of the group tested";
  EXPECT_EQ(t.verdict.extraction.bits_matched, 32u);
  const Identification u = identify(base.positions);
  EXPECT_FALSE(u.detected);
  // The group's marked cage reached the synchronisation: the unmarked copy was rejected by its
  // early check, and the marked copy passed the same check.
  EXPECT_NE(u.reason.find("rejected the suspect: unmarked"), std::string::npos) << u.reason;
  EXPECT_TRUE(t.sync.contains("unmarked_check")) << t.sync.dump();
}

// A flood of look-alikes of one asset fills the candidate budget (max_groups) of a tessellated
// suspect, so its own record is not on the first list: the one synchronisation it gets (onto a
// look-alike) recovers its cage, whose signature then finds the record, decoded without a
// second synchronisation; the true recipient is named.
TEST_F(Scale, CappedListStillFindsTheTessellatedTrueRecord) {
  Registry reg((dir / "reg.db").string(), true);
  const Cage base = blob();
  DetRng rng(31);
  add_look_alikes(reg, base, rng, 40, 0.01, 0.002, "decoy", true);
  const std::vector<Made> recipients = add_recipients(reg, base, {"ann", "ben"});
  IdentifyOptions o;
  o.key = kKey;
  Identifier id(reg, o);
  Cage c = base;
  c.positions = recipients[1].marked;
  Cage s = subdivide_mesh(c, 1);
  s.positions = random_similarity(rng, bounding_box(s.positions).largest_side()).apply(s.positions);
  std::unique_ptr<Asset> a = read_asset(kSamples + "/blob.obj");
  a->meshes.at(0).cage = s;
  const Identification t = id.identify(*a, "");
  EXPECT_TRUE(t.detected) << t.reason;
  EXPECT_EQ(t.recipient, "ben");
  EXPECT_EQ(t.verdict.extraction.bits_matched, 32u);
  EXPECT_EQ(t.synchronisations, 1u);
  EXPECT_EQ(t.via.rfind("sync:", 0), 0u) << t.via << ": found through the fitted cage";
}
