#include "registration/icp.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>
#include <tbb/parallel_for.h>

#include "core/error.h"
#include "mesh/mesh.h"
#include "registration/icp_steps.h"
#include "registration/initial_pose.h"
#include "registration/plane_icp.h"
#include "registration/point_index.h"

namespace cagemark {

namespace {

using detail::IcpRun;

// The probe of a many-start screen (see align_icp).
constexpr int kProbeIterations = 2;
constexpr double kProbeRatio = 8.0;
constexpr int kProbeKeep = 24;

// Mirrored starts run as proper ICP on moving with z negated (J), then J is folded back in:
// T(p) = T'(J·p) with det R' = +1, so R = R'·J.
const Eigen::Matrix3d kMirror = Eigen::Vector3d(1, 1, -1).asDiagonal();

IcpRun refine(const Positions& moving, const Positions& moving_mirrored, const PointIndex& fixed,
              const Similarity& start, int iterations, int polish_iterations, const IcpOptions& o) {
  const bool mirrored = start.R.determinant() < 0;
  Similarity proper = start;
  if (mirrored) proper.R = start.R * kMirror;
  const Positions& m = mirrored ? moving_mirrored : moving;
  IcpRun r = detail::trimmed_icp(m, fixed, proper, iterations, o.trim_fraction, o.tolerance);
  if (polish_iterations > 0)
    r = detail::polish(m, fixed, r, polish_iterations, o.trim_fraction, o.tolerance);
  if (mirrored) r.transform.R = r.transform.R * kMirror;
  return r;
}

// Two poses are "the same start" for refinement when they move the points nearly alike.
bool close_poses(const Similarity& a, const Similarity& b, double radius, double degrees = 2.0) {
  if (a.R.determinant() * b.R.determinant() < 0) return false;
  return rotation_angle(a.R * b.R.transpose()) < degrees * 3.14159265358979323846 / 180.0 &&
         std::abs(a.s / b.s - 1) < 0.02 && (a.t - b.t).norm() < 0.02 * radius;
}

// Truncated point-to-plane score of each pose in moving's units: sqrt(mean over all moving rows
// of min(r, cap)²), r the distance to the tangent plane of the nearest fixed point, cap the
// smallest median trimmed pair distance among the poses (a common cap, so scores compare).
std::vector<double> plane_scores(const Positions& moving, const PointIndex& index, const Positions& normals,
                                 const std::vector<Similarity>& poses, double trim) {
  std::vector<std::vector<PointIndex::Neighbour>> nbs;
  double cap = std::numeric_limits<double>::infinity();
  for (const Similarity& t : poses) {
    nbs.push_back(detail::nearest_all(moving, t, index));
    cap = std::min(cap, detail::median_kept_distance(nbs.back(), t.s, trim));
  }
  std::vector<double> out;
  for (std::size_t p = 0; p < poses.size(); ++p) {
    double sum = 0;
    for (Eigen::Index i = 0; i < moving.rows(); ++i) {
      const PointIndex::Neighbour& nb = nbs[p][static_cast<std::size_t>(i)];
      const Eigen::Vector3d d = poses[p].apply(Eigen::Vector3d(moving.row(i))) - index.points().row(nb.index).transpose();
      const double r = std::min(std::abs(normals.row(nb.index).dot(d)) / poses[p].s, cap);
      sum += r * r;
    }
    out.push_back(poses[p].s > 0 ? std::sqrt(sum / static_cast<double>(moving.rows()))
                                 : std::numeric_limits<double>::infinity());
  }
  return out;
}

void check_inputs(const Positions& moving, const Positions& fixed, const IcpOptions& o) {
  if (moving.rows() < 3 || fixed.rows() < 3)
    throw InputError("align_icp needs at least 3 points in each set, got " +
                     std::to_string(moving.rows()) + " moving and " + std::to_string(fixed.rows()) +
                     " fixed");
  if (!moving.allFinite() || !fixed.allFinite())
    throw InputError("align_icp: positions contain NaN or infinite values");
  if (!(o.trim_fraction > 0 && o.trim_fraction <= 1))
    throw UsageError("IcpOptions::trim_fraction must be in (0, 1], got " +
                     std::to_string(o.trim_fraction));
  if (o.max_iterations < 0 || o.coarse_iterations < 0 || o.polish_iterations < 0 ||
      o.plane_iterations < 0 || o.coarse_points < 3 || o.refine_best < 1 || !(o.tolerance >= 0) ||
      o.refine_points < 0)
    throw UsageError(
        "IcpOptions: iteration counts, point counts and tolerance must be >= 0, coarse_points "
        ">= 3 and refine_best >= 1");
}

}  // namespace

IcpResult align_icp(const Positions& moving, const Positions& fixed, const IcpOptions& o) {
  check_inputs(moving, fixed, o);
  const Moments mm = moments_of(moving), mf = moments_of(fixed);
  if (!(mm.rms_radius > 0) || !(mf.rms_radius > 0))
    throw InputError("align_icp: all points of the " +
                     std::string(mm.rms_radius > 0 ? "fixed" : "moving") +
                     " set coincide; registration needs a set with spatial extent");

  std::vector<Similarity> starts{Similarity{}};
  for (const Similarity& s : moment_poses(mm, mf, o.try_sign_flips, o.allow_reflection))
    starts.push_back(s);

  const PointIndex index(fixed);
  Positions mirrored = moving;
  mirrored.col(2) = -mirrored.col(2);
  // Screening on an even-stride subsample of moving (the whole set when it is small), no polish.
  const Eigen::Index n = moving.rows();
  const Eigen::Index k0 = std::min<Eigen::Index>(n, o.coarse_points);
  const Positions screen = even_stride(moving, k0), screen_mirrored = even_stride(mirrored, k0);
  // Refinement and scoring of the distinct screened poses: refine_points of moving, all of fixed.
  const Eigen::Index k = o.refine_points > 0 ? std::min<Eigen::Index>(n, o.refine_points) : k0;
  const Positions sub = even_stride(moving, k), sub_mirrored = even_stride(mirrored, k);
  // Every start and every chosen refinement is independent and writes its own slot: run in
  // parallel, the results are those of the serial loops (the moment search's 97 starts are
  // most of a moved verify's registration).
  std::vector<IcpRun> coarse(starts.size());
  std::vector<double> coarse_score(starts.size());
  auto score_of = [](const IcpRun& r) {
    return r.transform.s > 0 ? r.rms / r.transform.s : std::numeric_limits<double>::infinity();
  };
  // Many starts: each is probed for kProbeIterations first, and only the starts that are then
  // within kProbeRatio of the best probe score (or among the kProbeKeep best) run on to
  // coarse_iterations; the others keep their probe pose and rank last. Resuming a probe
  // from its pose is the uninterrupted run (trimmed_icp carries no other state), so when every
  // start the refinement below picks survives, the result is the unpruned screen's. Measured
  // on the 58 full moment searches (97 starts each: moved rook and bishop suspects) of the pose
  // sweep and the paper-4.4 experiments: the picked starts probed at most 4.0x the best (the
  // bishop noised or decimated, whose starts converge slowly), while the bishop's turns about
  // its flipped axis (half of its starts, and the slowest: far from the surface, each takes
  // every iteration) probe 9.5-12x on its CC3 suspect. Every picked start survived in all 58.
  const bool probe = static_cast<int>(starts.size()) > kProbeKeep && o.coarse_iterations > kProbeIterations;
  const int first = probe ? kProbeIterations : o.coarse_iterations;
  tbb::parallel_for(std::size_t{0}, starts.size(), [&](std::size_t s) {
    coarse[s] = refine(screen, screen_mirrored, index, starts[s], first, 0, o);
    coarse_score[s] = score_of(coarse[s]);
  });
  if (probe) {
    std::vector<double> ranked = coarse_score;
    std::nth_element(ranked.begin(), ranked.begin() + (kProbeKeep - 1), ranked.end());
    const double keep_below = std::max(ranked[kProbeKeep - 1], kProbeRatio * *std::min_element(ranked.begin(), ranked.end()));
    tbb::parallel_for(std::size_t{0}, starts.size(), [&](std::size_t s) {
      if (!(coarse_score[s] <= keep_below)) {
        coarse_score[s] = std::numeric_limits<double>::infinity();
        return;
      }
      if (coarse[s].converged) return;
      IcpRun more = refine(screen, screen_mirrored, index, coarse[s].transform, o.coarse_iterations - first, 0, o);
      more.iterations += coarse[s].iterations;
      coarse[s] = more;
      coarse_score[s] = score_of(coarse[s]);
    });
  }
  std::vector<std::size_t> order(starts.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return coarse_score[a] < coarse_score[b]; });

