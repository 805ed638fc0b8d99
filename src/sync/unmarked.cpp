// Early rejection of an unmarked copy of the reference (sync/steps.h, check_unmarked): before the
// full registration, the unmarked reference surface at a quick pose is compared with the
// suspect; a suspect that follows it far more closely than the recorded mark moves it is not
// marked, and the search stops.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <tuple>

#include "registration/initial_pose.h"
#include "sync/pose_search.h"
#include "sync/steps.h"

namespace cagemark::sync_detail {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kCapShare = 0.02;  // distances capped at 2 % of the side, as the turn sweep's

// Unit vertex normals (area-weighted) of a triangle mesh.
Positions mesh_normals(const Positions& p, const std::vector<std::array<std::uint32_t, 3>>& tris) {
  Positions n = Positions::Zero(p.rows(), 3);
  for (const auto& t : tris) {
    const Eigen::Vector3d a = p.row(t[0]), b = p.row(t[1]), c = p.row(t[2]);
    const Eigen::RowVector3d f = (b - a).cross(c - a).transpose();
    for (std::uint32_t v : t) n.row(v) += f;
  }
  for (Eigen::Index i = 0; i < n.rows(); ++i) {
    const double l = n.row(i).norm();
    if (l > 0) n.row(i) /= l;
  }
  return n;
}

}  // namespace

double mark_surface_displacement(const LevelCandidate& c, const Positions& reference,
                                 const Positions& marked, std::size_t count) {
  const Positions surface = c.mesh_rows * reference;
  const Positions moved = c.mesh_rows * marked;
  const Positions normals = mesh_normals(surface, c.triangles);
  const Eigen::Index n = surface.rows(),
                     k = std::min<Eigen::Index>(n, static_cast<Eigen::Index>(count));
  double s = 0;
  for (Eigen::Index i = 0; i < k; ++i) {  // the rows mean_distance measures (an even stride)
    const Eigen::Index r = (i * n) / k;
    s += std::abs((moved.row(r) - surface.row(r)).dot(normals.row(r)));
  }
  return k > 0 ? s / static_cast<double>(k) : 0.0;
}

namespace {

// Least squares d = a + t x (x the mark's offsets, d the suspect's): t, and the residuals.
struct LineFit {
  double t = 0;
  std::vector<double> residual, centred;  ///< d - a - t x, and x - mean(x)
  double sxx = 0;
};
LineFit fit_line(const std::vector<double>& x, const std::vector<double>& d) {
  LineFit f;
  const std::size_t n = x.size();
  double mx = 0, md = 0;
  for (std::size_t i = 0; i < n; ++i) mx += x[i], md += d[i];
  mx /= static_cast<double>(n);
  md /= static_cast<double>(n);
  double sxd = 0;
  f.centred.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    f.centred[i] = x[i] - mx;
    f.sxx += f.centred[i] * f.centred[i];
    sxd += f.centred[i] * (d[i] - md);
  }
  f.t = f.sxx > 0 ? sxd / f.sxx : 0.0;
  f.residual.resize(n);
  for (std::size_t i = 0; i < n; ++i) f.residual[i] = d[i] - md - f.t * f.centred[i];
  return f;
}

// Standard error of t clustered over cubic cells of `cell` (errors of neighbouring rows are
// correlated: a facet's chord, a smooth deformation), with the small-sample factor G/(G-1).
double clustered_se(const LineFit& f, const std::vector<Eigen::Vector3d>& at, double cell,
                    std::size_t& blocks) {
  std::map<std::tuple<long, long, long>, double> g;
  for (std::size_t i = 0; i < at.size(); ++i) {
    const auto key = std::make_tuple(static_cast<long>(std::floor(at[i].x() / cell)),
                                     static_cast<long>(std::floor(at[i].y() / cell)),
                                     static_cast<long>(std::floor(at[i].z() / cell)));
    g[key] += f.centred[i] * f.residual[i];
  }
  blocks = g.size();
  double s = 0;
  for (const auto& [k, v] : g) s += v * v;
  const double G = static_cast<double>(blocks);
  return blocks > 1 && f.sxx > 0 ? std::sqrt(G / (G - 1) * s) / f.sxx
                                 : std::numeric_limits<double>::infinity();
}

// Mean |average over each row's k nearest rows| of `v`.
double mean_local_average(const PointIndex& rows, const std::vector<double>& v, std::size_t k) {
  double s = 0;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const auto nb = rows.nearest_k(rows.points().row(static_cast<Eigen::Index>(i)).transpose(), k);
    double a = 0;
    for (const auto& n : nb) a += v[n.index];
    s += std::abs(a / static_cast<double>(std::max<std::size_t>(nb.size(), 1)));
  }
  return v.empty() ? 0.0 : s / static_cast<double>(v.size());
}

}  // namespace

