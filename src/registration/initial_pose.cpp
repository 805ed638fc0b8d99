#include "registration/initial_pose.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <numeric>

namespace cagemark {

namespace {

constexpr double kPi = 3.14159265358979323846;
// Axial sweep: 48 turns, 7.5° apart. Cages of revolution have local ICP minima at every ring step
// (the OpenSubdiv bishop and rook: 24 segments, so every 15°), and a start must fall within half
// a step (7.5°) of the truth to reach it; 16 turns missed it in tests.
constexpr int kAxialTurns = 48;

// The 24 proper rotations of the cube: signed permutation matrices with det +1.
std::vector<Eigen::Matrix3d> cube_rotations() {
  std::vector<Eigen::Matrix3d> out;
  const int perms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  for (const auto& p : perms)
    for (int signs = 0; signs < 8; ++signs) {
      Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
      for (int r = 0; r < 3; ++r) m(r, p[r]) = (signs >> r & 1) ? -1.0 : 1.0;
      if (m.determinant() > 0) out.push_back(m);
    }
  return out;
}

}  // namespace

std::vector<Eigen::Matrix3d> canonical_rotations(const Degeneracy& d, bool sign_flips) {
  std::vector<Eigen::Matrix3d> out;
  if (!sign_flips) {
    out.push_back(Eigen::Matrix3d::Identity());
    return out;
  }
  switch (d.kind) {
    case Degeneracy::None:
      // The principal axes are defined up to sign only: the four proper sign patterns.
      for (const Eigen::Vector3d& s : {Eigen::Vector3d(1, 1, 1), Eigen::Vector3d(1, -1, -1),
                                       Eigen::Vector3d(-1, 1, -1), Eigen::Vector3d(-1, -1, 1)})
        out.push_back(s.asDiagonal());
      break;
    case Degeneracy::Axial: {
      const Eigen::Vector3d axis = Eigen::Matrix3d::Identity().col(d.distinct);
      const Eigen::Vector3d perp = Eigen::Matrix3d::Identity().col((d.distinct + 1) % 3);
      const Eigen::Matrix3d half_turn = Eigen::AngleAxisd(kPi, perp).toRotationMatrix();
      for (int flip = 0; flip < 2; ++flip)
        for (int k = 0; k < kAxialTurns; ++k) {
          const Eigen::Matrix3d turn =
              Eigen::AngleAxisd(2.0 * kPi * k / kAxialTurns, axis).toRotationMatrix();
          out.push_back(flip ? Eigen::Matrix3d(turn * half_turn) : turn);
        }
      break;
    }
    case Degeneracy::Isotropic: {
      // No axis is defined: cover the rotation group. The cube group leaves points up to ~63°
      // from its nearest element; a second copy turned 45° about a body diagonal fills in between.
      const auto cube = cube_rotations();
      const Eigen::Matrix3d q =
          Eigen::AngleAxisd(kPi / 4, Eigen::Vector3d(1, 1, 1).normalized()).toRotationMatrix();
      for (const auto& g : cube) out.push_back(g);
      for (const auto& g : cube) out.push_back(g * q);
      break;
    }
  }
  return out;
}

Moments moments_of(const Positions& p) {
  // Far outliers would dominate second moments, so only points within 3 × the median distance
  // of the coordinate-wise median enter them (for a clean shape that is nearly all of them: even
  // a uniform rod reaches only 2 × its median distance).
  const Eigen::Index n = p.rows();
  Eigen::Vector3d median;
  for (int c = 0; c < 3; ++c) {
    std::vector<double> v(static_cast<std::size_t>(n));
    for (Eigen::Index i = 0; i < n; ++i) v[static_cast<std::size_t>(i)] = p(i, c);
    std::nth_element(v.begin(), v.begin() + n / 2, v.end());
    median[c] = v[static_cast<std::size_t>(n / 2)];
  }
  std::vector<double> dist(static_cast<std::size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i)
    dist[static_cast<std::size_t>(i)] = (p.row(i).transpose() - median).norm();
  std::vector<double> sorted = dist;
  std::nth_element(sorted.begin(), sorted.begin() + n / 2, sorted.end());
  const double limit = 3.0 * sorted[static_cast<std::size_t>(n / 2)];
  std::vector<Eigen::Index> rows;
  for (Eigen::Index i = 0; i < n; ++i)
    if (dist[static_cast<std::size_t>(i)] <= limit) rows.push_back(i);
  if (rows.size() < 3) {
    rows.resize(static_cast<std::size_t>(n));
    std::iota(rows.begin(), rows.end(), Eigen::Index{0});
  }
  Moments m;
  m.centroid.setZero();
  for (Eigen::Index i : rows) m.centroid += p.row(i).transpose();
  m.centroid /= static_cast<double>(rows.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (Eigen::Index i : rows) {
    const Eigen::Vector3d d = p.row(i).transpose() - m.centroid;
    cov += d * d.transpose();
  }
  cov /= static_cast<double>(rows.size());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  m.moments = eig.eigenvalues().cwiseMax(0.0);
  m.axes = eig.eigenvectors();
  if (m.axes.determinant() < 0) m.axes.col(2) = -m.axes.col(2);
  m.rms_radius = std::sqrt(std::max(0.0, cov.trace()));
  return m;
}

Degeneracy degeneracy_of(const Eigen::Vector3d& l, double gap) {
  Degeneracy d;
  if (!(l(2) > 0)) {
    d.kind = Degeneracy::Isotropic;
    return d;
  }
  const bool low_pair = (l(1) - l(0)) < gap * l(2);
  const bool high_pair = (l(2) - l(1)) < gap * l(2);
  if (low_pair && high_pair)
    d.kind = Degeneracy::Isotropic;
  else if (low_pair)
    d = {Degeneracy::Axial, 2};
  else if (high_pair)
    d = {Degeneracy::Axial, 0};
  return d;
}

std::vector<Similarity> moment_poses(const Moments& moving, const Moments& fixed, bool sign_flips,
                                     bool reflections) {
  // Take the worse-conditioned of the two sets: an axis is only usable if both define it.
  const Degeneracy dm = degeneracy_of(moving.moments), df = degeneracy_of(fixed.moments);
  Degeneracy d = dm;
  if (df.kind > d.kind) d = df;
  const double s = moving.rms_radius > 0 ? fixed.rms_radius / moving.rms_radius : 1.0;
  std::vector<Similarity> out;
  const auto gs = canonical_rotations(d, sign_flips);
  for (int mirrored = 0; mirrored < (reflections ? 2 : 1); ++mirrored)
    for (const Eigen::Matrix3d& g : gs) {
      // Moving's principal frame → canonical rotation (−G for the mirrored twin) → fixed's frame.
      Similarity t;
      t.R = fixed.axes * (mirrored ? Eigen::Matrix3d(-g) : g) * moving.axes.transpose();
      t.s = s;
      t.t = fixed.centroid - s * (t.R * moving.centroid);
      out.push_back(t);
    }
  return out;
}

}  // namespace cagemark
