// Early rejection of an unmarked copy of the reference (sync/steps.h, check_unmarked): before the
// full registration, the unmarked reference surface at a quick pose is compared with the
// suspect; a suspect that follows it far more closely than the recorded mark moves it is not
// marked, and the search stops.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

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
  // twice the gate's share of the mark's displacement of it): a marked copy, or a wrong basin,
  // is left to the full search without the candidates' measurement.
  const std::vector<Similarity> turned =
      axial_poses(ctx.moving, {quick.front(), flipped}, target.fixed, surface, ctx.side,
                  tu.unmarked_turns, static_cast<Eigen::Index>(tu.unmarked_sweep_points));
  const Positions points =
      even_stride(ctx.moving, static_cast<Eigen::Index>(tu.unmarked_sweep_points));
  const double mark2 = mark_surface_displacement(
      ctx.candidates[target.base], ctx.reference.positions, o.marked, tu.unmarked_points);
  const Similarity& best = turned.front();
  const double score = surface_score(points, best, surface, kCapShare * ctx.side);
  if (score < 2 * tu.unmarked_ratio * mark2) {
    measure_pose(ctx, best, u);
    conclude();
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