MarkTarget::MarkTarget(const SyncContext& ctx, const LevelCandidate& cand)
    : c(cand),
      surface(c.mesh_rows * ctx.reference.positions),
      normals(mesh_normals(surface, c.triangles)),
      index(surface, c.triangles, /*accelerate=*/false),
      vertices(surface) {
  const Positions moved = c.mesh_rows * ctx.options.marked;
  mark.resize(surface.rows());
  for (Eigen::Index i = 0; i < surface.rows(); ++i)
    mark[i] = (moved.row(i) - surface.row(i)).dot(normals.row(i));
  first_face.assign(static_cast<std::size_t>(surface.rows()), 0);
  for (std::size_t f = c.triangles.size(); f-- > 0;)
    for (std::uint32_t v : c.triangles[f]) first_face[v] = static_cast<std::uint32_t>(f);
}

MarkEstimate estimate_mark(const SyncContext& ctx, const MarkTarget& tg, const Similarity& pose,
                           std::size_t points) {
  const SyncTuning& tu = ctx.tuning();
  const Positions& sv = ctx.surf.vertices;
  const Eigen::Index n = sv.rows(),
                     k = std::min<Eigen::Index>(n, static_cast<Eigen::Index>(points));
  const double cap = kCapShare * ctx.side;
  // Suspect vertices (an even stride, unbiased samples of its surface: a vertex's height over
  // a smooth surface carries noise and mark alike) at the pose, in the reference's frame; their
  // signed heights over the unmarked surface and the mark's offset at the same footpoints.
  std::vector<double> mark(static_cast<std::size_t>(k)), offset(mark.size());
  std::vector<Eigen::Vector3d> at(mark.size());
  tbb::parallel_for(
      tbb::blocked_range<Eigen::Index>(0, k, 256), [&](const tbb::blocked_range<Eigen::Index>& r) {
        for (Eigen::Index i = r.begin(); i != r.end(); ++i) {
          const Eigen::Vector3d x = pose.apply(Eigen::Vector3d(sv.row((i * n) / k).transpose()));
          const TriangleIndex::Hit h =
              tg.index.closest(x, tg.first_face[tg.vertices.nearest(x).index]);
          const auto& t = tg.c.triangles[h.triangle];
          Eigen::Vector3d nr = Eigen::Vector3d::Zero();
          double m = 0;
          for (int j = 0; j < 3; ++j) {
            nr += h.barycentric[j] * tg.normals.row(t[j]).transpose();
            m += h.barycentric[j] * tg.mark[t[j]];
          }
          const double l = nr.norm();
          if (l > 0) nr /= l;
          const auto u = static_cast<std::size_t>(i);
          at[u] = h.point;
          mark[u] = m;
          offset[u] = std::clamp((x - h.point).dot(nr), -cap, cap);
        }
      });
  MarkEstimate e;
  if (mark.size() < 3) return e;
  const LineFit f = fit_line(mark, offset);
  e.strength = f.t;
  e.se = clustered_se(f, at, ctx.side / tu.mark_test_cells, e.blocks);
  Positions pts(k, 3);
  for (std::size_t i = 0; i < at.size(); ++i) pts.row(static_cast<Eigen::Index>(i)) = at[i];
  const PointIndex rows(pts);
  const double own = mean_local_average(rows, f.centred, tu.mark_test_neighbours);
  e.residual = own > 0 ? mean_local_average(rows, f.residual, tu.mark_test_neighbours) / own
                       : std::numeric_limits<double>::infinity();
  return e;
}

namespace {

// The nearest candidate surface of the unmarked reference at `pose` (mean L1 of its refined
// vertices to the suspect, as step 4 measures it, x the side) into `u` when nearer.
void measure_pose(const SyncContext& ctx, const Similarity& pose, UnmarkedCheck& u) {
  const Positions start = pose.inverse().apply(ctx.reference.positions);
  for (const LevelCandidate& c : ctx.candidates) {
    if (c.name == "cage") continue;
    const double d = mean_distance(c.mesh_rows, start, ctx.tuning().unmarked_points, ctx.surf,
                                   ctx.index, ctx.suspect_vertices) *
                     pose.s / ctx.side;
    if (u.level.empty() || d < u.distance) {
      u.distance = d;
      u.level = c.name;
    }
  }
  ++u.poses;
}

// The informed test at `poses` (the best first), for a suspect the distance ratio did not stop
// but that lies within mark_test_ratio marks of the measured candidate: rejected when every
// pose's upper bound is below the gate and the best pose's averaged residual below its gate.
void run_mark_test(const SyncContext& ctx, const std::vector<Similarity>& poses, UnmarkedCheck& u) {
  const SyncTuning& tu = ctx.tuning();
  if (u.rejected || !(u.ratio < tu.mark_test_ratio) || poses.empty()) return;
  const LevelCandidate* c = nullptr;
  for (const LevelCandidate& cand : ctx.candidates)
    if (cand.name == u.level) c = &cand;
  if (!c) return;
  u.tested = true;
  const MarkTarget target(ctx, *c);
  auto keep = [&](const MarkEstimate& e) {
    u.strength = e.strength;
    u.strength_se = e.se;
    u.residual = e.residual;
    u.strength_bound = e.strength + tu.mark_test_z * e.se;
  };
  // A screen on few vertices first: a marked copy's strength (near 1) is clear on them at one
  // of the poses.
  for (const Similarity& p : poses) {
    const MarkEstimate screen = estimate_mark(ctx, target, p, tu.mark_test_screen);
    ++u.strength_poses;
    if (screen.strength - tu.mark_test_z * screen.se > tu.mark_test_gate) {
      keep(screen);
      return;
    }
  }
  u.strength_poses = 0;
  double bound = -std::numeric_limits<double>::infinity();
  for (const Similarity& p : poses) {
    const MarkEstimate e = estimate_mark(ctx, target, p, tu.mark_test_points);
    if (u.strength_poses++ == 0) keep(e);
    bound = std::max(bound, e.strength + tu.mark_test_z * e.se);
  }
  u.strength_bound = bound;
  u.rejected = u.strength_bound < tu.mark_test_gate && u.residual < tu.mark_test_residual;
}

}  // namespace