  // Refine the best distinct coarse poses (neighbouring starts often land in the same basin) to
  // convergence, still on the subsample.
  std::vector<std::size_t> chosen;
  for (std::size_t s : order) {
    if (static_cast<int>(chosen.size()) >= o.refine_best) break;
    bool duplicate = false;
    for (std::size_t c : chosen)
      duplicate = duplicate || close_poses(coarse[s].transform, coarse[c].transform, mf.rms_radius);
    if (!duplicate) chosen.push_back(s);
  }
  std::vector<IcpRun> fine(chosen.size());
  tbb::parallel_for(std::size_t{0}, chosen.size(), [&](std::size_t c) {
    fine[c] = refine(sub, sub_mirrored, index, coarse[chosen[c]].transform, o.max_iterations, o.polish_iterations, o);
  });

  // Common cap for the truncated score: 3 × the smallest median pair distance among the
  // candidates (in moving's units), kept above rounding level so exact fits still win.
  std::vector<std::vector<PointIndex::Neighbour>> nbs(fine.size());
  double tau = std::numeric_limits<double>::infinity();
  for (std::size_t c = 0; c < fine.size(); ++c) {
    const bool mirrored_pose = fine[c].transform.R.determinant() < 0;
    Similarity proper = fine[c].transform;
    if (mirrored_pose) proper.R = proper.R * kMirror;
    nbs[c] = detail::nearest_all(mirrored_pose ? sub_mirrored : sub, proper, index);
    if (fine[c].transform.s > 0)
      tau = std::min(
          tau, 3.0 * detail::median_kept_distance(nbs[c], fine[c].transform.s, o.trim_fraction));
  }
  tau = std::max(tau, 1e-12 * mm.rms_radius);
  std::size_t winner = 0;
  double best_score = std::numeric_limits<double>::infinity();
  for (std::size_t c = 0; c < fine.size(); ++c) {
    const double sc = detail::truncated_score(nbs[c], fine[c].transform.s, tau);
    if (c == 0 || sc < best_score) {
      best_score = sc;
      winner = c;
    }
  }

