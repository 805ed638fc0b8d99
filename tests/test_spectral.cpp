// Tests of the spectral module: Laplacian, canonical basis, dense vs sparse solvers, digest.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "core/error.h"
#include "core/prf.h"
#include "mesh/cage.h"
#include "spectral/basis.h"
#include "spectral/canonical.h"
#include "spectral/digest.h"
#include "spectral/eigensolvers.h"
#include "spectral/laplacian.h"

using namespace cagemark;

namespace {

constexpr double kPi = 3.14159265358979323846;

struct TestCage {
  Topology t;
  Positions p;
};

void add_quad(Topology& t, std::uint32_t a, std::uint32_t b, std::uint32_t c, std::uint32_t d) {
  t.face_sizes.push_back(4);
  t.face_vertices.insert(t.face_vertices.end(), {a, b, c, d});
}

TestCage cube() {
  TestCage c;
  c.t.num_vertices = 8;
  c.p.resize(8, 3);
  for (int i = 0; i < 8; ++i) c.p.row(i) << (i & 1), (i >> 1) & 1, (i >> 2) & 1;
  add_quad(c.t, 0, 2, 3, 1);
  add_quad(c.t, 4, 5, 7, 6);
  add_quad(c.t, 0, 1, 5, 4);
  add_quad(c.t, 2, 6, 7, 3);
  add_quad(c.t, 0, 4, 6, 2);
  add_quad(c.t, 1, 3, 7, 5);
  return c;
}

/// Open (nx by ny quads) grid in the z = 0 plane, slightly bumped so no coordinate is trivial.
TestCage grid(std::uint32_t nx, std::uint32_t ny) {
  TestCage c;
  c.t.num_vertices = (nx + 1) * (ny + 1);
  c.p.resize(c.t.num_vertices, 3);
  auto id = [&](std::uint32_t i, std::uint32_t j) { return j * (nx + 1) + i; };
  for (std::uint32_t j = 0; j <= ny; ++j)
    for (std::uint32_t i = 0; i <= nx; ++i) c.p.row(id(i, j)) << i, j, 0.1 * std::sin(i + 2.0 * j);
  for (std::uint32_t j = 0; j < ny; ++j)
    for (std::uint32_t i = 0; i < nx; ++i)
      add_quad(c.t, id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
  return c;
}

/// Closed torus of nu by nv quads (graph C_nu × C_nv): eigenvalues (2 − 2cos 2πa/nu) + (2 − 2cos
/// 2πb/nv).
TestCage torus_grid(std::uint32_t nu, std::uint32_t nv) {
  TestCage c;
  c.t.num_vertices = nu * nv;
  c.p.resize(c.t.num_vertices, 3);
  auto id = [&](std::uint32_t i, std::uint32_t j) { return (j % nv) * nu + (i % nu); };
  for (std::uint32_t j = 0; j < nv; ++j)
    for (std::uint32_t i = 0; i < nu; ++i) {
      const double u = 2 * kPi * i / nu, v = 2 * kPi * j / nv;
      c.p.row(id(i, j)) << (2 + 0.7 * std::cos(v)) * std::cos(u),
          (2 + 0.7 * std::cos(v)) * std::sin(u), 0.7 * std::sin(v);
    }
  for (std::uint32_t j = 0; j < nv; ++j)
    for (std::uint32_t i = 0; i < nu; ++i)
      add_quad(c.t, id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
  return c;
}

TestCage disjoint_union(const TestCage& a, const TestCage& b) {
  TestCage c = a;
  const auto off = static_cast<std::uint32_t>(a.t.num_vertices);
  c.t.num_vertices += b.t.num_vertices;
  c.t.face_sizes.insert(c.t.face_sizes.end(), b.t.face_sizes.begin(), b.t.face_sizes.end());
  for (std::uint32_t v : b.t.face_vertices) c.t.face_vertices.push_back(v + off);
  c.p.conservativeResize(c.t.num_vertices, 3);
  c.p.bottomRows(b.p.rows()) = b.p;
  c.p.bottomRows(b.p.rows()).col(0).array() += 5.0;
  return c;
}

/// Minimal OBJ reader for the tests (v and f lines; "i/t/n" tokens; negative indices).
bool read_obj(const std::string& path, TestCage& out) {
  std::ifstream in(path);
  if (!in) return false;
  std::vector<double> xyz;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ss(line);
    std::string tag;
    ss >> tag;
    if (tag == "v") {
      double x, y, z;
      ss >> x >> y >> z;
      xyz.insert(xyz.end(), {x, y, z});
    } else if (tag == "f") {
      std::string tok;
      std::uint32_t count = 0;
      while (ss >> tok) {
        long idx = std::stol(tok.substr(0, tok.find('/')));
        const long nv = static_cast<long>(xyz.size() / 3);
        out.t.face_vertices.push_back(static_cast<std::uint32_t>(idx < 0 ? nv + idx : idx - 1));
        ++count;
      }
      out.t.face_sizes.push_back(count);
    }
  }
  out.t.num_vertices = xyz.size() / 3;
  out.p = Eigen::Map<Positions>(xyz.data(), static_cast<Eigen::Index>(out.t.num_vertices), 3);
  return true;
}

SpectralOptions forced(SpectralOptions::Solver s) {
  SpectralOptions o;
  o.solver = s;
  return o;
}

double max_abs(const Eigen::MatrixXd& m) { return m.size() ? m.cwiseAbs().maxCoeff() : 0.0; }

/// Sorted analytic Laplacian spectrum of the torus grid C_nu × C_nv.
std::vector<double> torus_spectrum(std::uint32_t nu, std::uint32_t nv) {
  std::vector<double> s;
  for (std::uint32_t a = 0; a < nu; ++a)
    for (std::uint32_t c = 0; c < nv; ++c)
      s.push_back(4 - 2 * std::cos(2 * kPi * a / nu) - 2 * std::cos(2 * kPi * c / nv));
  std::sort(s.begin(), s.end());
  return s;
}

/// Clusters of a computed basis (by the same rule the library uses) that have at least 2 columns.
std::size_t repeated_clusters(const SpectralBasis& b) {
  std::size_t r = 0;
  for (const auto& [s, e] : eigen_clusters(b.eigenvalues, b.null_dimension, 1e-6))
    if (s >= b.null_dimension && e - s > 1) ++r;
  return r;
}

void expect_eigenbasis(const Topology& t, const SpectralBasis& b, double tol) {
  const Eigen::SparseMatrix<double> L = laplacian(t);
  const Eigen::MatrixXd& w = b.vectors;
  const auto k = static_cast<Eigen::Index>(b.size());
  EXPECT_LT(max_abs(w.transpose() * w - Eigen::MatrixXd::Identity(k, k)), 1e-10);
  EXPECT_LT(max_abs(L * w - w * b.eigenvalues.asDiagonal()), tol);
  for (Eigen::Index i = 1; i < k; ++i) EXPECT_LE(b.eigenvalues[i - 1], b.eigenvalues[i]) << i;
}

}  // namespace

TEST(Laplacian, CubeIsValenceMinusAdjacency) {
  const TestCage c = cube();
  const Eigen::SparseMatrix<double> L = laplacian(c.t);
  ASSERT_EQ(L.rows(), 8);
  EXPECT_EQ(L.nonZeros(), 8 + 24);  // 8 diagonal entries, 12 edges both ways
  const Eigen::MatrixXd d(L);
  EXPECT_EQ(max_abs(d - d.transpose()), 0.0);
  EXPECT_EQ(max_abs(d * Eigen::VectorXd::Ones(8)), 0.0);
  for (int i = 0; i < 8; ++i) EXPECT_EQ(d(i, i), 3.0);
  EXPECT_EQ(d(0, 1), -1.0);  // an edge
  EXPECT_EQ(d(0, 3), 0.0);   // a face diagonal is not an edge
  EXPECT_EQ(d(0, 7), 0.0);
}

TEST(Laplacian, ComponentsAndNullSpace) {
  TestCage two = disjoint_union(cube(), cube());
  two.t.num_vertices += 1;  // plus one isolated vertex
  const Components comps = component_labels(two.t);
  EXPECT_EQ(comps.count, 3u);
  EXPECT_EQ(comps.label[0], 0u);
  EXPECT_EQ(comps.label[8], 1u);
  EXPECT_EQ(comps.label[16], 2u);
  const Eigen::MatrixXd z = null_space_basis(comps);
  EXPECT_LT(max_abs(laplacian(two.t) * z), 1e-15);
  EXPECT_LT(max_abs(z.transpose() * z - Eigen::MatrixXd::Identity(3, 3)), 1e-15);
}

TEST(Basis, NullDimensionEqualsComponentCount) {
  const TestCage two = disjoint_union(cube(), cube());
  const SpectralBasis b = compute_basis(two.t, kAllEigenvectors);
  EXPECT_EQ(b.null_dimension, 2u);
  EXPECT_EQ(b.size(), 16u);
  EXPECT_EQ(b.eigenvalues[0], 0.0);
  EXPECT_EQ(b.eigenvalues[1], 0.0);
  EXPECT_GT(b.eigenvalues[2], 1.0);  // the cube graph's λ_1 is 2
  expect_eigenbasis(two.t, b, 1e-12);
  // Null columns are constant on each cube.
  for (int c = 0; c < 2; ++c)
    for (int i = 1; i < 8; ++i) {
      EXPECT_NEAR(b.vectors(i, c), b.vectors(0, c), 1e-15);
      EXPECT_NEAR(b.vectors(8 + i, c), b.vectors(8, c), 1e-15);
    }
}

TEST(Basis, CubeSpectrumIsKnown) {
  // Cube graph Q3: eigenvalues 0, 2 (×3), 4 (×3), 6.
  const SpectralBasis b = compute_basis(cube().t, kAllEigenvectors);
  const double expected[8] = {0, 2, 2, 2, 4, 4, 4, 6};
  for (int i = 0; i < 8; ++i) EXPECT_NEAR(b.eigenvalues[i], expected[i], 1e-12);
  EXPECT_EQ(b.solver, "dense");
  EXPECT_EQ(repeated_clusters(b), 2u);
}

TEST(Basis, GridIsOrthonormalEigenbasis) {
  const TestCage g = grid(7, 5);
  const SpectralBasis b = compute_basis(g.t, kAllEigenvectors);
  EXPECT_EQ(b.size(), 48u);
  EXPECT_EQ(b.null_dimension, 1u);
  expect_eigenbasis(g.t, b, 1e-9);
}

TEST(Basis, TorusGridMatchesAnalyticSpectrum) {
  const TestCage tg = torus_grid(8, 6);
  const SpectralBasis b = compute_basis(tg.t, kAllEigenvectors);
  const std::vector<double> analytic = torus_spectrum(8, 6);
  ASSERT_EQ(b.size(), analytic.size());
  for (std::size_t i = 0; i < analytic.size(); ++i)
    EXPECT_NEAR(b.eigenvalues[i], analytic[i], 1e-12) << i;
  EXPECT_GE(repeated_clusters(b), 5u);
  expect_eigenbasis(tg.t, b, 1e-9);
}

TEST(PartialSolver, DeflationFindsAMissingCopyAndInertiaCounts) {
  // One Lanczos run from one start vector can miss copies of a repeated eigenvalue (seen on
  // square torus grids; whether it happens depends on rounding). Simulate a miss exactly: give
  // the deflated solver every eigenvector up to an 8-fold eigenspace except one copy.
  const TestCage tg = torus_grid(20, 20);
  const std::vector<double> analytic = torus_spectrum(20, 20);
  const Eigen::SparseMatrix<double> L = laplacian(tg.t);
  const SpectralBasis full = compute_basis(tg.t, kAllEigenvectors);
  std::pair<std::size_t, std::size_t> eight{0, 0};
  for (const auto& c : eigen_clusters(full.eigenvalues, 1, 1e-6))
    if (c.second - c.first == 8) {
      eight = c;
      break;
    }
  ASSERT_EQ(eight.second - eight.first, 8u);
  const double lambda = full.eigenvalues[static_cast<Eigen::Index>(eight.first)];
  const auto end = static_cast<Eigen::Index>(eight.second);
  Eigen::MatrixXd found(400, end - 1);
  found << full.vectors.leftCols(end - 3),
      full.vectors.middleCols(end - 2, 2);  // drop column end−3

  const detail::PartialEigensolver solver(L);
  const detail::EigenPairs more = solver.lowest(6, found, 7);
  EXPECT_NEAR(more.values[0], lambda, 1e-10);
  EXPECT_GT(more.values[1] - lambda, 1e-3);  // then the next eigenvalue after the cluster
  EXPECT_NEAR(more.values[1], analytic[static_cast<std::size_t>(end)], 1e-10);
  const Eigen::VectorXd v = more.vectors.col(0);
  EXPECT_LT((L * v - lambda * v).norm(), 1e-9);
  EXPECT_LT(max_abs(found.transpose() * v), 1e-9);

  // Inertia: number of eigenvalues below τ for τ inside three gaps of the analytic spectrum.
  for (std::size_t i : {std::size_t{1}, std::size_t{eight.second}, std::size_t{101}}) {
    if (analytic[i] - analytic[i - 1] < 1e-6) continue;
    EXPECT_EQ(solver.count_below(0.5 * (analytic[i - 1] + analytic[i])),
              static_cast<Eigen::Index>(i))
        << i;
  }
}

TEST(Basis, SparseFindsEveryCopyOnSquareTorus) {
  const TestCage tg = torus_grid(20, 20);  // multiplicities 4 and 8
  const std::vector<double> analytic = torus_spectrum(20, 20);
  const SpectralBasis b = compute_basis(tg.t, 60, forced(SpectralOptions::Solver::Sparse));
  ASSERT_EQ(b.solver, "sparse");
  ASSERT_GE(b.size(), 61u);
  for (std::size_t i = 0; i < b.size(); ++i)
    EXPECT_NEAR(b.eigenvalues[static_cast<Eigen::Index>(i)], analytic[i], 1e-10) << i;
  EXPECT_GT(analytic[b.size()] - analytic[b.size() - 1], 1e-6);  // ends at an eigenspace boundary
  expect_eigenbasis(tg.t, b, 1e-9);
}

TEST(Basis, Deterministic) {
  const TestCage tg = torus_grid(9, 7);
  const SpectralBasis a = compute_basis(tg.t, 20, forced(SpectralOptions::Solver::Sparse));
  const SpectralBasis b = compute_basis(tg.t, 20, forced(SpectralOptions::Solver::Sparse));
  EXPECT_EQ(a.solver, "sparse");
  EXPECT_TRUE(a.vectors == b.vectors);
  EXPECT_TRUE(a.eigenvalues == b.eigenvalues);
}

namespace {

/// Dense and forced-sparse bases of the same cage must agree column by column.
void expect_dense_equals_sparse(const TestCage& c, std::size_t usable) {
  const SpectralBasis d = compute_basis(c.t, usable, forced(SpectralOptions::Solver::Dense));
  const SpectralBasis s = compute_basis(c.t, usable, forced(SpectralOptions::Solver::Sparse));
  ASSERT_EQ(d.solver, "dense");
  ASSERT_EQ(s.solver, "sparse");
  ASSERT_EQ(d.size(), s.size());
  ASSERT_GE(d.size(), d.null_dimension + usable);
  ASSERT_LT(d.size(), c.t.num_vertices);  // a partial basis, k < n
  EXPECT_GE(repeated_clusters(d), 2u) << "the test needs a cage with repeated eigenvalues";
  EXPECT_LT(max_abs(d.eigenvalues - s.eigenvalues), 1e-10);
  EXPECT_LT(max_abs(d.vectors - s.vectors), 1e-9);
  EXPECT_LT(max_abs(coefficients(d, c.p) - coefficients(s, c.p)), 1e-9);
  expect_eigenbasis(c.t, s, 1e-9);
}

}  // namespace

TEST(Basis, DenseAndSparseAgreeOnTorusGrid) {
  const TestCage tg = torus_grid(20, 15);  // 300 vertices, many double and quadruple eigenvalues
  expect_dense_equals_sparse(tg, 40);
}

TEST(Basis, DenseAndSparseAgreeOnFourEqualComponents) {
  // Four copies of one torus: every eigenvalue is at least 4-fold, up to 16-fold, and the null
  // space is 4-dimensional — the hardest case for a one-vector Lanczos.
  const TestCage two = disjoint_union(torus_grid(10, 8), torus_grid(10, 8));
  const TestCage four = disjoint_union(two, two);
  ASSERT_EQ(four.t.num_vertices, 320u);
  expect_dense_equals_sparse(four, 40);
  EXPECT_EQ(compute_basis(four.t, 40, forced(SpectralOptions::Solver::Sparse)).null_dimension, 4u);
}

TEST(Basis, DenseAndSparseAgreeOnCatmarkTorus) {
  const std::string path = std::string(CAGEMARK_TEST_DATA) + "/opensubdiv/catmark_torus.obj";
  ASSERT_TRUE(std::filesystem::exists(path)) << "test data missing: " << path;
  TestCage c;
  ASSERT_TRUE(read_obj(path, c));
  ASSERT_EQ(c.t.num_vertices, 32u);
  const SpectralBasis full = compute_basis(c.t, kAllEigenvectors);
  EXPECT_GE(repeated_clusters(full), 4u);
  expect_dense_equals_sparse(c, 10);
}

TEST(Basis, CanonicalFormIgnoresRotationInsideEigenspaces) {
  const TestCage tg = torus_grid(8, 6);
  const SpectralBasis b = compute_basis(tg.t, kAllEigenvectors);
  Eigen::MatrixXd rotated = b.vectors;
  DetRng rng(42);
  std::size_t rotated_blocks = 0;
  for (const auto& [s, e] : eigen_clusters(b.eigenvalues, b.null_dimension, 1e-6)) {
    const auto d = static_cast<Eigen::Index>(e - s);
    Eigen::MatrixXd m(d, d);
    for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = rng.normal();
    const Eigen::MatrixXd o =
        Eigen::HouseholderQR<Eigen::MatrixXd>(m).householderQ();  // random orthogonal
    auto block = rotated.middleCols(static_cast<Eigen::Index>(s), d);
    block = (block * o).eval();
    if (d > 1) ++rotated_blocks;
  }
  ASSERT_GE(rotated_blocks, 5u);
  ASSERT_GT(max_abs(rotated - b.vectors), 0.1);  // the rotation really changed the basis
  canonicalise(b.eigenvalues, rotated, b.null_dimension, 1e-6);
  EXPECT_LT(max_abs(rotated - b.vectors), 1e-12);
}

TEST(Basis, SignRuleMakesFirstProbePositive) {
  const TestCage g = grid(6, 4);
  const SpectralBasis b = compute_basis(g.t, kAllEigenvectors);
  const Eigen::MatrixXd g1 = canonical_probes(g.t.num_vertices, 1);
  std::size_t singles = 0;
  for (const auto& [s, e] : eigen_clusters(b.eigenvalues, b.null_dimension, 1e-6)) {
    if (e - s != 1) continue;
    ++singles;
    EXPECT_GT(b.vectors.col(static_cast<Eigen::Index>(s)).dot(g1.col(0)), 0.0) << s;
  }
  EXPECT_GE(singles, 10u);
}

TEST(Basis, CoefficientsAndDelta) {
  const TestCage tg = torus_grid(8, 6);
  const SpectralBasis full = compute_basis(tg.t, kAllEigenvectors);
  const Eigen::MatrixXd coef = coefficients(full, tg.p);
  ASSERT_EQ(coef.rows(), 48);
  ASSERT_EQ(coef.cols(), 3);
  // The null coefficient is sqrt(n) times the centroid (|w_0| = 1/sqrt(n) with sign from g_1).
  const Eigen::RowVector3d centroid = tg.p.colwise().mean();
  EXPECT_LT((coef.row(0).cwiseAbs() - std::sqrt(48.0) * centroid.cwiseAbs()).cwiseAbs().maxCoeff(),
            1e-12);
  // Full basis: removing every coefficient leaves the origin; a zero delta changes nothing.
  EXPECT_LT(max_abs(apply_delta(full, tg.p, -coef)), 1e-12);
  EXPECT_LT(max_abs(apply_delta(full, tg.p, Eigen::MatrixXd::Zero(48, 3)) - tg.p), 1e-15);
  // Partial basis: a delta on one column moves positions along that eigenvector only.
  const SpectralBasis part = compute_basis(tg.t, 10);
  Eigen::MatrixXd delta = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(part.size()), 3);
  delta(3, 1) = 0.25;
  const Positions moved = apply_delta(part, tg.p, delta);
  const Eigen::MatrixXd change = coefficients(full, moved) - coef;
  EXPECT_NEAR(change.col(1).norm(), 0.25, 1e-12);
  EXPECT_LT(change.col(0).norm() + change.col(2).norm(), 1e-12);
  EXPECT_THROW(coefficients(part, tg.p.topRows(47)), InputError);
  EXPECT_THROW(apply_delta(part, tg.p, Eigen::MatrixXd::Zero(3, 3)), InternalError);
}

