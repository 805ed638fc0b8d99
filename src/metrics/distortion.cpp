#include "metrics/distortion.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "core/error.h"
#include "mesh/mesh.h"
#include "metrics/closest_point.h"

namespace cagemark {
namespace {

constexpr std::uint32_t kNoTriangle = std::numeric_limits<std::uint32_t>::max();

// One incident triangle per vertex (kNoTriangle for vertices on no face). A sample's own
// triangle in the undisplaced surface is the natural start for its closest-point search.
std::vector<std::uint32_t> incident_triangle(const std::vector<std::array<std::uint32_t, 3>>& tris,
                                             std::size_t num_vertices) {
  std::vector<std::uint32_t> hint(num_vertices, kNoTriangle);
  for (std::uint32_t t = 0; t < tris.size(); ++t)
    for (auto v : tris[t])
      if (hint[v] == kNoTriangle) hint[v] = t;
  return hint;
}

double reference_side(const Positions& p, const char* what) {
  const double side = bounding_box(p).largest_side();
  if (!(side > 0) || !std::isfinite(side))
    throw InputError(std::string(what) +
                     " has zero or non-finite extent; distortion is measured "
                     "relative to its bounding-box size, which must be positive");
  return side;
}

// Distances of the samples (rows of `pts` whose on_surface entry is not kNoTriangle) to the
// indexed surface. The parallel loop only fills per-sample slots; the sums run serially in
// sample order so the result does not depend on the thread count.
Distortion measure(const Positions& pts, const std::vector<std::uint32_t>& on_surface,
                   const TriangleIndex& surface, bool use_hints, double side, int level) {
  const std::size_t n = static_cast<std::size_t>(pts.rows());
  std::vector<double> dist(n, -1.0);
  tbb::parallel_for(
      tbb::blocked_range<std::size_t>(0, n, 256), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
          if (on_surface[i] == kNoTriangle) continue;
          const Eigen::Vector3d q = pts.row(static_cast<Eigen::Index>(i)).transpose();
          dist[i] = (use_hints ? surface.closest(q, on_surface[i]) : surface.closest(q)).distance;
        }
      });
  Distortion d;
  d.level = level;
  double sum = 0, sum2 = 0;
  for (double x : dist) {
    if (x < 0) continue;
    const double rel = x / side;
    sum += rel;
    sum2 += rel * rel;
    d.linf = std::max(d.linf, rel);
    ++d.samples;
  }
  if (d.samples == 0)
    throw InputError("no vertex of the sampled mesh lies on a face; nothing to measure");
  d.l1 = sum / static_cast<double>(d.samples);
  d.l2 = std::sqrt(sum2 / static_cast<double>(d.samples));
  return d;
}

void check_indices(const Topology& t, const Positions& p, const char* what) {
  if (p.rows() != static_cast<Eigen::Index>(t.num_vertices))
    throw InputError(std::string(what) + " has " + std::to_string(p.rows()) + " positions for " +
                     std::to_string(t.num_vertices) + " vertices; they must match");
  if (!p.allFinite()) throw InputError(std::string(what) + " has non-finite coordinates");
  if (t.num_faces() == 0) throw InputError(std::string(what) + " has no faces; it needs a surface");
  for (auto v : t.face_vertices)
    if (v >= t.num_vertices)
      throw InputError(std::string(what) + " has a face that references vertex " +
                       std::to_string(v) + " of " + std::to_string(t.num_vertices));
}

// Distortion of the refined marked vertices `pm` against the refined original surface `po`
// (and back when symmetric); both on `topology`, the refined mesh shared by the two cages.
Distortion distortion_of(Positions po, Positions pm, const Topology& topology, double side,
                         int level, bool symmetric) {
  auto tris = fan_triangulate(topology);
  const auto hint = incident_triangle(tris, static_cast<std::size_t>(po.rows()));
  if (!symmetric) {
    // Every query carries a hint (its own triangle before displacement): no kd-tree needed.
    // The index takes po and tris over (fresh memory is the main cost at these sizes).
    const TriangleIndex original_surface(std::move(po), std::move(tris), /*accelerate=*/false);
    return measure(pm, hint, original_surface, true, side, level);
  }
  Distortion d;
  {
    const TriangleIndex original_surface(po, tris, false);
    d = measure(pm, hint, original_surface, true, side, level);
  }
  const TriangleIndex marked_surface(std::move(pm), std::move(tris), false);
  const Distortion back = measure(po, hint, marked_surface, true, side, level);
  d.l1 = std::max(d.l1, back.l1);
  d.l2 = std::max(d.l2, back.l2);
  d.linf = std::max(d.linf, back.linf);
  return d;
}

void check_cages(const Positions& original, const Positions& marked, Eigen::Index vertices) {
  if (original.rows() != vertices || marked.rows() != vertices)
    throw InputError("distortion: the original (" + std::to_string(original.rows()) +
                     ") and marked (" + std::to_string(marked.rows()) +
                     ") cages must both have the cage's " + std::to_string(vertices) +
                     " vertices; they must share one topology");
  if (!original.allFinite() || !marked.allFinite())
    throw InputError("distortion: cage positions must be finite numbers");
}

}  // namespace

Distortion surface_distortion(const Refinement& r, const Positions& original,
                              const Positions& marked, bool symmetric) {
  check_cages(original, marked, r.S.cols());
  const double side = reference_side(original, "the original cage");
  // One S for both cages: they share topology and tags, only positions differ.
  return distortion_of(apply(r, original), apply(r, marked), r.topology, side, r.level, symmetric);
}

Distortion surface_distortion(const Cage& original, const Positions& marked, int level,
                              bool symmetric) {
  check_cages(original.positions, marked, static_cast<Eigen::Index>(original.num_vertices()));
  const double side = reference_side(original.positions, "the original cage");
  // Both cages go through one OpenSubdiv pass together (same topology and tags). Without an S
  // to keep, this skips building it: ~1/3 less fresh memory, which dominates the cost here.
  RefinedPositions rp = refine_positions(original, {original.positions, marked}, level);
  return distortion_of(std::move(rp.positions[0]), std::move(rp.positions[1]), rp.topology, side,
                       level, symmetric);
}

Distortion mesh_distance(const Topology& a, const Positions& pa, const Topology& b,
                         const Positions& pb) {
  check_indices(a, pa, "mesh A");
  check_indices(b, pb, "mesh B");
  const double side = reference_side(pb, "mesh B");
  // No correspondence between A and B: let CGAL's kd-tree find each query's start.
  const TriangleIndex surface(pb, fan_triangulate(b), /*accelerate=*/true);
  const auto on_face = incident_triangle(fan_triangulate(a), static_cast<std::size_t>(pa.rows()));
  return measure(pa, on_face, surface, false, side, 0);
}

}  // namespace cagemark
