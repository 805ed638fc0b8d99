#pragma once
/// \file tuning.h
/// The tuning constants of synchronise(), one struct (SyncOptions::tuning). Each has a one-line
/// why; the measurements behind the values are in docs/sync.md ("Tuning constants").
#include <Eigen/Core>
#include <cstddef>
#include <limits>

namespace cagemark {

struct SyncTuning {
  // ---- step 1: vertex fit in OpenSubdiv's order -------------------------------------------
  /// Order fit accepted below this RMS x the suspect's bbox side: a wrong order leaves errors of
  /// the object's size, noise only its own.
  double order_rms = 0.02;
  /// Refined and limit screens both kept only when the worse is within this factor of the better
  /// (further apart, the worse is not the suspect's).
  double order_screen_ratio = 1.2;
  /// Above this level refined and limit positions agree too closely to be worth two fits.
  int order_both_max_level = 3;

  // ---- step 2: registration ----------------------------------------------------------------
  /// A pose near the identity is taken at once below max(this x side, 1.5 x the target
  /// samples' spacing): an aligned suspect lies within about the spacing (plus the mark).
  double accept_side = 0.01;
  double accept_spacing = 1.5;

  /// Shape gate: a suspect whose radial profile (area samples' distances to their centroid
  /// over their RMS, 32 quantiles) differs from the reference level-2 surface's by more than
  /// this at some inner quantile is another shape, rejected before registration. True copies
  /// measured up to 0.159 (the bishop's three levels + 0.4 % noise, moved: noise inflates the
  /// area of the dense parts, 0.131-0.159 over 8 poses; Loop, bilinear, smoothed, 1.3x and
  /// remeshed copies up to 0.048), other assets from 0.06 (the rook against the helmet) to 0.27
  /// (the bench's other torus 0.22): the gate rejects only clearly other shapes.
  double shape_gate = 0.2;
  /// Far-surface gate (with SyncOptions::marked), after the full moment search and before a
  /// surface of revolution's turn sweep and any fit: when, at every pose the search kept (each
  /// refined by an affine fit onto the surface: stretched copies keep their mark), half of up to
  /// 500 of the suspect's vertices lie farther from the reference's level-2 surface than the
  /// larger of far_gate (a share of the side) and far_gate_marks times the recorded mark's own
  /// mean displacement of that surface, no copy that could still carry the mark is there:
  /// rejected, reason "far". Measured (scripts/sync_far_gate.sh, docs/sync.md "Far-surface
  /// gate"): the 32 marked copies there that decode 0.0013-0.0072 of the side (the farthest
  /// the pawn under noise-sym 0.016), the two rows the gate rejects (noise 0.03, ten smoothing
  /// passes of the Loop cage) do not decode without it either; the bulk bench's unrelated suspects
  /// against the records they were synchronised onto 0.0018-0.040 (68 of 72 above). The
  /// default mark moves the surface by ~0.0027 of the side: the gate is ~4.5 marks.
  double far_gate = 0.012;
  double far_gate_marks = 4.5;
  /// Early rejection (SyncOptions::marked): a suspect whose nearest unmarked candidate surface,
  /// at a quick pose, lies within this share of the recorded mark's own surface displacement
  /// is an unmarked copy; no mark of the recorded strength is on it.
  double unmarked_ratio = 0.1;
  /// The informed test (SyncOptions::marked; sync/unmarked.cpp) for suspects the distance
  /// ratio does not stop but that lie within mark_test_ratio marks of the unmarked surface (a
  /// coarse copy's quick pose 1.2-1.3): the suspect vertices' signed heights over the unmarked
  /// surface regressed on the mark's own offsets at their footpoints (strength t: 0 unmarked, 1
  /// marked; noise and chordal error add to both hypotheses alike). Rejected when t plus
  /// mark_test_z standard errors (clustered over mark_test_cells^3 cells of the side:
  /// neighbouring errors are correlated) is below mark_test_gate — the full search detects
  /// blends from 0.15 of the mark, measured t 0.12 there — at every quick pose within
  /// mark_test_poses of the best score, and the residual left, averaged over
  /// mark_test_neighbours neighbouring vertices (white noise averages out, a mark-sized field at
  /// a wrong turn does not), is below mark_test_residual of the mark's own average. On
  /// mark_test_points suspect vertices, after a screen on mark_test_screen that ends the test at
  /// the first pose where t is clearly above the gate (a marked copy).
  double mark_test_ratio = 3.0;
  double mark_test_gate = 0.05;
  double mark_test_z = 2.0;
  int mark_test_cells = 8;
  double mark_test_poses = 1.25;
  std::size_t mark_test_neighbours = 24;
  double mark_test_residual = 0.35;
  std::size_t mark_test_points = 8000;
  std::size_t mark_test_screen = 1000;
  /// ... the refined vertices per candidate measured, the suspect samples a surface of
  /// revolution's quick turn sweep uses and the sweep's minima refined.
  std::size_t unmarked_points = 2000;
  std::size_t unmarked_sweep_points = 150;
  std::size_t unmarked_turns = 3;