TEST(Basis, PartialBasisCompletesTheLastEigenspace) {
  // C_8 × C_6: λ_1 = 2 − 2cos(π/4) ≈ 0.586 is double (columns 1, 2). Asking for one usable
  // column must return both, so that no solver has to pick half of an eigenspace.
  const TestCage tg = torus_grid(8, 6);
  for (auto solver : {SpectralOptions::Solver::Dense, SpectralOptions::Solver::Sparse}) {
    const SpectralBasis b = compute_basis(tg.t, 1, forced(solver));
    ASSERT_EQ(b.size(), 3u) << b.solver;
    EXPECT_NEAR(b.eigenvalues[1], 2 - 2 * std::cos(kPi / 4), 1e-12);
    EXPECT_NEAR(b.eigenvalues[2], 2 - 2 * std::cos(kPi / 4), 1e-12);
  }
  EXPECT_EQ(compute_basis(tg.t, 1, forced(SpectralOptions::Solver::Sparse)).solver, "sparse");
  // Asking for three lands inside the next double eigenvalue, 1 = 2 − 2cos(π/3): k = 5.
  EXPECT_EQ(compute_basis(tg.t, 3).size(), 5u);
}

TEST(Basis, AutoPicksSolverBySize) {
  EXPECT_EQ(compute_basis(torus_grid(10, 10).t, 20).solver, "dense");
  EXPECT_EQ(compute_basis(torus_grid(40, 30).t, 20).solver, "sparse");
  // Forced sparse with k close to n falls back to the dense solver.
  EXPECT_EQ(compute_basis(cube().t, 5, forced(SpectralOptions::Solver::Sparse)).solver, "dense");
}

