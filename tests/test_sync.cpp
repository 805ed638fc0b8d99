// Synchronisation (paper Sec. 3.4): level detection, cage fitting, end to end (curvature:
// test_curvature.cpp; the early rejection of unmarked copies: test_sync_reject.cpp).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>

#include "attacks/attacks.h"
#include "attacks/tessellate.h"
#include "case_subset.h"
#include "core/error.h"
#include "formats/cage_io.h"
#include "metrics/distortion.h"
#include "pipeline/suspect.h"
#include "pipeline/verify.h"
#include "registration/transform.h"
#include "sync/curvature.h"
#include "sync/fit.h"
#include "sync/level.h"
#include "sync/pose_search.h"
#include "sync/sampling.h"
#include "sync/surface.h"
#include "sync/synchronise.h"
#include "sync_fixtures.h"
#include "torus_cage.h"
#include "watermark/mark.h"

using namespace cagemark;
using namespace cagemark::sync_test;

namespace {

constexpr double kPi = 3.14159265358979323846;

// A closed, bumpy torus cage of nu × nv quads (Catmull-Clark): smooth and without symmetry
// (tests/torus_cage.h, shared with test_vertex_subset).
using cagemark_test::torus_cage;

}  // namespace

// ---------------------------------------------------------------------------------------------
// Attacks of tessellate.h.

TEST(Tessellate, SubdivideTriangulateSimplifySmoothRemesh) {
  const Cage c = torus_cage(16, 10);
  const Cage s2 = subdivide_mesh(c, 2);
  EXPECT_EQ(s2.num_vertices(), 16u * 10u * 16u);  // a closed quad mesh: V quadruples per level
  EXPECT_TRUE(s2.tags.creases.empty());
  const Cage t = triangulate_mesh(s2);
  EXPECT_EQ(t.topology.num_faces(), 2 * s2.topology.num_faces());
  EXPECT_EQ(t.positions, s2.positions);
  const Cage simple = simplify_mesh(t, 300);
  EXPECT_EQ(simple.num_vertices(), 300u);
  validate_mesh(simple.topology, simple.positions);
  // Halfedge collapses keep the surviving vertices where they were: on the refined mesh.
  EXPECT_LT(mesh_distance(simple.topology, simple.positions, t.topology, t.positions).linf, 1e-12);
  // Laplacian smoothing shrinks a closed surface.
  const Cage smooth = smooth_mesh(t, 5);
  EXPECT_LT(bounding_box(smooth.positions).largest_side(),
            bounding_box(t.positions).largest_side());
  EXPECT_THROW(smooth_mesh(t, 1, 1.5), UsageError);
  // Remeshing at the mean edge length: about as many vertices, every one back on the surface.
  const Cage re = remesh_mesh(t);
  validate_mesh(re.topology, re.positions);
  EXPECT_NEAR(static_cast<double>(re.num_vertices()), static_cast<double>(t.num_vertices()),
              0.3 * t.num_vertices());
  EXPECT_LT(mesh_distance(re.topology, re.positions, t.topology, t.positions).linf, 1e-9);
  EXPECT_THROW(subdivide_mesh(c, 0), UsageError);
}

// ---------------------------------------------------------------------------------------------
// Level detection and fit error on a generated cage.

