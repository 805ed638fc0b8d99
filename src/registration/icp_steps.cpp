#include "registration/icp_steps.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "core/error.h"

namespace cagemark::detail {

namespace {

// Extrapolation of a trimmed-ICP step: at most 2^kMaxDoublings times the fitted motion.
constexpr int kMaxDoublings = 5;

// Rows of the `keep` closest pairs, in row order. Which rows is decided by (distance, row)
// records — ties at the cut broken by row — so the choice, and every sum over it (taken in row
// order), is deterministic. Linear time: nth_element finds the cut and one pass keeps what lies
// below it (sorting the kept pairs closest-first, as before, was ~5 % of the moved bench torus's
// profile; without it the moved rook verifies in 2.70 s instead of 2.84 s on one core).
struct Key {
  double d;
  std::uint32_t row;
  bool operator<(const Key& o) const { return d < o.d || (d == o.d && row < o.row); }
};
std::vector<std::uint32_t> closest_rows(const std::vector<Neighbour>& nb, std::size_t keep) {
  std::vector<std::uint32_t> order;
  order.reserve(std::min(keep, nb.size()));
  if (keep >= nb.size()) {
    for (std::size_t i = 0; i < nb.size(); ++i) order.push_back(static_cast<std::uint32_t>(i));
    return order;
  }
  std::vector<Key> keys(nb.size());
  for (std::size_t i = 0; i < nb.size(); ++i)
    keys[i] = {nb[i].squared_distance, static_cast<std::uint32_t>(i)};
  std::nth_element(keys.begin(), keys.begin() + static_cast<std::ptrdiff_t>(keep), keys.end());
  const Key cut = keys[keep];  // the first pair not kept
  for (std::size_t i = 0; i < nb.size(); ++i)
    if (Key{nb[i].squared_distance, static_cast<std::uint32_t>(i)} < cut)
      order.push_back(static_cast<std::uint32_t>(i));
  return order;
}

// The squared distance of the middle one of `rows` by distance (the (size / 2)-th closest).
double median_squared(const std::vector<Neighbour>& nb, const std::vector<std::uint32_t>& rows) {
  std::vector<Key> keys(rows.size());
  for (std::size_t k = 0; k < rows.size(); ++k) keys[k] = {nb[rows[k]].squared_distance, rows[k]};
  const auto mid = keys.begin() + static_cast<std::ptrdiff_t>(keys.size() / 2);
  std::nth_element(keys.begin(), mid, keys.end());
  return mid->d;
}

double rms_of(const std::vector<Neighbour>& nb, const std::vector<std::uint32_t>& rows) {
  double sum = 0;
  for (std::uint32_t i : rows) sum += nb[i].squared_distance;
  return std::sqrt(sum / static_cast<double>(rows.size()));
}

// Least-squares similarity over the given pairs; false when the moving rows coincide.
bool fit_pairs(const Positions& moving, const PointIndex& fixed, const std::vector<Neighbour>& nb,
               const std::vector<std::uint32_t>& rows, Similarity& out) {
  Positions from(static_cast<Eigen::Index>(rows.size()), 3), to(from.rows(), 3);
  for (std::size_t k = 0; k < rows.size(); ++k) {
    from.row(static_cast<Eigen::Index>(k)) = moving.row(rows[k]);
    to.row(static_cast<Eigen::Index>(k)) = fixed.points().row(nb[rows[k]].index);
  }
  try {
    out = fit_similarity(from, to);
  } catch (const InputError&) {
    return false;
  }
  return true;
}

// How far a change of pose moves the points: RMS over rows of |b(p) − a(p)|, relative to the RMS
// radius of a(moving). Closed form from moving's first and second moments, so O(1) per call.
struct PoseShift {
  Eigen::Vector3d mean;
  Eigen::Matrix3d second;  // mean of p·pᵀ
  double radius;           // RMS distance from the centroid
  explicit PoseShift(const Positions& p)
      : mean(p.colwise().mean().transpose()),
        second(p.transpose() * p / static_cast<double>(p.rows())),
        radius(std::sqrt(std::max(0.0, second.trace() - mean.squaredNorm()))) {}
  double operator()(const Similarity& a, const Similarity& b) const {
    const Eigen::Matrix3d M = b.s * b.R - a.s * a.R;
    const Eigen::Vector3d d = b.t - a.t;
    const double ms = (M * second * M.transpose()).trace() + 2 * d.dot(M * mean) + d.squaredNorm();
    const double r = a.s * radius;
    return r > 0 ? std::sqrt(std::max(0.0, ms)) / r : 0.0;
  }
};

}  // namespace

std::vector<Neighbour> nearest_all(const Positions& moving, const Similarity& t,
                                   const PointIndex& fixed, const std::vector<Neighbour>* hints) {
  std::vector<Neighbour> nb(static_cast<std::size_t>(moving.rows()));
  const bool hinted = hints && hints->size() == nb.size();
  for (Eigen::Index i = 0; i < moving.rows(); ++i) {
    const auto r = static_cast<std::size_t>(i);
    const Eigen::Vector3d q = t.apply(Eigen::Vector3d(moving.row(i)));
    nb[r] = hinted ? fixed.nearest(q, (*hints)[r].index) : fixed.nearest(q);
  }
  return nb;
}

std::size_t kept_count(std::size_t n, double trim) {
  const auto k = static_cast<std::size_t>(std::ceil(trim * static_cast<double>(n)));
  return std::clamp<std::size_t>(k, std::min<std::size_t>(3, n), n);
}

IcpRun trimmed_icp(const Positions& moving, const PointIndex& fixed, const Similarity& start,
                   int max_iterations, double trim, double tolerance) {
  const std::size_t keep = kept_count(static_cast<std::size_t>(moving.rows()), trim);
  IcpRun run;
  run.transform = start;
  std::vector<Neighbour> nb = nearest_all(moving, start, fixed);
  std::vector<std::uint32_t> rows = closest_rows(nb, keep);
  run.rms = rms_of(nb, rows);
  const PoseShift shift(moving);
  // Each fit lowers the sum over the kept pairs and re-pairing + re-trimming lowers it further,
  // so the trimmed RMS never rises; a rise can only be rounding, and then the old pose is optimal.
  run.converged = !(run.rms > 0);
  while (run.iterations < max_iterations && run.rms > 0) {
    Similarity next;
    if (!fit_pairs(moving, fixed, nb, rows, next)) {
      run.converged = true;
      break;
    }
    std::vector<Neighbour> next_nb = nearest_all(moving, next, fixed, &nb);
    std::vector<std::uint32_t> next_rows = closest_rows(next_nb, keep);
    double rms = rms_of(next_nb, next_rows);
    ++run.iterations;
    if (!(rms <= run.rms)) {
      run.converged = true;
      break;
    }
    // Point-to-point ICP crawls when the sets must slide along a surface (partial overlap, a
    // shifted centroid): successive steps repeat the same small motion. Extrapolate it, doubling
    // the step while that still lowers the trimmed RMS (a line search in the spirit of Besl &
    // McKay's accelerated ICP); only improvements are kept, so the descent stays monotone.
    Similarity step = compose(next, run.transform.inverse());
    for (int k = 0; k < kMaxDoublings; ++k) {
      const Similarity further = compose(step, next);
      std::vector<Neighbour> f_nb = nearest_all(moving, further, fixed, &next_nb);
      std::vector<std::uint32_t> f_rows = closest_rows(f_nb, keep);
      const double f_rms = rms_of(f_nb, f_rows);
      if (!(f_rms < rms)) break;
      next = further;
      rms = f_rms;
      next_nb.swap(f_nb);
      next_rows.swap(f_rows);
      step = compose(step, step);
    }
    const double gain = run.rms - rms, moved = shift(run.transform, next);
    run.transform = next;
    run.rms = rms;
    nb.swap(next_nb);
    rows.swap(next_rows);
    // Converged when the RMS stalls, or when the points barely move (√tolerance of their radius,
    // 1e-5 by default: far below what noise lets a pose be known to, and it spares large inputs
    // a long creep of negligible steps).
    if (gain <= tolerance * rms || moved <= std::sqrt(tolerance) || !(rms > 0)) {
      run.converged = true;
      break;
    }
  }
  return run;
}

IcpRun polish(const Positions& moving, const PointIndex& fixed, IcpRun run, int max_iterations,
              double trim, double tolerance) {
  const std::size_t keep = kept_count(static_cast<std::size_t>(moving.rows()), trim);
  std::vector<Neighbour> nb = nearest_all(moving, run.transform, fixed);
  const PoseShift shift(moving);
  for (int it = 0; it < max_iterations; ++it) {
    const std::vector<std::uint32_t> kept = closest_rows(nb, keep);
    const double limit2 = 9.0 * median_squared(nb, kept);  // (3 × median)²
    std::vector<std::uint32_t> inliers;
    for (std::uint32_t i = 0; i < nb.size(); ++i)
      if (nb[i].squared_distance <= limit2) inliers.push_back(i);
    Similarity next;
    if (inliers.size() < 3 || !fit_pairs(moving, fixed, nb, inliers, next)) break;
    ++run.iterations;
    const double moved = shift(run.transform, next);
    run.transform = next;
    nb = nearest_all(moving, run.transform, fixed, &nb);
    if (moved <= std::sqrt(tolerance)) break;
  }
  run.rms = rms_of(nb, closest_rows(nb, keep));
  return run;
}

double trimmed_rms(const std::vector<Neighbour>& nb, double trim) {
  return rms_of(nb, closest_rows(nb, kept_count(nb.size(), trim)));
}

double median_kept_distance(const std::vector<Neighbour>& nb, double s, double trim) {
  const std::vector<std::uint32_t> kept = closest_rows(nb, kept_count(nb.size(), trim));
  return std::sqrt(median_squared(nb, kept)) / s;
}

double truncated_score(const std::vector<Neighbour>& nb, double s, double tau) {
  if (!(s > 0)) return std::numeric_limits<double>::infinity();
  double sum = 0;
  for (const Neighbour& n : nb) {
    const double d = std::min(std::sqrt(n.squared_distance) / s, tau);
    sum += d * d;
  }
  return std::sqrt(sum / static_cast<double>(nb.size()));
}

}  // namespace cagemark::detail
