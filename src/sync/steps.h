#pragma once
/// \file steps.h
/// INTERNAL to src/sync: the steps of synchronise() (synchronise.h describes them), each a
/// function with its inputs and outputs in structs. synchronise.cpp runs them in order.
#include <array>
#include <chrono>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "core/clock.h"
#include "metrics/closest_point.h"
#include "registration/icp.h"
#include "registration/point_index.h"
#include "sync/cage_solver.h"
#include "sync/curvature.h"
#include "sync/fit.h"
#include "sync/level.h"
#include "sync/surface.h"
#include "sync/synchronise.h"
#include "sync/vertex_match.h"

namespace cagemark::sync_detail {

/// What the steps after step 1 read: the reference and the options, the suspect with its
/// indexes, the reference's level candidates and the suspect's registration samples.
struct SyncContext {
  const Cage& reference;
  const SyncOptions& options;
  double side;  ///< the reference's bounding-box side
  const SurfaceMesh& surf;
  const TriangleIndex& index;                     ///< over surf (footpoints)
  const PointIndex& suspect_vertices;             ///< over surf.vertices
  const std::vector<LevelCandidate>& candidates;  ///< level_candidates(reference)
  const Positions& moving;  ///< the suspect's area samples moved by registration
  const SyncTuning& tuning() const { return options.tuning; }
};

bool tagged_reference(const Cage& c);
/// The same control points with the creases and corners dropped: the smooth surface that tools
/// ignoring the tags (OpenMesh's subdividers, importers that drop OBJ `t` lines) refine.
Cage untagged(const Cage& c);
/// "cage", "1", "2", "3", "limit" (level 2) or "limit L".
std::string make_candidate_name(int level, bool limit);
/// Mean distance from up to `count` rows of a candidate's refined mesh (an even stride) to the
/// suspect surface, each search started from a face of the nearest suspect vertex.
double mean_distance(const SparseRows& rows, const Positions& cage, std::size_t count,
                     const SurfaceMesh& surf, const TriangleIndex& index,
                     const PointIndex& vertices);

// ---- step 1 ---------------------------------------------------------------------------------
/// The suspect's vertices in OpenSubdiv's order, at every level whose vertex count is the
/// suspect's (refined or limit positions), solved in the suspect's own frame. True (and `res`
/// filled as the answer) when a fit was accepted; `res.vertex_attempts` gets every try.
bool fit_vertices_in_order(const Cage& reference, const SurfaceMesh& surf, const SyncOptions& o,
                           SyncResult& res);

// ---- step 2 ---------------------------------------------------------------------------------
/// The registration target: area samples of a reference's level-2 surface (its candidates'
/// "2", else the last) and their spacing.
struct ReferenceSamples {
  std::size_t base = 0;   ///< index of the candidate sampled
  Positions base_points;  ///< that candidate's refined vertices
  Positions fixed;        ///< options.reference_points area samples of its surface
  double spacing = 0;     ///< sqrt(area / samples)
};
ReferenceSamples reference_samples(const SyncContext& ctx, const Cage& ref,
                                   const std::vector<LevelCandidate>& cands);
/// The shape gate: the largest difference between the suspect's and the reference's radial
/// profiles (inner quantiles 1..30 of 0..31: the extremes are a few samples each).
double profile_distance(const std::vector<double>& a, const std::vector<double>& b);
struct Registration {
  std::vector<Similarity> poses;  ///< suspect -> reference, best first
  bool swept = false;             ///< the poses came from the turn sweep (an axis of revolution)
  /// With a far gate: the median distance of the suspect's vertices to the level-2 surface at the
  /// moment search's nearest pose (x the side; 0 when not measured), and whether it exceeds the
  /// gate (the turn sweep was then not run).
  double far = 0;
  bool too_far = false;
};
/// The suspect's area samples registered onto `ref`'s level-2 surface (its candidates `cands`).
/// `quick` (optional): the identity and principal-axes ICP, shared with check_unmarked.
/// `far_gate` > 0: the far-surface gate (SyncTuning::far_gate) after the moment search.
Registration register_suspect(const SyncContext& ctx, const Cage& ref,
                              const std::vector<LevelCandidate>& cands,
                              const ReferenceSamples* samples = nullptr, IcpResult* quick = nullptr,
                              double far_gate = 0);
/// The median distance of `points` (suspect units) to `surface` (reference units) at the nearest
/// of `poses`, in reference units.
double median_surface_distance(const Positions& points, const std::vector<Similarity>& poses,
                               const TriangleIndex& surface);

/// Early rejection of an unmarked copy (SyncOptions::marked): the nearest candidate surface of
/// the unmarked reference at a quick pose (ICP's identity and principal-axes starts; a surface
/// of revolution's turn sweep of that pose and of it with the axis reversed), against the
/// recorded mark's own displacement of that surface.
struct UnmarkedCheck {
  bool rejected = false;
  double distance = 0;  ///< mean L1, candidate's refined vertices to the suspect (x side)
  double mark = 0;      ///< the mark's mean normal displacement of the same rows (x side)
  double ratio = std::numeric_limits<double>::infinity();  ///< distance / mark
  std::string level;                                       ///< the nearest candidate
  std::size_t poses = 0;                                   ///< quick poses measured
  /// The informed test (SyncTuning::mark_test_*), when run (tested): the mark's estimated
  /// strength at the best quick pose, its clustered standard error, the highest upper bound
  /// over the quick poses tested, and the averaged residual over the mark's own average.
  bool tested = false;
  double strength = 0, strength_se = 0, strength_bound = 0, residual = 0;
  std::size_t strength_poses = 0;
};
/// The informed test's reference side, for one candidate: its unmarked refined surface (the
/// reference's frame), normals, the mark's normal offset of every refined vertex, and indexes.
struct MarkTarget {
  MarkTarget(const SyncContext& ctx, const LevelCandidate& c);
  const LevelCandidate& c;
  Positions surface, normals;
  Eigen::VectorXd mark;
  TriangleIndex index;
  PointIndex vertices;
  std::vector<std::uint32_t> first_face;  ///< a triangle of each refined vertex
};
/// The informed test at one pose (suspect -> reference): the suspect vertices' signed heights
/// over the unmarked surface regressed on the mark's offsets at their footpoints.
struct MarkEstimate {
  double strength = 0, se = 0, residual = 0;
  std::size_t blocks = 0;
};
MarkEstimate estimate_mark(const SyncContext& ctx, const MarkTarget& target, const Similarity& pose,
                           std::size_t points);
/// `quick`: the identity and principal-axes ICP onto `target` (computed, or reused).
UnmarkedCheck check_unmarked(const SyncContext& ctx, const ReferenceSamples& target,
                             IcpResult& quick);
/// Mean |normal component| of the displacement `marked` - `reference` (cage positions) on up to
/// `count` rows of a candidate's refined mesh (an even stride, the rows mean_distance measures),
/// normals of the reference's refined mesh.
double mark_surface_displacement(const LevelCandidate& c, const Positions& reference,
                                 const Positions& marked, std::size_t count);

// ---- step 3 ---------------------------------------------------------------------------------
/// A vertex match that came close but was not accepted, for judge_close_matches.
struct CloseMatch {
  std::string name;
  double fraction;
  VertexFit fit;
};
struct MatchOutcome {
  bool final = false;  ///< `res` is the answer (an untagged order fit or an accepted match)
  bool swept = false;  ///< the untagged variant's own registration came from the turn sweep
  std::vector<CloseMatch> close_matches;  ///< with a judge, when nothing was accepted
};
/// Vertex fit by grown nearest-neighbour matches, tagged then untagged, with pose refinement,
/// refits and other starts. `reg` is the tagged registration.
MatchOutcome match_vertices(const SyncContext& ctx, const Registration& reg, SyncResult& res);

// ---- step 4 ---------------------------------------------------------------------------------
/// Level detection from the registered start (`start`, suspect frame): fills res.scores and
/// res.level; returns the winner's index in ctx.candidates. UsageError for an unknown
/// options.force_level.
std::size_t detect_level(const SyncContext& ctx, const Positions& start, double to_rel,
                         SyncResult& res);

// ---- step 5 ---------------------------------------------------------------------------------
/// One fit of the chosen pose on the way to the last (with a judge).
struct FitStage {
  std::string name;  ///< "pose trial", "fit", "pose round k"
  FitResult fit;
};
/// What every fit of step 5 shares: options, priors, the curvature field, the starts of every
/// pose and one solver for the winner's rows. Holds pointers into itself: not movable.
struct SurfaceFitSetup {
  SurfaceFitSetup(const SyncContext& ctx, const Registration& reg, const LevelCandidate& win,
                  const Positions& start);
  SurfaceFitSetup(const SurfaceFitSetup&) = delete;
  SurfaceFitSetup& operator=(const SurfaceFitSetup&) = delete;
  /// The winner's problem anchored at `anchor` (the centre of the prior).
  FitProblem problem_from(const Positions& anchor) const;

