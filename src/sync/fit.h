#pragma once
/// \file fit.h
/// The control-mesh synchronisation fit (Lavoué et al. 2007, Sec. 3.4.2, Eq. 12–14): move the
/// reference cage's control points so that its sample points S_k = S_k · P (rows of a subdivision
/// matrix) lie on the suspect surface, by iterated least squares on Pottmann–Leopoldseder
/// squared-distance approximants.
///
/// Per iteration (forward direction, the paper's): footpoints f_k of the samples on the suspect
/// (closest points, AABB tree), the frame at each footpoint (e1, e2 principal directions from
/// the normal-cycle tensor interpolated with barycentric weights, e3 the normal averaged over the
/// same ball), and the approximant
///     F_k(x) = w1 (e1·(x−f))² + w2 (e2·(x−f))² + (e3·(x−f))²,  w_i = d κ_i / (1 + d κ_i)
/// (Eq. 12 with ρ_i = 1/κ_i; d the signed distance of the sample along e3), each w_i clamped to
/// [0, 1] so the form stays positive semi-definite (w_i = 1 beyond the centre of curvature).
///
/// Reverse direction (our extension, on by default): every suspect vertex (up to
/// `reverse_points`, an even stride) is also pulled point-to-plane onto the current refined
/// reference mesh — its closest point there is a barycentric mix of three rows of S, so the term
/// stays linear in P. Simplification by halfedge collapses and remeshing by projection leave the
/// suspect's vertices ON the marked surface while its facets cut chords under it: this term has
/// no chord bias. Both directions carry the same total weight.
///
/// The sum of all terms gives sparse 3n×3n normal equations (sync/cage_solver.h). A Gaussian
/// prior λ‖P − P_start‖², λ = (σ / prior_amplitude)² with σ the current RMS residual, keeps what
/// the surface cannot tell (tangential sliding of control points over flat or gently curved
/// parts) at the reference instead of letting noise and chords push it: an exact suspect (σ → 0)
/// is fitted exactly. Samples beyond `trim_factor` × the median distance are dropped (parts the
/// suspect lacks). Iterations stop when the residual no longer falls by `min_improvement` or
/// after `max_iterations`; the best iterate is returned.
#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "metrics/closest_point.h"
#include "registration/point_index.h"
#include "subdiv/subdivide.h"
#include "sync/cage_solver.h"
#include "sync/curvature.h"
#include "sync/surface.h"