// Step 2's turn sweep (axial_poses) on a torus with three bumps about its axis: its surface
// maps onto itself under turns of 120 degrees. From an ICP pose 35 degrees off, the three turns
// come back first, each within 0.3 degree of the truth (measured 0.02), untilted and unshifted,
// the scale untouched; ICP's own pose comes last (kept for the judge). Without the turn search
// between the two refinements one turn stopped at 2.4x the others' score (point-to-plane ICP barely
// slides along a turn); the copy is noise-free, so its turns' scores differ by sampling noise only
// (1.2x, 1e-5 of the side), which the slack of axial_poses keeps.
TEST(Synchronise, TurnSweepFindsEveryTurnOfANearSymmetricSurface) {
  Cage c = torus_cage(24, 12);
  for (int i = 0; i < 24; ++i)
    for (int j = 0; j < 12; ++j) {
      const double u = 2 * kPi * i / 24, v = 2 * kPi * j / 12,
                   r = 0.35 * (1 + 0.25 * std::cos(3 * u));
      c.positions.row(i * 12 + j) << (1 + r * std::cos(v)) * std::cos(u),
          (1 + r * std::cos(v)) * std::sin(u), r * std::sin(v);
    }
  const Cage fine = triangulate_mesh(subdivide_mesh(c, 2));
  const SurfaceMesh s = make_surface(fine.topology, fine.positions);
  const TriangleIndex surface(s.vertices, s.triangles);
  const Positions fixed = area_samples(s.vertices, s.triangles, 10000, 1);
  Similarity truth;  // reference -> suspect
  truth.R = Eigen::AngleAxisd(50 * kPi / 180, Eigen::Vector3d(0.3, -0.2, 0.93).normalized())
                .toRotationMatrix();
  truth.s = 1.7;
  truth.t = Eigen::Vector3d(0.3, -2, 5);
  const Positions moving = truth.apply(area_samples(s.vertices, s.triangles, 3000, 2));
  const Eigen::Matrix3d off =
      Eigen::AngleAxisd(35 * kPi / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  Similarity icp = truth.inverse();
  icp.R = off * icp.R;
  icp.t = off * icp.t;
  const std::vector<Similarity> poses =
      axial_poses(moving, {icp}, fixed, surface, bounding_box(s.vertices).largest_side());
  ASSERT_EQ(poses.size(), 4u);  // the three turns, then ICP's pose (it scores worse: not first)
  EXPECT_LT(rotation_angle(poses.back().R.transpose() * icp.R), 1e-12);
  std::vector<bool> seen(3, false);
  for (std::size_t i = 0; i < 3; ++i) {
    const Similarity& p = poses[i];
    const Similarity e = compose(p, truth);  // reference -> reference: a turn about z
    EXPECT_NEAR(e.s, 1.0, 1e-12);
    const double turn = std::atan2(e.R(1, 0), e.R(0, 0)) * 180 / kPi;
    const int k = static_cast<int>(std::lround((turn < 0 ? turn + 360 : turn) / 120)) % 3;
    const double err = std::abs(std::remainder(turn - 120.0 * k, 360.0));
    EXPECT_LT(err, 0.3) << "turn " << turn;
    EXPECT_LT(std::acos(std::min(1.0, e.R(2, 2))), 0.3 * kPi / 180) << "tilted";
    EXPECT_LT(e.t.norm(), 0.005) << "shifted";
    seen[static_cast<std::size_t>(k)] = true;
  }
  EXPECT_TRUE(seen[0] && seen[1] && seen[2]);
}

// A hinted score (what the turn search does between neighbouring turns) is the unhinted one: an
// empty hint list is filled by the first score, and later scores at turns 0.1-2 degrees on, or
// from a hint list left by a far turn (60 degrees), give the same mean to rounding and leave
// each point's new triangle. A hint list of the wrong length is refused.
TEST(Synchronise, HintedSurfaceScoreIsTheUnhintedOne) {
  const Cage fine = triangulate_mesh(subdivide_mesh(torus_cage(16, 8), 2));
  const SurfaceMesh s = make_surface(fine.topology, fine.positions);
  const TriangleIndex surface(s.vertices, s.triangles);
  const Positions points = area_samples(s.vertices, s.triangles, 800, 3);
  const double cap = 0.02 * bounding_box(s.vertices).largest_side();
  auto about_z = [](double degrees) {
    Similarity t;
    t.R = Eigen::AngleAxisd(degrees * kPi / 180, Eigen::Vector3d(0.1, 0.2, 1).normalized())
              .toRotationMatrix();
    t.t = Eigen::Vector3d(0.01, -0.02, 0.03);
    return t;
  };
  std::vector<std::uint32_t> hint;
  const double first = surface_score(points, about_z(0), surface, cap, &hint);
  ASSERT_EQ(hint.size(), 800u);
  EXPECT_DOUBLE_EQ(first, surface_score(points, about_z(0), surface, cap));
  EXPECT_GT(first, 1e-4);  // the shift and tilt leave real distances to compare
  for (double deg : {0.1, 0.5, 2.0, 60.0, 60.3}) {
    const double plain = surface_score(points, about_z(deg), surface, cap);
    EXPECT_NEAR(surface_score(points, about_z(deg), surface, cap, &hint), plain,
                1e-14 * (1 + plain))
        << deg;
    // The hints now hold each point's closest triangle at this turn.
    const Positions x = about_z(deg).apply(points);
    for (Eigen::Index i = 0; i < x.rows(); ++i) {
      const Eigen::Vector3d q = x.row(i).transpose();
      const auto& t = s.triangles[hint[static_cast<std::size_t>(i)]];
      const TrianglePoint on =
          closest_on_triangle(q, s.vertices.row(t[0]).transpose(), s.vertices.row(t[1]).transpose(),
                              s.vertices.row(t[2]).transpose());
      ASSERT_NEAR((q - on.point).norm(), surface.closest(q).distance, 1e-12)
          << deg << " point " << i;
    }
  }
  std::vector<std::uint32_t> wrong(799, 0);
  EXPECT_THROW(surface_score(points, about_z(0), surface, cap, &wrong), InternalError);
}

// One cage solver shared by several fits of one problem (what step 5 does for its pose
// trials) must give exactly the fits of a solver per fit: the solver keeps its pattern and
// symbolic analysis between solves, nothing of the previous targets. Two starts (the reference
// cage turned 3 degrees either way), each fitted with a fresh solver and then with the shared
// one after the other start's fit: equal to the last bit.
// A marked torus cage refined 3 times, triangulated and simplified to 2500 vertices, with what a
// surface fit of it needs (the level-2 candidate's rows).
class SurfaceFit : public ::testing::Test {
 protected:
  const Marked m = mark(torus_cage(12, 8), 3);
  const Cage fine =
      triangulate_mesh(simplify_mesh(triangulate_mesh(subdivide_mesh(m.marked, 3)), 2500));
  const SurfaceMesh surf = make_surface(fine.topology, fine.positions);
  const TriangleIndex index{surf.vertices, surf.triangles, false};
  const PointIndex vertices{surf.vertices};
  const LevelCandidate c = make_candidate(m.original, 2, false);
  const Eigen::SparseMatrix<double> smoothing = cage_smoothing_operator(m.original.topology);
  CurvatureField field{surf, 2.0 * surf.mean_edge_length};
};

TEST_F(SurfaceFit, SharedCageSolverAndAdjacencyGiveTheFitsOfFreshOnes) {
  std::vector<Positions> starts;
  for (double deg : {3.0, -3.0}) {
    const Eigen::Matrix3d r =
        Eigen::AngleAxisd(deg * kPi / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    starts.push_back((m.original.positions * r.transpose()).eval());
  }
  FitOptions fo;
  fo.max_iterations = 3;
  fo.prior_amplitude = 0.005 * bounding_box(m.original.positions).largest_side();
  std::vector<FitResult> fresh;
  for (const Positions& s : starts) {
    const FitProblem p{&c.mesh_rows, c.forward_rows, &c.triangles, &s, &smoothing};
    fresh.push_back(fit_surface(p, s, surf, index, field, vertices, fo));
  }
  const std::unique_ptr<CageSolver> solver = make_fit_solver(
      FitProblem{&c.mesh_rows, c.forward_rows, &c.triangles, &starts[0], &smoothing}, fo);
  // ... and with the reverse term's triangle adjacency shared too (what make_surface links).
  const std::vector<std::array<std::uint32_t, 3>> adjacency = triangle_adjacency(c.triangles);
  EXPECT_EQ(adjacency,
            make_surface(Positions(c.mesh_rows * m.original.positions), c.triangles).across);
  for (std::size_t k : {std::size_t{1}, std::size_t{0}}) {
    FitProblem p{&c.mesh_rows, c.forward_rows, &c.triangles, &starts[k], &smoothing, solver.get()};
    p.adjacency = &adjacency;
    const FitResult shared = fit_surface(p, starts[k], surf, index, field, vertices, fo);
    ASSERT_GT(shared.iterations, 0);
    EXPECT_EQ(shared.iterations, fresh[k].iterations);
    EXPECT_EQ(shared.residuals, fresh[k].residuals);
    EXPECT_EQ((shared.cage - fresh[k].cage).cwiseAbs().maxCoeff(), 0.0) << "start " << k;
    // and the fit did move the cage: the test compares real solves
    EXPECT_GT((shared.cage - starts[k]).cwiseAbs().maxCoeff(), 1e-4);
  }
  // The pattern found by multiplying the sparse matrices out (the path beyond 4096 control
  // points) is the bitmap's: the same solves bit for bit.
  CageSolver by_products(c.mesh_rows, &c.triangles, &smoothing, CageSolver::PatternBuild::Products);
  FitProblem p{&c.mesh_rows, c.forward_rows, &c.triangles, &starts[0], &smoothing, &by_products};
  const FitResult multiplied = fit_surface(p, starts[0], surf, index, field, vertices, fo);
  EXPECT_EQ(multiplied.residuals, fresh[0].residuals);
  EXPECT_EQ((multiplied.cage - fresh[0].cage).cwiseAbs().maxCoeff(), 0.0);
}

// The judged pose trials give every pose one solve and the finalists a second one through
// their FitSession: that must be the 2-solve fit itself (the reverse term's walk starts from its
// last footpoints), residual for residual and bit for bit.
TEST_F(SurfaceFit, ContinuedThroughItsSessionIsTheLongerFit) {
  const Eigen::Matrix3d r =
      Eigen::AngleAxisd(4.0 * kPi / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Positions start = m.original.positions * r.transpose();
  const FitProblem p{&c.mesh_rows, c.forward_rows, &c.triangles, &start, &smoothing};
  FitOptions fo;
  fo.prior_amplitude = 0.005 * bounding_box(m.original.positions).largest_side();
  fo.max_iterations = 3;
  const FitResult whole = fit_surface(p, start, surf, index, field, vertices, fo);
  ASSERT_EQ(whole.iterations, 3);  // no early stop: every piece below solves
  fo.max_iterations = 1;
  FitSession session;
  std::vector<double> residuals;
  Positions cage = start;
  for (int piece = 0; piece < 3; ++piece) {
    const FitResult part = fit_surface(p, cage, surf, index, field, vertices, fo, &session);
    ASSERT_EQ(part.iterations, 1);
    ASSERT_EQ(part.best, 1) << "piece " << piece;  // each solve lowered the residual
    if (residuals.empty()) residuals.push_back(part.residuals[0]);
    EXPECT_EQ(part.residuals[0], residuals.back())
        << "piece " << piece << " starts where the last ended";
    residuals.push_back(part.residuals[1]);
    cage = part.cage;
  }
  EXPECT_EQ(residuals, whole.residuals);
  EXPECT_EQ((cage - whole.cage).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_GT((cage - start).cwiseAbs().maxCoeff(), 1e-4);  // real solves
}

TEST(Synchronise, DetectsTheLevelOfExactRefinements) {
  const Marked m = mark(torus_cage(12, 8), 1);
  struct Case {
    Cage suspect;
    const char* level;
  };
  const std::vector<Case> cases = {{subdivide_mesh(m.marked, 1), "1"},
                                   {triangulate_mesh(subdivide_mesh(m.marked, 2)), "2"},
                                   {subdivide_mesh(m.marked, 3), "3"},
                                   {triangulate_mesh(subdivide_mesh(m.marked, 2, true)), "limit"}};
  for (const Case& k : cases) {
    const SyncResult r = synchronise(m.original, k.suspect.topology, k.suspect.positions);
    EXPECT_EQ(r.level, k.level) << k.suspect.num_vertices() << " vertices";
    EXPECT_EQ(r.mode, "vertex order");
    // The fit error leaks into the spectral coefficients: it must be far below alpha = 0.005.
    EXPECT_LT(rel_rms_pose_free(r.cage, m.marked.positions, m.original.positions), 1e-8) << k.level;
  }
}

TEST(Synchronise, RelabelledRefinementIsMatchedVertexByVertex) {
  const Marked m = mark(torus_cage(12, 8), 2);
  DetRng rng(7);
  const Cage s = triangulate_mesh(subdivide_mesh(m.marked, 2));
  const Reordered r = reorder(s.topology, s.positions, rng);
  const SyncResult res = synchronise(m.original, r.topology, r.positions);
  EXPECT_EQ(res.level, "2");
  EXPECT_EQ(res.mode, "vertex match");
  EXPECT_GT(res.matched_fraction, 0.99);
  EXPECT_LT(rel_rms_pose_free(res.cage, m.marked.positions, m.original.positions), 1e-8);
}

TEST(Synchronise, SurfaceFitOfARemeshedSuspect) {
  const Marked m = mark(torus_cage(12, 8), 3);
  const Cage s = remesh_mesh(subdivide_mesh(m.marked, 2));
  const SyncResult r = synchronise(m.original, s.topology, s.positions);
  EXPECT_EQ(r.mode, "surface");
  EXPECT_NE(r.level, "1");
  EXPECT_NE(r.level, "cage");
  ASSERT_GE(r.residuals.size(), 2u);
  EXPECT_LT(r.residuals.back(), 0.25 * r.residuals.front());  // the fit closes most of the gap
  EXPECT_LT(r.residuals.back(), 1e-3);                        // ... to 0.1 % of the bbox
  // The surface cannot show how control points slid over it, so the cage error stays near the
  // mark's own size (what extraction tolerates is tested end to end below), but no worse.
  const double mark_rms = rel_rms(m.marked.positions, m.original.positions, m.original.positions);
  EXPECT_LT(rel_rms_pose_free(r.cage, m.marked.positions, m.original.positions), 1.2 * mark_rms);
}

// ---------------------------------------------------------------------------------------------
// End to end through correspond() (the verify path) and extraction.

TEST(SyncVerify, SubdividedTriangulatedAndMovedSuspectsDecodeEveryBit) {
  const Marked m = mark(torus_cage(12, 8), 4);
  std::string method;
  const Extraction e = verify_suspect(m, triangulate_mesh(subdivide_mesh(m.marked, 2)), &method);
  EXPECT_EQ(method, "synchronisation");
  EXPECT_EQ(e.bits_matched, 32u);
  EXPECT_LT(e.false_alarm_probability, 1e-9);
  // Rotated, scaled and moved.
  DetRng rng(11);
  Cage moved = triangulate_mesh(subdivide_mesh(m.marked, 2));
  moved.positions = random_similarity(rng, 1.0).apply(moved.positions);
  const Extraction em = verify_suspect(m, moved);
  EXPECT_EQ(em.bits_matched, 32u);
  EXPECT_LT(em.false_alarm_probability, 1e-9);
  // Three subdivisions and 0.4 % noise.
  const Cage noisy = subdivide_mesh(m.marked, 3);
  Cage n = noisy;
  n.positions = noise_symmetric(noisy.positions, 0.004, rng);
  const Extraction en = verify_suspect(m, n);
  EXPECT_EQ(en.bits_matched, 32u);
}

// A relabelled exact level-3 refinement of a 400-point cage (25 600 refined vertices: a dense
// candidate, > 20 000) is not vertex-matched — matching from the unmarked reference never closes
// at that spacing and cost seconds per attempt — but recovered by the surface fit, every bit.
TEST(SyncVerify, DenseRelabelledRefinementGoesStraightToTheSurfaceFit) {
  const Marked m = mark(torus_cage(20, 20), 6);
  Cage s = triangulate_mesh(subdivide_mesh(m.marked, 3));
  DetRng rng(12);
  const Reordered r = reorder(s.topology, s.positions, rng);
  s.topology = r.topology;
  s.positions = r.positions;
  ASSERT_EQ(s.positions.rows(), 25600);
  const CageVerdict v = verdict(m, s);
  const nlohmann::json& d = v.synchronisation;
  ASSERT_TRUE(d.is_object());
  EXPECT_EQ(d["mode"], "surface");
  EXPECT_FALSE(d["vertex_attempts"].contains("3 (match)")) << d["vertex_attempts"].dump();
  EXPECT_EQ(v.extraction.bits_matched, 32u);
  EXPECT_TRUE(v.detected);
  EXPECT_LT(v.extraction.false_alarm_probability, 1e-8);  // 2^-32 x the grid's maps tried (8)
}

// Judged pose trials stop once a pose is judged sure (>= 0.85) and every pose left is another
// turn (> 15 degrees away). A moved copy of the torus (a surface of revolution: turn-sweep
// poses), refined twice and simplified to 10x its 96 control points: with a stub judge that is
// never sure every pose is tried; with one that always is, the trials stop early, and the ones
// tried are the same fits in the same order.
TEST(SyncVerify, JudgedTrialsStopOnceOnePoseIsSureAndThePosesLeftAreOtherTurns) {
  const Marked m = mark(torus_cage(12, 8), 3);
  const Cage s = simplified_moved(m, 10.0, 4);
  SyncOptions unsure, sure;
  unsure.judge = [](const Positions&) { return 0.5; };
  sure.judge = [](const Positions&) { return 0.9; };
  const SyncResult all = synchronise(m.original, s.topology, s.positions, unsure);
  const SyncResult early = synchronise(m.original, s.topology, s.positions, sure);
  ASSERT_GE(all.pose_trials.size(), 3u) << all.to_json().dump();
  EXPECT_EQ(all.poses_untried, 0u);
  EXPECT_FALSE(all.to_json().contains("poses_untried"));
  EXPECT_GE(early.poses_untried, 1u) << early.to_json().dump();
  EXPECT_EQ(early.to_json()["poses_untried"], early.poses_untried);
  EXPECT_EQ(early.pose_trials.size() + early.poses_untried, all.pose_trials.size());
  EXPECT_EQ(early.pose_judgements.size(), early.pose_trials.size());
  for (std::size_t i = 0; i < early.pose_trials.size(); ++i)
    EXPECT_EQ(early.pose_trials[i], all.pose_trials[i]) << i;
  std::printf("poses %zu, tried with a sure judge %zu\n", all.pose_trials.size(),
              early.pose_trials.size());
}

// With a judge, step 5 keeps the fit of the chosen pose the judge is surest of: the last one
// (by residual) unless an earlier one is judged at least 0.7 and more than 0.05 above it. A
// coarse copy of the torus (simplified to 182 vertices, 1.9x its 96 control points, unmoved;
// at 1.3x its fit ends at 0.5 % of the side, above where pose rounds run) gets the fit and
// three pose rounds: four stages, judged in order. A stub judge preferring whatever it sees
// first keeps the first fit; one preferring the latest keeps the last, which is then exactly
// the fit without a judge; one valuing the first fit 0.65 and the others 0.5 keeps the last
// too (below the floor). Every solve is counted either way.
TEST(SyncVerify, EarlierFitIsKeptWhenTheJudgeIsSurerOfIt) {
  const Marked m = mark(torus_cage(12, 8), 3);
  const Cage s = simplify_mesh(triangulate_mesh(subdivide_mesh(m.marked, 2)), 182);
  // The simplifier kept its vertices where they were: the vertex subset (step 5b) would replace
  // every fit judged here by its exact one (SyncVerify.SimplifiedSuspectKeepingItsVertices...).
  SyncOptions base;
  base.vertex_subset = false;
  const SyncResult plain = synchronise(m.original, s.topology, s.positions, base);
  ASSERT_EQ(plain.mode, "surface");
  ASSERT_EQ(plain.pose_rounds, 3) << plain.to_json().dump();
  EXPECT_TRUE(plain.stage_judgements.empty());
  int calls = 0;
  SyncOptions first = base, latest = base;
  first.judge = [&](const Positions&) { return 1.0 - 0.1 * calls++; };
  latest.judge = [&](const Positions&) { return 0.1 * calls++; };
  const SyncResult kept_first = synchronise(m.original, s.topology, s.positions, first);
  calls = 0;
  const SyncResult kept_last = synchronise(m.original, s.topology, s.positions, latest);
  // The first fit leads by 0.15 but at 0.65, below the 0.7 the judge must reach: the last stays.
  SyncOptions weak = base;
  weak.judge = [&](const Positions&) { return calls++ == 0 ? 0.65 : 0.5; };
  calls = 0;
  const SyncResult kept_weak = synchronise(m.original, s.topology, s.positions, weak);
  ASSERT_EQ(kept_weak.stage_judgements.size(), 4u);
  EXPECT_EQ(kept_weak.fit_stage, "");
  EXPECT_EQ(kept_weak.residuals, plain.residuals);
  ASSERT_EQ(kept_first.stage_judgements.size(), 4u);
  const std::vector<std::string> names = {"fit", "pose round 1", "pose round 2", "pose round 3"};
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(kept_first.stage_judgements[i].first, names[i]);
    EXPECT_NEAR(kept_first.stage_judgements[i].second, 1.0 - 0.1 * static_cast<double>(i), 1e-12);
  }
  EXPECT_EQ(kept_first.fit_stage, "fit");
  EXPECT_EQ(kept_first.to_json()["fit_stage"], "fit");
  EXPECT_EQ(kept_last.fit_stage, "");
  EXPECT_EQ(kept_last.to_json()["fit_stage"], "pose round 3");
  EXPECT_EQ(kept_last.residuals, plain.residuals);
  EXPECT_EQ((kept_last.cage - plain.cage).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_NE(kept_first.residuals, plain.residuals);
  EXPECT_GT((kept_first.cage - plain.cage).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_EQ(kept_first.iterations, plain.iterations);
  EXPECT_EQ(kept_last.iterations, plain.iterations);
}

// A creased cage's surface fit also fits the untagged twin (tools that drop the creases) and
// keeps the lower residual, unless the twin's surface of the tagged fit's cage is more than 3x
// as far from the suspect as the tagged surface (SyncOptions::twin_skip_ratio); a twin that is
// fitted is given up after 3 solves when it then trails the tagged fit by more than 1.25x. A
// copy refined with the creases (3 levels, simplified to 2500 vertices, relabelled): surface
// ratio 7.3 (measured), so the twin is skipped; made to fit anyway, it trails and is given up
// (final tagged 1.8e-4 of the side, the twin 5.0e-4 after its 3 solves); every bit decodes.
// The same cage refined without them: surface ratio 1.3, the twin leads, goes on and wins
// (4.9e-4 against the tagged 6.4e-4).
TEST(SyncVerify, UntaggedTwinIsSkippedOrGivenUpWhenItTrailsAndWinsWhenTheCreasesWereDropped) {
  Cage c = torus_cage(12, 8);
  for (std::uint32_t i = 0; i < 12; ++i)
    for (std::uint32_t j : {0u, 4u})
      c.tags.creases.push_back({i * 8 + j, ((i + 1) % 12) * 8 + j, 10.0});
  const Marked m = mark(c, 5);
  auto suspect = [&](Cage from, std::uint64_t seed) {
    Cage s = simplify_mesh(triangulate_mesh(subdivide_mesh(from, 3)), 2500);
    DetRng rng(seed);
    const Reordered r = reorder(s.topology, s.positions, rng);
    s.topology = r.topology;
    s.positions = r.positions;
    return s;
  };
  const Cage kept = suspect(m.marked, 21);
  const CageVerdict tagged = verdict(m, kept);
  const nlohmann::json& t = tagged.synchronisation;
  ASSERT_TRUE(t.contains("surface_residuals")) << t.dump();
  EXPECT_EQ(t["mode"], "surface");
  EXPECT_EQ(t["level"].get<std::string>().find("untagged"), std::string::npos) << t["level"];
  EXPECT_GT(t["surface_residuals"]["untagged_surface_ratio"].get<double>(), 3.0) << t.dump();
  EXPECT_TRUE(t["surface_residuals"]["untagged"].is_null()) << t.dump();
  std::printf("tagged copy: %s\n", t["surface_residuals"].dump().c_str());
  EXPECT_EQ(tagged.extraction.bits_matched, 32u);
  EXPECT_TRUE(tagged.detected);
  SyncOptions always;
  always.twin_skip_ratio = std::numeric_limits<double>::infinity();
  const SyncResult probed = synchronise(m.original, kept.topology, kept.positions, always);
  EXPECT_EQ(probed.untagged_abandoned_after, 3);
  EXPECT_GT(probed.untagged_residual, 1.25 * probed.tagged_residual);
  EXPECT_EQ(probed.level.find("untagged"), std::string::npos) << probed.level;
  const SyncResult skipped = synchronise(m.original, kept.topology, kept.positions);
  EXPECT_EQ(skipped.untagged_residual, 0.0);
  EXPECT_EQ(skipped.untagged_surface_ratio, probed.untagged_surface_ratio);
  EXPECT_EQ(skipped.residuals, probed.residuals);  // the tagged fit is the same either way

  Cage dropped = m.marked;
  dropped.tags.creases.clear();
  const CageVerdict plain = verdict(m, suspect(dropped, 22));
  const nlohmann::json& u = plain.synchronisation;
  ASSERT_TRUE(u.contains("surface_residuals")) << u.dump();
  EXPECT_NE(u["level"].get<std::string>().find("untagged"), std::string::npos) << u["level"];
  EXPECT_FALSE(u["surface_residuals"].contains("untagged_abandoned_after"))
      << u["surface_residuals"].dump();
  EXPECT_LT(u["surface_residuals"]["untagged_surface_ratio"].get<double>(), 3.0) << u.dump();
  EXPECT_LT(u["surface_residuals"]["untagged"].get<double>(),
            u["surface_residuals"]["tagged"].get<double>());
  std::printf("creases dropped: %s\n", u["surface_residuals"].dump().c_str());
  EXPECT_EQ(plain.extraction.bits_matched, 32u);
  EXPECT_TRUE(plain.detected);
}

// Three levels + 0.4 % noise, relabelled: the vertex match pairs most rows but at the noise's
// residual, so it is not accepted; it goes to the judge beside the surface fit, and the clearer
// mark wins (for OpenMesh's and the Python helmet the match: 32/32, the fit 31/32).
TEST(SyncVerify, NoisedRelabelledRefinementJudgesItsCloseVertexMatchAgainstTheSurfaceFit) {
  const Marked m = mark(torus_cage(12, 8), 9);
  DetRng rng(14);
  Cage s = subdivide_mesh(m.marked, 3);
  s.positions = noise_symmetric(s.positions, 0.004, rng);
  const Reordered r = reorder(s.topology, s.positions, rng);
  s.topology = r.topology;
  s.positions = r.positions;
  const CageVerdict v = verdict(m, s);
  const nlohmann::json& d = v.synchronisation;
  ASSERT_TRUE(d.is_object());
  ASSERT_TRUE(d.contains("match_judgements")) << d.dump();
  const nlohmann::json& j = d["match_judgements"];
  ASSERT_TRUE(j.contains("surface"));
  ASSERT_GE(j.size(), 2u) << j.dump();
  std::string top;
  double best = -1;
  for (const auto& [name, value] : j.items())
    if (value.get<double>() > best) best = value.get<double>(), top = name;
  EXPECT_EQ(d["mode"], top == "surface" ? "surface" : "vertex match (judged)") << j.dump();
  // Measured: the matches 0.91 ("3") and 0.93 ("limit 3"), the surface fit 0.78.
  EXPECT_EQ(d["mode"], "vertex match (judged)");
  if (top != "surface") {
    EXPECT_EQ(d["level"], top);
  }
  EXPECT_GT(best, 0.8) << j.dump();  // a clear mark: wrong cages judge ~0.5
  std::printf("match judgements %s, mode %s\n", j.dump().c_str(),
              d["mode"].get<std::string>().c_str());
  EXPECT_EQ(v.extraction.bits_matched, 32u);
  EXPECT_TRUE(v.detected);
}

// A suspect asset whose first mesh is a tessellated copy of the marked cage and whose second is
// the marked cage itself (a multi-mesh asset: each recorded cage has its own mesh, the others
// are other objects). Every mesh is tried without synchronisation first, so the cage is found
// by identity in mesh 1 and mesh 0 is never synchronised (the Cesium Milk Truck: 14 s to 0.6 s).
// With no exact mesh, the second pass synchronises the meshes the first found nothing in (the
// unrelated one, then the tessellated copy, which is detected).
TEST(SyncVerify, MultiMeshSuspectTriesEveryMeshWithoutSynchronisationFirst) {
  const Marked m = mark(torus_cage(12, 8), 9);
  CageRecord rec;
  rec.original = m.original;
  rec.plan = m.prepared.plan;
  rec.message = m.message;
  const Cage dense = triangulate_mesh(subdivide_mesh(m.marked, 2));
  const Cage other = torus_cage(10, 6);  // an unrelated object of the same asset
  auto better = [](const CageVerdict& v, const CageVerdict& b) {
    return v.extraction.false_alarm_probability < b.extraction.false_alarm_probability;
  };
  auto enough = [](const CageVerdict& v) { return v.detected; };
  const CageVerdict both = verify_cage_among(rec, m.prepared.analysis, {&dense, &m.marked}, kKey,
                                             Align::Affine, kDefaultThreshold, better, enough);
  EXPECT_EQ(both.correspondence, "identity");
  EXPECT_EQ(both.suspect_mesh, 1u);
  EXPECT_EQ(both.extraction.bits_matched, 32u);
  const CageVerdict tessellated =
      verify_cage_among(rec, m.prepared.analysis, {&other, &dense}, kKey, Align::Affine,
                        kDefaultThreshold, better, enough);
  EXPECT_EQ(tessellated.correspondence, "synchronisation");
  EXPECT_EQ(tessellated.suspect_mesh, 1u);
  EXPECT_EQ(tessellated.extraction.bits_matched, 32u);
  EXPECT_TRUE(tessellated.detected);
  // The first pass's verdict for the tessellated copy: no vertex correspondence, nothing decoded.
  const CageVerdict none =
      verify_cage(rec, m.prepared.analysis, dense.topology, dense.positions, kKey, Align::Affine,
                  kDefaultThreshold, /*allow_synchronisation=*/false);
  EXPECT_EQ(none.correspondence, "none");
  EXPECT_FALSE(none.detected);
}

TEST(SyncVerify, RealCagesAfterTwoSubdivisionsAndTriangulation) {
  const std::string dir = std::string(CAGEMARK_TEST_DATA) + "/opensubdiv";
  ASSERT_TRUE(std::filesystem::exists(dir)) << "test data missing: " << dir;
  for (const char* name : {"catmark_helmet", "catmark_rook"}) {
    const Cage c = read_cage(dir + "/" + name + ".obj").cage;
    const Marked m = mark(c, 6);
    const Cage s = triangulate_mesh(subdivide_mesh(m.marked, 2));
    const SyncResult r = synchronise(m.original, s.topology, s.positions);
    EXPECT_EQ(r.level, "2") << name;
    EXPECT_LT(rel_rms_pose_free(r.cage, m.marked.positions, m.original.positions), 1e-8) << name;
    const Extraction e = verify_suspect(m, s);
    EXPECT_EQ(e.bits_matched, 32u) << name;
  }
}

// Two equal bumpy tori, B the half turn about z of A (moved off the axis): the cage as a whole
// is symmetric under that turn, which swaps the components, while neither torus is. A copy
// turned by it fits the reference exactly at the identity pose — with its vertices permuted —
// and only the mark tells the two apart (the shape of OpenSubdiv's loop_icos_semisharp, four equal
// icosahedra in a square, after a crease-free subdivider: 11 of its 20 bits before).
Cage twin_tori_cage() {
  const Cage a = torus_cage(12, 8);
  const auto n = static_cast<std::uint32_t>(a.topology.num_vertices);
  const Eigen::Matrix3d half = Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  Cage c = a;
  c.name = "twin tori";
  c.topology.num_vertices = 2 * n;
  for (std::uint32_t v : a.topology.face_vertices) c.topology.face_vertices.push_back(v + n);
  c.topology.face_sizes.insert(c.topology.face_sizes.end(), a.topology.face_sizes.begin(),
                               a.topology.face_sizes.end());
  c.positions.resize(2 * n, 3);
  for (std::uint32_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p = a.positions.row(i).transpose() + Eigen::Vector3d(2, 0, 0);
    c.positions.row(i) = p.transpose();
    c.positions.row(i + n) = (half * p).transpose();
  }
  return c;
}

TEST(SyncVerify, CageOfEqualComponentsTurnedOntoItselfIsJudgedByItsMark) {
  const Marked m = mark(twin_tori_cage(), 8);
  const Eigen::Matrix3d half = Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  auto turned = [&](Cage s) {
    DetRng rng(13);
    const Reordered r = reorder(s.topology, s.positions, rng);
    s.topology = r.topology;
    s.positions = r.positions * half.transpose();  // rows p -> (half p)^T
    return s;
  };
  // The cage itself relabelled and turned (vertex matching), and twice subdivided, triangulated,
  // relabelled and turned (synchronisation: the vertex match of the level-2 refinement).
  for (const Cage& s : {turned(m.marked), turned(triangulate_mesh(subdivide_mesh(m.marked, 2)))}) {
    const CageVerdict v = verdict(m, s);
    SCOPED_TRACE(v.correspondence);
    EXPECT_EQ(v.symmetries_judged, 2u);
    // The judge's choice is blind to the message: no factor for it (a relabelled cage's
    // nearest-vertex order is one more candidate, as for any cage).
    EXPECT_EQ(v.candidates_tried, v.correspondence == "registration" ? 2u : 1u);
    EXPECT_EQ(v.extraction.bits_matched, 32u);
    EXPECT_TRUE(v.detected);
    EXPECT_LT(v.extraction.false_alarm_probability, 1e-9);
  }
  // The unmarked original, turned the same way: an unmarked copy of the reference, rejected
  // before the registration (SyncTuning::unmarked_ratio), not detected; the whole search (no
  // recorded mark given) finds no mark either.
  const Cage plain = turned(triangulate_mesh(subdivide_mesh(m.original, 2)));
  const CageVerdict u = verdict(m, plain);
  EXPECT_EQ(u.correspondence, "none");
  EXPECT_NE(u.reason.find("unmarked:"), std::string::npos) << u.reason;
  EXPECT_FALSE(u.detected);
  const Extraction full = verify_suspect(m, plain);
  EXPECT_LT(full.bits_matched, 28u);
}

// A cage whose smooth surface has a symmetry its control points do not share: this torus is
// mapped onto itself by the half-turn about y (u -> pi - u, v -> -v), but with an odd number of
// rings the turned cage sits half a ring step off its own vertices. The turned pose fits the
// suspect's surface about as well as the right one in ICP's eyes (bench_sync's 100k suspect
// took it: 18/32 bits), and the surface fit then slides the cage by half a step. Only the fit
// tells the poses apart (its residual is ~3x larger in the turned one): synchronise() must try
// every near-equal ICP pose, whatever the suspect's own pose.
Cage symmetric_torus_cage(int nu, int nv) {
  Cage c = torus_cage(nu, nv);
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const double u = 2 * kPi * i / nu, v = 2 * kPi * j / nv;
      const double r = 0.35 * (1 + 0.25 * std::cos(3 * u) * std::sin(2 * v));
      c.positions.row(i * nv + j) << (1 + r * std::cos(v)) * std::cos(u),
          (1 + r * std::cos(v)) * std::sin(u), r * std::sin(v) + 0.15 * std::cos(u);
    }
  return c;
}

TEST(SyncVerify, SimplifiedSuspectOfACageWithAHiddenSurfaceSymmetry) {
  const Marked m = mark(symmetric_torus_cage(15, 10), 8);
  const Cage dense = triangulate_mesh(subdivide_mesh(m.marked, 3));
  DetRng rng(21);
  for (int pose = 0; pose < 3; ++pose) {
    Cage s = simplify_mesh(dense, 2500);
    const Reordered r = reorder(s.topology, s.positions, rng);
    s.topology = r.topology;
    s.positions = pose == 0 ? r.positions : random_similarity(rng, 1.0).apply(r.positions);
    if (!cagemark_test::run_case(static_cast<std::size_t>(pose)))
      continue;  // sanitizer build: pose 0
    const Extraction e = verify_suspect(m, s);
    EXPECT_EQ(e.bits_matched, 32u) << "pose " << pose;
    EXPECT_LT(e.false_alarm_probability, 1e-9) << "pose " << pose;
  }
}

// Paper 4.4 (b) as another tool's copy would come: simplified to 1.3x the cage's vertex count
// (94 vertices), relabelled and moved, in 8 random poses: the helmet (72 vertices; its mirror
// turn is a second candidate map). The vertex subset (step 5b) pairs each copy's 94 vertices
// with level 2: 32 bits in every pose (the pose rounds of step 5 alone: 31 32 32 32 32 32 32 30;
// without them 28 31 31 30 32 32 31 32). (At 3x, where no rounds run: 31 24
// 30 30 31 30 31 30 with this test's key and message — even unmoved, relabelled copies lose
// 1-3 bits — while the key and message of scripts/sync_pose_sweep.sh give 32/32 in all 8
// poses: the 3x margin depends on the mark.)
TEST(SyncVerify, SimplifiedThenMovedHelmetInEightPoses) {
  const std::string dir = std::string(CAGEMARK_TEST_DATA) + "/opensubdiv";
  ASSERT_TRUE(std::filesystem::exists(dir)) << "test data missing: " << dir;
  const Marked m = mark(read_cage(dir + "/catmark_helmet.obj").cage, 6);
  std::size_t full = 0, least = 32, ran = 0;
  std::string bits;
  for (std::uint64_t seed = 41; seed < 49; ++seed) {
    if (!cagemark_test::run_case(seed - 41)) continue;  // the sanitizer build: seeds 41 and 45
    const CageVerdict v = verdict(m, simplified_moved(m, 1.3, seed));
    EXPECT_EQ(v.correspondence, "synchronisation") << "seed " << seed;
    EXPECT_EQ(v.synchronisation.value("mode", ""), "vertex subset") << "seed " << seed;
    EXPECT_EQ(v.synchronisation.value("level", ""), "2") << "seed " << seed;
    full += v.extraction.bits_matched == 32u;
    least = std::min(least, v.extraction.bits_matched);
    bits += " " + std::to_string(v.extraction.bits_matched) + " (" +
            v.synchronisation.value("mode", "?") + ")";
    ++ran;
  }
  std::printf("helmet 1.3x moved, bits per pose:%s\n", bits.c_str());
  EXPECT_EQ(least, 32u) << "bits per pose" << bits;
  EXPECT_EQ(full, ran) << "bits per pose" << bits;
}

// The vertex subset (step 5b) of coarse simplified copies: OpenSubdiv's level 2, simplified by
// OpenMesh's decimater (which keeps the survivors' positions) to 1.3x the cage. The Loop cage
// (48 vertices, 20 bits, four equal icosahedra in a square): unmoved, all 62 vertices pair with
// level-2 vertices exactly from the surface fit (13/20 by the fit alone); moved (paper-4.4
// seed 5), every pose's surface fit ends ~2 % of the side off (the facets' chords) and the
// judge takes pose 4 (0.64) — only pose 0's trial fit pairs every vertex (judged 0.999), which
// step 5b tries because the judge is unsure of the chosen fit (10/20 without step 5b).
TEST(SyncVerify, CoarseSimplifiedLoopCageDecodesThroughItsVertexSubset) {
  const std::string dir = std::string(CAGEMARK_TEST_DATA) + "/opensubdiv";
  ASSERT_TRUE(std::filesystem::exists(dir)) << "test data missing: " << dir;
  const Marked m = mark(read_cage(dir + "/loop_icos_semisharp.obj").cage, 9, 20);
  const Cage s = simplify_mesh(triangulate_mesh(subdivide_mesh(m.marked, 2)), 62);
  ASSERT_EQ(s.positions.rows(), 62);
  for (int moved = 0; moved < 2; ++moved) {
    if (!cagemark_test::run_case(static_cast<std::size_t>(moved)))
      continue;  // the sanitizer build: unmoved
    Cage x = s;
    if (moved) {
      DetRng rng(5);
      const Reordered r = reorder(x.topology, x.positions, rng);
      x.topology = r.topology;
      x.positions = random_similarity(rng, 1.0).apply(r.positions);
    }
    const CageVerdict v = verdict(m, x);
    EXPECT_EQ(v.synchronisation.value("mode", ""), "vertex subset")
        << "moved " << moved << ": " << v.synchronisation.dump();
    EXPECT_EQ(v.synchronisation.value("level", ""), "2") << "moved " << moved;
    EXPECT_DOUBLE_EQ(v.synchronisation.value("matched_fraction", 0.0), 1.0) << "moved " << moved;
    EXPECT_EQ(v.extraction.bits_matched, 20u) << "moved " << moved;
    EXPECT_TRUE(v.detected) << "moved " << moved;
    std::printf(
        "loop cage 1.3x, moved %d: %zu/20 bits, %s, level %s%s\n", moved, v.extraction.bits_matched,
        v.synchronisation.value("mode", "?").c_str(), v.synchronisation.value("level", "?").c_str(),
        v.synchronisation.contains("subset_from_pose")
            ? (", from pose " + v.synchronisation["subset_from_pose"]["pose"].dump()).c_str()
            : "");
  }
}

// The rook (768 vertices): its 8 crenels make 8 turns of its surface that fit a simplified
// copy equally well, while its cage has no automorphism that verify's alternatives could undo a
// turn with. The turn sweep of step 2 finds the 8 turns and the mark's blind judge picks one in
// step 5 (without them, scripts/sync_pose_sweep.sh with another key gives every bit in only 3 of
// 8 poses at 1.3x).
TEST(SyncVerify, SimplifiedThenMovedRookInEightPoses) {
  const std::string dir = std::string(CAGEMARK_TEST_DATA) + "/opensubdiv";
  ASSERT_TRUE(std::filesystem::exists(dir)) << "test data missing: " << dir;
  const Marked m = mark(read_cage(dir + "/catmark_rook.obj").cage, 6);
  std::string bits;
  for (std::uint64_t seed = 41; seed < 49; ++seed) {
    if (!cagemark_test::run_case(seed - 41)) continue;  // the sanitizer build: seeds 41 and 45
    const CageVerdict v = verdict(m, simplified_moved(m, 1.3, seed));
    EXPECT_EQ(v.extraction.bits_matched, 32u) << "seed " << seed;
    EXPECT_TRUE(v.detected) << "seed " << seed;
    // Judged poses plus those left untried once one was judged sure (poses_untried).
    const std::size_t kept =
        v.synchronisation["pose_judgements"].size() + v.synchronisation.value("poses_untried", 0u);
    EXPECT_GE(kept, 8u) << "seed " << seed << ": the sweep should keep the 8 turns";
    bits += " " + std::to_string(v.extraction.bits_matched) + " (" +
            v.synchronisation.value("mode", "?") + ")";
  }
  std::printf("rook 1.3x moved, bits per pose:%s\n", bits.c_str());
}

// The same for the bishop (917 vertices, a near surface of revolution with one asymmetric
// feature, its mitre's slit): every bit in every pose, 3x and 1.3x, 8 poses each (about 80 s in
// Release). Without the judged fit stage 1.3x gives 27 in one pose (the right turn; its pose
// trial decodes every bit, the later solves fit the mark away); without the turn sweep and
// judge, 3x has every bit in 5 of 8 poses, 1.3x in 4. The sanitizer build runs every 4th case.
TEST(SyncVerify, SimplifiedThenMovedBishopInEightPoses) {
  const std::string dir = std::string(CAGEMARK_TEST_DATA) + "/opensubdiv";
  ASSERT_TRUE(std::filesystem::exists(dir)) << "test data missing: " << dir;
  const Marked m = mark(read_cage(dir + "/catmark_bishop.obj").cage, 6);
  std::size_t index = 0;
  for (double factor : {3.0, 1.3}) {
    std::string bits;
    for (std::uint64_t seed = 41; seed < 49; ++seed) {
      if (!cagemark_test::run_case(index++)) continue;  // the sanitizer build: every 4th
      const CageVerdict v = verdict(m, simplified_moved(m, factor, seed));
      EXPECT_EQ(v.extraction.bits_matched, 32u) << factor << "x, seed " << seed;
      EXPECT_TRUE(v.detected) << factor << "x, seed " << seed;
      bits += " " + std::to_string(v.extraction.bits_matched) + " (" +
              v.synchronisation.value("mode", "?") + ")";
    }
    std::printf("bishop %.1fx moved, bits per pose:%s\n", factor, bits.c_str());
  }
}