  // ---- step 3: vertex match ----------------------------------------------------------------
  /// A vertex match is accepted when its matched RMS is below this share of the vertex spacing.
  double vertex_rms = 0.02;
  /// A match that paired more than this share "came close": its pose is refined, the limit
  /// twin tried, and it joins the refits (less: nothing like the suspect's vertex set).
  double close_match = 0.45;
  /// A refit or other start that coincides on this share of the rows ends the search (a turned
  /// correspondence of a near-symmetric cage stays below it).
  double sure_match = 0.97;
  /// Suspect vertices (an even stride) used to refine a close match's pose by ICP.
  std::size_t pose_refine_points = 5000;
  /// A refined pose is used only with a scale within these bounds (ICP collapsing otherwise).
  double pose_refine_min_scale = 0.8, pose_refine_max_scale = 1.25;
  /// Near-automorphisms of the cage tried as other starts, and how near (x the bbox side).
  std::size_t symmetry_maps = 8;
  double symmetry_rms = 0.05;
  /// Other starts matched in full after the cheap screen, best screened first.
  std::size_t other_starts = 3;
  /// Other families' attempts (closest by matched RMS over the spacing) given the other starts.
  std::size_t family_other_starts = 2;
  /// Candidates with more refined vertices get no vertex match: at that spacing the reference's
  /// refined vertices sit about a spacing from the marked ones and the match never closes.
  Eigen::Index dense_rows = 20000;
  /// Close matches that paired at least this share are judged against the surface fit, at most
  /// judged_matches of them (noised copies from other tools pair 0.89-0.95, a turned one ~0.77).
  double judged_match_fraction = 0.8;
  std::size_t judged_matches = 3;

  // ---- step 4: level detection -------------------------------------------------------------
  /// Level 1 wins only below this factor of the best other candidate's score (real suspects are
  /// mostly two or more levels deep, and the mark moves every candidate about as much).
  double level1_ratio = 0.7;

  // ---- step 5: surface fit -----------------------------------------------------------------
  /// Solves per registration pose before the lowest residual goes on.
  int trial_solves = 2;
  /// Suspects with at least this many times the cage's vertices fit their pose trials on a
  /// subset (>= trial_rows forward rows, trial_reverse_points reverse points): dense fits are
  /// precise, and full-size trials were most of a dense moved suspect's fit.
  double dense_trial_suspect = 8.0;
  Eigen::Index trial_rows = 2000;
  std::size_t trial_reverse_points = 5000;
  /// Up to this many suspect vertices per forward row, every curvature tensor is computed up
  /// front (cheaper in the faces' order when nearly every vertex gets a footpoint).
  double eager_curvature = 4.5;
  /// Judged poses: those within this factor of the finalists' lowest residual.
  double judged_residual = 1.25;
  /// Judged trials: the poses judged highest after one solve that get the second (the ranking
  /// after one solve already is the one after two).
  std::size_t finalists = 3;
  /// ... only those judged within this of the highest (the others never won in the pose sweep).
  double finalist_gap = 0.15;
  /// A pose judged this sure after one solve ends the trials when every pose left is another
  /// turn (more than near_turn radians from it): a wrong turn was never judged this high.
  double sure_judgement = 0.85;
  double near_turn = 15.0 * 3.14159265358979323846 / 180.0;
  /// The untagged twin is given up after twin_probe_solves solves when its residual then exceeds
  /// twin_abandon_ratio x the tagged fit's: it could only win by falling below the tagged fit.
  int twin_probe_solves = 3;
  double twin_abandon_ratio = 1.25;
  /// An earlier fit of the chosen pose replaces the last when judged more than stage_margin
  /// above it and at least stage_floor (below which the judge sees what noise gives): the later
  /// solves can fit a coarse suspect's mark away.
  double stage_margin = 0.05;
  double stage_floor = 0.7;
  /// Suspects with fewer than this many times the cage's vertices get pose_rounds re-anchored
  /// fits: on a coarse suspect ICP's pose is biased by the facets' chords.
  double coarse_suspect = 2.0;
  int pose_rounds = 3;
  /// ... only when the first fit's residual is below this share of the side (a fit farther off
  /// than the mark's own size is a worse anchor than the registration).
  double round_residual = 0.004;

  // ---- step 5b: vertex subset --------------------------------------------------------------
  /// Suspects with fewer than this many times the cage's vertices are tried as a vertex subset
  /// of a refinement (where the surface fit is weakest; denser ones fit precisely).
  double subset_suspect = 2.0;
  /// The other poses' trial fits are tried when a candidate paired at least this share of the
  /// suspect's vertices from the chosen fit without closing.
  double subset_close = 0.8;
};

}  // namespace cagemark