TEST(Basis, CapacityAndUsageErrors) {
  const TestCage c = cube();
  EXPECT_EQ(compute_basis(c.t, 7).size(), 8u);
  try {
    compute_basis(c.t, 8);
    FAIL() << "expected CapacityError";
  } catch (const CapacityError& e) {
    EXPECT_NE(std::string(e.what()).find("only 7"), std::string::npos) << e.what();
  }
  SpectralOptions bad;
  bad.cluster_tolerance = 0;
  EXPECT_THROW(compute_basis(c.t, 3, bad), UsageError);
  SpectralOptions loose;
  loose.sparse_tolerance = 0.5;
  EXPECT_THROW(compute_basis(c.t, 3, loose), UsageError);
  SpectralOptions tiny;
  tiny.dense_limit_vertices = 4;
  EXPECT_THROW(compute_basis(c.t, kAllEigenvectors, tiny), CapacityError);
}

TEST(Digest, DenseAndSparseAgreeAndTopologyChangeIsDetected) {
  const TestCage tg = torus_grid(20, 15);
  const SpectralBasis d = compute_basis(tg.t, 40, forced(SpectralOptions::Solver::Dense));
  const SpectralBasis s = compute_basis(tg.t, 40, forced(SpectralOptions::Solver::Sparse));
  const BasisDigest dd = basis_digest(d, 40), ds = basis_digest(s, 40);
  ASSERT_EQ(dd.eigenvalues.size(), 40u);
  EXPECT_EQ(dd.sha256.size(), 64u);
  EXPECT_EQ(compare_digest(dd, ds), "");
  for (std::size_t i = 0; i < 40; ++i) EXPECT_NEAR(dd.probes[i], ds.probes[i], 1e-9);

  // Split one quad into two triangles: vertices 0 and 21 become adjacent.
  TestCage changed = tg;
  changed.t.face_sizes[0] = 3;
  changed.t.face_sizes.insert(changed.t.face_sizes.begin() + 1, 3);
  const std::vector<std::uint32_t> q(changed.t.face_vertices.begin(),
                                     changed.t.face_vertices.begin() + 4);
  changed.t.face_vertices.erase(changed.t.face_vertices.begin(),
                                changed.t.face_vertices.begin() + 4);
  changed.t.face_vertices.insert(changed.t.face_vertices.begin(),
                                 {q[0], q[1], q[2], q[0], q[2], q[3]});
  ASSERT_EQ(laplacian(changed.t).nonZeros(), laplacian(tg.t).nonZeros() + 2);
  const BasisDigest dc = basis_digest(compute_basis(changed.t, 40), 40);
  const std::string msg = compare_digest(dd, dc);
  EXPECT_NE(msg.find("non-null column"), std::string::npos) << msg;
  EXPECT_NE(dd.sha256, dc.sha256);

  BasisDigest shorter = dd;
  shorter.eigenvalues.pop_back();
  shorter.probes.pop_back();
  EXPECT_NE(compare_digest(dd, shorter), "");
  EXPECT_THROW(basis_digest(d, d.usable() + 1), UsageError);
}
