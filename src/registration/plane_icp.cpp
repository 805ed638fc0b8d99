#include "registration/plane_icp.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <string>

#include "core/error.h"

namespace cagemark {

namespace {

// One pair: moving row `row` (moved by the pose) against its nearest fixed point y, with y's
// unit normal n.
struct Pair {
  std::uint32_t row;
  std::uint32_t fixed;  // index of y in the fixed set
  Eigen::Vector3d y, n;
  double d2;  // squared point distance, fixed units
};

struct Sets {
  const Positions& moving;
  const PointIndex& fixed;
  const Positions& fixed_normals;
};

// With `before` (the pairs of a nearby pose, one per row), each search starts from the row's
// last partner: the same nearest point (PointIndex::nearest's hint), found faster.
std::vector<Pair> pair_up(const Sets& in, const Similarity& t,
                          const std::vector<Pair>* before = nullptr) {
  std::vector<Pair> out;
  out.reserve(static_cast<std::size_t>(in.moving.rows()));
  const bool hinted = before && before->size() == static_cast<std::size_t>(in.moving.rows());
  for (Eigen::Index i = 0; i < in.moving.rows(); ++i) {
    const Eigen::Vector3d x = t.apply(Eigen::Vector3d(in.moving.row(i)));
    const PointIndex::Neighbour nb =
        hinted ? in.fixed.nearest(x, (*before)[static_cast<std::size_t>(i)].fixed)
               : in.fixed.nearest(x);
    out.push_back({static_cast<std::uint32_t>(i), nb.index,
                   in.fixed.points().row(nb.index).transpose(),
                   in.fixed_normals.row(nb.index).transpose(), nb.squared_distance});
  }
  return out;
}

double median_of(std::vector<double> v) {
  if (v.empty()) return 0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// Inlier limit (squared point distance): factor × the median pair distance.
double limit_of(const std::vector<Pair>& pairs, double factor) {
  std::vector<double> d2;
  d2.reserve(pairs.size());
  for (const Pair& p : pairs) d2.push_back(p.d2);
  return factor * factor * median_of(d2);
}

// The combined squared residual of one pair: (n·d)² + λ|d|².
double residual2(const Eigen::Vector3d& d, const Eigen::Vector3d& n, double lambda) {
  const double r = n.dot(d);
  return r * r + lambda * d.squaredNorm();
}

// Truncated cost of pose t with its pairs: residuals capped at (1 + λ) × the inlier limit.
double cost_of(const Sets& in, const Similarity& t, const std::vector<Pair>& pairs, double cap2,
               double lambda) {
  const double cap = (1 + lambda) * cap2;
  double sum = 0;
  for (const Pair& p : pairs)
    sum += p.d2 > cap2
               ? cap
               : std::min(cap, residual2(t.apply(Eigen::Vector3d(in.moving.row(p.row))) - p.y, p.n,
                                         lambda));
  return sum;
}

}  // namespace

Positions estimate_normals(const PointIndex& index, int k) {
  const Positions& p = index.points();
  Positions n(p.rows(), 3);
  for (Eigen::Index i = 0; i < p.rows(); ++i) {
    const std::vector<PointIndex::Neighbour> nb =
        index.nearest_k(p.row(i).transpose(), static_cast<std::size_t>(std::max(3, k)));
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& q : nb) mean += p.row(q.index).transpose();
    mean /= static_cast<double>(nb.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const auto& q : nb) {
      const Eigen::Vector3d d = p.row(q.index).transpose() - mean;
      cov += d * d.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    n.row(i) = eig.eigenvectors().col(0).transpose();  // ascending: the least spread
  }
  return n;
}

PlaneIcpResult refine_point_to_plane(const Positions& moving, const PointIndex& fixed,
                                     const Positions& normals, const Similarity& start,
                                     const PlaneIcpOptions& o) {
  if (normals.rows() != static_cast<Eigen::Index>(fixed.size()))
    throw InputError("refine_point_to_plane: " + std::to_string(normals.rows()) + " normals for " +
                     std::to_string(fixed.size()) + " fixed points");
  if (moving.rows() < 3) throw InputError("refine_point_to_plane needs at least 3 moving points");
  const double lambda = std::max(0.0, o.point_weight);
  const Sets in{moving, fixed, normals};
  PlaneIcpResult res;
  res.transform = start;
  std::vector<Pair> pairs = pair_up(in, res.transform);
  double cap2 = limit_of(pairs, o.inlier_factor);
  for (int it = 0; it < o.max_iterations && cap2 > 0; ++it) {
    // Transformed points, their centroid (the update turns and scales about it) and RMS radius.
    const Positions q = res.transform.apply(moving);
    const Eigen::Vector3d c = q.colwise().mean().transpose();
    const double radius = std::sqrt((q.rowwise() - c.transpose()).rowwise().squaredNorm().mean());
    if (!(radius > 0)) break;
    // Unknowns x = (σ, ω·radius, τ): q' = c + (1 + σ)(q − c) + ω × (q − c) + τ, linearised; ω is
    // scaled by the radius so that all seven unknowns are lengths or ratios of like size. Without
    // fit_scale, σ has no column and stays 0 (the tiny damping below holds it).
    Eigen::Matrix<double, 7, 7> H = Eigen::Matrix<double, 7, 7>::Zero();
    Eigen::Matrix<double, 7, 1> g = Eigen::Matrix<double, 7, 1>::Zero();
    std::size_t used = 0;
    for (const Pair& p : pairs) {
      if (p.d2 > cap2) continue;
      const Eigen::Vector3d v = q.row(p.row).transpose() - c;
      const Eigen::Vector3d e = q.row(p.row).transpose() - p.y;
      Eigen::Matrix<double, 3, 7> J;
      J.col(0) = o.fit_scale ? v : Eigen::Vector3d::Zero();
      Eigen::Matrix3d vx;
      vx << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
      J.block<3, 3>(0, 1) = -vx / radius;
      J.block<3, 3>(0, 4) = Eigen::Matrix3d::Identity();
      const Eigen::Matrix<double, 1, 7> Jn = p.n.transpose() * J;
      H += Jn.transpose() * Jn + lambda * J.transpose() * J;
      g += Jn.transpose() * p.n.dot(e) + lambda * J.transpose() * e;
      ++used;
    }
    if (used < 7) break;
    // A tiny Levenberg term keeps exactly unconstrained directions (a perfect symmetry) still.
    H.diagonal().array() += 1e-9 * H.diagonal().maxCoeff() + 1e-300;
    Eigen::Matrix<double, 7, 1> x = -H.ldlt().solve(g);
    if (!x.allFinite()) break;
    const double big = std::max(std::abs(x(0)), x.segment<3>(1).norm() / radius);
    if (big > o.max_step) x *= o.max_step / big;
    const double old_cost = cost_of(in, res.transform, pairs, cap2, lambda);
    // Apply the update exactly (a rotation, not its linearisation); halve it while it does not pay.
    bool accepted = false;
    Similarity next;
    std::vector<Pair> next_pairs;
    for (int halving = 0; halving < 4 && !accepted; ++halving, x *= 0.5) {
      const Eigen::Vector3d w = x.segment<3>(1) / radius;
      const double angle = w.norm();
      const Eigen::Matrix3d dR = angle > 0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix()
                                           : Eigen::Matrix3d::Identity();
      const double ds = 1 + x(0);
      if (!(ds > 0)) continue;
      Similarity u;  // p ↦ c + ds·dR·(p − c) + τ
      u.R = dR;
      u.s = ds;
      u.t = c + x.segment<3>(4) - ds * (dR * c);
      next = compose(u, res.transform);
      next_pairs = pair_up(in, next, &pairs);
      accepted = cost_of(in, next, next_pairs, cap2, lambda) < old_cost;
    }
    if (!accepted) break;
    // How far the update moved the points, relative to their radius.
    const double shift =
        std::sqrt((next.apply(moving) - q).rowwise().squaredNorm().mean()) / radius;
    res.transform = next;
    ++res.iterations;
    pairs = std::move(next_pairs);
    cap2 = limit_of(pairs, o.inlier_factor);
    if (shift < o.tolerance) break;
  }
  // Final RMS point-to-plane distance over the inlier pairs.
  double sum = 0;
  std::size_t count = 0;
  for (const Pair& p : pairs) {
    if (p.d2 > cap2) continue;
    const double r = p.n.dot(res.transform.apply(Eigen::Vector3d(moving.row(p.row))) - p.y);
    sum += r * r;
    ++count;
  }
  res.rms = count > 0 ? std::sqrt(sum / static_cast<double>(count)) : 0.0;
  return res;
}

}  // namespace cagemark
