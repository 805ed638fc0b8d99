// The synchronisation's early rejection of unmarked copies (sync/unmarked.cpp: the distance
// ratio and the informed mark test), and the marked copies it must let through.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <string>
#include <utility>

#include "attacks/attacks.h"
#include "attacks/tessellate.h"
#include "core/prf.h"
#include "formats/cage_io.h"
#include "pipeline/verify.h"
#include "sync/synchronise.h"
#include "sync_fixtures.h"
#include "torus_cage.h"

using namespace cagemark;
using namespace cagemark::sync_test;
using cagemark_test::torus_cage;

TEST(SyncVerify, UnmarkedSubdividedOriginalIsNotDetected) {
  const Marked m = mark(torus_cage(12, 8), 5);
  const Extraction e = verify_suspect(m, triangulate_mesh(subdivide_mesh(m.original, 2)));
  EXPECT_TRUE(e.no_signal || e.false_alarm_probability > 1e-3) << e.false_alarm_probability;
  EXPECT_LT(e.bits_matched, 28u);
}

// Early rejection (SyncOptions::marked, SyncTuning::unmarked_ratio), on bench_sync's torus (25 x
// 25 quads, three waves): an unmarked copy subdivided twice, triangulated, simplified to 5000
// vertices, relabelled and moved lies far closer to the unmarked reference surface at the quick
// pose than the recorded mark moves that surface (0.05 of it in bench_sync); verify stops there
// with the reason and the measures. The marked cage under the same processing lies about the
// mark's own displacement away: the check does not stop it, and every bit decodes.
namespace {
// bench_sync's torus: 25 x 25 quads, three waves.
Cage bench_torus() {
  constexpr double kPi = 3.14159265358979323846;
  Cage torus;
  torus.topology.num_vertices = 625;
  torus.positions.resize(625, 3);
  for (int i = 0; i < 25; ++i)
    for (int j = 0; j < 25; ++j) {
      const double a = 2 * kPi * i / 25, b = 2 * kPi * j / 25;
      const double r = 0.35 * (1 + 0.25 * std::cos(3 * a) * std::sin(2 * b));
      torus.positions.row(i * 25 + j) << (1 + r * std::cos(b)) * std::cos(a),
          (1 + r * std::cos(b)) * std::sin(a), r * std::sin(b) + 0.15 * std::cos(a);
      torus.topology.face_sizes.push_back(4);
      for (auto [p, q] : {std::pair{i, j}, {i + 1, j}, {i + 1, j + 1}, {i, j + 1}})
        torus.topology.face_vertices.push_back(static_cast<std::uint32_t>((p % 25) * 25 + q % 25));
    }
  return torus;
}
// Relabelled (seed 9) and moved (seed 31), as a copy from other tools comes (bench_sync's
// recipe).
Cage relabelled_and_moved(Cage s) {
  DetRng rng(9);
  const Reordered r = reorder(s.topology, s.positions, rng);
  s.topology = r.topology;
  DetRng move(31);
  s.positions = random_similarity(move, 1.0).apply(r.positions);
  return s;
}
}  // namespace

