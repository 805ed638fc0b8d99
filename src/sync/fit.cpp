#include "sync/fit.h"

#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <string>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/error.h"

namespace cagemark {

// ---- CageSolver ---------------------------------------------------------------------------

struct CageSolver::Impl {
  const SparseRows& S;
  Eigen::Index n = 0;
  // Block pattern of the lower triangle of SᵀS (block rows a >= block column b), per column.
  std::vector<Eigen::Index> block_start;  // n + 1
  std::vector<Eigen::Index> block_row;    // sorted within each column; the diagonal first
  Eigen::SparseMatrix<double> A;          // 3n × 3n, lower triangle only
  std::vector<Eigen::Matrix3d> blocks;    // accumulated values, one per pattern block
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower> ldlt;
  bool analysed = false;

  explicit Impl(const SparseRows& s) : S(s), n(s.cols()) {
    const Eigen::SparseMatrix<double> StS = Eigen::SparseMatrix<double>(S.transpose()) * S;
    block_start.assign(static_cast<std::size_t>(n) + 1, 0);
    // Column b of StS holds rows a (sorted); keep a >= b, and make sure the diagonal is there.
    for (Eigen::Index b = 0; b < n; ++b) {
      block_row.push_back(b);
      for (Eigen::SparseMatrix<double>::InnerIterator it(StS, b); it; ++it)
        if (it.row() > b) block_row.push_back(it.row());
      block_start[static_cast<std::size_t>(b) + 1] = static_cast<Eigen::Index>(block_row.size());
    }
    blocks.assign(block_row.size(), Eigen::Matrix3d::Zero());
    // Scalar lower-triangular pattern: column 3b+j holds, for the diagonal block, rows 3b+j..3b+2,
    // then 3 rows per off-diagonal block.
    std::vector<Eigen::Triplet<double>> trip;
    trip.reserve(block_row.size() * 9);
    for (Eigen::Index b = 0; b < n; ++b)
      for (auto p = block_start[static_cast<std::size_t>(b)]; p < block_start[static_cast<std::size_t>(b) + 1]; ++p) {
        const Eigen::Index a = block_row[static_cast<std::size_t>(p)];
        for (int j = 0; j < 3; ++j)
          for (int i = (a == b ? j : 0); i < 3; ++i) trip.emplace_back(3 * a + i, 3 * b + j, 1.0);
      }
    A.resize(3 * n, 3 * n);
    A.setFromTriplets(trip.begin(), trip.end());
    A.makeCompressed();
  }

  Eigen::Index find_block(Eigen::Index a, Eigen::Index b) const {
    const auto first = block_row.begin() + block_start[static_cast<std::size_t>(b)];
    const auto last = block_row.begin() + block_start[static_cast<std::size_t>(b) + 1];
    const auto it = std::lower_bound(first + 1, last, a);  // [first] is the diagonal
    if (a == b) return first - block_row.begin();
    return it - block_row.begin();
  }

