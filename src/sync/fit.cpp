#include "sync/fit.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "core/error.h"
#include "mesh/mesh.h"

namespace cagemark {

namespace {

// Eq. 12 weight d/(d + ρ) = dκ/(1 + dκ), clamped to [0, 1] (PSD); beyond the centre of
// curvature (1 + dκ <= 0) the sample is best pulled point-to-point.
double pl_weight(double d_kappa) {
  const double den = 1 + d_kappa;
  if (den <= 1e-9) return 1.0;
  return std::clamp(d_kappa / den, 0.0, 1.0);
}

// True when the closest point lies on a boundary edge (or boundary vertex) of triangle t.
bool on_boundary(const SurfaceMesh& m, std::uint32_t t, const Eigen::Vector3d& bary) {
  constexpr double kEdge = 1e-9;
  // The edge opposite corner c is (c+1, c+2) = across[t][(c + 1) % 3].
  for (int c = 0; c < 3; ++c)
    if (bary(c) <= kEdge && m.across[t][static_cast<std::size_t>((c + 1) % 3)] == kNoFace)
      return true;
  return false;
}

double median_of(std::vector<double> d) {
  if (d.empty()) return 0;
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  return d[d.size() / 2];
}

// The reverse direction: suspect vertices onto the current refined reference mesh.
class ReverseTerm {
 public:
  ReverseTerm(const FitProblem& p, const SurfaceMesh& suspect, std::size_t max_points)
      : p_(p), first_triangle_(static_cast<std::size_t>(p.mesh_rows->rows()), kNoFace) {
    const std::size_t nv = suspect.num_vertices();
    std::vector<std::uint32_t> on_face;
    for (std::uint32_t v = 0; v < nv; ++v)
      if (suspect.vertex_face_offsets[v] < suspect.vertex_face_offsets[v + 1]) on_face.push_back(v);
    // No triangles to pull onto (a degenerate refined mesh): no reverse term.
    const std::size_t k = p.triangles->empty() ? 0 : std::min(max_points, on_face.size());
    points_.resize(static_cast<Eigen::Index>(k), 3);
    for (std::size_t i = 0; i < k; ++i)
      points_.row(static_cast<Eigen::Index>(i)) =
          suspect.vertices.row(on_face[(i * on_face.size()) / k]);
    for (std::uint32_t t = 0; t < p.triangles->size(); ++t)
      for (auto r : (*p.triangles)[t])
        if (first_triangle_[r] == kNoFace) first_triangle_[r] = t;
    hint_.assign(k, kNoFace);
    hits_.resize(k);
  }

  std::size_t size() const { return static_cast<std::size_t>(points_.rows()); }

