#include "sync/pose_search.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"
#include "registration/icp.h"
#include "registration/initial_pose.h"
#include "registration/plane_icp.h"
#include "registration/point_index.h"

namespace cagemark {

namespace {
// Registration poses whose ICP score is within this factor of the best are all returned (and
// tried by the surface fit).
constexpr double kAlternativeRatio = 1.25;
constexpr double kPi = 3.14159265358979323846;
constexpr int kSweepSteps = 144;  // 2.5 degrees apart
constexpr int kGoldenSteps = 16;  // a 5-degree bracket shrinks to 0.002 degrees
// Points of the suspect's area samples that the sweep, its refinements and the refined poses'
// scores use (an even stride). 500 instead of 1000 (run M): pose sweep (72 moved copies) and
// Draco sweep identical in every detection, bit, level and mode; experiments the same but for
// two moved 1.3x rows (the bishop: 32/32 in 16 instead of 19 solves; the undetected Loop cage
// 10/20, was 8/20); registration of the moved rook 1.17 -> 0.85 s, of the bench torus 1.79 ->
// 1.26 s. 300 was no faster overall: the noisier sweep kept more turns for the fit to try.
constexpr Eigen::Index kSweepPoints = 500;
// The most prominent grid minima of each sweep are refined (the rook's 8 turns are its 8 most
// prominent, 2.7-3.7e-4 of the side deep, the next 0.8e-4). Refinement matters: the grid
// scores poses a little off in tilt and position (a far turn of the rook scored 1.3x the best
// before it, within 2 % after it). 10 instead of 16 saved nothing measurable (run G).
constexpr std::size_t kSweepMinima = 16;
constexpr int kWindow = 4;  // prominence over 10 degrees either side
// Refined poses within this factor of the best are kept (the rook's 8 turns: within 2 %; the
// next minimum, between crenels, 12 % or 3.3e-4 of the side above).
constexpr double kTurnRatio = 1.1;
constexpr std::size_t kMaxTurnPoses = 8;
// ... or within this share of the side of it: a noise-free copy scores near 0, where 10 % is
// sampling noise (the three-bump torus of test_sync: its turns within 1.2x, 1e-5 of the side).
constexpr double kTurnSlack = 1e-4;
constexpr double kCapShare = 0.02;  // distances capped at 2 % of the side (outliers, lost parts)

// centre + R (x - centre) after `pose`: the pose turned by `angle` about the axis.
Similarity turned(const Similarity& pose, const Eigen::Vector3d& centre,
                  const Eigen::Vector3d& axis, double angle) {
  const Eigen::Matrix3d r = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
  Similarity out = pose;
  out.R = r * pose.R;
  out.t = r * (pose.t - centre) + centre;
  return out;
}
// Mean distance of the points at(0..n-1) to `surface`, each capped at `cap`. With `hint`, each
// point's search starts from its entry there (the same answer, faster) and leaves its triangle
// there; an empty `hint` is filled (searched without one). The sum is serial, in index order:
// independent of the thread count.
template <class At>
double capped_mean(Eigen::Index n, At&& at, const TriangleIndex& surface, double cap,
                   std::vector<std::uint32_t>* hint) {
  const bool hinted = hint && !hint->empty();
  if (hinted && hint->size() != static_cast<std::size_t>(n))
    throw InternalError("pose search: one hint triangle per point is needed");
  if (hint && !hinted) hint->assign(static_cast<std::size_t>(n), 0);
  std::vector<double> d(static_cast<std::size_t>(n));
  tbb::parallel_for(
      tbb::blocked_range<Eigen::Index>(0, n, 64), [&](const tbb::blocked_range<Eigen::Index>& b) {
        for (Eigen::Index i = b.begin(); i != b.end(); ++i) {
          const auto k = static_cast<std::size_t>(i);
          // Only the distance counts here: a near tie need not learn which triangle CGAL picks.
          const TriangleIndex::Hit h =
              hinted ? surface.closest_any_tie(at(i), (*hint)[k]) : surface.closest(at(i));
          if (hint) (*hint)[k] = h.triangle;
          d[k] = std::min(h.distance, cap);
        }
      });
  double s = 0;
  for (double v : d) s += v;
  return n > 0 ? s / static_cast<double>(n) : 0.0;
}

// Golden-section search of f on [a, b] (kGoldenSteps steps): the better of its last two points.
template <class F>
std::pair<double, double> golden(F&& f, double a, double b) {
  const double g = (std::sqrt(5.0) - 1) / 2;
  double c1 = b - g * (b - a), c2 = a + g * (b - a);
  double f1 = f(c1), f2 = f(c2);
  for (int it = 0; it < kGoldenSteps; ++it) {
    if (f1 < f2) {
      b = c2;
      c2 = c1;
      f2 = f1;
      c1 = b - g * (b - a);
      f1 = f(c1);
    } else {
      a = c1;
      c1 = c2;
      f1 = f2;
      c2 = a + g * (b - a);
      f2 = f(c2);
    }
  }
  return f1 < f2 ? std::pair{c1, f1} : std::pair{c2, f2};
}
}  // namespace

// Step 2: suspect → reference pose against one candidate surface. The suspect is first
// brought to the reference's centroid and RMS radius (no rotation), so the identity start only
// has a rotation left to find whatever the suspect's translation and scale. The identity and the
// principal-axes starts settle unmoved and most moved suspects; the full moment search (sign
// flips, sweeps for symmetric shapes) runs unless the identity start fits to within `accept`. A
// pose counts only with a plausible scale: trimmed ICP with scale can shrink the suspect onto a few
// target points, where its RMS (in the target's units) is tiny too.
std::vector<Similarity> initial_registration(const Positions& moving, const Positions& fixed,
                                             double accept, bool* settled, bool full_search,
                                             IcpResult* quick_icp) {
  if (settled) *settled = false;
  const Moments mm = moments_of(moving), mf = moments_of(fixed);
  Similarity pre;
  if (mm.rms_radius > 0 && mf.rms_radius > 0) {
    pre.s = mf.rms_radius / mm.rms_radius;
    pre.t = mf.centroid - pre.s * mm.centroid;
  }
  const Positions normalised = pre.apply(moving);
  auto plausible = [&](const Similarity& t) { return t.s > 0.5 && t.s < 2.0; };
  // RMS in the suspect's (normalised) units: comparable between poses of any scale.
  auto score = [&](const IcpResult& r) {
    return plausible(r.transform) ? r.rms / r.transform.s : std::numeric_limits<double>::infinity();
  };
  IcpOptions search;
  search.tolerance = 1e-7;  // the fit refines the pose further; no need to creep to 1e-10
  IcpOptions quick = search;
  quick.try_sign_flips = false;
  if (quick_icp && quick_icp->starts_tried == 0) *quick_icp = align_icp(normalised, fixed, quick);
  const IcpResult r = quick_icp ? *quick_icp : align_icp(normalised, fixed, quick);
  // Only an unmoved (or merely shifted and scaled) suspect settles within 10° of the identity
  // (from the identity or the unflipped principal-axes start, which then land in one basin): a
  // turned one may sit in a near-symmetric basin that fits as well (a wrong turn about the axis
  // of a surface of revolution leaves a small RMS), so any other pose gets the full search.
  constexpr double kTenDegrees = 10.0 * 3.14159265358979323846 / 180.0;
  if (plausible(r.transform) && r.rms <= accept && rotation_angle(r.transform.R) < kTenDegrees) {
    if (settled) *settled = true;
    return {compose(r.transform, pre)};
  }
  if (!full_search) return {compose(r.transform, pre)};
  // The full search also returns the distinct poses that fit nearly as well: a surface can be
  // symmetric where its cage is not (the cage's vertices fall between each other's images), and
  // point distances cannot tell those poses apart. The surface fit decides (step 5).
  search.alternative_ratio = kAlternativeRatio;
  const IcpResult full = align_icp(normalised, fixed, search);
  std::vector<Similarity> poses;
  const bool full_wins = score(full) < score(r) || !plausible(r.transform);
  poses.push_back(compose(full_wins ? full.transform : r.transform, pre));
  for (const auto& alt : full.alternatives)
    if (plausible(alt.transform)) poses.push_back(compose(alt.transform, pre));
  return poses;
}

double surface_score(const Positions& points, const Similarity& pose, const TriangleIndex& surface,
                     double cap, std::vector<std::uint32_t>* hint) {
  const Positions x = pose.apply(points);
  return capped_mean(
      x.rows(), [&](Eigen::Index i) -> Eigen::Vector3d { return x.row(i).transpose(); }, surface,
      cap, hint);
}

std::vector<TurnedPose> sweep_turns(const Positions& points, const Similarity& pose,
                                    const Eigen::Vector3d& centre, const Eigen::Vector3d& axis,
                                    const TriangleIndex& surface, double cap,
                                    std::size_t max_poses) {
  const Positions x = pose.apply(points);
  const Eigen::Index n = x.rows();
  // Each point's search starts from its triangle at the previous angle (the same answer, faster).
  std::vector<std::uint32_t> hint;
  auto score = [&](double angle) {
    const Eigen::Matrix3d r = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
    return capped_mean(
        n,
        [&](Eigen::Index i) -> Eigen::Vector3d {
          return centre + r * (x.row(i).transpose() - centre);
        },
        surface, cap, &hint);
  };
  const double step = 2 * kPi / kSweepSteps;
  std::vector<double> grid(kSweepSteps);
  std::vector<std::vector<std::uint32_t>> grid_hints(kSweepSteps);  // each angle's triangles
  for (int k = 0; k < kSweepSteps; ++k) {
    grid[static_cast<std::size_t>(k)] = score(k * step);
    grid_hints[static_cast<std::size_t>(k)] = hint;
  }
  // Grid minima, ranked by prominence: the lower of the highest scores within kWindow steps on
  // either side, less the minimum's own. The turns of a near-symmetry are narrow deep dips;
  // minima between them (the rook's crenels half a step apart) are shallow, and a raw score
  // would rank them above far turns, which score a little worse while the pose is imperfect.
  struct GridMinimum {
    int k;
    double prominence;
  };
  std::vector<GridMinimum> found;
  auto at = [&](int k) {
    return grid[static_cast<std::size_t>(((k % kSweepSteps) + kSweepSteps) % kSweepSteps)];
  };
  for (int k = 0; k < kSweepSteps; ++k) {
    const double here = at(k);
    if (!(here <= at(k - 1) && here < at(k + 1))) continue;
    double left = here, right = here;
    for (int j = 1; j <= kWindow; ++j) {
      left = std::max(left, at(k - j));
      right = std::max(right, at(k + j));
    }
    found.push_back({k, std::min(left, right) - here});
  }
  std::stable_sort(found.begin(), found.end(), [](const GridMinimum& u, const GridMinimum& v) {
    return u.prominence > v.prominence;
  });
  if (found.size() > max_poses) found.resize(max_poses);
  std::vector<TurnedPose> minima;
  for (const GridMinimum& m : found) {
    const int k = m.k;
    const double here = at(k);
    hint = grid_hints[static_cast<std::size_t>(
        k)];  // the bracket's searches start from its centre's triangles
    const auto [arg, f] = golden(score, (k - 1) * step, (k + 1) * step);
    const double best = f < here ? arg : k * step;
    minima.push_back({turned(pose, centre, axis, best), std::min(f, here), best, m.prominence});
  }
  return minima;
}

std::vector<Similarity> axial_poses(const Positions& moving,
                                    const std::vector<Similarity>& icp_poses,
                                    const Positions& fixed, const TriangleIndex& surface,
                                    double side, std::size_t minima, Eigen::Index sweep_points) {
  const Moments mf = moments_of(fixed);
  const Degeneracy d = degeneracy_of(mf.moments);
  if (d.kind != Degeneracy::Axial || icp_poses.empty()) return icp_poses;
  const Eigen::Vector3d axis = mf.axes.col(d.distinct);
  const Positions points = even_stride(moving, sweep_points > 0 ? sweep_points : kSweepPoints);
  const double cap = kCapShare * side;
  // The axis as the suspect sees it under each pose: a pose that reverses it starts a sweep too.
  std::vector<const Similarity*> from{&icp_poses.front()};
  const Eigen::Vector3d first = icp_poses.front().R.transpose() * axis;
  for (const Similarity& p : icp_poses)
    if ((p.R.transpose() * axis).dot(first) < 0) {
      from.push_back(&p);
      break;
    }
  const PointIndex fixed_index(fixed);
  const Positions normals = estimate_normals(fixed_index);
  PlaneIcpOptions po;
  po.fit_scale = false;  // the registration's scale stands; only the turn, tilt and shift move
  po.max_iterations = 30;
  // Each sweep turns a pose first refined in its own basin: the turn is about the reference's
  // axis, and a pose still tilted or shifted there (ICP stopped early) scores every turn away
  // from its start worse (the rook: 3 of its 8 turns crowded out by minima between crenels).
  std::vector<TurnedPose> all;
  for (const Similarity* p : from) {
    const Similarity start = refine_point_to_plane(points, fixed_index, normals, *p, po).transform;
    for (TurnedPose& t : sweep_turns(points, start, mf.centroid, axis, surface, cap,
                                     minima > 0 ? minima : kSweepMinima))
      all.push_back(std::move(t));
  }
  std::vector<std::pair<double, Similarity>> refined(all.size());
  // Point-to-plane ICP barely slides along the turn (the planes hardly resist it), so the turn
  // is searched again between two refinements: the sweep's turn was that of a pose tilted and
  // shifted for another basin (the three-bump torus of test_sync: one of its three turns stopped
  // at 2.4x the others' score without this, 1.2x with it).
  tbb::parallel_for(std::size_t{0}, all.size(), [&](std::size_t i) {
    const Similarity r =
        refine_point_to_plane(points, fixed_index, normals, all[i].pose, po).transform;
    const double half = kPi / kSweepSteps;  // half a grid step either side
    // Every score of this minimum starts its searches where the previous one ended (its turns
    // are within a grid step of each other): the same scores, at a fraction of the queries.
    std::vector<std::uint32_t> hint;
    const double unturned = surface_score(points, r, surface, cap, &hint);
    const auto [turn, f] = golden(
        [&](double a) {
          return surface_score(points, turned(r, mf.centroid, axis, a), surface, cap, &hint);
        },
        -half, half);
    const Similarity t = f < unturned ? turned(r, mf.centroid, axis, turn) : r;
    const Similarity r2 = refine_point_to_plane(points, fixed_index, normals, t, po).transform;
    refined[i] = {surface_score(points, r2, surface, cap, &hint), r2};
  });
  std::stable_sort(refined.begin(), refined.end(),
                   [](const auto& x, const auto& y) { return x.first < y.first; });
  std::vector<Similarity> out;
  constexpr double kOneDegree = kPi / 180;
  // ICP's own pose stays first while it scores with the best: the sweep only overrules it when
  // it found a clearly better turn (the bishop); a shape with a discrete near-symmetry that
  // happens to have two equal moments (the Loop icosahedron of test_sync_independent) keeps
  // the pose the vertex match starts from, and the judge still sees every kept turn.
  const double keep =
      refined.empty() ? 0.0 : kTurnRatio * refined.front().first + kTurnSlack * side;
  const bool icp_leads =
      !refined.empty() && surface_score(points, icp_poses.front(), surface, cap) <= keep;
  if (icp_leads) out.push_back(icp_poses.front());
  auto distinct =
      [&](const Similarity& pose) {  // two sweeps or neighbouring minima may refine into one basin
        for (const Similarity& o : out)
          if (rotation_angle(o.R.transpose() * pose.R) <= kOneDegree) return false;
        return true;
      };
  for (const auto& [score, pose] : refined) {
    if (out.size() >= kMaxTurnPoses || score > keep) break;
    if (distinct(pose)) out.push_back(pose);
  }
  // ICP's poses still come last: the refinement can fit a wrong turn better than the right one
  // (it absorbs part of the mark's low frequencies), and the judge may still prefer one of them.
  for (const Similarity& p : icp_poses)
    if (distinct(p)) out.push_back(p);
  return out.empty() ? icp_poses : out;
}

}  // namespace cagemark