  // Copies the accumulated blocks (plus λ on the diagonal) into A's value array, in its order.
  void scatter(double lambda) {
    double* val = A.valuePtr();
    Eigen::Index at = 0;
    for (Eigen::Index b = 0; b < n; ++b)
      for (int j = 0; j < 3; ++j)
        for (auto p = block_start[static_cast<std::size_t>(b)]; p < block_start[static_cast<std::size_t>(b) + 1]; ++p) {
          const Eigen::Index a = block_row[static_cast<std::size_t>(p)];
          const Eigen::Matrix3d& m = blocks[static_cast<std::size_t>(p)];
          for (int i = (a == b ? j : 0); i < 3; ++i) val[at++] = m(i, j) + (a == b && i == j ? lambda : 0.0);
        }
  }
};

CageSolver::CageSolver(const SparseRows& S) : impl_(new Impl(S)) {}
CageSolver::~CageSolver() { delete impl_; }

Positions CageSolver::solve(const SampleTargets& targets, const Positions& previous, double relative,
                            double absolute) {
  Impl& m = *impl_;
  const SparseRows& S = m.S;
  if (targets.points.rows() != S.rows() || static_cast<Eigen::Index>(targets.forms.size()) != S.rows() ||
      previous.rows() != m.n)
    throw InternalError("cage solver: targets or start do not match the sample matrix");
  for (auto& b : m.blocks) b.setZero();
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(3 * m.n);
  std::vector<Eigen::Index> cols;
  std::vector<double> w;
  std::vector<Eigen::Index> pos;
  for (Eigen::Index k = 0; k < S.rows(); ++k) {
    const Eigen::Matrix3d& Q = targets.forms[static_cast<std::size_t>(k)];
    if (Q.isZero(0)) continue;
    cols.clear();
    w.clear();
    for (SparseRows::InnerIterator it(S, k); it; ++it) {
      cols.push_back(it.col());
      w.push_back(it.value());
    }
    const Eigen::Vector3d Qt = Q * targets.points.row(k).transpose();
    for (std::size_t i = 0; i < cols.size(); ++i) {
      rhs.segment<3>(3 * cols[i]) += w[i] * Qt;
      for (std::size_t j = 0; j < cols.size(); ++j) {
        if (cols[i] < cols[j]) continue;  // lower triangle: block row >= block column
        m.blocks[static_cast<std::size_t>(m.find_block(cols[i], cols[j]))] += (w[i] * w[j]) * Q;
      }
    }
  }
  double trace = 0;
  for (Eigen::Index b = 0; b < m.n; ++b)
    trace += m.blocks[static_cast<std::size_t>(m.block_start[static_cast<std::size_t>(b)])].trace();
  const double mean_diag = trace > 0 ? trace / static_cast<double>(3 * m.n) : 1.0;
  double lambda = std::max(relative, 1e-12) * mean_diag + std::max(absolute, 0.0);
  // A singular system (a control point no sample sees) only happens when λ is tiny; raise it.
  for (int attempt = 0; attempt < 6; ++attempt, lambda *= 100) {
    m.scatter(lambda);
    if (!m.analysed) {
      m.ldlt.analyzePattern(m.A);
      m.analysed = true;
    }
    m.ldlt.factorize(m.A);
    if (m.ldlt.info() != Eigen::Success) continue;
    Eigen::VectorXd b = rhs;
    for (Eigen::Index v = 0; v < m.n; ++v) b.segment<3>(3 * v) += lambda * previous.row(v).transpose();
    const Eigen::VectorXd x = m.ldlt.solve(b);
    if (m.ldlt.info() != Eigen::Success || !x.allFinite()) continue;
    Positions out(m.n, 3);
    for (Eigen::Index v = 0; v < m.n; ++v) out.row(v) = x.segment<3>(3 * v).transpose();
    return out;
  }
  throw InternalError("synchronisation: the cage fit's normal equations could not be factorised "
                      "(the samples do not determine the control points even with regularisation)");
}

// ---- fits ---------------------------------------------------------------------------------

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
    if (bary(c) <= kEdge && m.across[t][static_cast<std::size_t>((c + 1) % 3)] == kNoFace) return true;
  return false;
}

}  // namespace

