// Steps 4 and 5 of synchronise(): level detection and the surface fit of the winner, with its
// pose trials, pose rounds, untagged twin and judged stages (sync/steps.h).
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "core/error.h"
#include "mesh/mesh.h"
#include "registration/transform.h"
#include "sync/families.h"
#include "sync/steps.h"

namespace cagemark::sync_detail {

namespace {

double mean_edge(const Positions& p, const std::vector<std::array<std::uint32_t, 3>>& tris) {
  double s = 0;
  for (const auto& t : tris)
    for (int k = 0; k < 3; ++k)
      s += (p.row(t[static_cast<std::size_t>(k)]) - p.row(t[static_cast<std::size_t>((k + 1) % 3)]))
               .norm();
  return tris.empty() ? 0.0 : s / static_cast<double>(3 * tris.size());
}

// The residual of a fit's returned cage.
double best_residual(const FitResult& t) { return t.residuals[static_cast<std::size_t>(t.best)]; }

// `fit` continued by `more` (a fit started from fit.cage): one residual history, the best
// iterate of both.
void append_fit(FitResult& fit, const FitResult& more) {
  fit.residuals.resize(static_cast<std::size_t>(fit.best) + 1);
  fit.residuals.insert(fit.residuals.end(), more.residuals.begin() + 1, more.residuals.end());
  fit.iterations += more.iterations;
  fit.best += more.best;
  fit.cage = more.cage;
}

double curvature_radius(const SyncContext& ctx, const LevelCandidate& win, const Positions& start) {
  const double cand_edge = mean_edge(win.mesh_rows * start, win.triangles);
  return std::max(2.0 * ctx.surf.mean_edge_length, ctx.options.curvature_radius * cand_edge);
}

// Judged trials, after every tried pose's one-solve trial, judged in res.pose_judgements: the
// tuning.finalists judged highest (and within finalist_gap of the highest) get their second
// solve (`second_solve(p)` continues trials[p] by one solve), unless the first already stalled
// (a 2-solve trial would have stopped there too); among the finalists whose residual is within
// judged_residual of their lowest the highest judgement wins (res.pose_finalists). Returns the
// chosen pose.
std::size_t choose_judged_pose(std::vector<FitResult>& trials,
                               const std::function<void(std::size_t)>& second_solve,
                               double min_improvement,
                               const std::function<double(const Positions&)>& judge,
                               const std::vector<Similarity>& poses, double side,
                               const SyncTuning& tu, SyncResult& res) {
  std::vector<std::size_t> order(trials.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  auto judgement = [&](std::size_t p) {  // a NaN judgement ranks last
    const double v = res.pose_judgements[p];
    return std::isnan(v) ? -std::numeric_limits<double>::infinity() : v;
  };
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return judgement(a) > judgement(b); });
  order.resize(std::min(order.size(), tu.finalists));
  const double highest = judgement(order.front());
  while (order.size() > 1 && judgement(order.back()) < highest - tu.finalist_gap) order.pop_back();
  for (std::size_t p : order) {
    const FitResult& t = trials[p];
    if (t.iterations == 1 && t.best == 1 && t.residuals[1] < (1 - min_improvement) * t.residuals[0])
      second_solve(p);
  }
  double least = std::numeric_limits<double>::infinity();
  for (std::size_t p : order) least = std::min(least, best_residual(trials[p]));
  double top = -std::numeric_limits<double>::infinity();
  std::size_t chosen = order.front();
  for (std::size_t p : order) {
    double v = std::numeric_limits<double>::quiet_NaN();
    if (best_residual(trials[p]) <= tu.judged_residual * least) {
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

// Forward rows of the pose trials: a dense suspect's trials fit the first rows down to a coarser
// level's copies (OpenSubdiv numbers coarser levels' vertices first, so the prefix spreads over
// the whole surface). The winner then goes on with every sample.
Eigen::Index trial_forward_rows(const SyncContext& ctx, const LevelCandidate& win,
                                FitOptions& trial_options) {
  const SyncTuning& tu = ctx.tuning();
  Eigen::Index trial_rows = win.forward_rows;
  if (static_cast<double>(ctx.surf.num_vertices()) >=
      tu.dense_trial_suspect * static_cast<double>(ctx.reference.positions.rows())) {
    trial_options.reverse_points = std::min(trial_options.reverse_points, tu.trial_reverse_points);
    const std::vector<std::size_t> counts = refined_vertex_counts(ctx.reference, win.level);
    for (int j = win.level; j >= 0; --j) {
      const auto c = static_cast<Eigen::Index>(counts[static_cast<std::size_t>(j)]);
      if (c < trial_rows && c >= tu.trial_rows) trial_rows = c;
    }
  }
  return trial_rows;
}

}  // namespace

std::size_t detect_level(const SyncContext& ctx, const Positions& start, double to_rel,
                         SyncResult& res) {
  const SyncOptions& o = ctx.options;
  const std::vector<LevelCandidate>& cands = ctx.candidates;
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
    s.mean_l1 = mean_distance(cands[c].mesh_rows, start, o.level_points, ctx.surf, ctx.index,
                              ctx.suspect_vertices) *
                to_rel;
    res.scores.push_back(s);
    if (!o.force_level.empty()) {
      if (cands[c].name == o.force_level) winner = c;
    } else if (cands[c].name == "1") {
      level1 = c;
    } else if (winner == cands.size() || s.mean_l1 < res.scores[winner].mean_l1) {
      winner = c;
    }
  }
  if (o.force_level.empty() && level1 < cands.size() &&
      (winner == cands.size() ||
       res.scores[level1].mean_l1 < ctx.tuning().level1_ratio * res.scores[winner].mean_l1))
    winner = level1;
  if (winner == cands.size())
    throw UsageError("unknown synchronisation level '" + o.force_level +
                     "' (expected 1, 2, 3 or limit)");
  res.level = cands[winner].name;
  return winner;
}

SurfaceFitSetup::SurfaceFitSetup(const SyncContext& ctx, const Registration& reg,
                                 const LevelCandidate& w, const Positions& start)
    : win(w),
      fo(ctx.options.fit),
      smoothing(cage_smoothing_operator(ctx.reference.topology)),
      field(ctx.surf, curvature_radius(ctx, w, start)) {
  const SyncOptions& o = ctx.options;
  if (fo.prior_amplitude <= 0 && o.prior_fraction > 0)
    fo.prior_amplitude = o.prior_fraction * ctx.side / reg.poses.front().s;
  // Nearly every vertex of a suspect not much denser than the fit's samples gets a footpoint:
  // computed up front in the faces' spatial order, the tensors cost less than filled in as
  // footpoints land.
  if (static_cast<double>(ctx.surf.num_vertices()) <=
      ctx.tuning().eager_curvature * static_cast<double>(win.forward_rows))
    field.prepare_all();
  for (const Similarity& pose : reg.poses)
    starts.push_back(pose.inverse().apply(ctx.reference.positions));
  // One solver for every fit of the winner (its pattern does not depend on the start).
  problem =
      FitProblem{&win.mesh_rows, win.forward_rows, &win.triangles, &starts.front(), &smoothing};
  adjacency = triangle_adjacency(win.triangles);
  problem.adjacency = &adjacency;
  solver = make_fit_solver(problem, fo);
  problem.solver = solver.get();
}

FitProblem SurfaceFitSetup::problem_from(const Positions& anchor) const {
  FitProblem p = problem;
  p.anchor = &anchor;
  return p;
}

void fit_poses(const SyncContext& ctx, const Registration& reg, bool subset_step,
               SurfaceFitSetup& setup, SurfaceFitState& st, SyncResult& res) {
  const SyncOptions& o = ctx.options;
  const SyncTuning& tu = ctx.tuning();
  const FitOptions& fo = setup.fo;
  const std::vector<Similarity>& poses = reg.poses;
  std::vector<Positions>& starts = setup.starts;
  auto fit = [&](const FitProblem& p, const Positions& from, const FitOptions& opt,
                 FitSession* session = nullptr) {
    return fit_surface(p, from, ctx.surf, ctx.index, setup.field, ctx.suspect_vertices, opt,
                       session);
  };
  if (starts.size() <= 1) {
    st.fit = fit(setup.problem_from(starts.front()), starts.front(), fo);
    return;
  }
  // Every registration pose kept gets trial_solves solves; the one with the lowest residual
  // (suspect units, so comparable) goes on from where its trial stopped, anchored at its own
  // start.
  FitOptions trial_options = fo;
  trial_options.max_iterations = tu.trial_solves;
  const Eigen::Index trial_rows = trial_forward_rows(ctx, setup.win, trial_options);
  // Judged trials: one solve each, then the second for the finalists only.
  const bool judged = o.judge && reg.swept;
  FitOptions first = trial_options;
  if (judged) first.max_iterations = 1;
  std::vector<FitResult> trials;
  std::vector<FitSession> sessions(judged ? starts.size()
                                          : 0);  // a finalist's second solve continues its first
  std::size_t& chosen = st.chosen;
  for (std::size_t p = 0; p < starts.size(); ++p) {
    FitProblem trial_problem = setup.problem_from(starts[p]);
    trial_problem.forward_rows = trial_rows;
    trials.push_back(fit(trial_problem, starts[p], first, judged ? &sessions[p] : nullptr));
    res.pose_trials.push_back(best_residual(trials.back()) * poses[p].s / ctx.side);
    if (best_residual(trials[p]) < best_residual(trials[chosen])) chosen = p;
    if (!judged) continue;
    res.pose_judgements.push_back(o.judge(trials[p].cage));
    bool far_from_the_rest = true;
    for (std::size_t q = p + 1; q < starts.size() && far_from_the_rest; ++q)
      far_from_the_rest = rotation_angle(poses[q].R * poses[p].R.transpose()) > tu.near_turn;
    if (res.pose_judgements.back() >= tu.sure_judgement && far_from_the_rest &&
        p + 1 < starts.size()) {
      res.poses_untried = starts.size() - p - 1;
      break;
    }
  }
  // A surface of revolution with an n-fold near-symmetry (the rook's crenels) fits every turn
  // equally well, and its cage has no automorphism for verify's alternatives to undo the turn:
  // the judge, when given, decides between the near-equal residuals. Other shapes keep the
  // residual's choice (the helmet's turned pose is an automorphism of its cage).
  if (judged) {
    FitOptions second = trial_options;  // continues the first through its session
    second.max_iterations = 1;
    auto second_solve = [&](std::size_t p) {
      FitProblem trial_problem = setup.problem_from(starts[p]);
      trial_problem.forward_rows = trial_rows;
      append_fit(trials[p], fit(trial_problem, trials[p].cage, second, &sessions[p]));
    };
    chosen = choose_judged_pose(trials, second_solve, trial_options.min_improvement, o.judge, poses,
                                ctx.side, tu, res);
  }
  if (subset_step && o.judge)
    for (std::size_t p = 0; p < trials.size(); ++p)
      if (p != chosen) st.other_trials.emplace_back(p, trials[p].cage);
  st.fit = std::move(trials[chosen]);
  if (st.fit.iterations == tu.trial_solves && fo.max_iterations > tu.trial_solves) {
    if (o.judge) st.stages.push_back({"pose trial", st.fit});
    FitOptions rest = fo;
    rest.max_iterations = fo.max_iterations - tu.trial_solves;
    append_fit(st.fit, fit(setup.problem_from(starts[chosen]), st.fit.cage, rest));
  }
}

// The prior holds the cage at its start, i.e. at the registration's pose, and ICP's pose is
// biased on a suspect with few vertices (its facets cut chords under the smooth reference):
// re-anchored at the similarity of the fitted cage and refitted, pose_rounds times; the last fit
// is kept (its residual is no guide). Only when the fit is close (round_residual).
void run_pose_rounds(const SyncContext& ctx, const Registration& reg, SurfaceFitSetup& setup,
                     SurfaceFitState& st, SyncResult& res) {
  const SyncTuning& tu = ctx.tuning();
  const double first_residual = best_residual(st.fit) * reg.poses[st.chosen].s / ctx.side;
  if (!(static_cast<double>(ctx.surf.num_vertices()) <
            tu.coarse_suspect * static_cast<double>(ctx.reference.positions.rows()) &&
        first_residual < tu.round_residual))
    return;
  Positions& anchor = setup.starts[st.chosen];
  for (int round = 0; round < tu.pose_rounds; ++round) {
    anchor = fit_similarity(ctx.reference.positions, st.fit.cage).apply(ctx.reference.positions);
    st.round_solves += st.fit.iterations;
    if (ctx.options.judge)
      st.stages.push_back({round == 0 ? "fit" : "pose round " + std::to_string(round), st.fit});
    st.fit = fit_surface(setup.problem_from(anchor), anchor, ctx.surf, ctx.index, setup.field,
                         ctx.suspect_vertices, setup.fo);
  }
  res.pose_rounds = tu.pose_rounds;
}

namespace {

// A twin's fit from the chosen pose: twin_probe_solves solves first, then (through its session:
// the same fit as in one call) the rest unless it trails the kept fit after as many solves by
// more than twin_abandon_ratio. `abandoned_after` > 0: given up after that many solves.
FitResult probe_twin(const SyncContext& ctx, SurfaceFitSetup& setup, const SurfaceFitState& st,
                     const LevelCandidate& twin, int& abandoned_after) {
  const SyncTuning& tu = ctx.tuning();
  const FitOptions& fo = setup.fo;
  const FitResult& fr = st.fit;
  const Positions& anchor = setup.starts[st.chosen];
  FitProblem problem{&twin.mesh_rows, twin.forward_rows, &twin.triangles, &anchor,
                     &setup.smoothing};
  // One solver for the probe and its continuation; one session, so its reverse term builds the
  // triangle adjacency once too.
  const std::unique_ptr<CageSolver> twin_solver = make_fit_solver(problem, fo);
  problem.solver = twin_solver.get();
  auto fit = [&](const Positions& from, const FitOptions& opt, FitSession* session) {
    return fit_surface(problem, from, ctx.surf, ctx.index, setup.field, ctx.suspect_vertices, opt,
                       session);
  };
  FitSession twin_session;
  FitOptions probe = fo;
  probe.max_iterations = std::min(fo.max_iterations, tu.twin_probe_solves);
  FitResult other = fit(anchor, probe, &twin_session);
  const auto k = static_cast<std::size_t>(other.iterations);
  // Not stopped on its own after the probe (a one-call fit would solve again here).
  const bool still_falling = other.iterations == probe.max_iterations && k >= 1 &&
                             other.best == other.iterations &&
                             other.residuals[k] < (1 - fo.min_improvement) * other.residuals[k - 1];
  if (still_falling && fo.max_iterations > probe.max_iterations) {
    const double kept_then = fr.residuals[std::min(k, fr.residuals.size() - 1)];
    if (other.residuals[k] > tu.twin_abandon_ratio * kept_then) {
      abandoned_after = other.iterations;
    } else {
      FitOptions rest = fo;
      rest.max_iterations = fo.max_iterations - probe.max_iterations;
      append_fit(other, fit(other.cage, rest, &twin_session));
    }
  }
  return other;
}

// The twin's surface of the kept fit's cage against the kept surface's (mean L1 to the
// suspect): near 1 where the suspect was made by the twin's rules (the kept fit could not
// follow it, both surfaces of its cage are about as far), large where it was made by the kept
// rules (the kept fit follows them, the twin's surface of its cage is far off).
double twin_surface_ratio(const SyncContext& ctx, const SparseRows& kept_rows,
                          const LevelCandidate& twin, const Positions& cage) {
  const SyncOptions& o = ctx.options;
  const double kept_l1 =
      mean_distance(kept_rows, cage, o.level_points, ctx.surf, ctx.index, ctx.suspect_vertices);
  const double twin_l1 = mean_distance(twin.mesh_rows, cage, o.level_points, ctx.surf, ctx.index,
                                       ctx.suspect_vertices);
  return kept_l1 > 0 ? twin_l1 / kept_l1 : std::numeric_limits<double>::infinity();
}

}  // namespace

// Tools that ignore the cage's creases and corners (OpenMesh, most importers) make the smooth
// surface of the same control points: the winner's untagged twin is fitted too, from the chosen
// pose, and the lower final residual (suspect units) wins — unless the surface ratio rules it
// out (SyncOptions::twin_skip_ratio; twin_surface_ratio).
void fit_untagged_twin(const SyncContext& ctx, const Registration& reg, SurfaceFitSetup& setup,
                       SurfaceFitState& st, SyncResult& res) {
  if (!tagged_reference(ctx.reference)) return;
  const LevelCandidate& win = setup.win;
  FitResult& fr = st.fit;
  const double pose_scale = reg.poses[st.chosen].s;
  LevelCandidate twin = make_candidate(untagged(ctx.reference), win.level, win.limit);
  twin.forward_rows = std::min(twin.forward_rows, win.forward_rows);  // level 3: level-2 children
  res.untagged_surface_ratio = twin_surface_ratio(ctx, win.mesh_rows, twin, fr.cage);
  res.tagged_residual = best_residual(fr) * pose_scale / ctx.side;
  if (res.untagged_surface_ratio > ctx.options.twin_skip_ratio) return;
  FitResult other = probe_twin(ctx, setup, st, twin, res.untagged_abandoned_after);
  const double mine = best_residual(fr);
  const double theirs = best_residual(other);
  res.untagged_residual = theirs * pose_scale / ctx.side;
  res.tagged_residual = mine * pose_scale / ctx.side;
  if (theirs < mine) {
    st.round_solves += fr.iterations;  // the tagged fit's solves, now not the kept one
    fr = std::move(other);
    res.level = win.name + " untagged";
    st.kept_untagged = true;
    // The residual told the surfaces apart (the suspect was made by the smooth rules): the
    // tagged fits are no candidates for the judge.
    st.stages.clear();
  }
}

void fit_family_twins(const SyncContext& ctx, const Registration& reg, SurfaceFitSetup& setup,
                      SurfaceFitState& st, SyncResult& res) {
  const LevelCandidate& win = setup.win;
  const double pose_scale = reg.poses[st.chosen].s;
  // The rows of the kept fit's surface: the winner's, or its untagged twin's when that won.
  std::unique_ptr<LevelCandidate> kept_twin;
  const SparseRows* kept_rows = &win.mesh_rows;
  if (st.kept_untagged) {
    kept_twin = std::make_unique<LevelCandidate>(
        make_candidate(untagged(ctx.reference), win.level, win.limit));
    kept_rows = &kept_twin->mesh_rows;
  }
  for (Family f : other_families(ctx.reference)) {
    // Loop's twin is not fitted: the other tool triangulated the marked cage, the mark flips the
    // shorter diagonal of near-square quads (62 of the helmet's 116 triangles), and with the
    // diagonals of the kept fit's cage the twin still trailed Catmull-Clark's untagged level 3
    // on the helmet's Loop copy (residual 4.7e-4 against 3.2e-4).
    if (f != Family::Bilinear) continue;
    const Cage fc = family_cage(ctx.reference, f);
    // The family's own level: the nearest of its levels 2 and 3 (and Loop's limit) to the
    // suspect, with the kept fit's cage (the family's level need not be the winner's).
    LevelCandidate twin;
    double twin_l1 = std::numeric_limits<double>::infinity();
    for (const auto& [level, limit] :
         std::vector<std::pair<int, bool>>{{2, false}, {3, false}, {2, true}}) {
      if (limit && f == Family::Bilinear) continue;  // bilinear has no limit of its own
      LevelCandidate c = make_candidate(fc, level, limit);
      if (level == 3)
        c.forward_rows = static_cast<Eigen::Index>(refined_vertex_counts(fc, 2)[2]);  // as "3"
      const double l1 = mean_distance(c.mesh_rows, st.fit.cage, ctx.options.level_points, ctx.surf,
                                      ctx.index, ctx.suspect_vertices);
      if (l1 < twin_l1) {
        twin_l1 = l1;
        twin = std::move(c);
      }
    }
    const double kept_l1 = mean_distance(*kept_rows, st.fit.cage, ctx.options.level_points,
                                         ctx.surf, ctx.index, ctx.suspect_vertices);
    SyncResult::FamilyTwin report;
    report.family = family_suffix(f) + 1;
    report.surface_ratio =
        kept_l1 > 0 ? twin_l1 / kept_l1 : std::numeric_limits<double>::infinity();
    report.level = twin.name;
    if (report.surface_ratio <= ctx.options.twin_skip_ratio) {
      FitResult other = probe_twin(ctx, setup, st, twin, report.abandoned_after);
      report.residual = best_residual(other) * pose_scale / ctx.side;
      bool better = best_residual(other) < best_residual(st.fit);
      if (better && ctx.options.judge) {
        report.judgements = {ctx.options.judge(other.cage), ctx.options.judge(st.fit.cage)};
        better = report.judgements.first >= report.judgements.second;
      }
      if (better) {
        st.round_solves += st.fit.iterations;
        st.fit = std::move(other);
        res.level = twin.name + family_suffix(f);
        st.stages.clear();
        kept_twin = std::make_unique<LevelCandidate>(std::move(twin));
        kept_rows = &kept_twin->mesh_rows;
        report.won = true;
      }
    }
    res.family_twins.push_back(report);
  }
}

void choose_judged_stage(std::vector<FitStage>& stages,
                         const std::function<double(const Positions&)>& judge, double floor,
                         double margin, FitResult& fr, SyncResult& res) {
  std::vector<double> judged;
  for (const FitStage& stage : stages) {
    judged.push_back(judge(stage.fit.cage));
    res.stage_judgements.emplace_back(stage.name, judged.back());
  }
  const std::size_t last = stages.size() - 1;
  std::size_t pick = last;
  for (std::size_t i = 0; i < last; ++i)
    if (judged[i] >= floor && judged[i] > judged[last] + margin &&
        (pick == last || judged[i] > judged[pick]))
      pick = i;
  if (pick == last) return;
  fr = std::move(stages[pick].fit);
  res.fit_stage = stages[pick].name;
}

}  // namespace cagemark::sync_detail
