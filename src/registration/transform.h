#pragma once
/// \file transform.h
/// Global transforms of point sets (similarity, affine) and their least-squares fits from known
/// correspondences. Positions are #V by 3 row-major (see mesh/cage.h); a transform acts on each
/// row p as  p' = s·R·p + t  (Similarity) or  p' = A·p + t  (Affine). Units are those of the
/// positions; angles are radians.
#include <Eigen/Core>

#include "mesh/cage.h"

namespace cagemark {

/// p ↦ s·R·p + t. R is a rotation (det +1) except when produced by align_icp with
/// IcpOptions::allow_reflection, where it may be a reflection (det −1).
struct Similarity {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  double s = 1.0;
  Eigen::Vector3d t = Eigen::Vector3d::Zero();

  /// Applies the transform to every row (#V by 3 in, #V by 3 out).
  Positions apply(const Positions& p) const;
  /// Applies the transform to one point.
  Eigen::Vector3d apply(const Eigen::Vector3d& p) const { return s * (R * p) + t; }
  /// The inverse map p ↦ (1/s)·Rᵀ·(p − t). Requires s != 0.
  Similarity inverse() const;
};

/// p ↦ A·p + t with a general 3×3 matrix A.
struct Affine {
  Eigen::Matrix3d A = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();

  /// Applies the transform to every row (#V by 3 in, #V by 3 out).
  Positions apply(const Positions& p) const;
  Eigen::Vector3d apply(const Eigen::Vector3d& p) const { return A * p + t; }
};

/// outer ∘ inner: the similarity that applies `inner` first, then `outer`.
Similarity compose(const Similarity& outer, const Similarity& inner);

/// Rotation angle in radians, in [0, π], of a rotation matrix (the angle of its axis–angle form).
/// Robust near 0 and π (clamps the cosine).
double rotation_angle(const Eigen::Matrix3d& R);

/// Least-squares similarity mapping `from` onto `to` (rows correspond; both #N by 3, N >= 3):
/// minimises Σ wᵢ ‖s·R·fromᵢ + t − toᵢ‖² over rotations R (det +1, never a reflection), scale
/// s > 0 and translation t (Umeyama 1991). `weights` is empty (all 1) or #N non-negative values
/// with a positive sum. Throws InputError when the row counts differ, N < 3, weights are invalid,
/// or the weighted `from` points all coincide (no scale is defined).
Similarity fit_similarity(const Positions& from, const Positions& to,
                          const Eigen::VectorXd& weights = Eigen::VectorXd());

/// Least-squares affine map mapping `from` onto `to` (rows correspond; both #N by 3, N >= 4):
/// minimises Σ wᵢ ‖A·fromᵢ + t − toᵢ‖² over all 3×3 A and t. Weights as fit_similarity. Throws
/// InputError when the weighted `from` points are coplanar (or worse): A is then not determined.
Affine fit_affine(const Positions& from, const Positions& to,
                  const Eigen::VectorXd& weights = Eigen::VectorXd());

}  // namespace cagemark
