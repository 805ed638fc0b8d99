#pragma once
/// \file synchronise.h
/// Control-mesh synchronisation (Lavoué et al. 2007, Sec. 3.4): recover the marked cage from a
/// suspect that is a dense tessellation of it — subdivided (by OpenSubdiv or another tool, with
/// vertices on the refined or on the limit surface), triangulated, simplified, remeshed, smoothed,
/// noised, and moved by any rotation, translation and uniform scale.
///
/// Steps (each reported in SyncResult):
/// 1. Vertex fit in OpenSubdiv's order (our extension), when the suspect has exactly as many
///    vertices as a refinement of the cage (levels 0..6, refined or limit positions): one
///    least-squares solve of rows·P onto the suspect's vertices, in the suspect's own frame (no
///    registration needed). Exact for OpenSubdiv-based tools, triangulated or not; noise is
///    averaged over every vertex (with a Gaussian prior of `prior_fraction` × the bbox side).
///    Accepted when the residual is below 2 % of the bbox (a wrong order leaves far more).
/// Gate: before registration, the radial profile of the suspect's area samples against the
///    reference surface's (SyncTuning::shape_gate); another shape is rejected
///    (SyncResult::rejected, no cage).
/// 2. Registration: `registration_points` area samples of the suspect are aligned onto area
///    samples of the reference's level-2 surface with align_icp (identity and principal-axes
///    starts first; the full moment search with sign flips when those do not fit). For a
///    reference with an axis of revolution (two equal principal moments) the poses are then
///    turned about that axis by a sweep of the surface distance (sync/pose_search.h,
///    axial_poses): every turn that fits within 10 % of the best is kept.
/// 3. Vertex fit by nearest neighbours grown over the edges (sync/vertex_match.h), when the
///    vertex count is within `vertex_count_tolerance` of a level's (relabelled or re-exported
///    refinements). Accepted only when the matched vertices coincide (RMS < 2 % of their spacing).
///    Steps 1 and 3 also recover the tangential part of the mark, which no surface distance sees.
///    After the cage's own rules and its untagged twin, other tools' rule families
///    (sync/families.h: bilinear, Loop of the triangulated cage) are tried, strictly.
/// 4. Otherwise level detection (sync/level.h): the mean L1 distance of every smooth candidate
///    ("1", "2", "3", "limit") to the suspect after registration; the smallest wins ("1" only
///    when clearly better).
/// 5. Surface fit (sync/fit.h, Eq. 12–14, plus the reverse term and a smoothness prior) of the
///    winner, from the registered reference cage, curvature by the normal cycle
///    (sync/curvature.h) over a ball of radius max(2 × the suspect's mean edge,
///    `curvature_radius` × the candidate's mean edge). Several registration poses: each gets
///    two trial solves; the lowest residual goes on, or, for swept poses and with
///    `SyncOptions::judge`, the judge's choice among the trials within 25 % of it.
/// 5b. Vertex subset (sync/vertex_subset.h): a suspect with fewer than 2 x
///    the cage's vertices may be a refinement simplified by edge collapses that kept the survivors
///    where they were (OpenMesh's decimater, meshoptimizer): its vertices are then a subset of
///    a candidate's refined vertices. Non-rigid ICP from the surface fit's cage pairs them (the
///    surface fit leaves the refined vertices slid along the few large facets by up to 0.75 of
///    their spacing) and solves the cage point to point; every candidate up to tuning.dense_rows
///    rows, tagged and untagged, is tried, and an accepted fit (>= 90 % of the suspect's vertices
///    paired with a median residual below 2 % of the spacing, or exact pairs beyond 1.5 x the
///    control points) replaces the surface fit (mode "vertex subset"; residuals stay the fit's).
///    None accepted and the judge unsure of the chosen pose's fit (< 0.85): the other poses'
///    trial fits are tried too, the highest judged kept if 0.05 above the fit.
/// 6. The fitted cage is mapped into the reference's frame by the similarity that best maps it
///    onto the reference cage (Procrustes, now that every control point corresponds; it
///    replaces ICP's pose, which the mark itself biases).
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "mesh/cage.h"
#include "registration/transform.h"
#include "sync/fit.h"
#include "sync/level.h"
#include "sync/tuning.h"

