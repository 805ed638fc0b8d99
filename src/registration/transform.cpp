#include "registration/transform.h"

#include <Eigen/LU>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <string>

#include "core/error.h"

namespace cagemark {

namespace {

// Validates shapes and weights shared by both fits; returns the normalised weights (sum 1).
Eigen::VectorXd checked_weights(const Positions& from, const Positions& to,
                                const Eigen::VectorXd& weights, Eigen::Index min_rows,
                                const char* what) {
  if (from.rows() != to.rows())
    throw InputError(std::string(what) + ": the two point sets have " +
                     std::to_string(from.rows()) + " and " + std::to_string(to.rows()) +
                     " rows; a fit with known correspondence needs one row per pair");
  if (from.rows() < min_rows)
    throw InputError(std::string(what) + " needs at least " + std::to_string(min_rows) +
                     " point pairs, got " + std::to_string(from.rows()));
  if (!from.allFinite() || !to.allFinite())
    throw InputError(std::string(what) + ": positions contain NaN or infinite values");
  Eigen::VectorXd w;
  if (weights.size() == 0) {
    w = Eigen::VectorXd::Ones(from.rows());
  } else {
    if (weights.size() != from.rows())
      throw InputError(std::string(what) + ": " + std::to_string(weights.size()) +
                       " weights given for " + std::to_string(from.rows()) +
                       " pairs; give one weight per pair or none");
    if (!weights.allFinite() || (weights.array() < 0).any())
      throw InputError(std::string(what) + ": weights must be finite and non-negative");
    w = weights;
  }
  const double sum = w.sum();
  if (!(sum > 0)) throw InputError(std::string(what) + ": the weights sum to zero");
  return w / sum;
}

Eigen::Vector3d weighted_mean(const Positions& p, const Eigen::VectorXd& w) {
  return (p.transpose() * w).eval();
}

}  // namespace

Positions Similarity::apply(const Positions& p) const {
  Positions out = p * (s * R).transpose();
  out.rowwise() += t.transpose();
  return out;
}

Similarity Similarity::inverse() const {
  Similarity inv;
  inv.R = R.transpose();
  inv.s = 1.0 / s;
  inv.t = -(inv.s * (inv.R * t));
  return inv;
}

Positions Affine::apply(const Positions& p) const {
  Positions out = p * A.transpose();
  out.rowwise() += t.transpose();
  return out;
}

Similarity compose(const Similarity& outer, const Similarity& inner) {
  Similarity c;
  c.R = outer.R * inner.R;
  c.s = outer.s * inner.s;
  c.t = outer.s * (outer.R * inner.t) + outer.t;
  return c;
}

double rotation_angle(const Eigen::Matrix3d& R) {
  // acos of (trace − 1)/2 loses precision near 0 and π; atan2 of sinθ (half the norm of the skew
  // part) and cosθ keeps ~1e-16 absolute accuracy over the whole range [0, π].
  const Eigen::Vector3d skew(R(2, 1) - R(1, 2), R(0, 2) - R(2, 0), R(1, 0) - R(0, 1));
  const double sin_part = 0.5 * skew.norm();
  const double cos_part = std::clamp(0.5 * (R.trace() - 1.0), -1.0, 1.0);
  return std::atan2(sin_part, cos_part);
}

Similarity fit_similarity(const Positions& from, const Positions& to,
                          const Eigen::VectorXd& weights) {
  const Eigen::VectorXd w = checked_weights(from, to, weights, 3, "fit_similarity");
  const Eigen::Vector3d mf = weighted_mean(from, w), mt = weighted_mean(to, w);
  Positions cf = from, ct = to;
  cf.rowwise() -= mf.transpose();
  ct.rowwise() -= mt.transpose();
  // Umeyama (1991): Σ = Σᵢ wᵢ·(toᵢ − μt)(fromᵢ − μf)ᵀ = U·D·Vᵀ; R = U·S·Vᵀ with S fixing det +1;
  // s = tr(D·S) / σ²_from; t = μt − s·R·μf.
  const Eigen::Matrix3d cov = ct.transpose() * w.asDiagonal() * cf;
  const double var_from = (cf.array().square().rowwise().sum().matrix().transpose() * w)(0);
  if (!(var_from > 0))
    throw InputError(
        "fit_similarity: all weighted source points coincide, so no rotation or "
        "scale is defined; give at least 3 distinct, non-collinear points");
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Vector3d sign(1.0, 1.0, 1.0);
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) sign(2) = -1.0;
  Similarity out;
  out.R = svd.matrixU() * sign.asDiagonal() * svd.matrixV().transpose();
  out.s = svd.singularValues().dot(sign) / var_from;
  out.t = mt - out.s * (out.R * mf);
  return out;
}

Affine fit_affine(const Positions& from, const Positions& to, const Eigen::VectorXd& weights) {
  const Eigen::VectorXd w = checked_weights(from, to, weights, 4, "fit_affine");
  const Eigen::Vector3d mf = weighted_mean(from, w), mt = weighted_mean(to, w);
  // Weighted least squares as an ordinary one on √w-scaled centred rows: X·Aᵀ = Y. QR on X (not
  // the normal equations XᵀX) keeps the recovered A exact to ~1e-15 relative.
  Eigen::MatrixXd X = from.rowwise() - mf.transpose();
  Eigen::MatrixXd Y = to.rowwise() - mt.transpose();
  const Eigen::ArrayXd sw = w.array().sqrt();
  X.array().colwise() *= sw;
  Y.array().colwise() *= sw;
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(X);
  qr.setThreshold(1e-12);
  if (qr.rank() < 3)
    throw InputError(
        "fit_affine: the weighted source points are coplanar or collinear, so a "
        "3D affine map is not determined; give at least 4 non-coplanar points");
  Affine out;
  out.A = qr.solve(Y).transpose();
  out.t = mt - out.A * mf;
  return out;
}

}  // namespace cagemark