TEST(SyncVerify, UnmarkedCopyIsRejectedEarlyAndTheMarkedCopyIsStillDecoded) {
  const Marked m = mark(bench_torus(), 5);
  auto processed = [](const Cage& from) {
    return relabelled_and_moved(simplify_mesh(triangulate_mesh(subdivide_mesh(from, 2)), 5000));
  };
  const double gate = SyncTuning{}.unmarked_ratio;
  const CageVerdict unmarked = verdict(m, processed(m.original));
  EXPECT_EQ(unmarked.correspondence, "none");
  EXPECT_FALSE(unmarked.detected);
  EXPECT_NE(unmarked.reason.find("synchronisation rejected the suspect: unmarked:"),
            std::string::npos)
      << unmarked.reason;
  const nlohmann::json& u = unmarked.synchronisation;
  ASSERT_TRUE(u.contains("unmarked_check")) << u.dump();
  EXPECT_EQ(u["mode"], "rejected");
  EXPECT_LT(u["unmarked_check"]["ratio"].get<double>(), gate) << u.dump();
  EXPECT_GT(u["unmarked_check"]["mark"].get<double>(), 0.0);
  std::printf("unmarked copy: %s\n", u["unmarked_check"].dump().c_str());

  const CageVerdict marked = verdict(m, processed(m.marked));
  const nlohmann::json& k = marked.synchronisation;
  ASSERT_TRUE(k.contains("unmarked_check")) << k.dump();
  EXPECT_GT(k["unmarked_check"]["ratio"].get<double>(), 5 * gate) << k.dump();
  std::printf("marked copy: %s\n", k["unmarked_check"].dump().c_str());
  EXPECT_EQ(marked.correspondence, "synchronisation");
  EXPECT_EQ(marked.extraction.bits_matched, 32u);
  EXPECT_TRUE(marked.detected);

  // Without the recorded mark (a library caller that passes none) nothing is checked, and the
  // unmarked copy runs the whole synchronisation to the same answer: not detected.
  std::string method;
  const Extraction full = verify_suspect(m, processed(m.original), &method);
  EXPECT_EQ(method, "synchronisation");
  EXPECT_TRUE(full.no_signal || full.false_alarm_probability > 1e-3)
      << full.false_alarm_probability;
}

// The informed test (SyncTuning::mark_test_*): copies that the distance ratio cannot stop —
// noise of +-0.4 % of the bbox adds its own distance (ratio 0.35-0.5), and so does a coarse
// copy's chordal error (simplified to 2x the cage's vertices, then split flat: 0.17) — carry no
// component along the mark's own offsets (estimated strength ~0, its upper bound below the
// gate): rejected early with the reason and the measures. The marked cage under the same
// processing is not stopped (estimated strength near 1, or not tested) and every bit decodes.
TEST(SyncVerify, NoisedAndCoarseUnmarkedCopiesAreRejectedByTheMarkTestAndMarkedOnesDecoded) {
  const Marked m = mark(bench_torus(), 5);
  auto noised = [&](const Cage& from) {
    Cage s = simplify_mesh(triangulate_mesh(subdivide_mesh(from, 2)), 5000);
    DetRng rng(3);
    s.positions = noise_symmetric(s.positions, 0.004, rng);
    return relabelled_and_moved(s);
  };
  auto coarse = [&](const Cage& from) {
    Cage c = simplify_mesh(triangulate_mesh(subdivide_mesh(from, 3)), 1250);
    c.tags.scheme = Scheme::Bilinear;  // split flat: the facets' chords stay
    return relabelled_and_moved(triangulate_mesh(subdivide_mesh(c, 1)));
  };
  const SyncTuning tu;
  for (const auto& [name, make] :
       std::vector<std::pair<std::string, std::function<Cage(const Cage&)>>>{{"noised", noised},
                                                                             {"coarse", coarse}}) {
    const CageVerdict unmarked = verdict(m, make(m.original));
    EXPECT_EQ(unmarked.correspondence, "none") << name;
    EXPECT_FALSE(unmarked.detected) << name;
    EXPECT_NE(unmarked.reason.find("unmarked: the recorded mark's estimated strength"),
              std::string::npos)
        << name << ": " << unmarked.reason;
    const nlohmann::json& u = unmarked.synchronisation;
    ASSERT_TRUE(u.contains("unmarked_check")) << u.dump();
    EXPECT_GE(u["unmarked_check"]["ratio"].get<double>(), tu.unmarked_ratio) << u.dump();
    ASSERT_TRUE(u["unmarked_check"].contains("mark_test")) << u.dump();
    const nlohmann::json& t = u["unmarked_check"]["mark_test"];
    EXPECT_LT(t["bound"].get<double>(), tu.mark_test_gate) << t.dump();
    EXPECT_LT(std::abs(t["strength"].get<double>()), 0.05) << t.dump();
    EXPECT_LT(t["residual"].get<double>(), tu.mark_test_residual) << t.dump();
    std::printf("%s unmarked copy: %s\n", name.c_str(), u["unmarked_check"].dump().c_str());

    const CageVerdict marked = verdict(m, make(m.marked));
    const nlohmann::json& k = marked.synchronisation;
    ASSERT_TRUE(k.contains("unmarked_check")) << k.dump();
    // Tested (the distance ratio is near 1): the best quick pose may be the surface's half-turn,
    // which leaves the mark in the residual; the mark shows at another quick pose.
    if (k["unmarked_check"].contains("mark_test")) {
      const nlohmann::json& t = k["unmarked_check"]["mark_test"];
      EXPECT_GT(t["bound"].get<double>(), 0.5) << t.dump();
      EXPECT_GE(t["poses"].get<int>(), 1) << t.dump();
    }
    std::printf("%s marked copy: %s\n", name.c_str(), k["unmarked_check"].dump().c_str());
    EXPECT_EQ(marked.correspondence, "synchronisation") << name;
    EXPECT_EQ(marked.extraction.bits_matched, 32u) << name;
    EXPECT_TRUE(marked.detected) << name;
  }
}