  // Closest points of the suspect points on the refined mesh of cage P, each by a walk over
  // edge neighbours from its last footpoint's triangle (the cage moves little between
  // iterations); the first call starts each walk from a triangle of the point's nearest mesh
  // vertex (an AABB tree over a level-3 mesh, 120k triangles for the bishop, cost ~70 ms per
  // pose trial to build for that one query, and changed no detection or level of the sweeps).
  const std::vector<TriangleIndex::Hit>& query(const Positions& P) {
    Y_ = *p_.mesh_rows * P;
    const Positions& Y = Y_;
    if (hint_.empty()) return hits_;
    if (hint_[0] == kNoFace) {
      const PointIndex nearest(Y);
      if (p_.adjacency) {
        adjacency_ = p_.adjacency;
      } else {
        own_adjacency_ = triangle_adjacency(*p_.triangles);
        adjacency_ = &own_adjacency_;
      }
      tbb::parallel_for(
          tbb::blocked_range<std::size_t>(0, size(), 256),
          [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
              const std::uint32_t h = first_triangle_
                  [nearest.nearest(points_.row(static_cast<Eigen::Index>(i)).transpose()).index];
              hint_[i] = h == kNoFace ? 0 : h;  // a mesh vertex on no triangle: walk from anywhere
            }
          });
    }
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, size(), 256),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                        for (std::size_t i = r.begin(); i != r.end(); ++i)
                          hits_[i] = walk(Y, points_.row(static_cast<Eigen::Index>(i)).transpose(),
                                          hint_[i]);
                      });
    for (std::size_t i = 0; i < size(); ++i) hint_[i] = hits_[i].triangle;
    return hits_;
  }

  // Point-to-plane targets (weight `w` each) for the points within `cut`, on the refined mesh
  // of the cage the last query() placed.
  void targets(double cut, double w, std::vector<MixedTarget>& out) const {
    out.clear();
    for (std::size_t i = 0; i < size(); ++i) {
      const auto& h = hits_[i];
      if (h.distance > cut) continue;
      const auto& tri = (*p_.triangles)[h.triangle];
      MixedTarget t;
      t.rows = tri;
      t.weights = h.barycentric;
      t.point = points_.row(static_cast<Eigen::Index>(i)).transpose();
      const Eigen::Vector3d a = Y_.row(tri[0]).transpose(), b = Y_.row(tri[1]).transpose(),
                            c = Y_.row(tri[2]).transpose();
      Eigen::Vector3d n = (b - a).cross(c - a);
      if (n.squaredNorm() < 1e-30) continue;
      n.normalize();
      t.form = w * n * n.transpose();
      out.push_back(t);
    }
  }

 private:
  TriangleIndex::Hit on(const Positions& Y, const Eigen::Vector3d& x, std::uint32_t t) const {
    const auto& f = (*p_.triangles)[t];
    const TrianglePoint tp = closest_on_triangle(x, Y.row(f[0]).transpose(),
                                                 Y.row(f[1]).transpose(), Y.row(f[2]).transpose());
    return {(x - tp.point).norm(), t, tp.point, tp.barycentric};
  }
  // Greedy descent over edge-adjacent triangles (at most 64 steps).
  TriangleIndex::Hit walk(const Positions& Y, const Eigen::Vector3d& x, std::uint32_t t) const {
    TriangleIndex::Hit best = on(Y, x, t);
    for (int step = 0; step < 64; ++step) {
      TriangleIndex::Hit next = best;
      for (std::uint32_t g : (*adjacency_)[best.triangle])
        if (g != kNoFace) {
          const TriangleIndex::Hit h = on(Y, x, g);
          if (h.distance < next.distance) next = h;
        }
      if (next.triangle == best.triangle) break;
      best = next;
    }
    return best;
  }

  const FitProblem p_;  // a copy: a session keeps the term beyond the caller's problem
  const std::vector<std::array<std::uint32_t, 3>>* adjacency_ =
      nullptr;  // the problem's, or own_adjacency_
  std::vector<std::array<std::uint32_t, 3>> own_adjacency_;
  Positions points_;
  Positions Y_;  // the refined mesh of the last query's cage
  std::vector<std::uint32_t> first_triangle_, hint_;
  std::vector<TriangleIndex::Hit> hits_;
};

// Nearest suspect footpoint of every forward row X (#K by 3), each search started from its last
// footpoint's triangle (`hint`, updated), or else from a face of the nearest suspect vertex.
// Independent queries, each writes its own slot (thread-count independent).
void find_footpoints(const Positions& X, const SurfaceMesh& suspect, const TriangleIndex& index,
                     const PointIndex& vertices, std::vector<std::uint32_t>& hint,
                     std::vector<TriangleIndex::Hit>& hits) {
  const std::size_t K = hits.size();
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, K, 128),
                    [&](const tbb::blocked_range<std::size_t>& rg) {
                      for (std::size_t k = rg.begin(); k != rg.end(); ++k) {
                        const Eigen::Vector3d x = X.row(static_cast<Eigen::Index>(k)).transpose();
                        std::uint32_t h = hint[k];
                        if (h == kNoFace) {
                          const std::uint32_t v = vertices.nearest(x).index;
                          if (suspect.vertex_face_offsets[v] < suspect.vertex_face_offsets[v + 1])
                            h = suspect.vertex_faces[suspect.vertex_face_offsets[v]];
                        }
                        hits[k] = h == kNoFace ? index.closest(x) : index.closest(x, h);
                      }
                    });
  for (std::size_t k = 0; k < K; ++k) hint[k] = hits[k].triangle;
}

// The distances within trim_factor × their median (plus a rounding margin): the cut, how many,
// their RMS and their mean.
struct Trimmed {
  double cut = 0, rms = 0, mean = 0;
  std::size_t kept = 0;
};