UnmarkedCheck check_unmarked(const SyncContext& ctx, const ReferenceSamples& target,
                             IcpResult& quick_icp) {
  const SyncOptions& o = ctx.options;
  const SyncTuning& tu = ctx.tuning();
  UnmarkedCheck u;
  auto conclude = [&] {
    u.mark = 0;
    for (const LevelCandidate& c : ctx.candidates)
      if (c.name == u.level)
        u.mark =
            mark_surface_displacement(c, ctx.reference.positions, o.marked, tu.unmarked_points) /
            ctx.side;
    u.ratio = u.mark > 0 ? u.distance / u.mark : std::numeric_limits<double>::infinity();
    u.rejected = u.ratio < tu.unmarked_ratio;
    return u.rejected;
  };
  auto test = [&](const std::vector<Similarity>& poses) { run_mark_test(ctx, poses, u); };
  // The quick pose: ICP from the identity and the principal-axes starts only (no moment
  // search).
  bool settled = false;
  const std::vector<Similarity> quick = initial_registration(
      ctx.moving, target.fixed,
      std::max(tu.accept_side * ctx.side, tu.accept_spacing * target.spacing), &settled,
      /*full_search=*/false, &quick_icp);
  const Moments mf = moments_of(target.fixed);
  const Degeneracy dg = degeneracy_of(mf.moments);
  if (settled || dg.kind != Degeneracy::Axial) {
    measure_pose(ctx, quick.front(), u);
    conclude();
    test({quick.front()});
    return u;
  }
  // A surface of revolution: ICP's turn about the axis is arbitrary. The turn sweeps of the
  // quick pose and (the principal-axes start has no sign) of that pose half-turned about a
  // perpendicular axis.
  const Eigen::Vector3d perp = mf.axes.col((dg.distinct + 1) % 3);
  const Eigen::Matrix3d half = Eigen::AngleAxisd(kPi, perp).toRotationMatrix();
  Similarity flipped = quick.front();
  flipped.R = half * flipped.R;
  flipped.t = half * (flipped.t - mf.centroid) + mf.centroid;
  const TriangleIndex surface(target.base_points, ctx.candidates[target.base].triangles);
  // The best turn is measured only when the swept samples lie near the level-2 surface (within
  // twice the ratio gate's share of the mark's displacement of it, or mark_test_ratio marks for
  // the informed test): a wrong basin or another shape is left to the full search without the
  // candidates' measurement.
  const std::vector<Similarity> turned =
      axial_poses(ctx.moving, {quick.front(), flipped}, target.fixed, surface, ctx.side,
                  tu.unmarked_turns, static_cast<Eigen::Index>(tu.unmarked_sweep_points));
  const Positions points =
      even_stride(ctx.moving, static_cast<Eigen::Index>(tu.unmarked_sweep_points));
  const double mark2 = mark_surface_displacement(
      ctx.candidates[target.base], ctx.reference.positions, o.marked, tu.unmarked_points);
  const Similarity& best = turned.front();
  const double score = surface_score(points, best, surface, kCapShare * ctx.side);
  if (score < std::max(2 * tu.unmarked_ratio, tu.mark_test_ratio) * mark2) {
    measure_pose(ctx, best, u);
    conclude();
    // Every turn the sweep kept that scores within mark_test_poses of the best: a surface
    // symmetry its cage lacks puts the mark at one of them.
    std::vector<Similarity> near{best};
    for (std::size_t i = 1; i < turned.size(); ++i)
      if (surface_score(points, turned[i], surface, kCapShare * ctx.side) <=
          tu.mark_test_poses * score)
        near.push_back(turned[i]);
    test(near);
    return u;
  }
  // No turn near enough to measure: the sweep's own distance is reported.
  u.level = "sweep";
  u.distance = score / ctx.side;
  u.mark = mark2 / ctx.side;
  u.ratio = score / mark2;
  return u;
}

}  // namespace cagemark::sync_detail
