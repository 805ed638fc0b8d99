#include "sync/cage_solver.h"

#include <Eigen/SparseCholesky>
#include <algorithm>
#include <string>

#include "core/error.h"

namespace cagemark {

struct CageSolver::Impl {
  const SparseRows& S;
  Eigen::Index n = 0;
  // Block pattern of the lower triangle (block rows a >= block column b), per column, diagonal
  // first.
  std::vector<Eigen::Index> block_start;  // n + 1
  std::vector<Eigen::Index> block_row;
  Eigen::SparseMatrix<double> A;        // 3n × 3n, lower triangle only
  std::vector<Eigen::Matrix3d> blocks;  // accumulated values, one per pattern block
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower> ldlt;
  bool analysed = false;
  // Scratch for one merged row.
  std::vector<std::pair<Eigen::Index, double>> merged;
  Eigen::VectorXd rhs;     // of the last assembly
  double mean_diag = 1.0;  // of the last assembly
  bool assembled = false;

  Positions factor_and_solve(const Positions& anchor, double relative, double absolute);

  Eigen::SparseMatrix<double> GtG;  // n × n, empty without smoothing

  Impl(const SparseRows& s, const std::vector<std::array<std::uint32_t, 3>>* triangles,
       const Eigen::SparseMatrix<double>* smoothing, bool by_products)
      : S(s), n(s.cols()) {
    if (smoothing) GtG = Eigen::SparseMatrix<double>(smoothing->transpose()) * (*smoothing);
    if (n <= kBitmapPattern && !by_products)
      bitmap_pattern(triangles);
    else
      product_pattern(triangles);
    blocks.assign(block_row.size(), Eigen::Matrix3d::Zero());
    if (n <= kDenseLookup) {
      lookup.assign(static_cast<std::size_t>(n * n), -1);
      for (Eigen::Index b = 0; b < n; ++b)
        for (auto p = block_start[static_cast<std::size_t>(b)];
             p < block_start[static_cast<std::size_t>(b) + 1]; ++p)
          lookup[static_cast<std::size_t>(b * n + block_row[static_cast<std::size_t>(p)])] =
              static_cast<std::int32_t>(p);
    }
    // Scalar lower-triangular pattern: column 3b+j holds, for the diagonal block, rows 3b+j..3b+2,
    // then 3 rows per off-diagonal block.
    std::vector<Eigen::Triplet<double>> trip;
    trip.reserve(block_row.size() * 9);
    for (Eigen::Index b = 0; b < n; ++b)
      for (auto p = block_start[static_cast<std::size_t>(b)];
           p < block_start[static_cast<std::size_t>(b) + 1]; ++p) {
        const Eigen::Index a = block_row[static_cast<std::size_t>(p)];
        for (int j = 0; j < 3; ++j)
          for (int i = (a == b ? j : 0); i < 3; ++i) trip.emplace_back(3 * a + i, 3 * b + j, 1.0);
      }
    A.resize(3 * n, 3 * n);
    A.setFromTriplets(trip.begin(), trip.end());
    A.makeCompressed();
  }