FitResult fit_surface(const SparseRows& S, const Positions& start, const SurfaceMesh& suspect,
                      const TriangleIndex& index, CurvatureField& curvature, const FitOptions& o,
                      const PointIndex* vertices) {
  if (start.rows() != S.cols())
    throw InputError("cage fit: the start cage has " + std::to_string(start.rows()) +
                     " vertices but the sample matrix has " + std::to_string(S.cols()) + " columns");
  const auto K = static_cast<std::size_t>(S.rows());
  CageSolver solver(S);
  FitResult r;
  Positions P = start, best_P = start;
  double best = std::numeric_limits<double>::infinity();
  std::vector<TriangleIndex::Hit> hits(K);
  std::vector<std::uint32_t> hint(K, kNoFace);
  SampleTargets targets;
  targets.points.resize(static_cast<Eigen::Index>(K), 3);
  targets.forms.assign(K, Eigen::Matrix3d::Zero());
  std::vector<double> sorted(K);
  for (int it = 0;; ++it) {
    const Positions X = S * P;
    // Footpoints: independent queries, each writes its own slot (thread-count independent).
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, K, 128), [&](const tbb::blocked_range<std::size_t>& rg) {
      for (std::size_t k = rg.begin(); k != rg.end(); ++k) {
        const Eigen::Vector3d x = X.row(static_cast<Eigen::Index>(k)).transpose();
        std::uint32_t h = hint[k];
        if (h == kNoFace && vertices) {
          const std::uint32_t v = vertices->nearest(x).index;
          if (suspect.vertex_face_offsets[v] < suspect.vertex_face_offsets[v + 1])
            h = suspect.vertex_faces[suspect.vertex_face_offsets[v]];
        }
        hits[k] = h == kNoFace ? index.closest(x) : index.closest(x, h);
      }
    });
    for (std::size_t k = 0; k < K; ++k) {
      sorted[k] = hits[k].distance;
      hint[k] = hits[k].triangle;
    }
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(K / 2), sorted.end());
    const double median = sorted[K / 2];
    const double cut = o.trim_factor * median + 1e-12 * (1 + median);
    double sum2 = 0, sum1 = 0;
    std::size_t kept = 0;
    for (std::size_t k = 0; k < K; ++k)
      if (hits[k].distance <= cut) {
        sum2 += hits[k].distance * hits[k].distance;
        sum1 += hits[k].distance;
        ++kept;
      }
    const double rms = kept ? std::sqrt(sum2 / static_cast<double>(kept)) : 0.0;
    r.residuals.push_back(rms);
    r.mean_residuals.push_back(kept ? sum1 / static_cast<double>(kept) : 0.0);
    if (rms < best) {
      best = rms;
      best_P = P;
      r.best = it;
    }
    const bool stalled = it > 0 && !(rms < (1 - o.min_improvement) * r.residuals[static_cast<std::size_t>(it) - 1]);
    if (stalled || it >= o.max_iterations || rms == 0) break;

    // Approximants at the footpoints (serial: the curvature cache fills as footpoints land).
    for (std::size_t k = 0; k < K; ++k) {
      const auto& h = hits[k];
      Eigen::Matrix3d& Q = targets.forms[k];
      targets.points.row(static_cast<Eigen::Index>(k)) = h.point.transpose();
      if (h.distance > cut) {
        Q.setZero();
        continue;
      }
      if (on_boundary(suspect, h.triangle, h.barycentric)) {
        Q.setIdentity();  // beyond a boundary the nearest point is the boundary itself
        continue;
      }
      // Normal averaged over the curvature ball: the one-ring normal of a noisy suspect points
      // anywhere, and would turn the point-to-plane term into a random tangential pull.
      Eigen::Vector3d n = curvature.normal_at(h.triangle, h.barycentric);
      if (n.squaredNorm() < 1e-20) n = suspect.face_normals.row(h.triangle).transpose();
      if (n.squaredNorm() < 1e-20) {
        Q.setIdentity();
        continue;
      }
      n.normalize();
      Q = n * n.transpose();
      if (o.use_curvature) {
        const double d = (X.row(static_cast<Eigen::Index>(k)).transpose() - h.point).dot(n);
        const Principal pc = tangent_principal_curvatures(curvature.tensor_at(h.triangle, h.barycentric), n);
        Q += pl_weight(d * pc.k_max) * pc.d_max * pc.d_max.transpose() +
             pl_weight(d * pc.k_min) * pc.d_min * pc.d_min.transpose();
      }
    }
    const double prior = o.prior_amplitude > 0 ? (rms / o.prior_amplitude) * (rms / o.prior_amplitude) : 0.0;
    P = solver.solve(targets, o.anchor_to_start ? start : P, o.regularisation, prior);
    ++r.iterations;
  }
  r.cage = best_P;
  return r;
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
    t.forms[k] = use[k] ? Eigen::Matrix3d(Eigen::Matrix3d::Identity()) : Eigen::Matrix3d(Eigen::Matrix3d::Zero());
  CageSolver solver(S);
  return solver.solve(t, start, regularisation);
}

}  // namespace cagemark