// The far-surface gate (SyncTuning::far_gate): a suspect of another shape that passes the shape
// gate — a tessellated pawn checked against a marked rook's record, the bulk bench's case of an
// unrelated suspect against a decoy its vertex count suits — lies, at every pose of the moment
// search, mostly farther from the reference surface than a mark could survive: rejected with
// the reason "far" before the turn sweep and the fit. A marked copy stretched by up to 25 % per
// axis (which the affine fit of verify undoes) is measured as near as an unstretched one,
// not stopped, and decodes every bit.
TEST(SyncVerify, FarSuspectIsRejectedAfterTheMomentSearchAndStretchedCopiesPass) {
  const std::string dir = std::string(CAGEMARK_TEST_DATA) + "/opensubdiv";
  ASSERT_TRUE(std::filesystem::exists(dir)) << "test data missing: " << dir;
  const Marked rook = mark(read_cage(dir + "/catmark_rook.obj").cage, 7);
  const Cage pawn = read_cage(dir + "/catmark_pawn.obj").cage;
  const SyncTuning tu;
  const CageVerdict far =
      verdict(rook, relabelled_and_moved(triangulate_mesh(subdivide_mesh(pawn, 2))));
  std::printf("pawn against the rook: %s\n", far.synchronisation.dump().c_str());
  EXPECT_EQ(far.correspondence, "none");
  EXPECT_FALSE(far.detected);
  EXPECT_NE(far.reason.find("synchronisation rejected the suspect: far:"), std::string::npos)
      << far.reason;
  ASSERT_TRUE(far.synchronisation.contains("far_distance")) << far.synchronisation.dump();
  EXPECT_GT(far.synchronisation["far_distance"].get<double>(), tu.far_gate);
  EXPECT_LT(far.synchronisation["shape_distance"].get<double>(), tu.shape_gate);

  DetRng rng(11);
  Cage stretched = triangulate_mesh(subdivide_mesh(rook.marked, 2));
  Eigen::Vector3d factors;
  stretched.positions = scale_axes(stretched.positions, 0.25, rng, &factors);
  const CageVerdict marked = verdict(rook, relabelled_and_moved(stretched));
  std::printf("stretched marked rook (axes x %.3f %.3f %.3f): %s\n", factors.x(), factors.y(),
              factors.z(), marked.synchronisation.dump().c_str());
  ASSERT_TRUE(marked.synchronisation.contains("far_distance")) << marked.synchronisation.dump();
  EXPECT_LT(marked.synchronisation["far_distance"].get<double>(), tu.far_gate / 3);
  EXPECT_EQ(marked.correspondence, "synchronisation");
  EXPECT_EQ(marked.extraction.bits_matched, 32u);
  EXPECT_TRUE(marked.detected);
}