  // The block pattern of the normal matrix: every pair of control points that one forward row,
  // one triangle's three rows (a mixed target) or the smoothness prior couples. Structurally
  // SᵀS + GᵀG + (TS)ᵀ(TS), T the triangles' row sums.
  //
  // Up to kBitmapPattern control points it is marked in an n × n bitmap from each row's support
  // (a repeat of the previous row's skipped) and each distinct triangle support once (a regular
  // region's triangles share one): the sparse products below did the same by multiplying out
  // (TS)ᵀ(TS), ~0.2 s for a level-3 cage of 900 points, built once per fitted problem.
  static constexpr Eigen::Index kBitmapPattern = 4096;
  void bitmap_pattern(const std::vector<std::array<std::uint32_t, 3>>* triangles) {
    const auto nn = static_cast<std::size_t>(n);
    std::vector<std::uint64_t> bits((nn * nn + 63) / 64, 0);
    auto set = [&](std::size_t a, std::size_t b) {  // a >= b
      const std::size_t i = b * nn + a;
      bits[i >> 6] |= std::uint64_t{1} << (i & 63);
    };
    std::vector<std::uint32_t> last;  // the previous support marked (rows in order repeat it)
    std::vector<std::vector<std::uint32_t>> seen;  // supports marked, sorted (for triangles)
    auto mark = [&](const std::vector<std::uint32_t>& sup) {
      if (sup == last) return;
      last = sup;
      for (std::size_t i = 0; i < sup.size(); ++i)
        for (std::size_t j = 0; j <= i; ++j) set(sup[i], sup[j]);
    };
    auto support_of = [&](Eigen::Index r, std::vector<std::uint32_t>& out) {
      for (SparseRows::InnerIterator it(S, r); it; ++it)
        out.push_back(static_cast<std::uint32_t>(it.col()));
    };
    std::vector<std::uint32_t> sup;
    for (Eigen::Index r = 0; r < S.rows(); ++r) {
      sup.clear();
      support_of(r, sup);
      std::sort(sup.begin(), sup.end());
      mark(sup);
    }
    if (triangles && !triangles->empty()) {
      for (const auto& t : *triangles) {
        sup.clear();
        for (auto r : t) support_of(r, sup);
        std::sort(sup.begin(), sup.end());
        sup.erase(std::unique(sup.begin(), sup.end()), sup.end());
        seen.push_back(sup);
      }
      std::sort(seen.begin(), seen.end());
      seen.erase(std::unique(seen.begin(), seen.end()), seen.end());
      for (const auto& u : seen) mark(u);
    }
    if (GtG.size() > 0)
      for (Eigen::Index b = 0; b < n; ++b)
        for (Eigen::SparseMatrix<double>::InnerIterator it(GtG, b); it; ++it)
          if (it.row() >= b) set(static_cast<std::size_t>(it.row()), static_cast<std::size_t>(b));
    block_start.assign(nn + 1, 0);
    for (std::size_t b = 0; b < nn; ++b) {
      block_row.push_back(static_cast<Eigen::Index>(b));
      for (std::size_t a = b + 1; a < nn; ++a) {
        const std::size_t i = b * nn + a;
        if (bits[i >> 6] >> (i & 63) & 1u) block_row.push_back(static_cast<Eigen::Index>(a));
      }
      block_start[b + 1] = static_cast<Eigen::Index>(block_row.size());
    }
  }
  // The same by sparse products (any size).
  void product_pattern(const std::vector<std::array<std::uint32_t, 3>>* triangles) {
    const Eigen::SparseMatrix<double> St(S.transpose());
    Eigen::SparseMatrix<double> pattern = St * S;
    if (GtG.size() > 0) {
      Eigen::SparseMatrix<double> p = GtG;
      p.coeffs() = p.coeffs().abs() + 1.0;
      pattern = pattern + p;
    }
    if (triangles && !triangles->empty()) {
      // Rows of T·S are the unions of a triangle's three rows: (TS)ᵀ(TS) holds every pair a
      // mixed target can touch.
      std::vector<Eigen::Triplet<double>> trip;
      trip.reserve(3 * triangles->size());
      for (std::size_t t = 0; t < triangles->size(); ++t)
        for (auto r : (*triangles)[t]) trip.emplace_back(static_cast<Eigen::Index>(t), r, 1.0);
      SparseRows T(static_cast<Eigen::Index>(triangles->size()), S.rows());
      T.setFromTriplets(trip.begin(), trip.end());
      SparseRows TS = T * S;
      TS.coeffs() = TS.coeffs().abs() + 1.0;  // pattern only: no cancellation can drop an entry
      const Eigen::SparseMatrix<double> TSt(TS.transpose());
      pattern = pattern + Eigen::SparseMatrix<double>(TSt * TS);
    }
    block_start.assign(static_cast<std::size_t>(n) + 1, 0);
    for (Eigen::Index b = 0; b < n; ++b) {
      block_row.push_back(b);
      for (Eigen::SparseMatrix<double>::InnerIterator it(pattern, b); it; ++it)
        if (it.row() > b) block_row.push_back(it.row());
      block_start[static_cast<std::size_t>(b) + 1] = static_cast<Eigen::Index>(block_row.size());
    }
  }

