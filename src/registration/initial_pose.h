#pragma once
/// \file initial_pose.h
/// Initial poses for ICP from second moments (centroid, principal axes, RMS radius).
#include <vector>

#include "mesh/cage.h"
#include "registration/transform.h"

namespace cagemark {

/// Centroid, principal axes and spread of a point set (#N by 3), from the points within 3 × the
/// median distance of the coordinate-wise median (robust to far outliers).
struct Moments {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();  ///< columns, ascending moments, det +1
  Eigen::Vector3d moments = Eigen::Vector3d::Zero();   ///< eigenvalues of the covariance (units²)
  double rms_radius = 0;                               ///< sqrt(trace of the covariance)
};
Moments moments_of(const Positions& p);

/// Which principal moments are too close for their axes to be trusted (relative gap to the
/// largest moment below `gap`): none, one pair (axis `distinct` is still defined), or all three.
struct Degeneracy {
  enum Kind { None, Axial, Isotropic } kind = None;
  int distinct = 2;  ///< for Axial: index (0..2) of the well-defined axis
};
Degeneracy degeneracy_of(const Eigen::Vector3d& ascending_moments, double gap = 0.15);

/// Similarities mapping `moving` onto `fixed` by matching centroids, RMS radii and principal axes:
/// the 4 proper sign combinations (plus the 4 improper ones if `reflections`), or only the first
/// if `!sign_flips`. With degenerate moments of `moving` or `fixed` the axes are arbitrary, so the
/// candidates become a sweep: 48 turns (7.5° apart) about the distinct axis, each with and
/// without a half-turn that reverses that axis (Axial), or the 24 rotations of the cube and the
/// same turned by 45° about a body diagonal (Isotropic). Mirrored candidates have det R = −1.
std::vector<Similarity> moment_poses(const Moments& moving, const Moments& fixed, bool sign_flips,
                                     bool reflections);

/// The rotations G of the canonical (principal-axes) frame moment_poses tries, identity first:
/// only the identity without `sign_flips`; else the four proper sign patterns (None), 48 turns
/// about the distinct axis with and without the half-turn reversing it (Axial), or the cube
/// group and its copy turned 45° about a body diagonal (Isotropic). In the frame of a point set
/// with principal axes A (det +1), G acts as A G Aᵀ.
std::vector<Eigen::Matrix3d> canonical_rotations(const Degeneracy& d, bool sign_flips);

}  // namespace cagemark