Trimmed trimmed(const std::vector<double>& d, double trim_factor) {
  Trimmed t;
  const double median = median_of(d);
  t.cut = trim_factor * median + 1e-12 * (1 + median);
  double sum2 = 0, sum1 = 0;
  for (double x : d)
    if (x <= t.cut) {
      sum2 += x * x;
      sum1 += x;
      ++t.kept;
    }
  t.rms = t.kept ? std::sqrt(sum2 / static_cast<double>(t.kept)) : 0.0;
  t.mean = t.kept ? sum1 / static_cast<double>(t.kept) : 0.0;
  return t;
}

// The quadratic form pulling forward row k of X towards its footpoint h: none beyond the cut,
// point-to-point on a boundary or without a normal, else point-to-plane plus (use_curvature)
// the Eq. 12 curvature terms.
Eigen::Matrix3d footpoint_form(const TriangleIndex::Hit& h, const Positions& X, Eigen::Index k,
                               double cut, const SurfaceMesh& suspect, CurvatureField& curvature,
                               const FitOptions& o) {
  if (h.distance > cut) return Eigen::Matrix3d::Zero();
  // Beyond a boundary the nearest point is the boundary itself.
  if (on_boundary(suspect, h.triangle, h.barycentric)) return Eigen::Matrix3d::Identity();
  // Normal averaged over the curvature ball: the one-ring normal of a noisy suspect points
  // anywhere, and would turn the point-to-plane term into a random tangential pull.
  Eigen::Vector3d n = curvature.normal_at(h.triangle, h.barycentric);
  if (n.squaredNorm() < 1e-20) n = suspect.face_normals.row(h.triangle).transpose();
  if (n.squaredNorm() < 1e-20) return Eigen::Matrix3d::Identity();
  n.normalize();
  Eigen::Matrix3d Q = n * n.transpose();
  if (o.use_curvature) {
    const double dd = (X.row(k).transpose() - h.point).dot(n);
    const Principal pc =
        tangent_principal_curvatures(curvature.tensor_at(h.triangle, h.barycentric), n);
    Q += pl_weight(dd * pc.k_max) * pc.d_max * pc.d_max.transpose() +
         pl_weight(dd * pc.k_min) * pc.d_min * pc.d_min.transpose();
  }
  return Q;
}

}  // namespace

struct FitSession::State {
  std::unique_ptr<ReverseTerm> reverse;
  std::vector<std::uint32_t> hint;  // forward footpoints' triangles
};
FitSession::FitSession() = default;
FitSession::~FitSession() = default;
FitSession::FitSession(FitSession&&) noexcept = default;
FitSession& FitSession::operator=(FitSession&&) noexcept = default;

