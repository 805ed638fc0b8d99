#include "lod/resample.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"
#include "mesh/mesh.h"
#include "metrics/closest_point.h"
#include "registration/icp.h"
#include "registration/point_index.h"

namespace cagemark {

namespace {

/// Shortest edge at every vertex (infinity for a vertex without edges).
std::vector<double> shortest_edges(const Topology& t, const Positions& p) {
  std::vector<double> h(t.num_vertices, std::numeric_limits<double>::infinity());
  for (const auto& [a, b] : unique_edges(t)) {
    const double d = (p.row(a) - p.row(b)).norm();
    h[a] = std::min(h[a], d);
    h[b] = std::min(h[b], d);
  }
  return h;
}

/// Suspect vertex of every reference vertex (-1: none): mutual nearest within the bound.
std::vector<int> pair_survivors(const PointIndex& ref_index, const Positions& moved,
                                const std::vector<double>& h, double fraction) {
  const std::size_t nr = ref_index.size();
  std::vector<int> of_ref(nr, -1);
  std::vector<double> best(nr, std::numeric_limits<double>::infinity());
  for (Eigen::Index s = 0; s < moved.rows(); ++s) {
    const PointIndex::Neighbour n = ref_index.nearest(moved.row(s).transpose());
    const double d = std::sqrt(n.squared_distance);
    if (d > fraction * h[n.index] || d >= best[n.index]) continue;
    best[n.index] = d;
    of_ref[n.index] = static_cast<int>(s);
  }
  return of_ref;
}

}  // namespace

ResampleResult resample_coarse(const Cage& reference, const Topology& st, const Positions& sp,
                               const ResampleOptions& o, const MarkBand& band) {
  ResampleResult r;
  const std::size_t nr = reference.num_vertices(), ns = static_cast<std::size_t>(sp.rows());
  if (ns < 4 || st.num_faces() == 0) {
    r.reason = "the suspect has too few vertices or no faces to resample";
    return r;
  }
  if (static_cast<double>(ns) > o.max_vertex_ratio * static_cast<double>(nr)) {
    r.reason = "the suspect is not coarser than the cage";
    return r;
  }
  if (!sp.allFinite() || st.num_vertices != ns ||
      std::any_of(st.face_vertices.begin(), st.face_vertices.end(),
                  [&](std::uint32_t v) { return v >= ns; })) {
    r.reason =
        "the suspect's faces or coordinates are not a mesh (indices out of range or non-finite "
        "values)";
    return r;
  }
  const Positions& ref = reference.positions;
  const double side = bounding_box(ref).largest_side();
  const std::vector<double> h = shortest_edges(reference.topology, ref);
  const PointIndex ref_index(ref);

  r.pose = align_icp(sp, ref).transform;
  Positions moved = r.pose.apply(sp);
  std::vector<int> of_ref = pair_survivors(ref_index, moved, h, o.pair_fraction);
  for (int round = 0; round < o.pose_refits; ++round) {
    std::vector<Eigen::Index> rows_s, rows_r;
    for (std::size_t v = 0; v < nr; ++v)
      if (of_ref[v] >= 0) {
        rows_s.push_back(of_ref[v]);
        rows_r.push_back(static_cast<Eigen::Index>(v));
      }
    if (rows_s.size() < 6) break;
    Positions from(static_cast<Eigen::Index>(rows_s.size()), 3),
        to(static_cast<Eigen::Index>(rows_s.size()), 3);
    for (std::size_t i = 0; i < rows_s.size(); ++i) {
      from.row(static_cast<Eigen::Index>(i)) = sp.row(rows_s[i]);
      to.row(static_cast<Eigen::Index>(i)) = ref.row(rows_r[i]);
    }
    r.pose = fit_similarity(from, to);
    moved = r.pose.apply(sp);
    of_ref = pair_survivors(ref_index, moved, h, o.pair_fraction);
  }

  double sum = 0;
  for (Eigen::Index s = 0; s < moved.rows(); ++s)
    sum += ref_index.nearest(moved.row(s).transpose()).squared_distance;
  r.rms = std::sqrt(sum / static_cast<double>(ns)) / side;
  if (!(r.rms <= o.max_rms)) {
    r.reason = "the suspect's vertices do not lie on the reference after registration (RMS " +
               std::to_string(r.rms) + " of the bounding box)";
    return r;
  }
  const TriangleIndex reference_surface(ref, fan_triangulate(reference.topology));
  double sum_surface = 0;
  for (Eigen::Index s = 0; s < moved.rows(); ++s) {
    const double d = reference_surface.closest(moved.row(s).transpose()).distance;
    sum_surface += d * d;
  }
  r.surface_rms = std::sqrt(sum_surface / static_cast<double>(ns)) / side;
  if (!(r.surface_rms <= o.max_surface_rms)) {
    r.reason =
        "the suspect's vertices do not lie on the reference's surface after registration (RMS " +
        std::to_string(r.surface_rms) + " of the bounding box)";
    return r;
  }
  const TriangleIndex surface(moved, fan_triangulate(st));
  r.cage.resize(static_cast<Eigen::Index>(nr), 3);
  Eigen::VectorXd weights(static_cast<Eigen::Index>(nr));
  for (std::size_t v = 0; v < nr; ++v) {
    const Eigen::Index row = static_cast<Eigen::Index>(v);
    if (of_ref[v] >= 0) {
      r.cage.row(row) = moved.row(of_ref[v]);
      weights[row] = 1;
      ++r.survivors;
    } else {
      r.cage.row(row) = surface.closest(ref.row(row).transpose()).point.transpose();
      weights[row] = o.projected_weight;
      ++r.projected;
    }
  }
  if (!band.empty()) {
    r.cage = band_fill(ref, r.cage, weights, band, o.ridge);
    r.filled = true;
  }
  r.ok = true;
  return r;
}

}  // namespace cagemark
