#include "sync/synchronise.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/error.h"
#include "mesh/mesh.h"
#include "registration/correspondence.h"
#include "registration/icp.h"
#include "registration/initial_pose.h"
#include "registration/transform.h"
#include "sync/pose_search.h"
#include "sync/sampling.h"
#include "sync/surface.h"
#include "sync/vertex_match.h"
#include "sync/vertex_subset.h"

namespace cagemark {

namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

constexpr std::uint64_t kSuspectSeed = 0x73796e632d737573ULL;    // "sync-sus"
constexpr std::size_t kSymmetryMaps = 8;  // near-automorphisms tried by the vertex match
constexpr std::uint64_t kReferenceSeed = 0x73796e632d726566ULL;  // "sync-ref"
// Every registration pose (sync/pose_search.h) gets this many solves of the surface fit; the
// lowest residual goes on.
constexpr int kTrialSolves = 2;
// Suspects with at least kDenseTrialSuspect x the cage's vertices get their pose trials on a
// subset of the fit's samples: at least kTrialRows forward rows (a prefix: the copies of a
// coarser level's vertices) and kTrialReversePoints reverse points. The rook moved, 100k
// triangles: 9 trials of 12k rows and 20k reverse points, 0.4 s each on one core, were most of
// its fit. Coarse suspects (the hard cases for the judge: 1.3x and 3x) keep every sample.
constexpr double kDenseTrialSuspect = 8.0;
constexpr Eigen::Index kTrialRows = 2000;
constexpr std::size_t kTrialReversePoints = 5000;
// Suspects with at most kEagerCurvature vertices per forward row of the fit get every vertex's
// curvature tensor before the fits (CurvatureField::prepare_all); denser ones fill it on demand.
// The fits' footpoints reached 53.5k of the moved bishop's 59.9k vertices (4.0 per row: eager,
// its fit ~5 % faster) and 32k of the bench torus's 50k (5.0 per row: lazy; eager no faster).
constexpr double kEagerCurvature = 4.5;
// Poses whose trial residual is within this factor of the lowest are judged (SyncOptions::judge).
constexpr double kJudgedResidual = 1.25;
// Judged trials (a judge and poses from the turn sweep) run in two stages: every pose gets one
// solve and is judged; the kFinalists it judged highest get the second solve and are judged
// again, as every pose's 2-solve trial was before. After one solve the judge already ranks the
// poses as after two (the moved rook at 100k, 10 poses: the right turn 0.90 against at most
// 0.60, after two 0.93 against 0.58; the bishop's best three the same three), and the second
// solves of the others were ~1 s of the rook's 3 s fit on one core.
constexpr std::size_t kFinalists = 3;
// ... and of those only the ones judged within kFinalistGap of the highest: in the pose sweep
// (scripts/sync_pose_sweep.sh, 72 moved copies of the rook and the bishop) the pose chosen after
// the second solve was always within 0.003 of the highest first judgement, while the finalists
// judged 0.25-0.35 below it (a wrong turn of the rook: 0.55-0.60 against 0.86-0.90) never won;
// their second solves were two of the moved rook's 13 trial solves.
constexpr double kFinalistGap = 0.15;
// Judged trials stop early: once a pose is judged at least kSureJudgement after its first solve
// and every pose still to be tried is more than kNearTurn from it (another turn: the rook's
// crenels are 45 degrees apart), those are not tried. In the pose sweep the highest first
// judgement was 0.83-0.90 where the mark was recovered and a wrong turn's at most 0.62; where
// two tried poses were both judged above 0.85 they were near each other (the bishop's refined
// turn and ICP's pose of the same turn), which is why near poses are still tried.
constexpr double kSureJudgement = 0.85;
constexpr double kNearTurn = 15.0 * 3.14159265358979323846 / 180.0;
// The untagged twin's fit (step 5) is given up after kTwinProbeSolves solves when its residual
// then exceeds kTwinAbandonRatio x the tagged fit's after as many: it could only win by falling
// below the tagged fit's final residual, which is lower still. Measured ratios after 3 solves
// (21 Dec): where the tagged fit won in the end 1.32 (the rook decimated from 4 levels, and
// simplified to 1.3x and moved), 1.41-1.68 (other moved rook and bishop copies), 4.0 (the bishop
// CC3); where the twin won 0.52 (OpenMesh's helmet decimated to 3x) and 0.92 (OpenMesh's rook,
// 3 levels + noise). The twin's remaining solves were 3-7 full-row solves of a moved real cage.
constexpr int kTwinProbeSolves = 3;
constexpr double kTwinAbandonRatio = 1.25;
// With a judge, an earlier fit of the chosen pose is kept instead of the last when the judge
// values it more than this above the last (SyncResult::fit_stage). The moved bishop simplified
// to 1.3x (scripts/sync_pose_sweep.sh, seeds 4 and 6): its pose trial decoded every bit at 0.80
// and 0.81, the fit continued from it 0.72 and 0.67, the last pose round 0.66 and 0.65 with 28
// and 30 bits (on 1192 vertices for 917 control points, the later solves fit the mark away).
// At 0.02 the helmet at 1.3x (SyncVerify.SimplifiedThenMovedHelmetInEightPoses), whose stages
// are judged 0.58-0.72 and within 0.045 of each other, lost bits in 2 of 8 poses.
constexpr double kStageMargin = 0.05;
// ... and only when it is judged at least this: below it the judge sees what noise gives (the
// unmarked rook simplified to 3x and moved: 0.49-0.56) and a choice between such fits is a toss.
constexpr double kStageFloor = 0.7;
// Step-3 vertex matches that paired at least this share of the rows without being accepted are
// judged against the surface fit, the closest kJudgedMatches of them (noised copies from other
// tools paired 0.89-0.95; a turned correspondence ~0.77).
constexpr double kJudgedMatchFraction = 0.8;
constexpr std::size_t kJudgedMatches = 3;
// Suspects with fewer vertices than kCoarseSuspect x the cage's get kPoseRounds pose rounds
// after the surface fit (step 5). The helmet (72 vertices) simplified to 1.3x (94) and moved:
// 3 of 8 random poses gave every bit without them, 8 of 8 with 2 or 3 rounds
// (scripts/sync_pose_sweep.sh). At 3x they are not needed (8 of 8 without) and cost a bit: with
// rounds up to 4x, OpenMesh's helmet CC 2 decimated to 3x (216 vertices) fell from 32 to 31/32.
// Dense suspects register precisely and skip them (their fits are the costly ones).
constexpr double kCoarseSuspect = 2.0;
constexpr int kPoseRounds = 3;
// Suspects with fewer than this many times the cage's vertices are tried as a vertex subset of
// a refinement (step 5b, fit_vertex_subset): the coarse ones of the pose rounds. At 3x the
// surface fit decodes every copy measured (paper 4.4, pose sweep, OpenMesh's helmet), and the
// pairing costs more there (the rook at 3x: 0.65-1.9 s of a 2.5-3.8 s verify with a 4x bound).
constexpr double kSubsetSuspect = kCoarseSuspect;
// Step 5b tries the other poses' trial fits only when a candidate paired at least this share of
// the suspect's vertices from the chosen pose's fit without closing.
constexpr double kSubsetClose = 0.8;
// ... and only when the first fit's residual is below this share of the bounding-box side (the
// mark's strength α is 0.5 % of it): helmet, rook and bishop fits end at 0.02-0.2 %.
constexpr double kRoundResidual = 0.004;
// A vertex match is accepted when its matched RMS is below this share of the vertex spacing.
constexpr double kVertexRms = 0.02;
// Candidates with more refined vertices than this (level 3 of cages over ~300 control points)
// get no vertex match: at that spacing the unmarked reference's refined vertices sit about a
// spacing from the marked ones, and matching from them never closed — in the whole test suite
// (8 attempts), nor for the rook at level 3 relabelled and moved, marked (90 % of the rows
// matched after 4 rounds) or even unmarked (96 %, RMS 0.22 of the spacing where 0.02 is
// needed), nor with the refits (they accepted a wrong limit-surface match of the unmarked
// rook). The surface fit recovers these (32/32), and the matches cost 1-1.3 s each, up to 6 per
// suspect plus the untagged twin's registration: the moved rook at 100k triangles spent 6-8 s
// of 18-21 there on one core (SyncVerify.DenseRelabelledRefinementGoesStraightToTheSurfaceFit).
constexpr Eigen::Index kDenseRows = 20000;

double mean_edge(const Positions& p, const std::vector<std::array<std::uint32_t, 3>>& tris) {
  double s = 0;
  for (const auto& t : tris)
    for (int k = 0; k < 3; ++k)
      s += (p.row(t[static_cast<std::size_t>(k)]) - p.row(t[static_cast<std::size_t>((k + 1) % 3)])).norm();
  return tris.empty() ? 0.0 : s / static_cast<double>(3 * tris.size());
}

// Mean distance from up to `count` rows of a candidate's refined mesh (an even stride) to the
// suspect surface, each search started from a face of the nearest suspect vertex.
double mean_distance(const SparseRows& rows, const Positions& cage, std::size_t count, const SurfaceMesh& surf,
                     const TriangleIndex& index, const PointIndex& vertices) {
  const Eigen::Index n = rows.rows(), k = std::min<Eigen::Index>(n, static_cast<Eigen::Index>(count));
  std::vector<double> d(static_cast<std::size_t>(k));
  tbb::parallel_for(tbb::blocked_range<Eigen::Index>(0, k, 256), [&](const tbb::blocked_range<Eigen::Index>& r) {
    for (Eigen::Index i = r.begin(); i != r.end(); ++i) {
      const Eigen::Vector3d x = (rows.row((i * n) / k) * cage).transpose();  // the measured rows only
      const std::uint32_t v = vertices.nearest(x).index;
      const bool has_face = surf.vertex_face_offsets[v] < surf.vertex_face_offsets[v + 1];
      d[static_cast<std::size_t>(i)] = has_face ? index.closest(x, surf.vertex_faces[surf.vertex_face_offsets[v]]).distance
                                                : index.closest(x).distance;
    }
  });
  double s = 0;
  for (double x : d) s += x;  // serial sum in index order: independent of the thread count
  return d.empty() ? 0.0 : s / static_cast<double>(d.size());
}

// The residual of a fit's returned cage.
double best_residual(const FitResult& t) { return t.residuals[static_cast<std::size_t>(t.best)]; }

// One fit of the chosen pose on the way to the last (step 5, with a judge).
struct FitStage {
  std::string name;  // "pose trial", "fit", "pose round k"
  FitResult fit;
};

// `fit` continued by `more` (a fit started from fit.cage): one residual history, the best
// iterate of both.
void append_fit(FitResult& fit, const FitResult& more) {
  fit.residuals.resize(static_cast<std::size_t>(fit.best) + 1);
  fit.residuals.insert(fit.residuals.end(), more.residuals.begin() + 1, more.residuals.end());
  fit.iterations += more.iterations;
  fit.best += more.best;
  fit.cage = more.cage;
}

}  // namespace

