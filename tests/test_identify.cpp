// Tests of the correspondence mechanisms 1:N identification relies on (src/pipeline/suspect.h):
// a synchronised cage moved onto sibling variants of one base mesh, and moved Draco copies of
// symmetric cages matched through their near-automorphisms.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <iostream>

#include "attacks/attacks.h"
#include "attacks/tessellate.h"
#include "core/error.h"
#include "core/prf.h"
#include "formats/asset.h"
#include "formats/draco/draco_attack.h"
#include "mesh/mesh.h"
#include "pipeline/suspect.h"
#include "watermark/mark.h"

using namespace cagemark;
namespace fs = std::filesystem;

namespace {
const std::string kData = CAGEMARK_TEST_DATA;
}  // namespace

// Variants of one base mesh (same topology, other shapes) share a tessellated suspect's
// synchronised cage: bulk identification synchronises against the first variant the index
// lists and moves the fitted cage onto the others (transfer_correspondence), ranked by residual.
// A vertex-order fit solves for the cage of any variant exactly, so the first is often a sibling.
TEST(Identify, SynchronisedCageTransfersToSiblingVariants) {
  const Cage b =
      read_asset(std::string(CAGEMARK_SOURCE_DIR) + "/samples/vase.obj")->meshes.at(0).cage;
  Cage a = b;  // a sibling: the same cage a little bent (the vertex-order fit's screen takes
               // variants within 2 % of the box after a similarity)
  const BoundingBox box = bounding_box(b.positions);
  const double side = box.largest_side();
  for (Eigen::Index i = 0; i < a.positions.rows(); ++i) {
    const Eigen::Vector3d x = (b.positions.row(i).transpose() - box.center()) / side;
    a.positions.row(i) =
        (box.center() + side * Eigen::Vector3d(x.x() + 0.12 * x.y() * x.y(), x.y(), x.z()))
            .transpose();
  }
  const Prepared pb = prepare_cage(b, WatermarkOptions{});
  Bits message(32, 0);
  DetRng rng(11);
  for (auto& bit : message) bit = static_cast<std::uint8_t>(rng.next_u64() & 1);
  const Bytes key(32, 0x42);
  Cage marked = b;
  marked.positions = embed_positions(b, pb, message, key);
  const Cage suspect = triangulate_mesh(subdivide_mesh(marked, 1));
  const Correspondence ca = correspond(a, suspect.topology, suspect.positions, Align::Affine);
  ASSERT_TRUE(ca.found) << ca.reason;
  EXPECT_EQ(ca.method, "synchronisation");
  const Correspondence cb = transfer_correspondence(ca, a, b, Align::Affine);
  ASSERT_TRUE(cb.found);
  // On the right variant only the mark's displacement is left (1.0 % of the box for the vase);
  // the sibling keeps its bend on top.
  EXPECT_LT(cb.fit_rms, 0.0105);
  EXPECT_GT(ca.fit_rms, cb.fit_rms);
  const Extraction e = extract(pb.plan, pb.analysis, cb.positions, key, message);
  EXPECT_EQ(e.bits_matched, 32u);
  // Decoded as the sibling's own mark (its plan and basis), the same cage carries nothing.
  const Prepared pa = prepare_cage(a, WatermarkOptions{});
  const Extraction ea = extract(pa.plan, pa.analysis, ca.positions, key, message);
  EXPECT_LE(ea.bits_matched, 26u);
  // Another topology cannot take it.
  const Cage other =
      read_asset(std::string(CAGEMARK_SOURCE_DIR) + "/samples/blob.obj")->meshes.at(0).cage;
  EXPECT_THROW(transfer_correspondence(ca, a, other, Align::Affine), InputError);
}

// A moved Draco copy of a symmetric cage (OpenSubdiv's pawn, a surface of revolution; a helmet
// variant) can be registered turned onto itself, and its nearest-vertex order is then the marked
// cage permuted by a near-automorphism: the consistent vertex maps of the matched cage are tried
// as alternatives (bench_bulk misses at 1k records: helmet 17/32, pawn 22/32; `verify --record`
// missed them too).
TEST(Identify, MovedDracoCopiesOfSymmetricCagesTryTheirTurns) {
  const std::string path = kData + "/opensubdiv/catmark_pawn.obj";
  ASSERT_TRUE(fs::exists(path)) << "test data missing: " << path;
  const Cage cage = read_asset(path)->meshes.at(0).cage;
  // The spectral layout: a turned match permutes its mark, the alternatives recover it. The
  // default (symmetry-aware) layout's carrier mark is the same on every turn: the primary match
  // reads it.
  for (LayoutChoice layout : {LayoutChoice::Spectral, LayoutChoice::Auto}) {
    WatermarkOptions o;
    o.layout = layout;
    const Prepared prep = prepare_cage(cage, o);
    Bits message(32, 0);
    DetRng rng(21);
    for (auto& bit : message) bit = static_cast<std::uint8_t>(rng.next_u64() & 1);
    const Bytes key(32, 0x17);
    const Positions marked = embed_positions(cage, prep, message, key);
    std::size_t turned = 0;
    for (int seed = 1; seed <= 8; ++seed) {
      DetRng r(static_cast<std::uint64_t>(seed));
      const DracoRoundTrip d = draco_roundtrip(cage.topology, marked, 14);
      const Positions moved =
          random_similarity(r, bounding_box(d.positions).largest_side()).apply(d.positions);
      const Correspondence c = correspond(cage, d.topology, moved, Align::Affine);
      ASSERT_TRUE(c.found) << seed << ": " << c.reason;
      EXPECT_EQ(c.method, "nearest") << seed;
      std::size_t best = extract(prep.plan, prep.analysis, c.positions, key, message).bits_matched;
      const bool primary_ok = best == 32;
      for (const Positions& a : c.alternatives)
        best = std::max(best, extract(prep.plan, prep.analysis, a, key, message).bits_matched);
      EXPECT_EQ(best, 32u) << "seed " << seed;
      turned += primary_ok ? 0 : 1;
    }
    if (layout == LayoutChoice::Spectral) {
      // The pawn, a surface of revolution, is matched turned about its axis by every pose here
      // (8 of 8 measured): the case this test is about.
      EXPECT_GE(turned, 1u);
    } else {
      EXPECT_EQ(prep.plan.layout, Layout::Invariant);
      EXPECT_EQ(turned, 0u);
    }
    std::cout << "[ info ] " << layout_choice_name(layout) << ": " << turned
              << " of 8 moved Draco copies were matched turned and misread\n";
  }
}