  const LevelCandidate& win;
  FitOptions fo;
  Eigen::SparseMatrix<double> smoothing;
  CurvatureField field;
  std::vector<Positions> starts;  ///< the reference cage at each registration pose
  std::vector<std::array<std::uint32_t, 3>> adjacency;
  FitProblem problem;
  std::unique_ptr<CageSolver> solver;
};
/// Step 5's state as it goes: the fit kept so far and the pose it came from.
struct SurfaceFitState {
  FitResult fit;
  std::size_t chosen = 0;        ///< index into the registration poses
  int round_solves = 0;          ///< solves of fits no longer kept (pose rounds, the tagged fit)
  std::vector<FitStage> stages;  ///< with a judge: the chosen pose's earlier fits
  std::vector<std::pair<std::size_t, Positions>>
      other_trials;            ///< coarse suspects: other poses' trial fits
  bool kept_untagged = false;  ///< the untagged twin's fit is kept
};
/// Every pose's trial fit (or the one fit of a single pose), the chosen one continued.
void fit_poses(const SyncContext& ctx, const Registration& reg, bool subset_step,
               SurfaceFitSetup& setup, SurfaceFitState& st, SyncResult& res);
/// Coarse suspects with a close fit: re-anchored at the fitted cage's pose and refitted.
void run_pose_rounds(const SyncContext& ctx, const Registration& reg, SurfaceFitSetup& setup,
                     SurfaceFitState& st, SyncResult& res);
/// A tagged cage's untagged twin fitted from the chosen pose; the lower residual is kept.
void fit_untagged_twin(const SyncContext& ctx, const Registration& reg, SurfaceFitSetup& setup,
                       SurfaceFitState& st, SyncResult& res);
/// Other rule families' twins (families.h; bilinear: Loop's is not fitted, see the .cpp) at
/// their nearest level, each fitted from the chosen pose unless the surface ratio rules it out;
/// the lower residual is kept (res.family_twins).
void fit_family_twins(const SyncContext& ctx, const Registration& reg, SurfaceFitSetup& setup,
                      SurfaceFitState& st, SyncResult& res);
/// With a judge: the chosen pose's earlier fits judged against the last (res.stage_judgements).
void choose_judged_stage(std::vector<FitStage>& stages,
                         const std::function<double(const Positions&)>& judge, double floor,
                         double margin, FitResult& fr, SyncResult& res);

// ---- step 5b and the close matches ----------------------------------------------------------
/// Step 5b for a coarse suspect: its vertices as a subset of a candidate's refined vertices,
/// from the surface fit's `cage` (replaced, and `res` reporting it, when one is accepted).
bool fit_subset_step(const SyncContext& ctx,
                     const std::vector<std::pair<std::size_t, Positions>>& other_trials,
                     double to_rel, Positions& cage, SyncResult& res);
/// The close vertex matches judged against the surface fit's `cage`; the clearer mark is kept.
void judge_close_matches(const std::vector<CloseMatch>& matches,
                         const std::function<double(const Positions&)>& judge, double to_rel,
                         Positions& cage, SyncResult& res);

}  // namespace cagemark::sync_detail
