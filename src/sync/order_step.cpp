// Step 1 of synchronise(): the vertex fit in OpenSubdiv's order (sync/steps.h).
#include <algorithm>
#include <cmath>
#include <limits>

#include "mesh/mesh.h"
#include "registration/transform.h"
#include "sync/steps.h"
#include "sync/vertex_match.h"

namespace cagemark::sync_detail {

// Step 1: the suspect's vertices in OpenSubdiv's order, at every level whose vertex count is the
// suspect's (refined or limit positions). No registration needed: rows·P = suspect is solved in
// the suspect's own frame (the rows sum to 1, so any pose is just another cage).
bool fit_vertices_in_order(const Cage& reference, const SurfaceMesh& surf, const SyncOptions& o,
                           SyncResult& res) {
  const std::size_t nsv = surf.num_vertices();
  const std::vector<std::size_t> counts = refined_vertex_counts(reference, kMaxRefinementLevel);
  const double side_s = bounding_box(surf.vertices).largest_side();
  const SyncTuning& tu = o.tuning;
  const double order_rms = tu.order_rms * side_s;
  VertexFit best;
  double best_rms = std::numeric_limits<double>::infinity();
  for (int level = 0; level <= kMaxRefinementLevel; ++level) {
    if (counts[static_cast<std::size_t>(level)] != nsv) continue;
    // Screen the refined and the limit positions of the reference first (positions only, far
    // cheaper than S): after Procrustes, the right variant leaves little more than the mark.
    std::vector<std::pair<double, bool>> screened;
    for (bool limit : {false, true}) {
      if (limit && (level == 0 || reference.tags.scheme == Scheme::Bilinear)) continue;
      const Positions X =
          level == 0
              ? reference.positions
              : refine_positions(reference, {reference.positions}, level, limit).positions.front();
      if (X.rows() != static_cast<Eigen::Index>(nsv)) continue;
      const double rms = std::sqrt((fit_similarity(X, surf.vertices).apply(X) - surf.vertices)
                                       .rowwise()
                                       .squaredNorm()
                                       .mean());
      res.vertex_attempts[make_candidate_name(level, limit) + " (order screen)"] = rms / side_s;
      if (rms <= order_rms) screened.emplace_back(rms, limit);
    }
    std::sort(screened.begin(), screened.end());
    // Both close (order_screen_ratio): deep levels, where refined and limit positions nearly
    // agree — fit both only while they still differ enough to matter (order_both_max_level).
    if (screened.size() == 2 && screened[1].first > tu.order_screen_ratio * screened[0].first)
      screened.pop_back();
    if (screened.size() == 2 && level > tu.order_both_max_level) {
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
      VertexFit f = fit_in_order(S, start, target, order_rms,
                                 o.prior_fraction * bounding_box(start).largest_side());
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

}  // namespace cagemark::sync_detail