nlohmann::json SyncResult::to_json() const {
  nlohmann::json j;
  j["level"] = level;
  j["mode"] = mode;
  j["iterations"] = iterations;
  j["residuals"] = residuals;
  j["vertex_residuals"] = vertex_residuals;
  j["matched_fraction"] = matched_fraction;
  if (!pose_trials.empty()) j["pose_trials"] = pose_trials;
  if (!pose_judgements.empty()) {
    nlohmann::json pj = nlohmann::json::array();
    for (double v : pose_judgements) pj.push_back(std::isfinite(v) ? nlohmann::json(v) : nlohmann::json());
    j["pose_judgements"] = pj;
  }
  if (!pose_finalists.empty()) {
    nlohmann::json pf = nlohmann::json::array();
    for (const PoseFinalist& f : pose_finalists)
      pf.push_back({{"pose", f.pose},
                    {"residual", f.residual},
                    {"judgement", std::isfinite(f.judgement) ? nlohmann::json(f.judgement) : nlohmann::json()}});
    j["pose_finalists"] = pf;
  }
  if (pose_rounds > 0) j["pose_rounds"] = pose_rounds;
  if (poses_untried > 0) j["poses_untried"] = poses_untried;
  if (!stage_judgements.empty()) {
    nlohmann::json sj = nlohmann::json::array();
    for (const auto& [name, v] : stage_judgements)
      sj.push_back({{"stage", name}, {"judgement", std::isfinite(v) ? nlohmann::json(v) : nlohmann::json()}});
    j["stage_judgements"] = sj;
    j["fit_stage"] = fit_stage.empty() ? stage_judgements.back().first : fit_stage;
  }
  if (tagged_residual > 0) {
    j["surface_residuals"] = {{"tagged", tagged_residual},
                              {"untagged", untagged_residual > 0 ? nlohmann::json(untagged_residual) : nlohmann::json()},
                              {"untagged_surface_ratio", untagged_surface_ratio}};
    if (untagged_abandoned_after > 0) j["surface_residuals"]["untagged_abandoned_after"] = untagged_abandoned_after;
  }
  if (!vertex_attempts.empty()) j["vertex_attempts"] = vertex_attempts;
  if (subset_pose >= 0)
    j["subset_from_pose"] = {{"pose", subset_pose},
                             {"surface_judgement", subset_judgements.first},
                             {"subset_judgement", subset_judgements.second}};
  if (!match_judgements.empty()) j["match_judgements"] = match_judgements;
  nlohmann::json s = nlohmann::json::object();
  for (const auto& c : scores)
    if (std::isfinite(c.mean_l1)) s[c.name] = c.mean_l1;  // "cage" is judged by its vertices only
  j["level_scores"] = s;
  const double deg = rotation_angle(registration.R) * 180.0 / 3.14159265358979323846;
  j["registration"] = {{"scale", registration.s},
                       {"rotation_deg", deg},
                       {"translation", {registration.t.x(), registration.t.y(), registration.t.z()}}};
  j["timings_ms"] = timings_ms;
  return j;
}

