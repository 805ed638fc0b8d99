#pragma once
/// \file vertex_match.h
/// Mutual nearest neighbours between refined reference vertices and suspect vertices: the test
/// and the targets of synchronise()'s vertex refinement (step 4 in synchronise.h).
#include <array>
#include <cstdint>
#include <vector>

#include "mesh/cage.h"
#include "registration/point_index.h"
#include "subdiv/subdivide.h"

namespace cagemark {

struct VertexMatch {
  Positions targets;               ///< #samples by 3: the matched suspect vertex (or the sample)
  std::vector<std::uint8_t> used;  ///< 1 where sample k and its suspect vertex are mutual nearest
  double fraction = 0;             ///< share of samples matched
  double rms = 0;                  ///< RMS distance of the matched pairs (units of the inputs)
};

/// For every row of `samples` (#K by 3) its nearest suspect vertex j (from `suspect_index`), kept
/// when sample k is in turn the nearest sample to j and j is nearer than `ratio` × the distance
/// to the second-nearest suspect vertex (1 = no ratio test). Deterministic.
VertexMatch mutual_nearest(const Positions& samples, const PointIndex& suspect_index,
                           double ratio = 1.0);

/// Median distance from each row of `points` to its nearest other row (0 for fewer than 2 rows).
double median_spacing(const Positions& points);

/// Grows a vertex correspondence from seed matches over the two meshes' edges: from a matched
/// pair (r, s), each unmatched refined neighbour r' is predicted at s + (X_r' − X_r) — relative
/// positions survive a smooth displacement such as the mark far better than absolute ones — and
/// takes the suspect neighbour of s nearest to that prediction when it is unambiguous (still
/// unmatched, nearer than half the second nearest and than a quarter of the edge). Returns the
/// suspect vertex of each refined vertex (kNoMatch where none). `seeds`: VertexMatch from
/// mutual_nearest.
constexpr std::uint32_t kNoMatch = 0xffffffffu;
std::vector<std::uint32_t> propagate_matches(
    const Positions& refined, const std::vector<std::array<std::uint32_t, 3>>& refined_triangles,
    const Positions& suspect, const std::vector<std::array<std::uint32_t, 3>>& suspect_triangles,
    const VertexMatch& seeds, const PointIndex& suspect_index);

/// Point-to-point fit of a cage to suspect vertices that ARE its refined vertices (an exact
/// subdivision, triangulated or not, on the refined or the limit surface, maybe noised): rounds
/// of seed matching (mutual, unambiguous nearest neighbours), propagation over the edges
/// (propagate_matches), and a least-squares solve of rows·P onto the matched vertices
/// (fit_vertices), until the match stops growing and the RMS stops falling (at most
/// `max_rounds`). Accepted when at least `min_fraction` of the rows are matched by mutual nearest
/// neighbours at the end and their RMS is below `max_rms_ratio` × the median spacing of the
/// refined vertices — then nearest neighbours are the true correspondents. Failing that (and
/// when `refit`), refit_vertices.
struct VertexFit {
  bool accepted = false;
  Positions cage;           ///< #n by 3, units of the inputs
  std::vector<double> rms;  ///< matched RMS after each solve (units of the inputs)
  double fraction = 0;      ///< final matched share
  double spacing = 0;       ///< median spacing of the refined vertices at the end
  int rounds = 0;           ///< solves performed
};
VertexFit fit_to_vertices(const SparseRows& rows,
                          const std::vector<std::array<std::uint32_t, 3>>& refined_triangles,
                          const Positions& start, const Positions& suspect,
                          const std::vector<std::array<std::uint32_t, 3>>& suspect_triangles,
                          const PointIndex& suspect_index, int max_rounds = 8,
                          double min_fraction = 0.9, double max_rms_ratio = 0.02,
                          bool refit = true);

/// For a fit that matched at least `min_fraction` but was not accepted: iteratively reweighted
/// refits on pairs grown over the edges (vertices another implementation refines by other rules,
/// e.g. boundaries, weigh next to nothing once the rest coincide); accepted when at least 3/4 of
/// the rows coincide within 3 × their median distance, RMS below `max_rms_ratio` × the spacing
/// (`fraction` is then that share). Does nothing to an accepted fit.
void refit_vertices(const SparseRows& rows,
                    const std::vector<std::array<std::uint32_t, 3>>& refined_triangles,
                    const Positions& suspect,
                    const std::vector<std::array<std::uint32_t, 3>>& suspect_triangles,
                    const PointIndex& suspect_index, double min_fraction, double max_rms_ratio,
                    VertexFit& f);

/// The suspect keeps OpenSubdiv's vertex order (row k of `suspect` is refined vertex k, as
/// OpenSubdiv-based tools write them, triangulated or not): one least-squares solve of
/// rows·P onto the suspect's rows. Accepted when there are as many rows as suspect vertices and
/// the RMS residual is below `max_rms` (a wrong order leaves residuals of the object's size;
/// noise leaves its own size). When the residual shows noise σ (per coordinate), a second solve
/// adds the Gaussian prior λ = (σ / prior)² towards `start` (FitOptions::prior_amplitude; 0 =
/// off). `spacing` is left 0.
VertexFit fit_in_order(const SparseRows& rows, const Positions& start, const Positions& suspect,
                       double max_rms, double prior = 0);

}  // namespace cagemark
