#pragma once
/// \file fit.h
/// The control-mesh synchronisation fit (Lavoué et al. 2007, Sec. 3.4.2, Eq. 12–14): move the
/// reference cage's control points so that its sample points S_k = S_k · P (rows of a subdivision
/// matrix) lie on the suspect surface, by iterated least squares on Pottmann–Leopoldseder
/// squared-distance approximants.
///
/// Per iteration: footpoints f_k of the samples on the suspect (closest points, AABB tree), the
/// frame at each footpoint (e1, e2 principal directions from the normal-cycle tensor interpolated
/// with barycentric weights, e3 the interpolated vertex normal), and the approximant
///     F_k(x) = w1 (e1·(x−f))² + w2 (e2·(x−f))² + (e3·(x−f))²,  w_i = d κ_i / (1 + d κ_i)
/// (Eq. 12 with ρ_i = 1/κ_i; d the signed distance of the sample along e3), each w_i clamped to
/// [0, 1] so the form stays positive semi-definite (w_i = 1 beyond the centre of curvature).
/// Summing Σ_k ω_k F_k(S_k · P) gives sparse 3n×3n normal equations, solved with Eigen's
/// SimplicialLDLT (pattern analysed once: it is the block pattern of SᵀS). A Tikhonov term
/// λ‖P − P_prev‖² with λ = `regularisation` × mean diagonal keeps directions the surface cannot
/// see (tangential motion on flat parts) where they were. Iterations stop when the residual no
/// longer falls by `min_improvement` (relative) or after `max_iterations`; the best iterate is
/// returned. Robust weights ω_k: 0 for samples farther than `trim_factor` × the median distance
/// (parts of the reference missing from the suspect, e.g. a cropped suspect), 1 otherwise.
///
/// Vertex mode (our extension): when the suspect's vertices ARE the sample points (an exact
/// subdivision at the sample level, triangulated or not, on the limit surface or noised),
/// synchronise() uses point-to-point targets instead — f_k = the suspect vertex matched to
/// sample k, F_k(x) = ‖x − f_k‖² — which also recovers tangential displacements that no surface
/// distance can see. See sync/synchronise.h for when it is chosen.
#include <cstdint>
#include <vector>

#include "metrics/closest_point.h"
#include "registration/point_index.h"
#include "subdiv/subdivide.h"
#include "sync/curvature.h"
#include "sync/surface.h"

namespace cagemark {

struct FitOptions {
  int max_iterations = 20;        ///< cap on least-squares solves
  double min_improvement = 0.01;  ///< stop when the RMS residual falls by less than this fraction
  double regularisation = 1e-6;   ///< λ floor, relative to the mean diagonal of the normal matrix
  /// Expected size of the displacement being recovered (the mark), in suspect units; 0 = off.
  /// Adds λ = (σ / prior)² with σ the current RMS residual: the Bayesian weight of a Gaussian
  /// prior of that size against samples of that noise. Exact suspects (σ → 0) are fitted
  /// exactly; noisy or simplified ones keep what the surface cannot tell (tangential sliding
  /// on flat parts) at the start cage instead of letting noise push it.
  double prior_amplitude = 0;
  double trim_factor = 4.0;       ///< samples beyond this × median distance get weight 0
  bool use_curvature = true;      ///< false: w1 = w2 = 0 (plain point-to-plane)
  bool anchor_to_start = true;    ///< regularise towards the start cage, not the previous iterate
};

struct FitResult {
  Positions cage;                  ///< #n by 3 fitted control points (units of the suspect)
  /// RMS sample-to-suspect distance (suspect units) of the start (entry 0) and after each solve.
  std::vector<double> residuals;
  std::vector<double> mean_residuals;  ///< the same as mean (L1) distances
  int iterations = 0;              ///< solves performed
  int best = 0;                    ///< index into residuals of the returned cage
};

/// Targets of one iteration, for fit_step: per sample a point and a 3×3 PSD form.
struct SampleTargets {
  Positions points;                    ///< K by 3
  std::vector<Eigen::Matrix3d> forms;  ///< K (zero form = sample ignored)
};

/// One regularised least-squares solve: argmin Σ_k (S_k P − t_k)ᵀ Q_k (S_k P − t_k)
/// + λ‖P − previous‖². Reuses the factorisation pattern across calls.
class CageSolver {
 public:
  /// `S`: K by n rows (each sums to 1). Builds the block pattern of SᵀS.
  explicit CageSolver(const SparseRows& S);
  ~CageSolver();
  CageSolver(const CageSolver&) = delete;
  CageSolver& operator=(const CageSolver&) = delete;
  /// λ = relative × mean diagonal + absolute. Throws InternalError when the factorisation fails
  /// even after raising λ.
  Positions solve(const SampleTargets& targets, const Positions& previous, double relative,
                  double absolute = 0);

 private:
  struct Impl;
  Impl* impl_;
};

/// Surface fit: iterates footpoints → approximants → solve from `start` (#n by 3, suspect units).
/// `index` and `curvature` are over `suspect`; the curvature field fills its cache as footpoints
/// land. `vertices` (optional, over suspect.vertices): the first footpoint search of each sample
/// starts from a face of its nearest suspect vertex, later ones from the previous footpoint's
/// face (much faster than unhinted searches on large suspects; same answers).
/// Throws InputError when S's column count differs from start's rows.
FitResult fit_surface(const SparseRows& S, const Positions& start, const SurfaceMesh& suspect,
                      const TriangleIndex& index, CurvatureField& curvature, const FitOptions& options = {},
                      const PointIndex* vertices = nullptr);

/// Vertex fit: point-to-point onto fixed targets (#K by 3, rows matched to S's rows; `use[k]`
/// false drops sample k). One solve, regularised towards `start`.
Positions fit_vertices(const SparseRows& S, const Positions& start, const Positions& targets,
                       const std::vector<std::uint8_t>& use, double regularisation = 1e-6);

}  // namespace cagemark