  // Dense (a, b) -> block index table for cages up to kDenseLookup control points (the
  // accumulation looks a block up for every pair of every row; a binary search per pair cost
  // more than the factorisation's setup).
  static constexpr Eigen::Index kDenseLookup = 2048;
  std::vector<std::int32_t> lookup;

  Eigen::Index find_block(Eigen::Index a, Eigen::Index b) const {
    if (!lookup.empty()) {
      const std::int32_t p = lookup[static_cast<std::size_t>(b * n + a)];
      if (p < 0)
        throw InternalError("cage solver: a target reaches outside the normal-matrix pattern");
      return p;
    }
    const auto first = block_row.begin() + block_start[static_cast<std::size_t>(b)];
    if (a == b) return first - block_row.begin();
    const auto last = block_row.begin() + block_start[static_cast<std::size_t>(b) + 1];
    const auto it = std::lower_bound(first + 1, last, a);  // [first] is the diagonal
    if (it == last || *it != a)
      throw InternalError("cage solver: a target reaches outside the normal-matrix pattern");
    return it - block_row.begin();
  }

  // Adds w_i w_j Q to every block pair of one (merged, column-sorted) row, and w_i Q t to rhs.
  void accumulate(const std::vector<std::pair<Eigen::Index, double>>& row, const Eigen::Matrix3d& Q,
                  const Eigen::Vector3d& target, Eigen::VectorXd& rhs) {
    const Eigen::Vector3d Qt = Q * target;
    for (std::size_t i = 0; i < row.size(); ++i) {
      rhs.segment<3>(3 * row[i].first) += row[i].second * Qt;
      for (std::size_t j = 0; j <= i; ++j)  // columns sorted: row[i] >= row[j] (lower triangle)
        blocks[static_cast<std::size_t>(find_block(row[i].first, row[j].first))] +=
            (row[i].second * row[j].second) * Q;
    }
  }

