#include "registration/icp.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>

#include "core/error.h"
#include "registration/icp_steps.h"
#include "registration/initial_pose.h"
#include "registration/point_index.h"

namespace cagemark {

namespace {

using detail::IcpRun;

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
bool close_poses(const Similarity& a, const Similarity& b, double radius) {
  constexpr double kTwoDegrees = 2.0 * 3.14159265358979323846 / 180.0;
  if (a.R.determinant() * b.R.determinant() < 0) return false;
  return rotation_angle(a.R * b.R.transpose()) < kTwoDegrees && std::abs(a.s / b.s - 1) < 0.02 &&
         (a.t - b.t).norm() < 0.02 * radius;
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
      o.coarse_points < 3 || o.refine_best < 1 || !(o.tolerance >= 0))
    throw UsageError(
        "IcpOptions: iteration counts and tolerance must be >= 0, coarse_points "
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
  // Screening on an even-stride subsample (the whole set when it is small), no polish.
  const Eigen::Index n = moving.rows(), k = std::min<Eigen::Index>(n, o.coarse_points);
  Positions sub(k, 3), sub_mirrored(k, 3);
  for (Eigen::Index i = 0; i < k; ++i) {
    sub.row(i) = moving.row((i * n) / k);
    sub_mirrored.row(i) = mirrored.row((i * n) / k);
  }
  std::vector<IcpRun> coarse(starts.size());
  std::vector<double> coarse_score(starts.size());
  for (std::size_t s = 0; s < starts.size(); ++s) {
    coarse[s] = refine(sub, sub_mirrored, index, starts[s], o.coarse_iterations, 0, o);
    coarse_score[s] = coarse[s].transform.s > 0 ? coarse[s].rms / coarse[s].transform.s
                                                : std::numeric_limits<double>::infinity();
  }
  std::vector<std::size_t> order(starts.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return coarse_score[a] < coarse_score[b]; });

  // Refine the best distinct coarse poses (neighbouring starts often land in the same basin) to
  // convergence, still on the subsample.
  std::vector<std::size_t> chosen;
  std::vector<IcpRun> fine;
  for (std::size_t s : order) {
    if (static_cast<int>(chosen.size()) >= o.refine_best) break;
    bool duplicate = false;
    for (std::size_t c : chosen)
      duplicate = duplicate || close_poses(coarse[s].transform, coarse[c].transform, mf.rms_radius);
    if (duplicate) continue;
    chosen.push_back(s);
    fine.push_back(refine(sub, sub_mirrored, index, coarse[s].transform, o.max_iterations,
                          o.polish_iterations, o));
  }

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
  auto finish = [&](IcpRun run, int& spent) {
    for (Eigen::Index size = std::min<Eigen::Index>(n, 8 * k); k < n;
         size = std::min<Eigen::Index>(n, 8 * size)) {
      Positions stage(size, 3), stage_mirrored(size, 3);
      for (Eigen::Index i = 0; i < size; ++i) {
        stage.row(i) = moving.row((i * n) / size);
        stage_mirrored.row(i) = mirrored.row((i * n) / size);
      }
      run = refine(stage, stage_mirrored, index, run.transform, o.max_iterations, o.polish_iterations, o);
      spent += run.iterations;
      if (size == n) break;
    }
    return run;
  };

  IcpResult best;
  best.starts_tried = static_cast<int>(starts.size());
  best.start = static_cast<int>(chosen[winner]);
  int spent = coarse[chosen[winner]].iterations + fine[winner].iterations;
  const IcpRun final_run = finish(fine[winner], spent);
  if (o.alternative_ratio > 0) {
    std::vector<std::pair<double, std::size_t>> others;
    for (std::size_t c = 0; c < fine.size(); ++c) {
      if (c == winner || !(fine[c].transform.s > 0)) continue;
      const double ratio = detail::truncated_score(nbs[c], fine[c].transform.s, tau) / std::max(best_score, 1e-300);
      if (ratio <= o.alternative_ratio) others.emplace_back(ratio, c);
    }
    std::stable_sort(others.begin(), others.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    for (const auto& [ratio, c] : others) {
      if (static_cast<int>(best.alternatives.size()) >= o.max_alternatives) break;
      int unused = 0;
      const IcpRun alt = finish(fine[c], unused);
      // Finishing can bring a runner-up into the winner's basin: keep distinct poses only.
      bool duplicate = close_poses(alt.transform, final_run.transform, mf.rms_radius);
      for (const auto& a : best.alternatives)
        duplicate = duplicate || close_poses(alt.transform, a.transform, mf.rms_radius);
      if (!duplicate) best.alternatives.push_back({alt.transform, alt.rms, ratio});
    }
  }
  best.transform = final_run.transform;
  best.rms = final_run.rms;
  best.iterations = spent;
  return best;
}

}  // namespace cagemark
