#include "registration/icp.h"

#include <tbb/parallel_for.h>

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>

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
std::vector<double> plane_scores(const Positions& moving, const PointIndex& index,
                                 const Positions& normals, const std::vector<Similarity>& poses,
                                 double trim) {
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
      const Eigen::Vector3d d =
          poses[p].apply(Eigen::Vector3d(moving.row(i))) - index.points().row(nb.index).transpose();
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

/// The point sets the stages run on: moving (and its mirror image, for mirrored starts) whole
/// and at the screening and refinement subsample sizes, and the index over fixed.
struct IcpSets {
  IcpSets(const Positions& moving_points, const PointIndex& fixed_index, const IcpOptions& o)
      : moving(moving_points),
        mirrored(moving_points),
        index(fixed_index),
        n(moving_points.rows()) {
    mirrored.col(2) = -mirrored.col(2);
    // Screening on an even-stride subsample of moving (the whole set when it is small), no polish.
    const Eigen::Index k0 = std::min<Eigen::Index>(n, o.coarse_points);
    screen = even_stride(moving, k0);
    screen_mirrored = even_stride(mirrored, k0);
    // Refinement and scoring of the distinct screened poses: refine_points of moving, all of fixed.
    k = o.refine_points > 0 ? std::min<Eigen::Index>(n, o.refine_points) : k0;
    sub = even_stride(moving, k);
    sub_mirrored = even_stride(mirrored, k);
  }

  const Positions& moving;
  Positions mirrored;  ///< moving with z negated
  const PointIndex& index;
  Eigen::Index n = 0;                 ///< moving's rows
  Eigen::Index k = 0;                 ///< rows of the refinement subsample
  Positions screen, screen_mirrored;  ///< coarse_points even-stride rows (screening)
  Positions sub, sub_mirrored;        ///< refine_points even-stride rows (refinement, ranking)
};

double run_score(const IcpRun& r) {
  return r.transform.s > 0 ? r.rms / r.transform.s : std::numeric_limits<double>::infinity();
}

/// Every start run on the screening subsample, and the starts by score, best first.
struct Screen {
  std::vector<IcpRun> coarse;
  std::vector<double> score;
  std::vector<std::size_t> order;
};

// Every start and every chosen refinement is independent and writes its own slot: run in
// parallel, the results are those of the serial loops (the moment search's 97 starts are
// most of a moved verify's registration).
Screen screen_starts(const IcpSets& s, const std::vector<Similarity>& starts, const IcpOptions& o) {
  Screen sc;
  sc.coarse.resize(starts.size());
  sc.score.resize(starts.size());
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
  const bool probe =
      static_cast<int>(starts.size()) > kProbeKeep && o.coarse_iterations > kProbeIterations;
  const int first = probe ? kProbeIterations : o.coarse_iterations;
  tbb::parallel_for(std::size_t{0}, starts.size(), [&](std::size_t i) {
    sc.coarse[i] = refine(s.screen, s.screen_mirrored, s.index, starts[i], first, 0, o);
    sc.score[i] = run_score(sc.coarse[i]);
  });
  if (probe) {
    std::vector<double> ranked = sc.score;
    std::nth_element(ranked.begin(), ranked.begin() + (kProbeKeep - 1), ranked.end());
    const double keep_below = std::max(
        ranked[kProbeKeep - 1], kProbeRatio * *std::min_element(ranked.begin(), ranked.end()));
    tbb::parallel_for(std::size_t{0}, starts.size(), [&](std::size_t i) {
      if (!(sc.score[i] <= keep_below)) {
        sc.score[i] = std::numeric_limits<double>::infinity();
        return;
      }
      if (sc.coarse[i].converged) return;
      IcpRun more = refine(s.screen, s.screen_mirrored, s.index, sc.coarse[i].transform,
                           o.coarse_iterations - first, 0, o);
      more.iterations += sc.coarse[i].iterations;
      sc.coarse[i] = more;
      sc.score[i] = run_score(sc.coarse[i]);
    });
  }
  sc.order.resize(starts.size());
  std::iota(sc.order.begin(), sc.order.end(), std::size_t{0});
  std::stable_sort(sc.order.begin(), sc.order.end(),
                   [&](std::size_t a, std::size_t b) { return sc.score[a] < sc.score[b]; });
  return sc;
}

/// The best refine_best screened starts whose poses differ (neighbouring starts often land in
/// the same basin).
std::vector<std::size_t> distinct_best(const Screen& sc, int refine_best, double radius) {
  std::vector<std::size_t> chosen;
  for (std::size_t s : sc.order) {
    if (static_cast<int>(chosen.size()) >= refine_best) break;
    bool duplicate = false;
    for (std::size_t c : chosen)
      duplicate = duplicate || close_poses(sc.coarse[s].transform, sc.coarse[c].transform, radius);
    if (!duplicate) chosen.push_back(s);
  }
  return chosen;
}

/// The refined candidates' pairs on the subsample, the common cap of their truncated score, and
/// the winner by that score.
struct Ranking {
  std::vector<std::vector<PointIndex::Neighbour>> nbs;
  double tau = std::numeric_limits<double>::infinity();
  std::size_t winner = 0;
  double best_score = std::numeric_limits<double>::infinity();
};

Ranking rank_refined(const std::vector<IcpRun>& fine, const IcpSets& s, double moving_radius,
                     double trim) {
  // Common cap for the truncated score: 3 × the smallest median pair distance among the
  // candidates (in moving's units), kept above rounding level so exact fits still win.
  Ranking rk;
  rk.nbs.resize(fine.size());
  for (std::size_t c = 0; c < fine.size(); ++c) {
    const bool mirrored_pose = fine[c].transform.R.determinant() < 0;
    Similarity proper = fine[c].transform;
    if (mirrored_pose) proper.R = proper.R * kMirror;
    rk.nbs[c] = detail::nearest_all(mirrored_pose ? s.sub_mirrored : s.sub, proper, s.index);
    if (fine[c].transform.s > 0)
      rk.tau = std::min(rk.tau,
                        3.0 * detail::median_kept_distance(rk.nbs[c], fine[c].transform.s, trim));
  }
  rk.tau = std::max(rk.tau, 1e-12 * moving_radius);
  for (std::size_t c = 0; c < fine.size(); ++c) {
    const double sc = detail::truncated_score(rk.nbs[c], fine[c].transform.s, rk.tau);
    if (c == 0 || sc < rk.best_score) {
      rk.best_score = sc;
      rk.winner = c;
    }
  }
  return rk;
}

// A converged candidate is finished on ever larger even-stride subsets (×8 per stage, then all
// points). Each stage starts close to its optimum, so the long creep of point-to-point ICP
// happens on few points and the full set needs only a few passes.
class Finisher {
 public:
  Finisher(const IcpSets& s, const IcpOptions& o) : s_(s), o_(o) {}

  IcpRun operator()(IcpRun run, int& spent) {
    for (Eigen::Index size = std::min<Eigen::Index>(s_.n, 8 * s_.k); s_.k < s_.n;
         size = std::min<Eigen::Index>(s_.n, 8 * size)) {
      run = refine(even_stride(s_.moving, size), even_stride(s_.mirrored, size), s_.index,
                   run.transform, o_.max_iterations, o_.polish_iterations, o_);
      spent += run.iterations;
      if (size == s_.n) break;
    }
    last_plane_ = run.transform;
    if (o_.plane_iterations > 0) finish_on_planes(run, spent);
    return run;
  }

  /// The point-to-plane pose of the last finish (its result unless IcpOptions::plane_moves_poses
  /// is off).
  const Similarity& last_plane() const { return last_plane_; }
  /// Normals of fixed (estimated on the first point-to-plane finish).
  const Positions& normals() const { return normals_; }

 private:
  void finish_on_planes(IcpRun& run, int& spent) {
    if (normals_.rows() == 0) normals_ = estimate_normals(s_.index);
    // Rotation and translation only: the point-to-point scale is kept (PlaneIcpOptions::fit_scale).
    PlaneIcpOptions po;
    po.max_iterations = o_.plane_iterations;
    po.tolerance = std::sqrt(o_.tolerance);
    // A stronger point-to-point anchor than the default: it stops ~0.8° short of the plane
    // optimum on the bench torus (from 2° off), but with 0 or 0.01 the helmet of
    // test_sync_independent (decimated to 3x) lost a bit — its fit is that sensitive to the pose.
    po.point_weight = 0.05;
    po.fit_scale = false;
    const PlaneIcpResult p =
        refine_point_to_plane(s_.moving, s_.index, normals_, run.transform, po);
    spent += p.iterations;
    // A slide along a near-symmetry is a few degrees (the torus: 2°); a bigger turn means the
    // planes do not pin the rotation (a near-sphere: every turn slides it onto itself) and
    // the point-to-point pose is kept.
    if (rotation_angle(p.transform.R * run.transform.R.transpose()) <= o_.plane_max_turn) {
      last_plane_ = p.transform;
      if (o_.plane_moves_poses) {
        run.transform = p.transform;
        run.rms = detail::trimmed_rms(detail::nearest_all(s_.moving, run.transform, s_.index),
                                      o_.trim_fraction);
      }
    }
  }

  const IcpSets& s_;
  const IcpOptions& o_;
  Positions normals_;
  Similarity last_plane_;
};

/// Finishes the runner-ups within alternative_ratio of the winner's score (up to
/// max_alternatives distinct poses) into best.alternatives; plane_poses gets each one's
/// point-to-plane pose after the winner's.
void finish_alternatives(const std::vector<IcpRun>& fine, const Ranking& rk,
                         const IcpRun& final_run, double radius, const IcpOptions& o,
                         Finisher& finish, IcpResult& best, std::vector<Similarity>& plane_poses) {
  std::vector<std::pair<double, std::size_t>> others;
  for (std::size_t c = 0; c < fine.size(); ++c) {
    if (c == rk.winner || !(fine[c].transform.s > 0)) continue;
    const double ratio = detail::truncated_score(rk.nbs[c], fine[c].transform.s, rk.tau) /
                         std::max(rk.best_score, 1e-300);
    if (ratio <= o.alternative_ratio) others.emplace_back(ratio, c);
  }
  std::stable_sort(others.begin(), others.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<std::size_t> finished{rk.winner};
  for (const auto& [ratio, c] : others) {
    if (static_cast<int>(best.alternatives.size()) >= o.max_alternatives) break;
    if (o.plane_iterations > 0 && o.plane_moves_poses) {
      bool near = false;
      for (std::size_t f : finished)
        near = near || close_poses(fine[c].transform, fine[f].transform, radius, 5.0);
      if (near) continue;
      finished.push_back(c);
    }
    int unused = 0;
    const IcpRun alt = finish(fine[c], unused);
    // Finishing can bring a runner-up into the winner's basin: keep distinct poses only.
    bool duplicate = close_poses(alt.transform, final_run.transform, radius);
    for (const auto& a : best.alternatives)
      duplicate = duplicate || close_poses(alt.transform, a.transform, radius);
    if (!duplicate) {
      best.alternatives.push_back({alt.transform, alt.rms, ratio});
      plane_poses.push_back(finish.last_plane());
    }
  }
}

// The finished poses are accurate, and their point-to-plane scores tell a true near-symmetry
// (ratio ~1) from a pose that only the sample spacing made look as good as the winner:
// runner-ups more than alternative_ratio above the best plane score are dropped. The winner
// stays first (re-ranking it by plane score picked a turn of the Loop icosahedron of
// test_sync_independent whose vertex match failed).
void drop_by_plane_score(const IcpSets& s, const Positions& normals,
                         const std::vector<Similarity>& poses, const IcpOptions& o,
                         IcpResult& best) {
  const std::vector<double> sc = plane_scores(s.moving, s.index, normals, poses, o.trim_fraction);
  const double top = std::max(*std::min_element(sc.begin(), sc.end()), 1e-300);
  std::vector<IcpResult::Alternative> kept;
  for (std::size_t i = 1; i < poses.size(); ++i)
    if (sc[i] / top <= o.alternative_ratio) kept.push_back(best.alternatives[i - 1]);
  best.alternatives = kept;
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
  const IcpSets sets(moving, index, o);
  const Screen screen = screen_starts(sets, starts, o);
  // Refine the best distinct coarse poses to convergence, still on the subsample.
  const std::vector<std::size_t> chosen = distinct_best(screen, o.refine_best, mf.rms_radius);
  std::vector<IcpRun> fine(chosen.size());
  tbb::parallel_for(std::size_t{0}, chosen.size(), [&](std::size_t c) {
    fine[c] = refine(sets.sub, sets.sub_mirrored, index, screen.coarse[chosen[c]].transform,
                     o.max_iterations, o.polish_iterations, o);
  });
  const Ranking rk = rank_refined(fine, sets, mm.rms_radius, o.trim_fraction);

  // The winner (and any runner-up kept) converged on the subsample; finish it on all points.
  Finisher finish(sets, o);
  IcpResult best;
  best.starts_tried = static_cast<int>(starts.size());
  best.start = static_cast<int>(chosen[rk.winner]);
  int spent = screen.coarse[chosen[rk.winner]].iterations + fine[rk.winner].iterations;
  const IcpRun final_run = finish(fine[rk.winner], spent);
  std::vector<Similarity> plane_poses{finish.last_plane()};  // winner, then each alternative kept
  if (o.alternative_ratio > 0) {
    finish_alternatives(fine, rk, final_run, mf.rms_radius, o, finish, best, plane_poses);
    if (o.plane_iterations > 0 && !best.alternatives.empty())
      drop_by_plane_score(sets, finish.normals(), plane_poses, o, best);
  }
  best.transform = final_run.transform;
  best.rms = final_run.rms;
  best.iterations = spent;
  return best;
}

}  // namespace cagemark