  // The winner (and any runner-up kept) converged on the subsample; finish it on ever larger
  // even-stride subsets (×8 per stage, then all points). Each stage starts close to its
  // optimum, so the long creep of point-to-point ICP happens on few points and the full set
  // needs only a few passes.
  Positions normals;  // of fixed, for the point-to-plane finish (estimated when first needed)
  Similarity last_plane;  // the point-to-plane pose of the last finish (= its result unless
                          // IcpOptions::plane_moves_poses is off)
  auto finish = [&](IcpRun run, int& spent) {
    for (Eigen::Index size = std::min<Eigen::Index>(n, 8 * k); k < n;
         size = std::min<Eigen::Index>(n, 8 * size)) {
      run = refine(even_stride(moving, size), even_stride(mirrored, size), index, run.transform, o.max_iterations,
                   o.polish_iterations, o);
      spent += run.iterations;
      if (size == n) break;
    }
    last_plane = run.transform;
    if (o.plane_iterations > 0) {
      if (normals.rows() == 0) normals = estimate_normals(index);
      // Rotation and translation only: the point-to-point scale is kept (PlaneIcpOptions::fit_scale).
      PlaneIcpOptions po;
      po.max_iterations = o.plane_iterations;
      po.tolerance = std::sqrt(o.tolerance);
      // A stronger point-to-point anchor than the default: it stops ~0.8° short of the plane
      // optimum on the bench torus (from 2° off), but with 0 or 0.01 the helmet of
      // test_sync_independent (decimated to 3x) lost a bit — its fit is that sensitive to the pose.
      po.point_weight = 0.05;
      po.fit_scale = false;
      const PlaneIcpResult p = refine_point_to_plane(moving, index, normals, run.transform, po);
      spent += p.iterations;
      // A slide along a near-symmetry is a few degrees (the torus: 2°); a bigger turn means the
      // planes do not pin the rotation (a near-sphere: every turn slides it onto itself) and
      // the point-to-point pose is kept.
      if (rotation_angle(p.transform.R * run.transform.R.transpose()) <= o.plane_max_turn) {
        last_plane = p.transform;
        if (o.plane_moves_poses) {
          run.transform = p.transform;
          run.rms = detail::trimmed_rms(detail::nearest_all(moving, run.transform, index), o.trim_fraction);
        }
      }
    }
    return run;
  };