namespace cagemark {

struct FitOptions {
  int max_iterations = 10;        ///< cap on least-squares solves (the paper needed 5)
  double min_improvement = 0.03;  ///< stop when the residual falls by less than this fraction
  double regularisation = 1e-6;   ///< λ floor, relative to the mean diagonal of the normal matrix
  /// Expected size of the displacement being recovered (the mark), in suspect units; 0 = no prior.
  double prior_amplitude = 0;
  double trim_factor = 4.0;   ///< samples beyond this × median distance get weight 0
  bool use_curvature = true;  ///< false: w1 = w2 = 0 (plain point-to-plane)
  bool reverse = true;        ///< add the reverse direction (suspect vertices → reference)
  /// Smoothness prior: adds smoothness × λ_prior × ‖G (P − anchor)‖² (FitProblem::smoothing),
  /// so what the surface cannot see is filled in from the neighbours rather than left at 0.
  double smoothness = 30;
  std::size_t reverse_points = 20000;  ///< suspect vertices used by the reverse term (even stride)
  /// Total weight of the reverse term relative to the forward one, × max(1, K / V): a suspect
  /// with fewer vertices (V) than the fit has samples (K) is coarse, its facets cut chords, and
  /// its vertices are the better evidence.
  double reverse_weight = 1.0;
};

struct FitResult {
  Positions cage;  ///< #n by 3 fitted control points (units of the suspect)
  /// RMS residual (suspect units) of the start (entry 0) and after each solve: the forward RMS,
  /// or sqrt((forward² + reverse²) / 2) with the reverse term.
  std::vector<double> residuals;
  std::vector<double> mean_residuals;  ///< the forward mean (L1) distances
  int iterations = 0;                  ///< solves performed
  int best = 0;                        ///< index into residuals of the returned cage
};

/// What the surface fit works on. `mesh_rows` (#refined by n) are the rows of the refined
/// reference mesh, `triangles` its faces; the forward samples are its first `forward_rows` rows.
struct FitProblem {
  const SparseRows* mesh_rows = nullptr;
  Eigen::Index forward_rows = 0;
  const std::vector<std::array<std::uint32_t, 3>>* triangles = nullptr;
  const Positions* anchor = nullptr;  ///< centre of the prior (#n by 3); null = the start cage
  /// Optional n by n operator G of the smoothness prior (e.g. cage_smoothing_operator()).
  const Eigen::SparseMatrix<double>* smoothing = nullptr;
  /// Optional solver from make_fit_solver() for these rows, triangles and smoothing and the
  /// fit's options, reused by every fit of one problem (pose trials, continuations, pose
  /// rounds); null = each fit builds its own. Building one costs about as much as a solve:
  /// the normal-matrix pattern (SᵀS and the triangle unions) and its symbolic analysis
  /// (170 ms for the rook's 49k level-3 rows, built 11 times by one moved verify).
  CageSolver* solver = nullptr;
  /// Optional triangle_adjacency(*triangles), shared by the fits of one problem for the reverse
  /// term's walks; null = each fit's reverse term builds it (a sort of every half-edge: ~20 ms
  /// for the rook's level 3, once per pose trial).
  const std::vector<std::array<std::uint32_t, 3>>* adjacency = nullptr;
};

/// The solver fit_surface() builds for `problem` under `options` (problem.solver ignored).
std::unique_ptr<CageSolver> make_fit_solver(const FitProblem& problem, const FitOptions& options);

/// G = I − D⁻¹A of the cage's edge graph: (G d)_v is how far vertex v's displacement is from
/// its neighbours' mean. ‖G d‖² is small for smooth displacement fields (a mark on the lowest
/// spectral coefficients, a pose change) and large for rough ones.
Eigen::SparseMatrix<double> cage_smoothing_operator(const Topology& cage);

/// What a surface fit carries from one iteration to the next besides the cage: the forward
/// footpoints' triangles and the reverse term's footpoints, from which its next search walks
/// (the walk is greedy, so where it starts can change where it ends). A fit given a session
/// leaves its state there; the next fit given the same session, started from the last one's
/// cage with the same problem and options, continues exactly as one longer fit would
/// (before its stopping test: a continued fit always solves at least once).
class FitSession {
 public:
  FitSession();
  ~FitSession();
  FitSession(FitSession&&) noexcept;
  FitSession& operator=(FitSession&&) noexcept;
  struct State;
  std::unique_ptr<State> state;
};

/// Surface fit from `start` (#n by 3, suspect units). `index` and `curvature` are over `suspect`
/// (the curvature cache fills as footpoints land); `vertices` (over suspect.vertices) gives
/// every first footpoint search a start face. `session` (optional): continue the fit that last
/// used it (FitSession). Throws InputError when sizes do not match.
FitResult fit_surface(const FitProblem& problem, const Positions& start, const SurfaceMesh& suspect,
                      const TriangleIndex& index, CurvatureField& curvature,
                      const PointIndex& vertices, const FitOptions& options = {},
                      FitSession* session = nullptr);

/// Vertex fit: point-to-point onto fixed targets (#K by 3, rows matched to S's rows; `use[k]`
/// false drops sample k). One solve, regularised towards `start`.
Positions fit_vertices(const SparseRows& S, const Positions& start, const Positions& targets,
                       const std::vector<std::uint8_t>& use, double regularisation = 1e-6);

}  // namespace cagemark