namespace {

bool tagged_reference(const Cage& c) { return !c.tags.creases.empty() || !c.tags.corners.empty(); }

/// The same control points with the creases and corners dropped: the smooth surface that tools
/// ignoring the tags (OpenMesh's subdividers, importers that drop OBJ `t` lines) refine.
Cage untagged(const Cage& c) {
  Cage plain = c;
  plain.tags.creases.clear();
  plain.tags.corners.clear();
  return plain;
}

// Starts turned about the reference's principal axes, for the vertex match when no registration
// pose closes it. A cage of revolution (the rook, the bishop: 24 segments) has an ICP minimum at
// every segment step, and a turned start matches most vertices turned too (the grown matches
// then close a turned correspondence on most rows). The turns are those of the moment search
// (canonical_rotations, identity left out): axial moments, 47 turns 7.5° apart about the distinct
// axis and 48 with the axis reversed; distinct moments, the three half-turns; isotropic, none
// (the rotation group is too large to screen this way).
std::vector<Positions> turned_starts(const Positions& reference, const Similarity& pose) {
  const Moments m = moments_of(reference);
  const Degeneracy d = degeneracy_of(m.moments);
  if (d.kind == Degeneracy::Isotropic) return {};
  const Similarity back = pose.inverse();
  std::vector<Positions> out;
  for (const Eigen::Matrix3d& g : canonical_rotations(d, /*sign_flips=*/true)) {
    if (g.isIdentity()) continue;
    const Eigen::Matrix3d r = m.axes * g * m.axes.transpose();
    Positions x = reference;
    for (Eigen::Index i = 0; i < x.rows(); ++i)
      x.row(i) = (m.centroid + r * (reference.row(i).transpose() - m.centroid)).transpose();
    out.push_back(back.apply(x));
  }
  return out;
}

std::string make_candidate_name(int level, bool limit) {
  if (level == 0) return "cage";
  return limit ? (level == 2 ? std::string("limit") : "limit " + std::to_string(level)) : std::to_string(level);
}

// Step 1: the suspect's vertices in OpenSubdiv's order, at every level whose vertex count is the
// suspect's (refined or limit positions). No registration needed: rows·P = suspect is solved in
// the suspect's own frame (the rows sum to 1, so any pose is just another cage).
bool fit_vertices_in_order(const Cage& reference, const SurfaceMesh& surf, const SyncOptions& o, SyncResult& res) {
  const std::size_t nsv = surf.num_vertices();
  const std::vector<std::size_t> counts = refined_vertex_counts(reference, kMaxRefinementLevel);
  const double side_s = bounding_box(surf.vertices).largest_side();
  const double order_rms = 0.02 * side_s;  // a wrong order leaves errors of the object's size
  VertexFit best;
  double best_rms = std::numeric_limits<double>::infinity();
  for (int level = 0; level <= kMaxRefinementLevel; ++level) {
    if (counts[static_cast<std::size_t>(level)] != nsv) continue;
    // Screen the refined and the limit positions of the reference first (positions only, far
    // cheaper than S): after Procrustes, the right variant leaves little more than the mark.
    std::vector<std::pair<double, bool>> screened;
    for (bool limit : {false, true}) {
      if (limit && (level == 0 || reference.tags.scheme == Scheme::Bilinear)) continue;
      const Positions X = level == 0 ? reference.positions
                                     : refine_positions(reference, {reference.positions}, level, limit).positions.front();
      if (X.rows() != static_cast<Eigen::Index>(nsv)) continue;
      const double rms = std::sqrt((fit_similarity(X, surf.vertices).apply(X) - surf.vertices).rowwise().squaredNorm().mean());
      res.vertex_attempts[make_candidate_name(level, limit) + " (order screen)"] = rms / side_s;
      if (rms <= order_rms) screened.emplace_back(rms, limit);
    }
    std::sort(screened.begin(), screened.end());
    // Both within 20 %: deep levels, where refined and limit positions nearly agree — fit both
    // only while they still differ enough to matter (levels up to 3).
    if (screened.size() == 2 && screened[1].first > 1.2 * screened[0].first) screened.pop_back();
    if (screened.size() == 2 && level > 3) {
      screened.clear();
      screened.emplace_back(0.0, false);
    }
    for (const auto& [screen_rms, limit] : screened) {
      const LevelCandidate c = make_candidate(reference, level, limit);
      // Rows k < V_j (j <= level) are the level's copies of the level-j vertices (OpenSubdiv
      // numbers vertex children first): a prefix of at most `order_rows` rows is as exact and
      // averages noise over hundreds of samples per control point anyway.
      Eigen::Index rows = c.mesh_rows.rows();
      for (int j = level; j >= 0 && rows > static_cast<Eigen::Index>(o.order_rows); --j)
        rows = static_cast<Eigen::Index>(counts[static_cast<std::size_t>(j)]);
      const SparseRows S = c.mesh_rows.topRows(rows);
      const Positions target = surf.vertices.topRows(rows);
      // Procrustes with the order as correspondence gives the start and the prior's centre.
      const Similarity pose = fit_similarity(S * reference.positions, target);
      const Positions start = pose.apply(reference.positions);
      VertexFit f = fit_in_order(S, start, target, order_rms, o.prior_fraction * bounding_box(start).largest_side());
      res.vertex_attempts[c.name + " (order)"] = f.rms.back() / side_s;
      if (f.accepted && f.rms.back() < best_rms) {
        best_rms = f.rms.back();
        best = std::move(f);
        res.level = c.name;
      }
    }
  }
  if (!best.accepted) return false;
  res.mode = "vertex order";
  res.matched_fraction = 1;
  res.iterations = best.rounds;
  res.registration = fit_similarity(best.cage, reference.positions);
  const double to_rel = res.registration.s / bounding_box(reference.positions).largest_side();
  for (double r : best.rms) res.vertex_residuals.push_back(r * to_rel);
  res.residuals = res.vertex_residuals;
  res.cage = res.registration.apply(best.cage);
  return true;
}

// A step-3 vertex match that came close but was not accepted (a noised copy: the residual is the
// noise's, far above an exact refinement's), kept for judge_close_matches.
struct CloseMatch {
  std::string name;
  double fraction;
  VertexFit fit;
};

// After the surface fit (step 5): a close vertex match (most rows paired, but at the noise's
// residual: 0.4 % noise on an independent tool's three levels) pins every control point by
// point pairs, where the surface fit only sees normal distances: for the OpenMesh helmet and the
// Python one the match decoded every bit and the fit 31/32. The judge (blind to the expected
// message, so no false-alarm factor) keeps the clearer mark — `cage` (the fit's, suspect units)
// is replaced and `res` reports the match — and wrong matches (a turned correspondence) judge
// like noise. `to_rel`: suspect units to a share of the reference's side.
void judge_close_matches(const std::vector<CloseMatch>& matches, const std::function<double(const Positions&)>& judge,
                         double to_rel, Positions& cage, SyncResult& res) {
  const double surface_value = judge(cage);
  res.match_judgements["surface"] = surface_value;
  double top = surface_value;
  const CloseMatch* picked = nullptr;
  for (const CloseMatch& m : matches) {
    const double v = judge(m.fit.cage);
    res.match_judgements[m.name] = v;
    if (v > top) {
      top = v;
      picked = &m;
    }
  }
  if (!picked) return;
  cage = picked->fit.cage;
  res.mode = "vertex match (judged)";
  res.level = picked->name;
  res.matched_fraction = picked->fraction;
  res.iterations += picked->fit.rounds;
  res.vertex_residuals.clear();
  for (double r : picked->fit.rms) res.vertex_residuals.push_back(r * to_rel);
}

// Step 5's judged pose trials, after every tried pose's one-solve trial, judged in
// res.pose_judgements: the kFinalists judged highest (and within kFinalistGap of the
// highest) get their second solve (`second_solve(p)`
// continues trials[p] by one solve), unless the first already stalled (a 2-solve trial would
// have stopped there too); among the finalists whose residual is within kJudgedResidual of
// their lowest the highest judgement wins (res.pose_finalists). Returns the chosen pose.
std::size_t choose_judged_pose(std::vector<FitResult>& trials, const std::function<void(std::size_t)>& second_solve,
                               double min_improvement, const std::function<double(const Positions&)>& judge,
                               const std::vector<Similarity>& poses, double side, SyncResult& res) {
  std::vector<std::size_t> order(trials.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  auto judgement = [&](std::size_t p) {  // a NaN judgement ranks last
    const double v = res.pose_judgements[p];
    return std::isnan(v) ? -std::numeric_limits<double>::infinity() : v;
  };
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return judgement(a) > judgement(b); });
  order.resize(std::min(order.size(), kFinalists));
  const double highest = judgement(order.front());
  while (order.size() > 1 && judgement(order.back()) < highest - kFinalistGap) order.pop_back();
  for (std::size_t p : order) {
    const FitResult& t = trials[p];
    if (t.iterations == 1 && t.best == 1 && t.residuals[1] < (1 - min_improvement) * t.residuals[0]) second_solve(p);
  }
  double least = std::numeric_limits<double>::infinity();
  for (std::size_t p : order) least = std::min(least, best_residual(trials[p]));
  double top = -std::numeric_limits<double>::infinity();
  std::size_t chosen = order.front();
  for (std::size_t p : order) {
    double v = std::numeric_limits<double>::quiet_NaN();
    if (best_residual(trials[p]) <= kJudgedResidual * least) {
      v = judge(trials[p].cage);
      if (v > top) {
        top = v;
        chosen = p;
      }
    }
    res.pose_finalists.push_back({p, best_residual(trials[p]) * poses[p].s / side, v});
  }
  return chosen;
}