FitResult fit_surface(const FitProblem& pr, const Positions& start, const SurfaceMesh& suspect,
                      const TriangleIndex& index, CurvatureField& curvature,
                      const PointIndex& vertices, const FitOptions& o, FitSession* session) {
  if (!pr.mesh_rows || !pr.triangles || start.rows() != pr.mesh_rows->cols() ||
      pr.forward_rows < 1 || pr.forward_rows > pr.mesh_rows->rows() ||
      (pr.anchor && pr.anchor->rows() != start.rows()))
    throw InputError(
        "cage fit: the start cage, the sample rows and the refined mesh do not match in size");
  const SparseRows& M = *pr.mesh_rows;
  const auto K = static_cast<std::size_t>(pr.forward_rows);
  std::unique_ptr<CageSolver> own;
  if (!pr.solver) own = make_fit_solver(pr, o);
  CageSolver& solver = pr.solver ? *pr.solver : *own;
  FitSession::State fresh;
  if (session && !session->state) session->state = std::make_unique<FitSession::State>();
  FitSession::State& st = session ? *session->state : fresh;
  if (o.reverse && !st.reverse)
    st.reverse = std::make_unique<ReverseTerm>(pr, suspect, o.reverse_points);
  ReverseTerm* const reverse = o.reverse ? st.reverse.get() : nullptr;
  if (st.hint.size() != K) st.hint.assign(K, kNoFace);
  FitResult r;
  Positions P = start, best_P = start;
  double best = std::numeric_limits<double>::infinity();
  std::vector<TriangleIndex::Hit> hits(K);
  SampleTargets targets;
  targets.points.setZero(M.rows(), 3);
  targets.forms.assign(static_cast<std::size_t>(M.rows()), Eigen::Matrix3d::Zero());
  std::vector<MixedTarget> mixed;
  std::vector<double> d(K);
  for (int it = 0;; ++it) {
    const Positions X = M.topRows(pr.forward_rows) * P;
    find_footpoints(X, suspect, index, vertices, st.hint, hits);
    for (std::size_t k = 0; k < K; ++k) d[k] = hits[k].distance;
    const Trimmed fwd = trimmed(d, o.trim_factor);
    double rms = fwd.rms;
    r.mean_residuals.push_back(fwd.mean);
    Trimmed rev;
    if (reverse && reverse->size() > 0) {
      const auto& rh = reverse->query(P);
      std::vector<double> rd(rh.size());
      for (std::size_t i = 0; i < rh.size(); ++i) rd[i] = rh[i].distance;
      rev = trimmed(rd, o.trim_factor);
      rms = std::sqrt(0.5 * (rms * rms + rev.rms * rev.rms));
    }
    r.residuals.push_back(rms);
    if (rms < best) {
      best = rms;
      best_P = P;
      r.best = it;
    }
    const bool stalled =
        it > 0 && !(rms < (1 - o.min_improvement) * r.residuals[static_cast<std::size_t>(it) - 1]);
    if (stalled || it >= o.max_iterations || rms == 0) break;

    // Approximants at the footpoints (serial: the curvature cache fills as footpoints land).
    for (std::size_t k = 0; k < K; ++k) {
      targets.points.row(static_cast<Eigen::Index>(k)) = hits[k].point.transpose();
      targets.forms[k] =
          footpoint_form(hits[k], X, static_cast<Eigen::Index>(k), fwd.cut, suspect, curvature, o);
    }
    if (reverse && rev.kept > 0)
      reverse->targets(
          rev.cut,
          o.reverse_weight *
              std::max(1.0, static_cast<double>(K) / static_cast<double>(suspect.num_vertices())) *
              static_cast<double>(fwd.kept) / static_cast<double>(rev.kept),
          mixed);
    const double prior =
        o.prior_amplitude > 0 ? (rms / o.prior_amplitude) * (rms / o.prior_amplitude) : 0.0;
    P = solver.solve(targets, pr.anchor ? *pr.anchor : start, o.regularisation, prior,
                     reverse ? &mixed : nullptr, o.smoothness * prior);
    ++r.iterations;
  }
  r.cage = best_P;
  return r;
}

std::unique_ptr<CageSolver> make_fit_solver(const FitProblem& pr, const FitOptions& o) {
  if (!pr.mesh_rows) throw InputError("cage fit: no sample rows to build a solver for");
  return std::make_unique<CageSolver>(*pr.mesh_rows, o.reverse ? pr.triangles : nullptr,
                                      o.smoothness > 0 ? pr.smoothing : nullptr);
}

Eigen::SparseMatrix<double> cage_smoothing_operator(const Topology& cage) {
  const auto n = static_cast<Eigen::Index>(cage.num_vertices);
  const auto edges = unique_edges(cage);
  std::vector<double> degree(static_cast<std::size_t>(n), 0);
  for (const auto& [a, b] : edges) {
    ++degree[a];
    ++degree[b];
  }
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(static_cast<std::size_t>(n) + 2 * edges.size());
  for (Eigen::Index v = 0; v < n; ++v)
    trip.emplace_back(v, v, degree[static_cast<std::size_t>(v)] > 0 ? 1.0 : 0.0);
  for (const auto& [a, b] : edges) {
    trip.emplace_back(a, b, -1.0 / degree[a]);
    trip.emplace_back(b, a, -1.0 / degree[b]);
  }
  Eigen::SparseMatrix<double> G(n, n);
  G.setFromTriplets(trip.begin(), trip.end());
  return G;
}

Positions fit_vertices(const SparseRows& S, const Positions& start, const Positions& targets,
                       const std::vector<std::uint8_t>& use, double regularisation) {
  if (start.rows() != S.cols() || targets.rows() != S.rows() ||
      use.size() != static_cast<std::size_t>(S.rows()))
    throw InputError("vertex fit: the start cage, targets and sample matrix do not match in size");
  SampleTargets t;
  t.points = targets;
  t.forms.resize(use.size());
  for (std::size_t k = 0; k < use.size(); ++k)
    t.forms[k] = use[k] ? Eigen::Matrix3d(Eigen::Matrix3d::Identity())
                        : Eigen::Matrix3d(Eigen::Matrix3d::Zero());
  CageSolver solver(S);
  return solver.solve(t, start, regularisation);
}

}  // namespace cagemark
