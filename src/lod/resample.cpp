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

/// Uniform scale and translation mapping the bounding box of `from` onto that of `to`.
Similarity box_pose(const Positions& from, const Positions& to) {
  const BoundingBox a = bounding_box(from), b = bounding_box(to);
  Similarity p;
  p.s = a.largest_side() > 0 ? b.largest_side() / a.largest_side() : 1.0;
  p.t = b.center() - p.s * a.center();
  return p;
}

/// A pose refitted on its pairs, the suspect moved by it, and the pairs.
struct Posed {
  Similarity pose;
  Positions moved;
  std::vector<int> of_ref;
  std::size_t pairs = 0;
};

/// From `start`: pair, then refit the pose on the pairs' Procrustes fit (the ICP pose is biased
/// by the vertices that have no partner, the pairs' fit is not) and pair again, pose_refits times.
Posed refit_pose(const Similarity& start, const Positions& sp, const Positions& ref,
                 const PointIndex& ref_index, const std::vector<double>& h,
                 const ResampleOptions& o) {
  Posed p;
  p.pose = start;
  p.moved = p.pose.apply(sp);
  p.of_ref = pair_survivors(ref_index, p.moved, h, o.pair_fraction);
  for (int round = 0; round < o.pose_refits; ++round) {
    std::vector<Eigen::Index> rows_s, rows_r;
    for (std::size_t v = 0; v < p.of_ref.size(); ++v)
      if (p.of_ref[v] >= 0) {
        rows_s.push_back(p.of_ref[v]);
        rows_r.push_back(static_cast<Eigen::Index>(v));
      }
    if (rows_s.size() < 6) break;
    Positions from(static_cast<Eigen::Index>(rows_s.size()), 3),
        to(static_cast<Eigen::Index>(rows_s.size()), 3);
    for (std::size_t i = 0; i < rows_s.size(); ++i) {
      from.row(static_cast<Eigen::Index>(i)) = sp.row(rows_s[i]);
      to.row(static_cast<Eigen::Index>(i)) = ref.row(rows_r[i]);
    }
    p.pose = fit_similarity(from, to);
    p.moved = p.pose.apply(sp);
    p.of_ref = pair_survivors(ref_index, p.moved, h, o.pair_fraction);
  }
  p.pairs = static_cast<std::size_t>(
      std::count_if(p.of_ref.begin(), p.of_ref.end(), [](int v) { return v >= 0; }));
  return p;
}

/// Every reference vertex's measurement: its survivor where it has one (weight 1), else the
/// closest point of the suspect's surface to `at`'s row (weight `projected_weight`).
Positions measured_cage(const Positions& at, const Positions& moved, const TriangleIndex& surface,
                        const std::vector<int>& of_ref, double projected_weight,
                        Eigen::VectorXd& weights) {
  Positions cage(at.rows(), 3);
  weights.resize(at.rows());
  for (Eigen::Index v = 0; v < at.rows(); ++v) {
    const int s = of_ref[static_cast<std::size_t>(v)];
    cage.row(v) = s >= 0 ? Eigen::RowVector3d(moved.row(s))
                         : Eigen::RowVector3d(surface.closest(at.row(v).transpose()).point);
    weights[v] = s >= 0 ? 1.0 : projected_weight;
  }
  return cage;
}

/// The distinct poses worth resampling at, most pairs first: ICP's winner and runner-ups
/// (near-symmetries), no move at all (a level of detail usually keeps the asset's frame, and ICP
/// may slide a shape with near-symmetries — a pair of wheels turned about their axle — off it by
/// a fraction of an edge, which pairs no vertex with its own), and the bounding box mapped onto
/// the reference's (a quantised copy — gltfpack, KHR_mesh_quantization — sits in grid units).
/// Each is refitted on its pairs; those with at least alternative_pairs × the best's pairs are
/// kept, at most max_poses.
std::vector<Posed> candidate_poses(const Positions& sp, const Positions& ref,
                                   const PointIndex& ref_index, const std::vector<double>& h,
                                   const ResampleOptions& o) {
  IcpOptions icp_options;
  icp_options.alternative_ratio = o.icp_alternative_ratio;
  icp_options.max_alternatives = o.icp_alternatives;
  const IcpResult icp = align_icp(sp, ref, icp_options);
  std::vector<Similarity> starts = {icp.transform, Similarity{}, box_pose(sp, ref)};
  for (const IcpResult::Alternative& a : icp.alternatives) starts.push_back(a.transform);
  std::vector<Posed> all;
  all.reserve(starts.size());
  for (const Similarity& start : starts) all.push_back(refit_pose(start, sp, ref, ref_index, h, o));
  std::stable_sort(all.begin(), all.end(),
                   [](const Posed& a, const Posed& b) { return a.pairs > b.pairs; });
  const double side = bounding_box(ref).largest_side();
  std::vector<Posed> kept;
  for (Posed& p : all) {
    if (kept.size() >= static_cast<std::size_t>(o.max_poses)) break;
    if (!kept.empty() && static_cast<double>(p.pairs) <
                             o.alternative_pairs * static_cast<double>(kept.front().pairs))
      break;
    // Two starts that converged to one pose: the same pairs and a vertex moved by a rounding.
    const bool seen = std::any_of(kept.begin(), kept.end(), [&](const Posed& k) {
      return k.of_ref == p.of_ref && (k.moved - p.moved).rowwise().norm().maxCoeff() < 1e-6 * side;
    });
    if (!seen) kept.push_back(std::move(p));
  }
  return kept;
}