// Step 5's judged fit stage: `stages` are the chosen pose's fits in order, the last the one the
// residuals chose (all of one surface). Each is judged (res.stage_judgements); the last is kept
// in `fr` unless the judge is clearly surer of an earlier one, which the later solves moved the
// mark out of: among the earlier stages judged at least kStageFloor and more than kStageMargin
// above the last, the highest replaces `fr` (res.fit_stage). Blind, like the pose choice: no
// false-alarm correction.
void choose_judged_stage(std::vector<FitStage>& stages, const std::function<double(const Positions&)>& judge,
                         FitResult& fr, SyncResult& res) {
  std::vector<double> judged;
  for (const FitStage& stage : stages) {
    judged.push_back(judge(stage.fit.cage));
    res.stage_judgements.push_back({stage.name, judged.back()});
  }
  const std::size_t last = stages.size() - 1;
  std::size_t pick = last;
  for (std::size_t i = 0; i < last; ++i)
    if (judged[i] >= kStageFloor && judged[i] > judged[last] + kStageMargin && (pick == last || judged[i] > judged[pick]))
      pick = i;
  if (pick == last) return;
  fr = std::move(stages[pick].fit);
  res.fit_stage = stages[pick].name;
}

}  // namespace

SyncResult synchronise(const Cage& reference, const Topology& st, const Positions& sp, const SyncOptions& o) {
  const auto t_start = Clock::now();
  SyncResult res;
  const double side = bounding_box(reference.positions).largest_side();
  if (!(side > 0)) throw InputError("the reference cage has zero extent; it cannot be synchronised");

  auto t0 = Clock::now();
  const SurfaceMesh surf = make_surface(st, sp);
  res.timings_ms["prepare"] = ms_since(t0);

  // ---- 1. vertex fit in OpenSubdiv's order (before any registration: it needs none) --------
  t0 = Clock::now();
  if (o.vertex_refinement && o.force_level.empty() && fit_vertices_in_order(reference, surf, o, res)) {
    res.timings_ms["vertices"] = ms_since(t0);
    res.timings_ms["total"] = ms_since(t_start);
    return res;
  }
  res.timings_ms["vertices"] = ms_since(t0);

  t0 = Clock::now();
  // Every footpoint search starts from a face of the nearest suspect vertex, so the AABB tree
  // needs no kd-tree acceleration of its own.
  const TriangleIndex index(surf.vertices, surf.triangles, /*accelerate=*/false);
  const PointIndex suspect_vertices(surf.vertices);
  std::vector<LevelCandidate> cands = level_candidates(reference, o.max_level, o.try_limit);
  res.timings_ms["prepare"] += ms_since(t0);

  // ---- 2. registration against the level-2 surface ----------------------------------------
  t0 = Clock::now();
  const Positions moving = area_samples(surf.vertices, surf.triangles, o.registration_points, kSuspectSeed);
  bool swept = false;  // the reference is a surface of revolution: poses from the turn sweep
  auto register_on = [&](const Cage& ref, const std::vector<LevelCandidate>& cs) {
    std::size_t base = cs.size() - 1;
    for (std::size_t c = 0; c < cs.size(); ++c)
      if (cs[c].name == "2") base = c;
    const Positions base_points = cs[base].mesh_rows * ref.positions;
    const Positions fixed = area_samples(base_points, cs[base].triangles, o.reference_points, kReferenceSeed);
    // An aligned suspect lies within ~the spacing of the target samples (plus the mark).
    const double spacing = std::sqrt(total_area(base_points, cs[base].triangles) /
                                     static_cast<double>(o.reference_points));
    bool settled = false;
    const std::vector<Similarity> icp =
        initial_registration(moving, fixed, std::max(0.01 * side, 1.5 * spacing), &settled);
    // A moved suspect of a surface of revolution: ICP stops wherever it started about the axis;
    // the turn sweep finds the turns (axial_poses). Other shapes keep the ICP poses, and so do
    // suspects that settled from the identity start (unmoved: their turn is ICP's; the Loop
    // icosahedron simplified to 1.3x, whose moments happen to be axial, lost 5 of its 14 bits
    // to the sweep).
    if (settled || degeneracy_of(moments_of(fixed).moments).kind != Degeneracy::Axial) return icp;
    swept = true;
    const TriangleIndex surface(base_points, cs[base].triangles);
    return axial_poses(moving, icp, fixed, surface, side);
  };
  const std::vector<Similarity> poses = register_on(reference, cands);
  res.registration = poses.front();
  res.timings_ms["registration"] = ms_since(t0);

  const Similarity back = res.registration.inverse();
  const double to_rel = res.registration.s / side;  // suspect units -> fraction of the bbox side
  const Positions start = back.apply(reference.positions);

  // ---- 3. vertex fit by grown nearest-neighbour matches (relabelled refinements) ---------
  // Tools that ignore the cage's creases and corners (OpenMesh's subdividers, importers that
  // drop the OBJ `t` tags) refine the same cage by the smooth rules: when the tagged reference
  // matches nothing, steps 1 and 3 are tried again with the tags removed (same control points,
  // so the fitted cage is the reference's all the same).
  t0 = Clock::now();
  // Vertex matches that came close but were not accepted, for the judge after step 5.
  std::vector<CloseMatch> close_matches;
  if (o.vertex_refinement && o.force_level.empty()) {
    const double nsv = static_cast<double>(surf.num_vertices());
    VertexFit best;
    const Cage plain = untagged(reference);
    const bool tagged = tagged_reference(reference);
    // The cage's near-symmetries (non-identity automorphisms of its connectivity that map its
    // vertices within 5 % of the bbox side onto each other), computed once when first needed.
    std::vector<std::vector<std::uint32_t>> symmetry_maps;
    bool symmetries_listed = false;
    auto symmetries = [&]() -> const std::vector<std::vector<std::uint32_t>>& {
      if (symmetries_listed) return symmetry_maps;
      symmetries_listed = true;
      const Positions& x = reference.positions;
      for (auto& map : match_vertex_candidates(reference.topology, x, reference.topology, x, kSymmetryMaps)) {
        Positions y(x.rows(), 3);
        for (std::size_t i = 0; i < map.size(); ++i)
          y.row(static_cast<Eigen::Index>(i)) = x.row(static_cast<Eigen::Index>(map[i]));
        const double rms = std::sqrt((fit_similarity(y, x).apply(y) - x).rowwise().squaredNorm().mean());
        if (!is_identity_map(map) && rms < 0.05 * side) symmetry_maps.push_back(std::move(map));
      }
      return symmetry_maps;
    };
    // Matches that came close but were not accepted, for the refits and other starts below.
    struct Attempt {
      double fraction;
      VertexFit fit;
      SparseRows rows;
      std::vector<std::array<std::uint32_t, 3>> triangles;
      std::string name;
      std::vector<Similarity> poses;
      Positions start;
    };
    std::vector<Attempt> attempts;
    for (int variant = 0; variant < (tagged ? 2 : 1) && !best.accepted; ++variant) {
      const Cage& ref = variant == 0 ? reference : plain;
      const std::string suffix = variant == 0 ? "" : " untagged";
      if (variant == 1) {
        SyncResult order_res;
        if (fit_vertices_in_order(plain, surf, o, order_res)) {
          for (const auto& [k, v] : res.vertex_attempts) order_res.vertex_attempts.emplace(k, v);
          order_res.level += suffix;
          order_res.timings_ms = res.timings_ms;
          res = std::move(order_res);
          res.timings_ms["vertices"] += ms_since(t0);
          res.timings_ms["total"] = ms_since(t_start);
          return res;
        }
        for (const auto& [k, v] : order_res.vertex_attempts) res.vertex_attempts[k + suffix] = v;
      }
      // Candidates matched: a vertex count within tolerance of the suspect's, and not dense
      // (kDenseRows). The untagged variant has the tagged one's counts: without such a level
      // there is nothing to match, nor its candidates and registration to build.
      auto in_range = [&](const LevelCandidate& c) {
        const double nr = static_cast<double>(c.mesh_rows.rows());
        return (variant == 0 || c.name != "cage") && c.mesh_rows.rows() <= kDenseRows &&
               std::abs(nsv - nr) <= o.vertex_count_tolerance * nr;
      };
      if (variant == 1 && std::none_of(cands.begin(), cands.end(), in_range)) break;
      const std::vector<LevelCandidate> variant_cands =
          variant == 0 ? std::vector<LevelCandidate>{} : level_candidates(plain, o.max_level, o.try_limit);
      const std::vector<LevelCandidate>& vc = variant == 0 ? cands : variant_cands;
      // The untagged surface differs from the tagged one along every crease: register again
      // (a full search: refining the tagged poses locally kept a turned basin of the OpenMesh
      // rook at one level and of the Loop icosahedron, 17/32 and 9/20 bits) — only once a
      // candidate's vertex count is in range (3.6 s for the moved rook on one core).
      std::vector<Similarity> variant_poses;
      Positions start_v;
      auto pose_variant = [&] {
        if (!variant_poses.empty()) return;
        variant_poses = variant == 0 ? poses : register_on(plain, vc);
        start_v = variant_poses.front().inverse().apply(reference.positions);
      };
      auto matched = [&](const SparseRows& rows, const LevelCandidate& c, const std::string& name) {
        pose_variant();
        VertexFit f = fit_to_vertices(rows, c.triangles, start_v, surf.vertices, surf.triangles, suspect_vertices, 8,
                                      o.match_fraction, kVertexRms, /*refit=*/false);
        res.vertex_attempts[name + " (match)"] = f.fraction;
        const double fraction = f.fraction;
        // A pose from ICP against a sampled surface can be off by a good part of the vertex
        // spacing (an open, creased or marked surface): when matching almost worked, the pose
        // is refined by ICP of the suspect's vertices onto the candidate's refined vertices
        // (two samplings of one surface, about equally many) and the match is tried again.
        if (!f.accepted && fraction > 0.45) {
          IcpOptions pose;
          pose.try_sign_flips = false;
          pose.tolerance = 1e-8;
          // An even stride of at most 5000 suspect vertices: as good a pose, at a fraction of the
          // nearest-neighbour queries on a dense suspect.
          const IcpResult r = align_icp(even_stride(surf.vertices, 5000), rows * start_v, pose);
          if (r.transform.s > 0.8 && r.transform.s < 1.25) {
            VertexFit g = fit_to_vertices(rows, c.triangles, r.transform.inverse().apply(start_v), surf.vertices,
                                          surf.triangles, suspect_vertices, 8, o.match_fraction, kVertexRms,
                                          /*refit=*/false);
            res.vertex_attempts[name + " (match, refined pose)"] = g.fraction;
            if (g.accepted || g.fraction > f.fraction) f = std::move(g);
          }
        }
        if (f.accepted) {
          best = std::move(f);
          res.level = name;
        } else if (fraction > 0.45) {
          attempts.push_back({f.fraction, std::move(f), rows, c.triangles, name, variant_poses, start_v});
        }
        return fraction;
      };
      for (const LevelCandidate& c : vc) {
        if (best.accepted) break;
        if (!in_range(c)) continue;  // (the untagged cage: it has no tags to ignore)
        const double fraction = matched(c.mesh_rows, c, c.name + suffix);
        // Tools that put refined vertices on the limit surface (the level-2 one is a candidate);
        // not worth trying when the refined vertices matched nothing like a vertex set.
        if (!c.limit && c.level != 2 && c.name != "cage" && !best.accepted && fraction > 0.45)
          matched(refine(ref, c.level, true).S, c, "limit " + c.name + suffix);
        if (c.name == "2" && fraction <= 0.45) break;  // nor its limit-surface twin, next
      }
    }
    // Nothing matched exactly (another implementation's rules on part of the rows, or a turned
    // pose): the close matches get the refits (refit_vertices), closest first, until one
    // coincides on 97 % of the rows; failing that, the closest is matched from other starts.
    std::stable_sort(attempts.begin(), attempts.end(),
                     [](const Attempt& x, const Attempt& y) { return x.fraction > y.fraction; });
    for (Attempt& at : attempts) {
      if (best.accepted && best.fraction >= 0.97) break;
      refit_vertices(at.rows, at.triangles, surf.vertices, surf.triangles, suspect_vertices, o.match_fraction,
                     kVertexRms, at.fit);
      res.vertex_attempts[at.name + " (refit)"] = at.fit.accepted ? at.fit.fraction : 0.0;
      if (at.fit.accepted && (!best.accepted || at.fit.fraction > best.fraction)) {
        best = at.fit;
        res.level = at.name;
      }
    }
    // Other starts, for the closest match: the registration's other near-equal poses, the start
    // permuted by each near-automorphism of the cage (same vertex counts only), and starts turned
    // about the cage's principal axes (turned_starts). A near-symmetric cage registered turned
    // also coincides on most rows in the turned correspondence, so an accepted refit below 97 %
    // may be such a one. Each start is screened by the share of its refined vertices mutually
    // nearest to a suspect vertex (cheap); the three best are matched, and the match whose rows
    // coincide most wins.
    if (!attempts.empty() && (!best.accepted || best.fraction < 0.97)) {
      const Attempt& at = attempts.front();
      std::vector<std::pair<std::string, Positions>> starts;
      for (std::size_t i = 1; i < at.poses.size(); ++i)
        starts.emplace_back("pose " + std::to_string(i + 1), at.poses[i].inverse().apply(reference.positions));
      if (std::abs(nsv - static_cast<double>(at.rows.rows())) < 0.5)
        for (const auto& map : symmetries()) {
          Positions permuted(at.start.rows(), 3);
          for (std::size_t i = 0; i < map.size(); ++i)
            permuted.row(static_cast<Eigen::Index>(i)) = at.start.row(static_cast<Eigen::Index>(map[i]));
          starts.emplace_back("turned", std::move(permuted));
        }
      for (Positions& x : turned_starts(reference.positions, at.poses.front()))
        starts.emplace_back("axis turn", std::move(x));
      std::vector<std::pair<double, std::size_t>> screened(starts.size());
      tbb::parallel_for(std::size_t{0}, starts.size(), [&](std::size_t i) {
        screened[i] = {mutual_nearest(at.rows * starts[i].second, suspect_vertices, 0.5).fraction, i};
      });
      std::stable_sort(screened.begin(), screened.end(),
                       [](const auto& x, const auto& y) { return x.first > y.first; });
      for (std::size_t k = 0; k < std::min<std::size_t>(3, screened.size()); ++k) {
        const auto& [label, x] = starts[screened[k].second];
        VertexFit g = fit_to_vertices(at.rows, at.triangles, x, surf.vertices, surf.triangles, suspect_vertices, 8,
                                      o.match_fraction, kVertexRms);
        if (g.accepted && (!best.accepted || g.fraction > best.fraction + 0.01)) {
          best = std::move(g);
          res.level = at.name;
          res.vertex_attempts[at.name + " (match, " + label + ")"] = best.fraction;
          if (best.fraction >= 0.97) break;
        }
      }
    }
    if (!best.accepted && o.judge)
      for (Attempt& at : attempts) {  // closest first
        if (close_matches.size() >= kJudgedMatches || at.fraction < kJudgedMatchFraction) break;
        close_matches.push_back({at.name, at.fraction, std::move(at.fit)});
      }
    if (best.accepted) {
      res.mode = "vertex match";
      res.matched_fraction = best.fraction;
      res.iterations = best.rounds;
      for (double r : best.rms) res.vertex_residuals.push_back(r * to_rel);
      res.residuals = res.vertex_residuals;
      // The correspondence is now known: Procrustes onto the reference replaces ICP's pose.
      res.registration = fit_similarity(best.cage, reference.positions);
      res.cage = res.registration.apply(best.cage);
      res.timings_ms["vertices"] += ms_since(t0);
      res.timings_ms["total"] = ms_since(t_start);
      return res;
    }
  }
  res.timings_ms["vertices"] += ms_since(t0);

  // ---- 4. level detection (paper Sec. 3.4.2) -----------------------------------------------
  // The mean L1 distance from each registered candidate surface to the suspect. An exact
  // refinement never gets here (steps 1 and 3 took it), so this only has to tell one subdivision from
  // two or more and pick the nearest of "2", "3" and "limit" for a simplified, remeshed, smoothed
  // or noised suspect — close calls between those change the fit little.
  t0 = Clock::now();
  std::size_t winner = cands.size(), level1 = cands.size();
  for (std::size_t c = 0; c < cands.size(); ++c) {
    LevelScore s;
    s.name = cands[c].name;
    s.registration = res.registration;
    if (cands[c].name == "cage") {  // only ever chosen by its vertices (steps 1 and 3)
      s.mean_l1 = std::numeric_limits<double>::infinity();
      res.scores.push_back(s);
      continue;
    }
    s.mean_l1 = mean_distance(cands[c].mesh_rows, start, o.level_points, surf, index, suspect_vertices) * to_rel;
    res.scores.push_back(s);
    if (!o.force_level.empty()) {
      if (cands[c].name == o.force_level) winner = c;
    } else if (cands[c].name == "1") {
      level1 = c;
    } else if (winner == cands.size() || s.mean_l1 < res.scores[winner].mean_l1) {
      winner = c;
    }
  }
  // One subdivision only when it is clearly better: real suspects are mostly two or more levels
  // deep (paper: l0 = 2), and the mark alone moves every candidate by about as much.
  if (o.force_level.empty() && level1 < cands.size() &&
      (winner == cands.size() || res.scores[level1].mean_l1 < 0.7 * res.scores[winner].mean_l1))
    winner = level1;
  if (winner == cands.size())
    throw UsageError("unknown synchronisation level '" + o.force_level + "' (expected 1, 2, 3 or limit)");
  const LevelCandidate& win = cands[winner];
  res.level = win.name;
  res.timings_ms["levels"] = ms_since(t0);

  // ---- 5. surface fit of the winner ----------------------------------------------------------
  t0 = Clock::now();
  FitOptions fo = o.fit;
  if (fo.prior_amplitude <= 0 && o.prior_fraction > 0) fo.prior_amplitude = o.prior_fraction * side / res.registration.s;
  const Eigen::SparseMatrix<double> smoothing = cage_smoothing_operator(reference.topology);
  const double cand_edge = mean_edge(win.mesh_rows * start, win.triangles);
  CurvatureField field(surf, std::max(2.0 * surf.mean_edge_length, o.curvature_radius * cand_edge));
  // Nearly every vertex of a suspect not much denser than the fit's samples gets a footpoint:
  // computed up front in the faces' spatial order, the tensors cost less than filled in as
  // footpoints land (the moved bishop's fit 1.58 -> 1.53 s; the same bytes out).
  if (static_cast<double>(surf.num_vertices()) <= kEagerCurvature * static_cast<double>(win.forward_rows))
    field.prepare_all();
  // Every registration pose kept (step 2) gets kTrialSolves solves; the one with the lowest
  // residual (suspect units, so comparable) goes on from where its trial stopped, anchored at
  // its own start. One pose: no trial.
  std::vector<Positions> starts;
  for (const Similarity& pose : poses) starts.push_back(pose.inverse().apply(reference.positions));
  std::size_t chosen = 0;
  FitResult fr;
  // Coarse suspects: the other poses' trial fits, for step 5b (pose index, cage).
  const bool subset_step = o.vertex_subset && static_cast<double>(surf.num_vertices()) <
                                                  kSubsetSuspect * static_cast<double>(reference.positions.rows());
  std::vector<std::pair<std::size_t, Positions>> other_trials;
  // The fits of the chosen pose on the way to the last (with a judge): the pose trial before
  // its continuation, the fit before each pose round (none when the untagged twin wins).
  std::vector<FitStage> stages;
  auto keep_stage = [&](const std::string& name, const FitResult& f) {
    if (o.judge) stages.push_back({name, f});
  };
  // One solver for every fit of the winner (its pattern does not depend on the start).
  FitProblem win_problem{&win.mesh_rows, win.forward_rows, &win.triangles, &start, &smoothing};
  const std::vector<std::array<std::uint32_t, 3>> win_adjacency = triangle_adjacency(win.triangles);
  win_problem.adjacency = &win_adjacency;
  const std::unique_ptr<CageSolver> solver = make_fit_solver(win_problem, fo);
  win_problem.solver = solver.get();
  auto problem_from = [&](const Positions& anchor) {
    FitProblem p = win_problem;
    p.anchor = &anchor;
    return p;
  };
  if (starts.size() > 1) {
    FitOptions trial_options = fo;
    trial_options.max_iterations = kTrialSolves;
    // A dense suspect's trials fit a subset: the first rows down to a coarser level's copies
    // (OpenSubdiv numbers coarser levels' vertices first, so the prefix spreads over the whole
    // surface) and fewer reverse points. The winner then goes on with every sample.
    Eigen::Index trial_rows = win.forward_rows;
    if (static_cast<double>(surf.num_vertices()) >= kDenseTrialSuspect * static_cast<double>(reference.positions.rows())) {
      trial_options.reverse_points = std::min(trial_options.reverse_points, kTrialReversePoints);
      const std::vector<std::size_t> counts = refined_vertex_counts(reference, win.level);
      for (int j = win.level; j >= 0; --j) {
        const auto c = static_cast<Eigen::Index>(counts[static_cast<std::size_t>(j)]);
        if (c < trial_rows && c >= kTrialRows) trial_rows = c;
      }
    }
    // Judged trials: one solve each, then the second for the finalists only (kFinalists).
    const bool judged = o.judge && swept;
    FitOptions first = trial_options;
    if (judged) first.max_iterations = 1;
    std::vector<FitResult> trials;
    std::vector<FitSession> sessions(judged ? starts.size() : 0);  // a finalist's second solve continues its first
    for (std::size_t p = 0; p < starts.size(); ++p) {
      FitProblem trial_problem = problem_from(starts[p]);
      trial_problem.forward_rows = trial_rows;
      trials.push_back(fit_surface(trial_problem, starts[p], surf, index, field, suspect_vertices, first,
                                   judged ? &sessions[p] : nullptr));
      res.pose_trials.push_back(best_residual(trials.back()) * poses[p].s / side);
      if (best_residual(trials[p]) < best_residual(trials[chosen])) chosen = p;
      if (!judged) continue;
      res.pose_judgements.push_back(o.judge(trials[p].cage));
      bool far_from_the_rest = true;
      for (std::size_t q = p + 1; q < starts.size() && far_from_the_rest; ++q)
        far_from_the_rest = rotation_angle(poses[q].R * poses[p].R.transpose()) > kNearTurn;
      if (res.pose_judgements.back() >= kSureJudgement && far_from_the_rest && p + 1 < starts.size()) {
        res.poses_untried = starts.size() - p - 1;
        break;
      }
    }
    // A surface of revolution with an n-fold near-symmetry (the rook's crenels) fits every
    // turn equally well, and its cage has no automorphism for verify's alternatives to undo the
    // turn: the judge, when given, decides between the near-equal residuals. Other shapes keep
    // the residual's choice (the helmet's turned pose is an automorphism of its cage, and
    // judging its primary map alone chose worse: 5 of 8 moved 1.3x copies with every bit, at
    // least 6 by the residual — SyncVerify.SimplifiedThenMovedHelmetInEightPoses).
    if (judged) {
      // The second solve continues the first (its session, anchored at the pose's start).
      FitOptions second = trial_options;
      second.max_iterations = 1;
      auto second_solve = [&](std::size_t p) {
        FitProblem trial_problem = problem_from(starts[p]);
        trial_problem.forward_rows = trial_rows;
        append_fit(trials[p], fit_surface(trial_problem, trials[p].cage, surf, index, field, suspect_vertices, second,
                                          &sessions[p]));
      };
      chosen = choose_judged_pose(trials, second_solve, trial_options.min_improvement, o.judge, poses, side, res);
    }
    if (subset_step && o.judge)
      for (std::size_t p = 0; p < trials.size(); ++p)
        if (p != chosen) other_trials.emplace_back(p, trials[p].cage);
    fr = std::move(trials[chosen]);
    if (fr.iterations == kTrialSolves && fo.max_iterations > kTrialSolves) {
      keep_stage("pose trial", fr);
      FitOptions rest = fo;
      rest.max_iterations = fo.max_iterations - kTrialSolves;
      append_fit(fr, fit_surface(problem_from(starts[chosen]), fr.cage, surf, index, field, suspect_vertices, rest));
    }
  } else {
    fr = fit_surface(problem_from(start), start, surf, index, field, suspect_vertices, fo);
  }
  // Pose rounds for coarse suspects: the prior holds the cage at its start, i.e. at the
  // registration's pose, and ICP's pose is biased on a suspect with few vertices (its facets
  // cut chords under the smooth reference). Re-anchored at the similarity of the fitted cage
  // and refitted, kPoseRounds times; the last fit is kept (its residual is no guide: the
  // helmet's pose-ruined fits have the same residual as the right ones). Only when the fit is
  // close (residual below kRoundResidual of the side): a fit farther off than the mark's own
  // size gives a worse anchor than the registration (the Loop cage simplified to 3x and moved,
  // residual 0.75 % of the side: 20/20 bits without rounds, 11/20 with them).
  int round_solves = 0;
  const double first_residual = best_residual(fr) * poses[chosen].s / side;
  if (static_cast<double>(surf.num_vertices()) < kCoarseSuspect * static_cast<double>(reference.positions.rows()) &&
      first_residual < kRoundResidual) {
    for (int round = 0; round < kPoseRounds; ++round) {
      starts[chosen] = fit_similarity(reference.positions, fr.cage).apply(reference.positions);
      round_solves += fr.iterations;
      keep_stage(round == 0 ? "fit" : "pose round " + std::to_string(round), fr);
      fr = fit_surface(problem_from(starts[chosen]), starts[chosen], surf, index, field, suspect_vertices, fo);
    }
    res.pose_rounds = kPoseRounds;
  }
  // Tools that ignore the cage's creases and corners (OpenMesh, most importers) make the smooth
  // surface of the same control points: for a tagged cage the winner's untagged twin is fitted
  // too, from the chosen pose, and the lower final residual (suspect units) wins — unless a
  // test that needs no fit rules it out: the twin's surface of the tagged fit's cage against the
  // tagged one's (mean L1 to the suspect, as in level detection). Where the suspect kept the
  // creases, the tagged fit follows them and the smooth surface of its cage is far off there;
  // where they were dropped, the tagged fit could not follow the suspect and both surfaces of
  // its cage are about as far (SyncOptions::twin_skip_ratio).
  if (tagged_reference(reference)) {
    LevelCandidate twin = make_candidate(untagged(reference), win.level, win.limit);
    twin.forward_rows = std::min(twin.forward_rows, win.forward_rows);  // level 3: level-2 children
    const double tagged_l1 = mean_distance(win.mesh_rows, fr.cage, o.level_points, surf, index, suspect_vertices);
    const double twin_l1 = mean_distance(twin.mesh_rows, fr.cage, o.level_points, surf, index, suspect_vertices);
    res.untagged_surface_ratio = tagged_l1 > 0 ? twin_l1 / tagged_l1 : std::numeric_limits<double>::infinity();
    res.tagged_residual = best_residual(fr) * poses[chosen].s / side;
    if (!(res.untagged_surface_ratio > o.twin_skip_ratio)) {
      FitProblem problem{&twin.mesh_rows, twin.forward_rows, &twin.triangles, &starts[chosen], &smoothing};
      // One solver for the probe and its continuation (its pattern and symbolic analysis cost
      // about a solve each time they are built: the rook's level 3, ~0.2 s); one session, so
      // its reverse term builds the triangle adjacency once too.
      const std::unique_ptr<CageSolver> twin_solver = make_fit_solver(problem, fo);
      problem.solver = twin_solver.get();
      // kTwinProbeSolves first, then (through the session: the same fit as in one call) the rest
      // unless it trails the tagged fit after as many solves by more than kTwinAbandonRatio.
      FitSession twin_session;
      FitOptions probe = fo;
      probe.max_iterations = std::min(fo.max_iterations, kTwinProbeSolves);
      FitResult other = fit_surface(problem, starts[chosen], surf, index, field, suspect_vertices, probe, &twin_session);
      const auto k = static_cast<std::size_t>(other.iterations);
      // Not stopped on its own after the probe (a one-call fit would solve again here).
      const bool still_falling = other.iterations == probe.max_iterations && k >= 1 && other.best == other.iterations &&
                                other.residuals[k] < (1 - fo.min_improvement) * other.residuals[k - 1];
      if (still_falling && fo.max_iterations > probe.max_iterations) {
        const double tagged_then = fr.residuals[std::min(k, fr.residuals.size() - 1)];
        if (other.residuals[k] > kTwinAbandonRatio * tagged_then) {
          res.untagged_abandoned_after = other.iterations;
        } else {
          FitOptions rest = fo;
          rest.max_iterations = fo.max_iterations - probe.max_iterations;
          append_fit(other, fit_surface(problem, other.cage, surf, index, field, suspect_vertices, rest, &twin_session));
        }
      }
      const double mine = best_residual(fr);
      const double theirs = best_residual(other);
      res.untagged_residual = theirs * poses[chosen].s / side;
      res.tagged_residual = mine * poses[chosen].s / side;
      if (theirs < mine) {
        round_solves += fr.iterations;  // the tagged fit's solves, now not the kept one
        fr = std::move(other);
        res.level = win.name + " untagged";
        // The residual told the surfaces apart (the suspect was made by the smooth rules): the
        // tagged fits are no candidates for the judge (OpenMesh's helmet decimated to 1.3x: its
        // tagged pose trial judged 0.61 against the twin's 0.54, 23 bits against 31).
        stages.clear();
      }
    }
  }
  res.iterations = round_solves + fr.iterations;  // every solve spent, whichever fit is kept
  if (o.judge && !stages.empty()) {
    keep_stage(res.pose_rounds > 0 ? "pose round " + std::to_string(kPoseRounds) : "fit", fr);
    choose_judged_stage(stages, o.judge, fr, res);
  }
  res.registration = poses[chosen];
  const double fit_rel = res.registration.s / side;
  for (double r : fr.residuals) res.residuals.push_back(r * fit_rel);
  Positions cage = fr.cage;
  res.mode = "surface";
  // ---- 5b. vertex subset: a simplifier that kept its vertices where they were ---------------
  // Edge collapses onto an end (OpenMesh's decimater, meshoptimizer) leave a subset of the
  // refined vertices, each exactly a row of S·P: paired with the fitted cage's refined vertices
  // and solved point to point they pin the control points that the surface, cut into a few
  // large facets, cannot (fit_vertex_subset). Tried for every candidate, tagged and untagged,
  // from the surface fit's cage; an accepted fit replaces the surface fit (the most exact
  // pairs beyond the unknowns' count first, then the lowest median residual relative to the
  // spacing). Only coarse suspects (kSubsetSuspect): there the surface fit is weakest, while
  // denser ones register and fit precisely and would pay a tree of each level per pairing.
  // timings_ms["subset"] is part of "fit".
  bool subset = false;
  if (subset_step) {
    const auto ts = Clock::now();
    // Not the dense candidates (kDenseRows, as for the vertex match): at their spacing the
    // surface fit's slide spans several refined vertices, and the pairing never closes (the
    // rook's and the bishop's level 3, 49k and 58k rows: 300-600 ms of a 3x suspect's verify).
    auto sparse = [&](const LevelCandidate& c) { return c.name != "cage" && c.mesh_rows.rows() <= kDenseRows; };
    std::vector<LevelCandidate> plain;
    if (tagged_reference(reference)) {
      const Cage smooth = untagged(reference);
      for (const LevelCandidate& c : cands)
        if (sparse(c)) plain.push_back(make_candidate(smooth, c.level, c.limit));
    }
    std::vector<std::pair<std::string, const SparseRows*>> subset_candidates;
    for (const LevelCandidate& c : cands)
      if (sparse(c)) subset_candidates.emplace_back(c.name, &c.mesh_rows);
    for (const LevelCandidate& c : plain) subset_candidates.emplace_back(c.name + " untagged", &c.mesh_rows);
    // None from the chosen pose's fit, though one candidate came close (kSubsetClose of the
    // vertices paired), and the fit judged below kStageFloor (what a recovered mark reaches):
    // the other poses' trial fits are tried too, and the one judged highest is kept if it beats
    // the fit by kStageMargin. The Loop cage simplified to 1.3x and moved: its surface fits end
    // 2 % of the side off from every pose (the facets' chords), the judge chose pose 4 (0.64),
    // its fit paired 84 % at most, and only pose 0's trial, the lowest residual, pairs every
    // vertex exactly (judged 0.999; a wrong pose's accepted subset 0.55). The moved rook and
    // bishop at 1.3x skip it (fits judged 0.74-0.86; the rook's paired 86 %): their poses'
    // attempts cost 0.8-2.2 s.
    const SubsetChoice chosen_subset =
        choose_vertex_subset(subset_candidates, cage, other_trials, surf.vertices, o.judge, kSubsetClose,
                             kStageFloor, kStageMargin, res.vertex_attempts);
    if (chosen_subset.fit.accepted) {
      const SubsetFit& sf = chosen_subset.fit;
      subset = true;
      cage = sf.cage;
      res.mode = "vertex subset";
      res.level = chosen_subset.name;
      res.matched_fraction = sf.fraction;
      res.vertex_residuals = {sf.rms * to_rel};
      res.iterations += sf.rounds;
      if (chosen_subset.pose >= 0) {
        res.subset_pose = chosen_subset.pose;
        res.subset_judgements = {chosen_subset.surface_judgement, chosen_subset.subset_judgement};
      }
    }
    res.timings_ms["subset"] = ms_since(ts);
  }
  if (!subset && !close_matches.empty()) judge_close_matches(close_matches, o.judge, to_rel, cage, res);
  res.timings_ms["fit"] = ms_since(t0);

  res.registration = fit_similarity(cage, reference.positions);
  res.cage = res.registration.apply(cage);
  res.timings_ms["total"] = ms_since(t_start);
  return res;
}

}  // namespace cagemark