  IcpResult best;
  best.starts_tried = static_cast<int>(starts.size());
  best.start = static_cast<int>(chosen[winner]);
  int spent = coarse[chosen[winner]].iterations + fine[winner].iterations;
  IcpRun final_run = finish(fine[winner], spent);
  std::vector<Similarity> plane_poses{last_plane};  // winner, then each alternative kept
  if (o.alternative_ratio > 0) {
    std::vector<std::pair<double, std::size_t>> others;
    for (std::size_t c = 0; c < fine.size(); ++c) {
      if (c == winner || !(fine[c].transform.s > 0)) continue;
      const double ratio = detail::truncated_score(nbs[c], fine[c].transform.s, tau) / std::max(best_score, 1e-300);
      if (ratio <= o.alternative_ratio) others.emplace_back(ratio, c);
    }
    std::stable_sort(others.begin(), others.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    std::vector<std::size_t> finished{winner};
    for (const auto& [ratio, c] : others) {
      if (static_cast<int>(best.alternatives.size()) >= o.max_alternatives) break;
      if (o.plane_iterations > 0 && o.plane_moves_poses) {
        bool near = false;
        for (std::size_t f : finished) near = near || close_poses(fine[c].transform, fine[f].transform, mf.rms_radius, 5.0);
        if (near) continue;
        finished.push_back(c);
      }
      int unused = 0;
      const IcpRun alt = finish(fine[c], unused);
      // Finishing can bring a runner-up into the winner's basin: keep distinct poses only.
      bool duplicate = close_poses(alt.transform, final_run.transform, mf.rms_radius);
      for (const auto& a : best.alternatives)
        duplicate = duplicate || close_poses(alt.transform, a.transform, mf.rms_radius);
      if (!duplicate) {
        best.alternatives.push_back({alt.transform, alt.rms, ratio});
        plane_poses.push_back(last_plane);
      }
    }
    if (o.plane_iterations > 0 && !best.alternatives.empty()) {
      // The finished poses are now accurate, and their point-to-plane scores tell a true
      // near-symmetry (ratio ~1) from a pose that only the sample spacing made look as good as
      // the winner: runner-ups more than alternative_ratio above the best plane score are
      // dropped. The winner stays first (re-ranking it by plane score picked a turn of the Loop
      // icosahedron of test_sync_independent whose vertex match failed).
      const std::vector<Similarity>& poses = plane_poses;
      const std::vector<double> sc = plane_scores(moving, index, normals, poses, o.trim_fraction);
      const double top = std::max(*std::min_element(sc.begin(), sc.end()), 1e-300);
      std::vector<IcpResult::Alternative> kept;
      for (std::size_t i = 1; i < poses.size(); ++i)
        if (sc[i] / top <= o.alternative_ratio) kept.push_back(best.alternatives[i - 1]);
      best.alternatives = kept;
    }
  }
  best.transform = final_run.transform;
  best.rms = final_run.rms;
  best.iterations = spent;
  return best;
}

}  // namespace cagemark