  // Copies the accumulated blocks (plus λ on the diagonal) into A's value array, in its order.
  void scatter(double lambda) {
    double* val = A.valuePtr();
    Eigen::Index at = 0;
    for (Eigen::Index b = 0; b < n; ++b)
      for (int j = 0; j < 3; ++j)
        for (auto p = block_start[static_cast<std::size_t>(b)];
             p < block_start[static_cast<std::size_t>(b) + 1]; ++p) {
          const Eigen::Index a = block_row[static_cast<std::size_t>(p)];
          const Eigen::Matrix3d& m = blocks[static_cast<std::size_t>(p)];
          for (int i = (a == b ? j : 0); i < 3; ++i)
            val[at++] = m(i, j) + (a == b && i == j ? lambda : 0.0);
        }
  }
};

CageSolver::CageSolver(const SparseRows& S,
                       const std::vector<std::array<std::uint32_t, 3>>* triangles,
                       const Eigen::SparseMatrix<double>* smoothing, PatternBuild build)
    : impl_(std::make_unique<Impl>(S, triangles, smoothing, build == PatternBuild::Products)) {}
CageSolver::~CageSolver() = default;

Positions CageSolver::solve(const SampleTargets& targets, const Positions& anchor, double relative,
                            double absolute, const std::vector<MixedTarget>* mixed,
                            double smoothing) {
  Impl& m = *impl_;
  const SparseRows& S = m.S;
  if (targets.points.rows() != S.rows() ||
      static_cast<Eigen::Index>(targets.forms.size()) != S.rows() || anchor.rows() != m.n)
    throw InternalError("cage solver: targets or anchor do not match the sample matrix");
  for (auto& b : m.blocks) b.setZero();
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(3 * m.n);
  for (Eigen::Index k = 0; k < S.rows(); ++k) {
    const Eigen::Matrix3d& Q = targets.forms[static_cast<std::size_t>(k)];
    if (Q.isZero(0)) continue;
    m.merged.clear();
    for (SparseRows::InnerIterator it(S, k); it; ++it) m.merged.emplace_back(it.col(), it.value());
    m.accumulate(m.merged, Q, targets.points.row(k).transpose(), rhs);
  }
  if (mixed)
    for (const MixedTarget& t : *mixed) {
      if (t.form.isZero(0)) continue;
      m.merged.clear();
      for (int c = 0; c < 3; ++c)
        for (SparseRows::InnerIterator it(S, t.rows[static_cast<std::size_t>(c)]); it; ++it)
          m.merged.emplace_back(it.col(), t.weights(c) * it.value());
      std::sort(m.merged.begin(), m.merged.end(),
                [](const auto& x, const auto& y) { return x.first < y.first; });
      std::size_t out = 0;  // merge equal columns
      for (std::size_t i = 0; i < m.merged.size(); ++i) {
        if (out > 0 && m.merged[out - 1].first == m.merged[i].first)
          m.merged[out - 1].second += m.merged[i].second;
        else
          m.merged[out++] = m.merged[i];
      }
      m.merged.resize(out);
      m.accumulate(m.merged, t.form, t.point, rhs);
    }
  if (smoothing > 0 && m.GtG.nonZeros() > 0) {
    // μ GᵀG per axis: block (a, b) gains μ (GᵀG)_ab I₃; the right side μ GᵀG P₀.
    const Eigen::MatrixXd GP = m.GtG * anchor;
    for (Eigen::Index b = 0; b < m.n; ++b) {
      rhs.segment<3>(3 * b) += smoothing * GP.row(b).transpose();
      for (Eigen::SparseMatrix<double>::InnerIterator it(m.GtG, b); it; ++it)
        if (it.row() >= b)
          m.blocks[static_cast<std::size_t>(m.find_block(it.row(), b))] +=
              (smoothing * it.value()) * Eigen::Matrix3d::Identity();
    }
  }
  double trace = 0;
  for (Eigen::Index b = 0; b < m.n; ++b)
    trace += m.blocks[static_cast<std::size_t>(m.block_start[static_cast<std::size_t>(b)])].trace();
  m.mean_diag = trace > 0 ? trace / static_cast<double>(3 * m.n) : 1.0;
  m.rhs = std::move(rhs);
  m.assembled = true;
  return m.factor_and_solve(anchor, relative, absolute);
}

Positions CageSolver::resolve(const Positions& anchor, double relative, double absolute) {
  if (!impl_->assembled) throw UsageError("cage solver: resolve() needs a solve() first");
  if (anchor.rows() != impl_->n)
    throw InternalError("cage solver: the anchor does not match the cage");
  return impl_->factor_and_solve(anchor, relative, absolute);
}

Positions CageSolver::Impl::factor_and_solve(const Positions& anchor, double relative,
                                             double absolute) {
  double lambda = std::max(relative, 1e-12) * mean_diag + std::max(absolute, 0.0);
  auto positions = [&](const Eigen::VectorXd& x) {
    Positions out(n, 3);
    for (Eigen::Index v = 0; v < n; ++v) out.row(v) = x.segment<3>(3 * v).transpose();
    return out;
  };
  auto right_side = [&](double l) {
    Eigen::VectorXd b = rhs;
    for (Eigen::Index v = 0; v < n; ++v) b.segment<3>(3 * v) += l * anchor.row(v).transpose();
    return b;
  };
  // A singular system (a control point no sample sees) only happens when λ is tiny; raise it.
  for (int attempt = 0; attempt < 6; ++attempt, lambda *= 100) {
    scatter(lambda);
    if (!analysed) {
      ldlt.analyzePattern(A);
      analysed = true;
    }
    ldlt.factorize(A);
    if (ldlt.info() != Eigen::Success) continue;
    const Eigen::VectorXd x = ldlt.solve(right_side(lambda));
    if (ldlt.info() != Eigen::Success || !x.allFinite()) continue;
    return positions(x);
  }
  throw InternalError(
      "synchronisation: the cage fit's normal equations could not be factorised "
      "(the samples do not determine the control points even with regularisation)");
}

}  // namespace cagemark