/// The projections' weight against the survivors' 1 from how far each kind lies from the fitted
/// cage (inverse variances): a simplifier that keeps its survivors where they were (meshoptimizer,
/// halfedge collapses) leaves them on the fit and the projections far off it, so `floor`; one
/// that moves every kept vertex to a quadric optimum (Blender-style decimation) leaves both kinds
/// off by the same chordal error, so up to 1.
double residual_weight(const Positions& measured, const Positions& fitted,
                       const std::vector<int>& of_ref, double floor) {
  double survivors = 0, projected = 0;
  std::size_t ns = 0, np = 0;
  for (Eigen::Index v = 0; v < measured.rows(); ++v) {
    const double d = (measured.row(v) - fitted.row(v)).squaredNorm();
    if (of_ref[static_cast<std::size_t>(v)] >= 0) {
      survivors += d;
      ++ns;
    } else {
      projected += d;
      ++np;
    }
  }
  if (ns == 0 || np == 0 || !(projected > 0)) return floor;
  const double ratio =
      (survivors / static_cast<double>(ns)) / (projected / static_cast<double>(np));
  return std::clamp(ratio, floor, 1.0);
}

/// The cage at one pose: survivors and projections, band-filled when a band is given.
ResampledCandidate finish(const Posed& posed, const Positions& ref, const Topology& st,
                          const std::vector<double>& h, const MarkBand& band,
                          const ResampleOptions& o, Positions* unfilled = nullptr) {
  ResampledCandidate c;
  c.pose = posed.pose;
  const TriangleIndex surface(posed.moved, fan_triangulate(st));
  std::vector<int> of_ref = posed.of_ref;
  Eigen::VectorXd weights;
  double projected_weight = o.projected_weight;
  Positions measured = measured_cage(ref, posed.moved, surface, of_ref, projected_weight, weights);
  c.cage = measured;
  if (unfilled) *unfilled = measured;
  if (!band.empty()) {
    c.filled = true;
    c.cage = band_fill(ref, measured, weights, band, o.ridge);
    // The fitted cage predicts where the mark put every vertex: pairs whose mark moved them
    // further than the pairing bound (short edges, a strong mark) are found against it.
    for (int round = 0; round < o.fill_rounds; ++round) {
      projected_weight = residual_weight(measured, c.cage, of_ref, o.projected_weight);
      const Positions predicted = c.cage;
      of_ref = pair_survivors(PointIndex(predicted), posed.moved, h, o.pair_fraction);
      measured = measured_cage(predicted, posed.moved, surface, of_ref, projected_weight, weights);
      c.cage = band_fill(ref, measured, weights, band, o.ridge);
    }
  }
  for (int v : of_ref) (v >= 0 ? c.survivors : c.projected) += 1;
  return c;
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

  std::vector<Posed> poses = candidate_poses(sp, ref, ref_index, h, o);
  const Posed& best = poses.front();
  r.pose = best.pose;
  const Positions& moved = best.moved;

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
  ResampledCandidate unfilled;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    ResampledCandidate c = finish(poses[k], ref, st, h, band, o, k == 0 ? &unfilled.cage : nullptr);
    if (k == 0) {
      r.cage = std::move(c.cage);
      r.survivors = c.survivors;
      r.projected = c.projected;
      r.filled = c.filled;
      unfilled.pose = c.pose;
      unfilled.survivors = poses[0].pairs;
      unfilled.projected = nr - poses[0].pairs;
    } else {
      r.alternatives.push_back(std::move(c));
    }
  }
  // The best pose's cage as measured, unfilled: where the simplifier moved every kept vertex to
  // a quadric optimum (no survivor is exact) the projections, all of them, may read the band
  // better than the fit does.
  if (!band.empty()) r.alternatives.push_back(std::move(unfilled));
  r.ok = true;
  return r;
}

}  // namespace cagemark