namespace cagemark {

struct SyncOptions {
  int max_level = 3;        ///< highest exact level tried (1..3)
  std::string force_level;  ///< "", or a candidate name ("1", "2", "3", "limit") to skip detection
  bool try_limit = true;    ///< also try the limit surface
  std::size_t registration_points = 3000;  ///< suspect area samples moved by ICP
  std::size_t reference_points = 10000;    ///< area samples of the level-2 surface (ICP target)
  double curvature_radius = 1.0;    ///< ball radius, × the candidate mesh's mean edge length
  std::size_t level_points = 5000;  ///< refined vertices per candidate measured for the level score
  bool vertex_refinement = true;    ///< steps 1 and 3
  std::size_t order_rows = 200000;  ///< step 1 solves on at most this many rows (a prefix)
  double vertex_count_tolerance = 0.1;  ///< |#suspect − #level| / #level allowed for matching
  double match_fraction = 0.9;          ///< mutual nearest-neighbour share needed for matching
  /// Expected mark displacement, as a fraction of the reference's bounding-box side: the prior of
  /// the surface fit (FitOptions::prior_amplitude). 0.01 ≈ the RMS cage displacement of a mark
  /// of strength α = 0.005 with LFF.
  double prior_fraction = 0.01;
  FitOptions fit;
  /// A tagged cage's untagged twin (step 5) is not fitted when its surface of the tagged fit's
  /// cage lies more than this times as far from the suspect (mean L1) as the tagged surface of
  /// that cage (SyncResult::untagged_surface_ratio); infinity: always fitted. Measured where the
  /// twin went on to win: 0.64-1.49 (test_sync_independent's OpenMesh, Python and other-scheme
  /// refinements, 14 fits; the rook CC3 without its creases, relabelled and moved, 0.82); where
  /// the tagged fit won: 1.5-2.9 on copies simplified to 1.3x and 3x (the twin is then still
  /// probed), 7.3-24 on dense ones (the moved rook, decimated rook and bishop at ~100k
  /// triangles). A skip saves the twin's solver and 3-solve probe: ~0.5 s of the moved rook.
  double twin_skip_ratio = 3.0;
  /// Step 5b: after the surface fit of a suspect with fewer than 2 x the cage's vertices, try its
  /// vertices as a subset of a refinement's (fit_vertex_subset; simplifiers that keep vertex
  /// positions). false: the surface fit stands (tests of the fit's own stages; ablations).
  bool vertex_subset = true;
  /// Decides between registration poses whose trial fits leave residuals within 25 % of the
  /// best (a surface with a near-symmetry its cage lacks: the rook's 8 crenels are turns of
  /// the surface, not of the cage's vertices, and every turn fits as well). Called with each
  /// such trial fit (the cage in the reference's vertex order, in the suspect's frame); the
  /// highest value wins. Verify passes the mark's blind decoding confidence
  /// (decoding_confidence). Empty: the lowest residual decides.
  std::function<double(const Positions&)> judge;
  /// Also try other tools' rule families (sync/families.h: bilinear and Loop of the cage
  /// triangulated in the vertex match, bilinear as a twin of the surface fit). false: the cage's
  /// own rules and its untagged twin only.
  bool families = true;
  /// The cage the record's mark gives (the reference's rows and frame; empty: no early
  /// rejection). With it, a suspect that the unmarked reference surface already follows far
  /// more closely than this mark moves it is rejected before the full registration
  /// (SyncTuning::unmarked_ratio; SyncResult::unmarked_*).
  Positions marked;
  /// The steps' tuning constants (sync/tuning.h; their measurements in docs/sync.md).
  SyncTuning tuning;
};

struct SyncResult {
  std::string level;  ///< winning candidate: "cage", "1", "2", "3" or "limit"
  std::string mode;   ///< "vertex order" (step 1), "vertex match" (step 3), "surface" (step 5),
                      ///< "vertex match (judged)" (a close step-3 match the judge preferred to step
                      ///< 5) or "vertex subset" (step 5b)
  Positions cage;     ///< fitted cage, #V(reference) by 3, in the reference's frame and units
                      ///< (empty when `rejected`)
  /// The shape gate's measure (largest difference of the radial profiles, in RMS radii; 0 when
  /// step 1 answered first) and, when non-empty, why the suspect was rejected before any fit
  /// (mode "rejected": the suspect is not this reference's surface; no cage).
  double shape_distance = 0;
  /// The far-surface gate's measure (SyncTuning::far_gate: the median distance of the suspect's
  /// vertices to the reference's level-2 surface at the moment search's nearest pose, x the side;
  /// 0 when not measured: step 1 answered, or the identity start settled at once).
  double far_distance = 0;
  std::string rejected;
  /// With SyncOptions::marked: the early check for an unmarked copy — the nearest unmarked
  /// candidate surface's mean distance to the suspect at a quick pose and the mark's own mean
  /// normal displacement of it (both x the reference's side; 0: not checked), their ratio and
  /// the candidate.
  double unmarked_distance = 0, unmarked_mark = 0, unmarked_ratio = 0;
  std::string unmarked_level;
  /// ... and the informed test when it ran (unmarked_tested; SyncTuning::mark_test_*): the
  /// mark's estimated strength (0 unmarked, 1 marked) at the best quick pose with its standard
  /// error, the highest upper bound over the quick poses tested, and the averaged residual over
  /// the mark's own average.
  bool unmarked_tested = false;
  double unmarked_strength = 0, unmarked_strength_se = 0, unmarked_strength_bound = 0,
         unmarked_residual = 0;
  std::size_t unmarked_strength_poses = 0;
  Similarity registration;  ///< suspect → reference frame (final Procrustes pose, step 6)
  /// Surface fit: RMS distance of the samples to the suspect, relative to the reference's
  /// bounding-box side, at the start (entry 0) and after every solve.
  std::vector<double> residuals;
  std::vector<double> vertex_residuals;  ///< RMS matched-vertex distance per vertex round (same
                                         ///< units; step 5b: its final RMS only)
  int iterations = 0;                    ///< surface solves + vertex solves
  double matched_fraction = 0;  ///< vertex fit's mutual nearest-neighbour share (0 if not used;
                                ///< step 5b: the share of the suspect's vertices paired)
  /// Matched share of every vertex fit tried; step 5b's as "<candidate> (subset)" (of the
  /// suspect's vertices, where the pairing ended or was given up).
  std::map<std::string, double> vertex_attempts;
  std::vector<LevelScore> scores;  ///< every candidate, in level_candidates order
  /// Surface fit from more than one registration pose (near-symmetric shapes): each pose's
  /// residual after its trial solves (relative to the bbox side), in pose order; the lowest won
  /// (with a judge and swept poses: after one solve each; see pose_finalists).
  std::vector<double> pose_trials;
  /// With SyncOptions::judge and poses from the turn sweep: the judge's value of each pose's
  /// trial fit after its first solve (pose order); the highest three became finalists.
  std::vector<double> pose_judgements;
  /// Judged trials: the poses not tried because one was judged sure (>= 0.85) and every pose
  /// left was another turn (> 15 degrees from it); pose_trials and pose_judgements list the
  /// tried ones, in order.
  std::size_t poses_untried = 0;
  /// ... and the finalists after their second solve: pose index, residual (relative to the
  /// bbox side), judgement (NaN where the residual exceeded 1.25 x the finalists' lowest). The
  /// highest judgement chose the pose.
  struct PoseFinalist {
    std::size_t pose = 0;
    double residual = 0;
    double judgement = 0;
  };
  std::vector<PoseFinalist> pose_finalists;
  /// With SyncOptions::judge, when vertex matches came close (at least 80 % of the rows) but were
  /// not accepted: the judge's value of the surface fit ("surface") and of each such match (by
  /// its vertex_attempts name). The highest is kept (mode "vertex match (judged)" if a match).
  std::map<std::string, double> match_judgements;
  /// Surface fit of a coarse suspect (fewer than 2 × the cage's vertices): the fits re-anchored
  /// at the fitted cage's own pose after the first (0: none). `residuals` are the kept fit's;
  /// `iterations` counts the solves of every fit of the chosen pose (rounds, untagged twin).
  int pose_rounds = 0;
  /// With SyncOptions::judge and more than one fit of the chosen pose (a pose trial continued,
  /// pose rounds; not when the untagged twin won): the judge's value of each, in order ("pose
  /// trial", "fit", "pose round k"; the last is the one the residuals chose). `fit_stage` names
  /// the kept one when it is not the last: the highest of the earlier fits judged at least 0.7
  /// and more than 0.05 above the last (the later solves can fit a coarse suspect's mark away).
  std::vector<std::pair<std::string, double>> stage_judgements;
  std::string fit_stage;
  /// Surface fit of a tagged cage: the final residual against the tagged winner and against its
  /// untagged twin (relative to the bbox side; 0 when not fitted); the lower one won.
  double tagged_residual = 0, untagged_residual = 0;
  /// Surface fit of a tagged cage: the mean L1 distance to the suspect of the untagged twin's
  /// surface of the tagged fit's cage, over the tagged surface's (0: not tested). Above
  /// SyncOptions::twin_skip_ratio the twin is not fitted (the suspect kept the creases), and
  /// untagged_residual stays 0.
  double untagged_surface_ratio = 0;
  /// > 0: the untagged twin's fit was given up after this many solves, trailing the tagged fit
  /// (untagged_residual is then its residual there).
  int untagged_abandoned_after = 0;
  /// Surface fit: the other rule families' twins tried (families.h) — the family and its level, its
  /// surface ratio (as untagged_surface_ratio; above SyncOptions::twin_skip_ratio it was not
  /// fitted), its final residual (0: not fitted), the solves after which it was given up (0: not),
  /// and whether it won (res.level then names it, e.g. "2 loop").
  struct FamilyTwin {
    std::string family;
    std::string level;  ///< the family's candidate fitted: "2", "3" or "limit"
    double surface_ratio = 0, residual = 0;
    int abandoned_after = 0;
    /// With a judge: its value of the twin's fit and of the fit it competed with (0: not judged).
    /// A twin of lower residual wins only when the judge does not prefer the other fit: on a
    /// simplified copy, whose flat facets a bilinear surface follows as closely as the
    /// suspect's own rule, the residual alone cannot tell the families apart.
    std::pair<double, double> judgements{0, 0};
    bool won = false;
  };
  std::vector<FamilyTwin> family_twins;
  /// Step 5b from another pose's trial fit (none accepted from the chosen pose's fit, which the
  /// judge was unsure of): that pose's index (-1: none), and the judge's value of the surface
  /// fit and of the subset fit kept.
  int subset_pose = -1;
  std::pair<double, double> subset_judgements{0, 0};
  std::map<std::string, double>
      timings_ms;  ///< registration, levels, fit, vertices, subset (5b), total
  /// {level, mode, iterations, residuals[], vertex_residuals[], matched_fraction, pose_trials[]
  /// and pose_judgements[] when tried, poses_untried (when > 0), pose_finalists[{pose,
  /// residual, judgement (null where not judged)}] when judged, pose_rounds (when run),
  /// stage_judgements[{stage, judgement}] and
  /// fit_stage (the kept one's name) when judged, surface_residuals{tagged, untagged (null when
  /// not fitted), untagged_surface_ratio, untagged_abandoned_after} for a tagged cage's surface
  /// fit, family_twins[{family, level, surface_ratio, residual (null when not fitted),
  /// abandoned_after, won}] when tried, vertex_attempts{...}, subset_from_pose{pose,
  /// surface_judgement, subset_judgement} (step 5b from another pose), scores{name: mean_l1},
  /// registration{scale, rotation_deg, translation[]}, timings_ms{...}}
  nlohmann::json to_json() const;
};

/// Synchronises `reference` (the original cage, with its tags) to a suspect mesh (polygons of
/// any size, #V by 3 positions). Deterministic. Throws InputError for an empty or invalid
/// suspect, and what refine() throws for a malformed reference.
SyncResult synchronise(const Cage& reference, const Topology& suspect_topology,
                       const Positions& suspect_positions, const SyncOptions& options = {});

}  // namespace cagemark
