#pragma once
/// \file cage_solver.h
/// The least-squares core of the cage fits: argmin over the control points P (#n by 3) of
///     Σ_k (S_k P − t_k)ᵀ Q_k (S_k P − t_k)  +  Σ_j (R_j P − u_j)ᵀ W_j (R_j P − u_j)  +  λ ‖P −
///     P₀‖²
/// (+ μ ‖G (P − P₀)‖² per axis with an optional sparse operator G), where S_k are rows of a sparse
/// matrix S (#K by n; samples), R_j = Σ_c w_jc S_{i_jc} mixes three rows of S (a point inside a
/// refined triangle, for the reverse direction of the surface fit), Q_k and W_j are 3×3 positive
/// semi-definite forms and t_k, u_j target points. The normal equations are 3n×3n sparse; their
/// block pattern (SᵀS plus the pairs that share a triangle) is built once and factorised with
/// Eigen's SimplicialLDLT, its ordering analysed once.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "subdiv/subdivide.h"

namespace cagemark {

/// Targets for the rows of S: K points and K forms (a zero form drops the row).
struct SampleTargets {
  Positions points;                    ///< K by 3
  std::vector<Eigen::Matrix3d> forms;  ///< K
};

/// A target for a point inside triangle (rows[0], rows[1], rows[2]) of S's refined mesh.
struct MixedTarget {
  std::array<std::uint32_t, 3> rows{};
  Eigen::Vector3d weights = Eigen::Vector3d::Zero();  ///< barycentric, sum 1
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  Eigen::Matrix3d form = Eigen::Matrix3d::Zero();
};

class CageSolver {
 public:
  /// `S`: K by n rows. `triangles` (optional): triples of S's rows that MixedTargets may mix;
  /// their pairs join the pattern. `smoothing` (optional, n by n, e.g. the cage's graph
  /// Laplacian): solve() may add μ ‖G (P − anchor)‖² per axis. All must outlive the solver.
  /// How the normal matrix's pattern is found: Automatic marks every row's and triangle's
  /// support in a bitmap up to 4096 control points and multiplies the sparse matrices out
  /// beyond; Products always multiplies (the same pattern, slower; for tests).
  enum class PatternBuild { Automatic, Products };
  explicit CageSolver(const SparseRows& S,
                      const std::vector<std::array<std::uint32_t, 3>>* triangles = nullptr,
                      const Eigen::SparseMatrix<double>* smoothing = nullptr,
                      PatternBuild build = PatternBuild::Automatic);
  ~CageSolver();
  CageSolver(const CageSolver&) = delete;
  CageSolver& operator=(const CageSolver&) = delete;

  /// One solve with λ = relative × (mean diagonal of the normal matrix) + absolute, anchored at
  /// `anchor` (#n by 3). `mixed` may be null. Throws InternalError when the factorisation fails
  /// even after raising λ a hundredfold five times.
  Positions solve(const SampleTargets& targets, const Positions& anchor, double relative,
                  double absolute = 0, const std::vector<MixedTarget>* mixed = nullptr,
                  double smoothing = 0);
  /// The last solve's targets again with another anchor and λ (no reassembly). UsageError
  /// before any solve().
  Positions resolve(const Positions& anchor, double relative, double absolute = 0);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cagemark
