#include "sync/synchronise.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/error.h"
#include "mesh/mesh.h"
#include "registration/icp.h"
#include "sync/sampling.h"
#include "sync/surface.h"
#include "sync/vertex_match.h"

namespace cagemark {

namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

constexpr std::uint64_t kSuspectSeed = 0x73796e632d737573ULL;    // "sync-sus"
constexpr std::uint64_t kReferenceSeed = 0x73796e632d726566ULL;  // "sync-ref"

double mean_edge(const Positions& p, const std::vector<std::array<std::uint32_t, 3>>& tris) {
  double s = 0;
  for (const auto& t : tris)
    for (int k = 0; k < 3; ++k)
      s += (p.row(t[static_cast<std::size_t>(k)]) - p.row(t[static_cast<std::size_t>((k + 1) % 3)])).norm();
  return tris.empty() ? 0.0 : s / static_cast<double>(3 * tris.size());
}

// Step 1: suspect → reference pose against one candidate surface. The identity and the
// principal-axes starts settle unmoved and most moved suspects; the full moment search (sign
// flips, sweeps for symmetric shapes) runs only when neither fits to within `accept`.
Similarity initial_registration(const Positions& moving, const Positions& fixed, double accept) {
  IcpOptions search;
  search.tolerance = 1e-7;  // the fit refines the pose further; no need to creep to 1e-10
  IcpOptions quick = search;
  quick.try_sign_flips = false;
  const IcpResult r = align_icp(moving, fixed, quick);
  if (r.rms <= accept) return r.transform;
  const IcpResult full = align_icp(moving, fixed, search);
  return full.rms < r.rms ? full.transform : r.transform;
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
  if (!vertex_attempts.empty()) j["vertex_attempts"] = vertex_attempts;
  nlohmann::json s = nlohmann::json::object();
  for (const auto& c : scores) s[c.name] = c.mean_l1;
  j["level_scores"] = s;
  const double deg = rotation_angle(registration.R) * 180.0 / 3.14159265358979323846;
  j["registration"] = {{"scale", registration.s},
                       {"rotation_deg", deg},
                       {"translation", {registration.t.x(), registration.t.y(), registration.t.z()}}};
  j["timings_ms"] = timings_ms;
  return j;
}

SyncResult synchronise(const Cage& reference, const Topology& st, const Positions& sp, const SyncOptions& o) {
  const auto t_start = Clock::now();
  SyncResult res;
  const double side = bounding_box(reference.positions).largest_side();
  if (!(side > 0)) throw InputError("the reference cage has zero extent; it cannot be synchronised");

  auto t0 = Clock::now();
  const SurfaceMesh surf = make_surface(st, sp);
  // Every footpoint search starts from a face of the nearest suspect vertex, so the AABB tree
  // needs no kd-tree acceleration of its own.
  const TriangleIndex index(surf.vertices, surf.triangles, /*accelerate=*/false);
  const PointIndex suspect_vertices(surf.vertices);
  std::vector<LevelCandidate> cands = level_candidates(reference, o.max_level, o.try_limit);
  res.timings_ms["prepare"] = ms_since(t0);

  // ---- 1. registration against the level-2 surface ----------------------------------------
  t0 = Clock::now();
  std::size_t base = cands.size() - 1;
  for (std::size_t c = 0; c < cands.size(); ++c)
    if (cands[c].name == "2") base = c;
  const Positions base_points = cands[base].mesh_rows * reference.positions;
  const Positions fixed = area_samples(base_points, cands[base].triangles, o.reference_points, kReferenceSeed);
  const Positions moving = area_samples(surf.vertices, surf.triangles, o.registration_points, kSuspectSeed);
  // An aligned suspect lies within ~the spacing of the target samples (plus the mark).
  const double spacing = std::sqrt(total_area(base_points, cands[base].triangles) /
                                   static_cast<double>(o.reference_points));
  res.registration = initial_registration(moving, fixed, std::max(0.01 * side, 1.5 * spacing));
  res.timings_ms["registration"] = ms_since(t0);

  const Similarity back = res.registration.inverse();
  const double to_rel = res.registration.s / side;  // suspect units -> fraction of the bbox side
  const Positions start = back.apply(reference.positions);

  // ---- 2. vertex fit: the suspect's vertices are a refinement's vertices --------------------
  t0 = Clock::now();
  if (o.vertex_refinement) {
    const double nsv = static_cast<double>(surf.num_vertices());
    VertexFit best;
    std::string best_mode;
    // Same count and OpenSubdiv's order first: exact, cheap, and it survives noise. Refined and
    // limit positions of one level both qualify; the smaller residual tells them apart.
    const double order_rms = 0.02 * side / res.registration.s;
    double best_rms = std::numeric_limits<double>::infinity();
    auto in_order = [&](const SparseRows& rows, const std::string& name) {
      VertexFit f = fit_in_order(rows, start, surf.vertices, order_rms, o.prior_fraction * side / res.registration.s);
      if (f.rounds == 0) return;
      res.vertex_attempts[name + " (order)"] = f.rms.back() * to_rel;
      if (f.accepted && f.rms.back() < best_rms) {
        best_rms = f.rms.back();
        best = std::move(f);
        best_mode = "vertex order";
        res.level = name;
      }
    };
    for (const LevelCandidate& c : cands) {
      if (c.mesh_rows.rows() != static_cast<Eigen::Index>(surf.num_vertices())) continue;
      in_order(c.mesh_rows, c.name);
      if (!c.limit && c.name != "cage" && c.level != 2) in_order(refine(reference, c.level, true).S, "limit " + c.name);
    }
    // Otherwise nearest neighbours grown over the edges (relabelled or re-exported vertices).
    auto matched = [&](const SparseRows& rows, const LevelCandidate& c, const std::string& name) {
      VertexFit f = fit_to_vertices(rows, c.triangles, start, surf.vertices, surf.triangles, suspect_vertices,
                                    8, o.match_fraction);
      res.vertex_attempts[name + " (match)"] = f.fraction;
      if (f.accepted) {
        best = std::move(f);
        best_mode = "vertex match";
        res.level = name;
      }
    };
    for (const LevelCandidate& c : cands) {
      if (best.accepted) break;
      const double nr = static_cast<double>(c.mesh_rows.rows());
      if (std::abs(nsv - nr) > o.vertex_count_tolerance * nr) continue;
      matched(c.mesh_rows, c, c.name);
      // Tools that put refined vertices on the limit surface (the level-2 one is a candidate).
      if (!c.limit && c.level != 2 && c.name != "cage" && !best.accepted)
        matched(refine(reference, c.level, true).S, c, "limit " + c.name);
    }
    if (best.accepted) {
      res.mode = best_mode;
      res.matched_fraction = best.fraction;
      res.iterations = best.rounds;
      for (double r : best.rms) res.vertex_residuals.push_back(r * to_rel);
      res.residuals = res.vertex_residuals;
      res.cage = res.registration.apply(best.cage);
      res.timings_ms["vertices"] = ms_since(t0);
      res.timings_ms["total"] = ms_since(t_start);
      return res;
    }
  }
  res.timings_ms["vertices"] = ms_since(t0);

  // ---- 3. level detection: a short fit of every smooth candidate ----------------------------
  // The mean L1 distance of the paper, measured after two fitting iterations: by then the pose
  // left over from registration and the mark itself are largely fitted away, and what remains is
  // the mismatch between the candidate's surface and the suspect's (shrinkage of a wrong level).
  t0 = Clock::now();
  const double radius_floor = 2.0 * surf.mean_edge_length;
  FitOptions fit_options = o.fit;
  if (fit_options.prior_amplitude <= 0 && o.prior_fraction > 0)
    fit_options.prior_amplitude = o.prior_fraction * side / res.registration.s;
  std::vector<CurvatureField> fields;
  fields.reserve(cands.size());
  std::vector<FitResult> short_fits(cands.size());
  std::size_t winner = cands.size(), level1 = cands.size();
  for (std::size_t c = 0; c < cands.size(); ++c) {
    LevelScore s;
    s.name = cands[c].name;
    s.registration = res.registration;
    if (cands[c].name == "cage") {  // only ever chosen by its vertices (step 2)
      s.mean_l1 = std::numeric_limits<double>::infinity();
      res.scores.push_back(s);
      fields.emplace_back(surf, std::max(radius_floor, 1e-300));
      continue;
    }
    const Positions cp = cands[c].mesh_rows * start;
    fields.emplace_back(surf, std::max(radius_floor, o.curvature_radius * mean_edge(cp, cands[c].triangles)));
    FitOptions quick = fit_options;
    quick.max_iterations = 2;
    quick.min_improvement = -1;  // always both iterations
    short_fits[c] = fit_surface(cands[c].rows, start, surf, index, fields[c], quick, &suspect_vertices);
    s.mean_l1 = short_fits[c].mean_residuals[static_cast<std::size_t>(short_fits[c].best)] * to_rel;
    res.scores.push_back(s);
    if (!o.force_level.empty()) {
      if (cands[c].name == o.force_level) winner = c;
    } else if (cands[c].name == "1") {
      level1 = c;
    } else if (winner == cands.size() || s.mean_l1 < res.scores[winner].mean_l1) {
      winner = c;
    }
  }
  // One subdivision only when it is clearly better: with 4x fewer samples it fits any surface
  // more easily, and real suspects are mostly two or more levels deep (paper: l0 = 2).
  if (o.force_level.empty() && level1 < cands.size() &&
      (winner == cands.size() || res.scores[level1].mean_l1 < 0.5 * res.scores[winner].mean_l1))
    winner = level1;
  if (winner == cands.size())
    throw UsageError("unknown synchronisation level '" + o.force_level + "' (expected 1, 2, 3 or limit)");
  const LevelCandidate& win = cands[winner];
  res.level = win.name;
  res.timings_ms["levels"] = ms_since(t0);

  // ---- 4. surface fit of the winner to convergence ------------------------------------------
  t0 = Clock::now();
  const FitResult& first = short_fits[winner];
  for (std::size_t i = 0; i < first.residuals.size(); ++i) res.residuals.push_back(first.residuals[i] * to_rel);
  res.iterations = first.iterations;
  FitOptions fo = fit_options;
  fo.max_iterations = std::max(0, o.fit.max_iterations - first.iterations);
  const FitResult fr = fit_surface(win.rows, first.cage, surf, index, fields[winner], fo, &suspect_vertices);
  for (std::size_t i = 1; i < fr.residuals.size(); ++i) res.residuals.push_back(fr.residuals[i] * to_rel);
  res.iterations += fr.iterations;
  const Positions cage = fr.cage;
  res.mode = "surface";
  res.timings_ms["fit"] = ms_since(t0);

  res.cage = res.registration.apply(cage);
  res.timings_ms["total"] = ms_since(t_start);
  return res;
}

}  // namespace cagemark
