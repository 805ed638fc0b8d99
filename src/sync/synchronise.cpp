#include "sync/synchronise.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"
#include "mesh/mesh.h"
#include "mesh/profile.h"
#include "registration/initial_pose.h"
#include "registration/transform.h"
#include "sync/pose_search.h"
#include "sync/sampling.h"
#include "sync/steps.h"
#include "sync/vertex_subset.h"

namespace cagemark {

namespace sync_detail {

namespace {
constexpr std::uint64_t kSuspectSeed = 0x73796e632d737573ULL;    // "sync-sus"
constexpr std::uint64_t kReferenceSeed = 0x73796e632d726566ULL;  // "sync-ref"
constexpr Eigen::Index kFarPoints = 500;  // suspect vertices the far-surface gate measures
constexpr int kAffineRounds = 10;         // its affine refinements of each pose
constexpr double kAffineSpread = 2.0;     // largest ratio of an accepted affine's stretches
}  // namespace

bool tagged_reference(const Cage& c) { return !c.tags.creases.empty() || !c.tags.corners.empty(); }

Cage untagged(const Cage& c) {
  Cage plain = c;
  plain.tags.creases.clear();
  plain.tags.corners.clear();
  return plain;
}

std::string make_candidate_name(int level, bool limit) {
  if (level == 0) return "cage";
  return limit ? (level == 2 ? std::string("limit") : "limit " + std::to_string(level))
               : std::to_string(level);
}

double mean_distance(const SparseRows& rows, const Positions& cage, std::size_t count,
                     const SurfaceMesh& surf, const TriangleIndex& index,
                     const PointIndex& vertices) {
  const Eigen::Index n = rows.rows(),
                     k = std::min<Eigen::Index>(n, static_cast<Eigen::Index>(count));
  std::vector<double> d(static_cast<std::size_t>(k));
  tbb::parallel_for(
      tbb::blocked_range<Eigen::Index>(0, k, 256), [&](const tbb::blocked_range<Eigen::Index>& r) {
        for (Eigen::Index i = r.begin(); i != r.end(); ++i) {
          const Eigen::Vector3d x =
              (rows.row((i * n) / k) * cage).transpose();  // the measured rows only
          const std::uint32_t v = vertices.nearest(x).index;
          const bool has_face = surf.vertex_face_offsets[v] < surf.vertex_face_offsets[v + 1];
          d[static_cast<std::size_t>(i)] =
              has_face ? index.closest(x, surf.vertex_faces[surf.vertex_face_offsets[v]]).distance
                       : index.closest(x).distance;
        }
      });
  double s = 0;
  for (double x : d) s += x;  // serial sum in index order: independent of the thread count
  return d.empty() ? 0.0 : s / static_cast<double>(d.size());
}

ReferenceSamples reference_samples(const SyncContext& ctx, const Cage& ref,
                                   const std::vector<LevelCandidate>& cs) {
  const SyncOptions& o = ctx.options;
  ReferenceSamples r;
  r.base = cs.size() - 1;
  for (std::size_t c = 0; c < cs.size(); ++c)
    if (cs[c].name == "2") r.base = c;
  r.base_points = cs[r.base].mesh_rows * ref.positions;
  r.fixed = area_samples(r.base_points, cs[r.base].triangles, o.reference_points, kReferenceSeed);
  r.spacing = std::sqrt(total_area(r.base_points, cs[r.base].triangles) /
                        static_cast<double>(o.reference_points));
  return r;
}

double profile_distance(const std::vector<double>& a, const std::vector<double>& b) {
  double d = 0;
  for (std::size_t i = 1; i + 1 < std::min(a.size(), b.size()); ++i)
    d = std::max(d, std::abs(a[i] - b[i]));
  return d;
}

double median_surface_distance(const Positions& points, const std::vector<Similarity>& poses,
                               const TriangleIndex& surface) {
  double best = std::numeric_limits<double>::infinity();
  const Eigen::Index n = points.rows();
  if (n == 0) return best;
  std::vector<double> d(static_cast<std::size_t>(n));
  Positions x, foot(n, 3);
  auto project = [&] {  // footpoints of x and their distances
    tbb::parallel_for(Eigen::Index{0}, n, [&](Eigen::Index i) {
      const TriangleIndex::Hit h = surface.closest(Eigen::Vector3d(x.row(i).transpose()));
      foot.row(i) = h.point.transpose();
      d[static_cast<std::size_t>(i)] = h.distance;
    });
  };
  for (const Similarity& pose : poses) {
    // The pose, then an affine fit onto the footpoints, kAffineRounds times: a stretched copy
    // (non-uniform scale, which the mark survives) is measured as near as an unstretched one.
    // A fit that would distort the samples by more than kAffineSpread is not taken.
    const Positions start = pose.apply(points);
    x = start;
    project();
    for (int round = 0; round < kAffineRounds; ++round) {
      const Affine a = fit_affine(start, foot);
      const Eigen::JacobiSVD<Eigen::Matrix3d> svd(a.A);
      const Eigen::Vector3d& sv = svd.singularValues();
      if (!(sv(2) > 0) || sv(0) / sv(2) > kAffineSpread) break;
      x = a.apply(start);
      project();
    }
    std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
    best = std::min(best, d[d.size() / 2]);
  }
  return best;
}

Registration register_suspect(const SyncContext& ctx, const Cage& ref,
                              const std::vector<LevelCandidate>& cs, const ReferenceSamples* given,
                              IcpResult* quick, double far_gate) {
  const ReferenceSamples own = given ? ReferenceSamples{} : reference_samples(ctx, ref, cs);
  const ReferenceSamples& rs = given ? *given : own;
  const std::size_t base = rs.base;
  const Positions& base_points = rs.base_points;
  const Positions& fixed = rs.fixed;
  // An aligned suspect lies within ~the spacing of the target samples (plus the mark).
  const double spacing = rs.spacing;
  bool settled = false;
  Registration reg;
  reg.poses = initial_registration(
      ctx.moving, fixed,
      std::max(ctx.tuning().accept_side * ctx.side, ctx.tuning().accept_spacing * spacing),
      &settled, /*full_search=*/true, quick);
  // Suspects that settled from the identity start (unmoved) keep ICP's pose. The far-surface
  // gate (SyncTuning::far_gate) comes next: a suspect that no pose of the moment search brings
  // near the surface is another shape, and a turn sweep would not change that. A moved suspect
  // of a surface of revolution: ICP stops wherever it started about the axis; the turn sweep
  // finds the turns (axial_poses). Other shapes keep the ICP poses.
  if (settled) return reg;
  const bool axial = degeneracy_of(moments_of(fixed).moments).kind == Degeneracy::Axial;
  if (!axial && !(far_gate > 0)) return reg;
  const TriangleIndex surface(base_points, cs[base].triangles);
  if (far_gate > 0) {
    // The suspect's vertices, not its area samples: a coarse copy's facets cut chords under the
    // smooth surface while its vertices stay on it; noise moves both alike.
    reg.far =
        median_surface_distance(even_stride(ctx.surf.vertices, kFarPoints), reg.poses, surface) /
        ctx.side;
    reg.too_far = reg.far > far_gate;
  }
  if (reg.too_far || !axial) return reg;
  reg.swept = true;
  reg.poses = axial_poses(ctx.moving, reg.poses, fixed, surface, ctx.side);
  return reg;
}

// Edge collapses onto an end (OpenMesh's decimater, meshoptimizer) leave a subset of the refined
// vertices, each exactly a row of S·P: paired with the fitted cage's refined vertices and solved
// point to point they pin the control points that the surface, cut into a few large facets,
// cannot (fit_vertex_subset). Tried for every sparse candidate (dense_rows, as for the vertex
// match: at their spacing the surface fit's slide spans several refined vertices), tagged and
// untagged, from the surface fit's cage; an accepted fit replaces it. When none is accepted from
// the chosen pose's fit though one came close (subset_close) and the judge is unsure of that fit
// (stage_floor), the other poses' trial fits are tried too, the highest judged kept when it beats
// the fit by stage_margin. timings_ms["subset"] is part of "fit".
bool fit_subset_step(const SyncContext& ctx,
                     const std::vector<std::pair<std::size_t, Positions>>& other_trials,
                     double to_rel, Positions& cage, SyncResult& res) {
  const auto ts = Clock::now();
  const SyncTuning& tu = ctx.tuning();
  auto sparse = [&](const LevelCandidate& c) {
    return c.name != "cage" && c.mesh_rows.rows() <= tu.dense_rows;
  };
  std::vector<LevelCandidate> plain;
  if (tagged_reference(ctx.reference)) {
    const Cage smooth = untagged(ctx.reference);
    for (const LevelCandidate& c : ctx.candidates)
      if (sparse(c)) plain.push_back(make_candidate(smooth, c.level, c.limit));
  }
  std::vector<std::pair<std::string, const SparseRows*>> subset_candidates;
  for (const LevelCandidate& c : ctx.candidates)
    if (sparse(c)) subset_candidates.emplace_back(c.name, &c.mesh_rows);
  for (const LevelCandidate& c : plain)
    subset_candidates.emplace_back(c.name + " untagged", &c.mesh_rows);
  const SubsetChoice chosen = choose_vertex_subset(
      subset_candidates, cage, other_trials, ctx.surf.vertices, ctx.options.judge, tu.subset_close,
      tu.stage_floor, tu.stage_margin, res.vertex_attempts);
  const bool accepted = chosen.fit.accepted;
  if (accepted) {
    const SubsetFit& sf = chosen.fit;
    cage = sf.cage;
    res.mode = "vertex subset";
    res.level = chosen.name;
    res.matched_fraction = sf.fraction;
    res.vertex_residuals = {sf.rms * to_rel};
    res.iterations += sf.rounds;
    if (chosen.pose >= 0) {
      res.subset_pose = chosen.pose;
      res.subset_judgements = {chosen.surface_judgement, chosen.subset_judgement};
    }
  }
  res.timings_ms["subset"] = ms_since(ts);
  return accepted;
}

// After the surface fit (step 5): a close vertex match (most rows paired, but at the noise's
// residual: 0.4 % noise on an independent tool's three levels) pins every control point by
// point pairs, where the surface fit only sees normal distances: for the OpenMesh helmet and the
// Python one the match decoded every bit and the fit 31/32. The judge (blind to the expected
// message, so no false-alarm factor) keeps the clearer mark — `cage` (the fit's, suspect units)
// is replaced and `res` reports the match — and wrong matches (a turned correspondence) judge
// like noise. `to_rel`: suspect units to a share of the reference's side.
void judge_close_matches(const std::vector<CloseMatch>& matches,
                         const std::function<double(const Positions&)>& judge, double to_rel,
                         Positions& cage, SyncResult& res) {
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

namespace {

// Step 5 from the winner of step 4: pose trials, pose rounds, the untagged twin and the judged
// stage; then step 5b for coarse suspects and the judged close matches. Returns the fitted
// cage (suspect frame); res reports the fit.
Positions fit_winner(const SyncContext& ctx, Registration& reg, const LevelCandidate& win,
                     const Positions& start, const std::vector<CloseMatch>& close_matches,
                     SyncResult& res) {
  const SyncOptions& o = ctx.options;
  const SyncTuning& tu = ctx.tuning();
  const double to_rel = reg.poses.front().s / ctx.side;
  const bool subset_step =
      o.vertex_subset &&
      static_cast<double>(ctx.surf.num_vertices()) <
          tu.subset_suspect * static_cast<double>(ctx.reference.positions.rows());
  SurfaceFitSetup setup(ctx, reg, win, start);
  SurfaceFitState fit;
  fit_poses(ctx, reg, subset_step, setup, fit, res);
  run_pose_rounds(ctx, reg, setup, fit, res);
  fit_untagged_twin(ctx, reg, setup, fit, res);
  if (o.families) fit_family_twins(ctx, reg, setup, fit, res);
  res.iterations =
      fit.round_solves + fit.fit.iterations;  // every solve spent, whichever fit is kept
  if (o.judge && !fit.stages.empty()) {
    fit.stages.push_back(
        {res.pose_rounds > 0 ? "pose round " + std::to_string(tu.pose_rounds) : "fit", fit.fit});
    choose_judged_stage(fit.stages, o.judge, tu.stage_floor, tu.stage_margin, fit.fit, res);
  }
  res.registration = reg.poses[fit.chosen];
  const double fit_rel = res.registration.s / ctx.side;
  for (double r : fit.fit.residuals) res.residuals.push_back(r * fit_rel);
  Positions cage = fit.fit.cage;
  res.mode = "surface";
  const bool subset = subset_step && fit_subset_step(ctx, fit.other_trials, to_rel, cage, res);
  if (!subset && !close_matches.empty())
    judge_close_matches(close_matches, o.judge, to_rel, cage, res);
  return cage;
}

}  // namespace

}  // namespace sync_detail

nlohmann::json SyncResult::to_json() const {
  nlohmann::json j;
  j["level"] = level;
  j["mode"] = mode;
  if (shape_distance > 0) j["shape_distance"] = shape_distance;
  if (far_distance > 0) j["far_distance"] = far_distance;
  if (!rejected.empty()) j["rejected"] = rejected;
  if (unmarked_mark > 0)
    j["unmarked_check"] = {{"distance", unmarked_distance},
                           {"mark", unmarked_mark},
                           {"ratio", unmarked_ratio},
                           {"level", unmarked_level}};
  if (unmarked_tested)
    j["unmarked_check"]["mark_test"] = {{"strength", unmarked_strength},
                                        {"se", unmarked_strength_se},
                                        {"bound", unmarked_strength_bound},
                                        {"residual", unmarked_residual},
                                        {"poses", unmarked_strength_poses}};
  j["iterations"] = iterations;
  j["residuals"] = residuals;
  j["vertex_residuals"] = vertex_residuals;
  j["matched_fraction"] = matched_fraction;
  if (!pose_trials.empty()) j["pose_trials"] = pose_trials;
  if (!pose_judgements.empty()) {
    nlohmann::json pj = nlohmann::json::array();
    for (double v : pose_judgements)
      pj.push_back(std::isfinite(v) ? nlohmann::json(v) : nlohmann::json());
    j["pose_judgements"] = pj;
  }
  if (!pose_finalists.empty()) {
    nlohmann::json pf = nlohmann::json::array();
    for (const PoseFinalist& f : pose_finalists)
      pf.push_back({{"pose", f.pose},
                    {"residual", f.residual},
                    {"judgement",
                     std::isfinite(f.judgement) ? nlohmann::json(f.judgement) : nlohmann::json()}});
    j["pose_finalists"] = pf;
  }
  if (pose_rounds > 0) j["pose_rounds"] = pose_rounds;
  if (poses_untried > 0) j["poses_untried"] = poses_untried;
  if (!stage_judgements.empty()) {
    nlohmann::json sj = nlohmann::json::array();
    for (const auto& [name, v] : stage_judgements)
      sj.push_back({{"stage", name},
                    {"judgement", std::isfinite(v) ? nlohmann::json(v) : nlohmann::json()}});
    j["stage_judgements"] = sj;
    j["fit_stage"] = fit_stage.empty() ? stage_judgements.back().first : fit_stage;
  }
  if (tagged_residual > 0) {
    j["surface_residuals"] = {
        {"tagged", tagged_residual},
        {"untagged", untagged_residual > 0 ? nlohmann::json(untagged_residual) : nlohmann::json()},
        {"untagged_surface_ratio", untagged_surface_ratio}};
    if (untagged_abandoned_after > 0)
      j["surface_residuals"]["untagged_abandoned_after"] = untagged_abandoned_after;
  }
  if (!family_twins.empty()) {
    nlohmann::json ft = nlohmann::json::array();
    for (const FamilyTwin& t : family_twins)
      ft.push_back(
          {{"family", t.family},
           {"level", t.level},
           {"surface_ratio", t.surface_ratio},
           {"residual", t.residual > 0 ? nlohmann::json(t.residual) : nlohmann::json()},
           {"abandoned_after", t.abandoned_after},
           {"judgements", t.judgements.first > 0 || t.judgements.second > 0
                              ? nlohmann::json::array({t.judgements.first, t.judgements.second})
                              : nlohmann::json()},
           {"won", t.won}});
    j["family_twins"] = ft;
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
  j["registration"] = {
      {"scale", registration.s},
      {"rotation_deg", deg},
      {"translation", {registration.t.x(), registration.t.y(), registration.t.z()}}};
  j["timings_ms"] = timings_ms;
  return j;
}

SyncResult synchronise(const Cage& reference, const Topology& st, const Positions& sp,
                       const SyncOptions& o) {
  using namespace sync_detail;
  const auto t_start = Clock::now();
  SyncResult res;
  const double side = bounding_box(reference.positions).largest_side();
  if (!(side > 0))
    throw InputError("the reference cage has zero extent; it cannot be synchronised");
  auto finish = [&](const char* step, Clock::time_point t0) {
    res.timings_ms[step] += ms_since(t0);
    res.timings_ms["total"] = ms_since(t_start);
    return res;
  };
  auto t0 = Clock::now();
  const SurfaceMesh surf = make_surface(st, sp);
  res.timings_ms["prepare"] = ms_since(t0);

  // 1. vertex fit in OpenSubdiv's order (before any registration: it needs none)
  t0 = Clock::now();
  const bool vertex_steps = o.vertex_refinement && o.force_level.empty();
  if (vertex_steps && fit_vertices_in_order(reference, surf, o, res)) return finish("vertices", t0);
  res.timings_ms["vertices"] = ms_since(t0);

  // The suspect's indexes (every footpoint search starts from a face of the nearest suspect
  // vertex, so the AABB tree needs no acceleration of its own) and the reference's candidates.
  t0 = Clock::now();
  const TriangleIndex index(surf.vertices, surf.triangles, /*accelerate=*/false);
  const PointIndex suspect_vertices(surf.vertices);
  const std::vector<LevelCandidate> cands = level_candidates(reference, o.max_level, o.try_limit);
  res.timings_ms["prepare"] += ms_since(t0);

  // 2. registration against the level-2 surface
  t0 = Clock::now();
  const Positions moving =
      area_samples(surf.vertices, surf.triangles, o.registration_points, kSuspectSeed);
  const SyncContext ctx{reference, o, side, surf, index, suspect_vertices, cands, moving};
  const ReferenceSamples target = reference_samples(ctx, reference, cands);
  // Shape gate, before any fit: a suspect whose radial profile is far from the reference
  // surface's is another shape (SyncTuning::shape_gate).
  res.shape_distance = profile_distance(radial_profile(moving), radial_profile(target.fixed));
  if (res.shape_distance > o.tuning.shape_gate) {
    res.mode = "rejected";
    res.rejected = "shape: the suspect's radial profile is " + std::to_string(res.shape_distance) +
                   " of its RMS radius from the reference surface's (gate " +
                   std::to_string(o.tuning.shape_gate) + ")";
    return finish("registration", t0);
  }
  // Early rejection of an unmarked copy of the reference (SyncTuning::unmarked_ratio).
  IcpResult quick;  // the quick ICP, shared by the check and the registration
  if (o.marked.rows() == reference.positions.rows() && o.marked.rows() > 0) {
    const auto tu0 = Clock::now();
    const UnmarkedCheck u = check_unmarked(ctx, target, quick);
    res.timings_ms["unmarked"] = ms_since(tu0);
    res.unmarked_distance = u.distance;
    res.unmarked_mark = u.mark;
    res.unmarked_ratio = u.ratio;
    res.unmarked_level = u.level;
    res.unmarked_tested = u.tested;
    res.unmarked_strength = u.strength;
    res.unmarked_strength_se = u.strength_se;
    res.unmarked_strength_bound = u.strength_bound;
    res.unmarked_residual = u.residual;
    res.unmarked_strength_poses = u.strength_poses;
    if (u.rejected && u.ratio >= o.tuning.unmarked_ratio) {
      res.mode = "rejected";
      res.rejected = "unmarked: the recorded mark's estimated strength on the suspect is " +
                     std::to_string(u.strength) + " (upper bound " +
                     std::to_string(u.strength_bound) + " over " +
                     std::to_string(u.strength_poses) + " quick poses, gate " +
                     std::to_string(o.tuning.mark_test_gate) + "; 1 = the full mark), residual " +
                     std::to_string(u.residual) + " of the mark (gate " +
                     std::to_string(o.tuning.mark_test_residual) + ")";
      return finish("registration", t0);
    }
    if (u.rejected) {
      res.mode = "rejected";
      res.rejected = "unmarked: the unmarked reference surface (" + u.level + ") lies within " +
                     std::to_string(u.distance) + " of the side of the suspect, " +
                     std::to_string(u.ratio) +
                     " of the recorded mark's own displacement of it (gate " +
                     std::to_string(o.tuning.unmarked_ratio) + ")";
      return finish("registration", t0);
    }
  }
  // With the recorded mark only (a decision about this record), as the unmarked check.
  const bool marked = o.marked.rows() == reference.positions.rows() && o.marked.rows() > 0;
  const double far_gate =
      marked ? std::max(o.tuning.far_gate, o.tuning.far_gate_marks * res.unmarked_mark) : 0.0;
  Registration reg = register_suspect(ctx, reference, cands, &target, &quick, far_gate);
  res.far_distance = reg.far;
  if (reg.too_far) {
    res.mode = "rejected";
    res.rejected = "far: at each of the " + std::to_string(reg.poses.size()) +
                   " poses the moment search kept, half of the suspect lies farther from the "
                   "reference surface than " +
                   std::to_string(reg.far) + " of its side (the nearest pose's median; gate " +
                   std::to_string(far_gate) + ")";
    return finish("registration", t0);
  }
  res.registration = reg.poses.front();
  res.timings_ms["registration"] = ms_since(t0);
  const double to_rel = res.registration.s / side;  // suspect units -> fraction of the bbox side
  const Positions start = res.registration.inverse().apply(reference.positions);

  // 3. vertex fit by grown nearest-neighbour matches (relabelled refinements)
  t0 = Clock::now();
  MatchOutcome matches;
  if (vertex_steps) {
    matches = match_vertices(ctx, reg, res);
    reg.swept = reg.swept || matches.swept;
    if (matches.final) return finish("vertices", t0);
  }
  res.timings_ms["vertices"] += ms_since(t0);

  // 4. level detection (paper Sec. 3.4.2)
  t0 = Clock::now();
  const LevelCandidate& win = cands[detect_level(ctx, start, to_rel, res)];
  res.timings_ms["levels"] = ms_since(t0);

  // 5. surface fit of the winner (5b: vertex subset; close vertex matches judged)
  t0 = Clock::now();
  const Positions cage = fit_winner(ctx, reg, win, start, matches.close_matches, res);
  res.timings_ms["fit"] = ms_since(t0);

  // 6. into the reference's frame by Procrustes, now that every control point corresponds
  res.registration = fit_similarity(cage, reference.positions);
  res.cage = res.registration.apply(cage);
  res.timings_ms["total"] = ms_since(t_start);
  return res;
}

}  // namespace cagemark
