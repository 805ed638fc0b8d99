// Tests of src/registration: least-squares fits, nearest points, ICP with scale, point-to-plane
// refinement (vertex correspondence: test_correspondence.cpp).
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include "core/error.h"
#include "core/prf.h"
#include "mesh/mesh.h"
#include "registration/icp.h"
#include "registration/icp_steps.h"
#include "registration/plane_icp.h"
#include "registration/point_index.h"
#include "registration/transform.h"
#include "registration_fixtures.h"

using namespace cagemark;
using namespace cagemark::registration_test;

namespace {

// Rotation error modulo symmetries of the reference. Q = est ∘ truth maps ref onto itself; a
// small Q (< 0.1 rad) is the error itself. A large Q must be near a symmetry S of ref: S is fitted
// to nearest-vertex pairs (re-paired a few rounds) and every vertex of S(ref) must land on a ref
// vertex within `symmetry_tolerance`·size; the error is then angle(Q·S⁻¹), otherwise 10.
double rotation_error_mod_symmetry(const Positions& ref, const Similarity& truth,
                                   const Similarity& est, double symmetry_tolerance,
                                   bool* used_symmetry) {
  const Similarity q = compose(est, truth);
  *used_symmetry = false;
  if (rotation_angle(q.R) < 0.1) return rotation_angle(q.R);
  const PointIndex index(ref);
  Similarity sym = q;
  Positions target(ref.rows(), 3);
  double worst = 0;
  for (int round = 0; round < 4; ++round) {
    const Positions moved = sym.apply(ref);
    worst = 0;
    for (Eigen::Index i = 0; i < ref.rows(); ++i) {
      const PointIndex::Neighbour nb = index.nearest(Eigen::Vector3d(moved.row(i)));
      target.row(i) = ref.row(nb.index);
      worst = std::max(worst, std::sqrt(nb.squared_distance));
    }
    sym = fit_similarity(ref, target);
  }
  if (worst > symmetry_tolerance * size_of(ref)) return 10.0;
  *used_symmetry = true;
  return rotation_angle(q.R * sym.R.transpose());
}

}  // namespace

// ---------------------------------------------------------------- transforms and fits

TEST(Transform, InverseAndCompose) {
  DetRng rng(1);
  const Similarity t = random_pose(rng, 1.0);
  const Positions p = random_points(rng, 20);
  EXPECT_LT((t.inverse().apply(t.apply(p)) - p).cwiseAbs().maxCoeff(), 1e-12);
  const Similarity u = random_pose(rng, 1.0);
  EXPECT_LT((compose(u, t).apply(p) - u.apply(t.apply(p))).cwiseAbs().maxCoeff(), 1e-12);
  Affine a;
  a.A << 1, 2, 0, 0, 1, 0, 0.5, 0, 3;
  a.t << 1, -1, 2;
  EXPECT_NEAR(a.apply(p)(3, 0), p(3, 0) + 2 * p(3, 1) + 1, 1e-14);
}

TEST(Transform, RotationAngleOverTheWholeRange) {
  const Eigen::Vector3d axis = Eigen::Vector3d(1, -2, 0.5).normalized();
  for (double a : {0.0, 1e-9, 0.3, 2.0, kPi - 1e-9, kPi})
    EXPECT_NEAR(rotation_angle(Eigen::AngleAxisd(a, axis).toRotationMatrix()), a, 1e-12) << a;
}

TEST(FitSimilarity, RecoversAKnownTransformExactly) {
  DetRng rng(2);
  for (int trial = 0; trial < 20; ++trial) {
    const Positions from = random_points(rng, 30);
    const Similarity truth = random_pose(rng, 1.0);
    const Similarity fit = fit_similarity(from, truth.apply(from));
    EXPECT_LT((fit.R - truth.R).cwiseAbs().maxCoeff(), 1e-10);
    EXPECT_NEAR(fit.s, truth.s, 1e-10);
    EXPECT_LT((fit.t - truth.t).cwiseAbs().maxCoeff(), 1e-10);
    EXPECT_NEAR(fit.R.determinant(), 1.0, 1e-12);
  }
}

TEST(FitSimilarity, IsLeastSquaresOptimalAndHonoursWeights) {
  DetRng rng(3);
  const Positions from = random_points(rng, 40);
  const Similarity truth = random_pose(rng, 1.0);
  const Positions to = with_symmetric_noise(truth.apply(from), 0.05, rng);
  Eigen::VectorXd w(40);
  for (int i = 0; i < 40; ++i) w[i] = rng.uniform(0.1, 2.0);
  const Similarity fit = fit_similarity(from, to, w);
  auto cost = [&](const Similarity& t) {
    return (w.array() * (t.apply(from) - to).rowwise().squaredNorm().array()).sum();
  };
  const double c0 = cost(fit);
  // Every one of the 7 degrees of freedom, nudged either way, must raise the weighted cost.
  for (double eps : {1e-3, -1e-3})
    for (int k = 0; k < 7; ++k) {
      Similarity t = fit;
      if (k < 3)
        t.R = Eigen::AngleAxisd(eps, Eigen::Matrix3d::Identity().col(k)).toRotationMatrix() * t.R;
      else if (k < 6)
        t.t[k - 3] += eps;
      else
        t.s *= 1 + eps;
      EXPECT_GT(cost(t), c0) << k;
    }
  // Zero weights drop rows: same fit as on the remaining rows alone.
  Eigen::VectorXd w2 = Eigen::VectorXd::Ones(40);
  w2.tail(10).setZero();
  const Similarity a = fit_similarity(from, to, w2);
  const Similarity b = fit_similarity(from.topRows(30), to.topRows(30));
  EXPECT_LT((a.R - b.R).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_NEAR(a.s, b.s, 1e-12);
  // A mirrored target is still fitted by a proper rotation.
  Positions mirrored = to;
  mirrored.col(0) = -mirrored.col(0);
  EXPECT_NEAR(fit_similarity(from, mirrored).R.determinant(), 1.0, 1e-12);
}

TEST(FitAffine, RecoversAKnownTransformExactlyAndIsLeastSquares) {
  DetRng rng(4);
  const Positions from = random_points(rng, 50);
  Affine truth;
  truth.A << 1.3, 0.2, -0.1, 0.05, 0.7, 0.3, -0.4, 0.1, 1.1;
  truth.t << 3, -2, 0.5;
  const Affine exact = fit_affine(from, truth.apply(from));
  EXPECT_LT((exact.A - truth.A).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_LT((exact.t - truth.t).cwiseAbs().maxCoeff(), 1e-10);

  const Positions to = with_symmetric_noise(truth.apply(from), 0.05, rng);
  Eigen::VectorXd w(50);
  for (int i = 0; i < 50; ++i) w[i] = rng.uniform(0.1, 2.0);
  const Affine fit = fit_affine(from, to, w);
  auto cost = [&](const Affine& a) {
    return (w.array() * (a.apply(from) - to).rowwise().squaredNorm().array()).sum();
  };
  const double c0 = cost(fit);
  for (double eps : {1e-4, -1e-4})
    for (int k = 0; k < 12; ++k) {
      Affine a = fit;
      if (k < 9)
        a.A(k / 3, k % 3) += eps;
      else
        a.t[k - 9] += eps;
      EXPECT_GT(cost(a), c0) << k;
    }
  // Normal equations: weighted residuals are orthogonal to [from, 1].
  const Positions r = fit.apply(from) - to;
  Eigen::MatrixXd X(50, 4);
  X << from, Eigen::VectorXd::Ones(50);
  EXPECT_LT((X.transpose() * w.asDiagonal() * r).cwiseAbs().maxCoeff(), 1e-10);
}

TEST(FitAffine, UndoesAGlobalLinearDeformationAndKeepsTheMark) {
  // A marked cage, then per-axis scaling, shear and translation: the affine fit onto the original
  // gives back exactly what fitting the unattacked marked cage would (the attack is gone), and
  // that still differs from the original by most of the mark (the mark is not affine).
  const Positions original = generated_cage().positions;
  const Positions marked = with_mark(original);
  Affine attack;
  attack.A << 1.3, 0.05, 0, 0, 0.75, 0.1, 0, 0, 1.1;
  attack.t << 0.4, -2, 1;
  const Positions attacked = attack.apply(marked);
  const Positions restored = fit_affine(attacked, original).apply(attacked);
  const Positions reference = fit_affine(marked, original).apply(marked);
  EXPECT_LT((restored - reference).cwiseAbs().maxCoeff(), 1e-10);
  const double mark = (marked - original).norm(), kept = (restored - original).norm();
  EXPECT_GT(kept, 0.5 * mark);
  EXPECT_LT(kept, mark);  // the affine part of the mark, and only that, is lost
}

TEST(Fits, RejectDegenerateInput) {
  DetRng rng(5);
  Positions flat = random_points(rng, 10);
  flat.col(2).setZero();
  EXPECT_THROW(fit_affine(flat, flat), InputError);
  EXPECT_THROW(fit_similarity(flat.topRows(5), flat), InputError);
  EXPECT_THROW(fit_similarity(flat.topRows(2), flat.topRows(2)), InputError);
  EXPECT_THROW(fit_similarity(Positions::Ones(5, 3), Positions::Ones(5, 3)), InputError);
  EXPECT_THROW(fit_similarity(flat, flat, -Eigen::VectorXd::Ones(10)), InputError);
}

// ---------------------------------------------------------------- ICP

namespace {
// `got` is a nearest point of x among the rows of p: its squared distance (summed over x, y, z
// in order, as the index sums it) is the least, and it is one of the points at that distance.
void expect_brute_force_nearest(const Positions& p, const Eigen::Vector3d& x,
                                const PointIndex::Neighbour& got, int q) {
  double least = std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < p.rows(); ++i) {
    double d2 = 0;
    for (int k = 0; k < 3; ++k) d2 += (x(k) - p(i, k)) * (x(k) - p(i, k));
    least = std::min(least, d2);
  }
  double mine = 0;
  for (int k = 0; k < 3; ++k) mine += (x(k) - p(got.index, k)) * (x(k) - p(got.index, k));
  ASSERT_EQ(got.squared_distance, least) << "query " << q;
  ASSERT_EQ(mine, least) << "query " << q;
}
}  // namespace

// The hinted search (ICP's re-pairing from the last partner) must return exactly the plain
// search's neighbour, ties included: a 10×10×10 integer grid (queries at half-integers are
// equidistant from 2, 4 or 8 points) plus random queries, hints near, far and out of range.
TEST(PointIndex, HintedSearchReturnsThePlainSearchsNeighbour) {
  Positions grid(1000, 3);
  for (int i = 0; i < 1000; ++i) grid.row(i) << i % 10, (i / 10) % 10, i / 100;
  const PointIndex index(grid);
  DetRng rng(77);
  int ties = 0;
  for (int q = 0; q < 4000; ++q) {
    Eigen::Vector3d x;
    for (int k = 0; k < 3; ++k)
      x(k) = q % 2 ? rng.uniform(-2, 11) : 0.5 * static_cast<double>(rng.next_u64() % 22) - 1;
    const PointIndex::Neighbour plain = index.nearest(x);
    // Even queries (on the half-integer lattice): the hint is the grid point at the rounded-up
    // corner, often one of several equidistant nearest points; odd ones: any index, >= 1000 none.
    auto corner = [&](int k) { return std::clamp(static_cast<int>(std::ceil(x(k))), 0, 9); };
    const auto hint =
        q % 2 ? static_cast<std::uint32_t>(rng.next_u64() % 1100)
              : static_cast<std::uint32_t>(corner(0) + 10 * corner(1) + 100 * corner(2));
    const PointIndex::Neighbour hinted = index.nearest(x, hint);
    ASSERT_EQ(hinted.index, plain.index) << "query " << q << " hint " << hint;
    ASSERT_EQ(hinted.squared_distance, plain.squared_distance) << "query " << q;
    expect_brute_force_nearest(grid, x, plain, q);
    // The hint at the same distance as the answer: a tie the plain search resolved otherwise.
    if (hint < 1000 && hint != plain.index &&
        (x - grid.row(hint).transpose()).squaredNorm() == plain.squared_distance)
      ++ties;
  }
  EXPECT_GT(ties, 20);  // the tie case was exercised
}

// The same on what ICP re-pairs: samples of a surface (a unit sphere, and a flat square, whose
// bounding box has no depth) queried a small move away from their last partner, as in the
// moment search's iterations, where the hinted search scans the few grid cells within the
// partner's distance instead of descending the tree.
TEST(PointIndex, HintedSearchAfterSmallMovesOnSampledSurfaces) {
  DetRng rng(5);
  for (const bool flat : {false, true}) {
    Positions p(10000, 3);
    for (Eigen::Index i = 0; i < p.rows(); ++i) {
      if (flat) {
        p.row(i) << rng.uniform(-1, 1), rng.uniform(-1, 1), 0;
      } else {
        Eigen::Vector3d v(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
        p.row(i) = v.normalized().transpose();
      }
    }
    const PointIndex index(p);
    for (int q = 0; q < 20000; ++q) {
      const Eigen::Vector3d x =
          p.row(q % p.rows()).transpose() +
          Eigen::Vector3d(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)) *
              (q % 3 == 0 ? 0.2 : 0.02);
      const std::uint32_t hint = index.nearest(p.row(q % p.rows()).transpose() * 1.001).index;
      const PointIndex::Neighbour plain = index.nearest(x), hinted = index.nearest(x, hint);
      ASSERT_EQ(hinted.index, plain.index) << (flat ? "square" : "sphere") << " query " << q;
      ASSERT_EQ(hinted.squared_distance, plain.squared_distance) << "query " << q;
      if (q % 10 == 0) expect_brute_force_nearest(p, x, plain, q);
    }
    // Far queries (a wild ICP pose): clamped onto the grid's border, answered like any other.
    for (const double far : {1e6, -1e12, 1e20}) {
      const Eigen::Vector3d x(far, 0.5, -0.25);
      const PointIndex::Neighbour plain = index.nearest(x), hinted = index.nearest(x, 7);
      EXPECT_EQ(plain.index, hinted.index);
      expect_brute_force_nearest(p, x, plain, -1);
    }
  }
}

namespace {

// Runs ICP on a random pose of `ref` with noise E (fraction of the size) and measures the error.
struct IcpTrial {
  double rotation_error;
  double scale_error;   // |s_est · s_true − 1|
  double centre_error;  // |est(centroid of the suspect) − centroid of ref| / size
  bool used_symmetry;
};
IcpTrial icp_trial(const Positions& ref, const Similarity& truth, double E, bool symmetric_noise,
                   DetRng& rng) {
  const Positions suspect = truth.apply(with_noise(ref, E, rng, symmetric_noise));
  const IcpResult r = align_icp(suspect, ref);
  IcpTrial out;
  // A pose is also right if it differs from the truth by a symmetry of the reference that the
  // noise cannot resolve: one exact to a tenth of the noise amplitude (1e-5 without noise).
  out.rotation_error = rotation_error_mod_symmetry(ref, truth, r.transform, std::max(1e-5, E / 10),
                                                   &out.used_symmetry);
  out.scale_error = std::abs(r.transform.s * truth.s - 1.0);
  const Eigen::Vector3d cs = suspect.colwise().mean().transpose();
  const Eigen::Vector3d cr = ref.colwise().mean().transpose();
  out.centre_error = (r.transform.apply(cs) - cr).norm() / size_of(ref);
  return out;
}

// Rotation error < 1e-3 rad without noise and < 1e-2 rad with noise up to 2 %, scale within
// 1e-6 / 1 %, centroid within 1e-6 / 0.5 % of the size.
int expect_icp_recovers(const Positions& ref, std::uint64_t seed, int poses, bool allow_symmetry,
                        bool symmetric_noise = false) {
  DetRng rng(seed);
  int symmetric_poses = 0;
  const double size = size_of(ref);
  for (int k = 0; k < poses; ++k) {
    Similarity truth = random_pose(rng, size);
    if (k == 0)  // a half turn, where the sign ambiguities of the principal axes bite
      truth.R =
          Eigen::AngleAxisd(kPi, Eigen::Vector3d(0.3, -1, 0.2).normalized()).toRotationMatrix();
    for (double E : {0.0, 0.005, 0.02}) {
      const IcpTrial t = icp_trial(ref, truth, E, symmetric_noise, rng);
      const bool clean = E == 0;
      EXPECT_LT(t.rotation_error, clean ? 1e-3 : 1e-2) << "pose " << k << " noise " << E;
      EXPECT_LT(t.scale_error, clean ? 1e-6 : 1e-2) << "pose " << k << " noise " << E;
      EXPECT_LT(t.centre_error, clean ? 1e-6 : 5e-3) << "pose " << k << " noise " << E;
      if (!allow_symmetry) {
        EXPECT_FALSE(t.used_symmetry) << "pose " << k << " noise " << E;
      }
      symmetric_poses += t.used_symmetry;
    }
  }
  return symmetric_poses;
}

}  // namespace

TEST(AlignIcp, UndoesRandomSimilaritiesOfAGeneratedCage) {
  expect_icp_recovers(generated_cage().positions, 10, 4, false);
  expect_icp_recovers(generated_cage().positions, 14, 2, false, /*symmetric_noise=*/true);
}

TEST(AlignIcp, ExactWithoutNoiseAndDeterministic) {
  const Mesh m = generated_cage();
  DetRng rng(11);
  const Similarity truth = random_pose(rng, size_of(m.positions));
  const IcpResult r = align_icp(truth.apply(m.positions), m.positions);
  EXPECT_LT(rotation_angle(compose(r.transform, truth).R), 1e-9);
  EXPECT_LT((r.transform.apply(truth.apply(m.positions)) - m.positions).cwiseAbs().maxCoeff(),
            1e-9 * size_of(m.positions));
  EXPECT_LT(r.rms, 1e-9);
  EXPECT_GT(r.starts_tried, 4);
  // Deterministic: the same input gives bit-identical output.
  const Positions suspect = truth.apply(with_noise(m.positions, 0.02, rng));
  const IcpResult a = align_icp(suspect, m.positions), b = align_icp(suspect, m.positions);
  EXPECT_TRUE(a.transform.R == b.transform.R && a.transform.t == b.transform.t &&
              a.transform.s == b.transform.s && a.rms == b.rms);
}

TEST(AlignIcp, UnmovedPartialSuspect) {
  // Only the vertices left of the middle, not moved: their moments say little about the whole,
  // the identity start does not care.
  const Mesh m = generated_cage();
  DetRng rng(12);
  const double cut = bounding_box(m.positions).center().x();
  std::vector<Eigen::Index> rows;
  for (Eigen::Index i = 0; i < m.positions.rows(); ++i)
    if (m.positions(i, 0) < cut) rows.push_back(i);
  Positions part(static_cast<Eigen::Index>(rows.size()), 3);
  for (std::size_t i = 0; i < rows.size(); ++i)
    part.row(static_cast<Eigen::Index>(i)) = m.positions.row(rows[i]);
  const IcpResult r = align_icp(with_symmetric_noise(part, 0.005, rng), m.positions);
  EXPECT_LT(rotation_angle(r.transform.R), 1e-2);
  EXPECT_LT(std::abs(r.transform.s - 1.0), 1e-2);
  EXPECT_LT(r.transform.t.norm(), 1e-2 * size_of(m.positions));
}

TEST(AlignIcp, UndoesRandomSimilaritiesOfRealCages) {
  ASSERT_TRUE(shared_data_present()) << "test data missing in " << CAGEMARK_TEST_DATA;
  // All three are (nearly) symmetric: the bishop and rook about their axis, the four icosahedra
  // under half turns; errors are measured modulo exact symmetries of each reference.
  std::uint64_t seed = 20;
  for (const char* name : {"catmark_bishop.obj", "catmark_rook.obj", "loop_icos_semisharp.obj"}) {
    SCOPED_TRACE(name);
    const int sym = expect_icp_recovers(shared_cage(name).positions, seed++, 2, true);
    RecordProperty(std::string(name) + "_poses_off_by_a_symmetry", sym);
  }
}

TEST(AlignIcp, DenseSamplingsWithPartialOverlapAndOutliers) {
  // Two different dense samplings of the same surface: `fixed` all of it, `moving` only the part
  // with x below 90 % of the way across, with noise, plus 5 % outliers in a box 4 sizes wide,
  // then moved. The cut shifts moving's centroid and moments, so ICP must slide a long way.
  const Mesh m = generated_cage();
  const auto tris = fan_triangulate(m.topology);
  DetRng rng(30);
  auto sample = [&](int n) {  // uniform in barycentric coordinates of random triangles
    Positions p(n, 3);
    for (int i = 0; i < n; ++i) {
      const auto& t = tris[rng.below(tris.size())];
      double a = rng.uniform01(), b = rng.uniform01();
      if (a + b > 1) a = 1 - a, b = 1 - b;
      p.row(i) = (1 - a - b) * m.positions.row(t[0]) + a * m.positions.row(t[1]) +
                 b * m.positions.row(t[2]);
    }
    return p;
  };
  const Positions fixed = sample(5000);
  const Positions all = with_symmetric_noise(sample(5000), 0.002, rng);
  const BoundingBox box = bounding_box(m.positions);
  const double size = box.largest_side(), cut = box.min.x() + 0.9 * box.extent().x();
  std::vector<Eigen::Index> keep;
  for (Eigen::Index i = 0; i < all.rows(); ++i)
    if (all(i, 0) < cut) keep.push_back(i);
  const Eigen::Index inliers = static_cast<Eigen::Index>(keep.size()), outliers = inliers / 20;
  Positions part(inliers + outliers, 3);
  for (Eigen::Index i = 0; i < inliers; ++i)
    part.row(i) = all.row(keep[static_cast<std::size_t>(i)]);
  for (Eigen::Index i = 0; i < outliers; ++i)
    for (int c = 0; c < 3; ++c) part(inliers + i, c) = rng.uniform(-2.0, 2.0) * size;
  for (int trial = 0; trial < 2; ++trial) {
    const Similarity truth = random_pose(rng, size);
    const IcpResult r = align_icp(truth.apply(part), fixed);
    EXPECT_LT(rotation_angle(compose(r.transform, truth).R), 1e-2) << trial;
    EXPECT_LT(std::abs(r.transform.s * truth.s - 1.0), 1e-2) << trial;
    EXPECT_LT((compose(r.transform, truth).t).norm(), 1e-2 * size) << trial;
  }
}

TEST(AlignIcp, IsotropicMomentsAndReflections) {
  // Six blobs of different sizes and counts at random places, whitened (a linear map making the
  // covariance a multiple of I): no symmetry, but the principal axes are undefined.
  DetRng rng(40);
  Positions p(165, 3);  // blob b has 20 + 3b points of spread 0.04 + 0.03b
  for (Eigen::Index row = 0, blob = 0; blob < 6; ++blob) {
    const Eigen::Vector3d centre = random_points(rng, 1).row(0).transpose();
    for (int i = 0; i < 20 + 3 * blob; ++i, ++row)
      for (int c = 0; c < 3; ++c) p(row, c) = centre[c] + (0.04 + 0.03 * blob) * rng.normal();
  }
  p.rowwise() -= p.colwise().mean();
  const Eigen::Matrix3d cov = p.transpose() * p / static_cast<double>(p.rows());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  p = (p * eig.operatorInverseSqrt()).eval();
  for (int trial = 0; trial < 3; ++trial) {
    const Similarity truth = random_pose(rng, 1.0);
    const IcpResult r = align_icp(truth.apply(with_symmetric_noise(p, 0.005, rng)), p);
    EXPECT_LT(rotation_angle(compose(r.transform, truth).R), 1e-2) << trial;
    EXPECT_EQ(r.starts_tried, 49);  // identity + 2 × 24 rotations of the cube
  }

  // A mirrored suspect: recovered as a reflection only when reflections are allowed.
  const Mesh m = generated_cage();
  Positions mirrored = random_pose(rng, 1.0).apply(m.positions);
  mirrored.col(1) = -mirrored.col(1);
  IcpOptions o;
  o.allow_reflection = true;
  const IcpResult with = align_icp(mirrored, m.positions, o);
  EXPECT_LT(with.transform.R.determinant(), 0);
  EXPECT_LT((with.transform.apply(mirrored) - m.positions).cwiseAbs().maxCoeff(), 1e-8);
  const IcpResult without = align_icp(mirrored, m.positions);
  EXPECT_GT(without.transform.R.determinant(), 0);
  EXPECT_GT(without.rms, 1e3 * with.rms);
}

TEST(AlignIcp, RejectsBadInput) {
  const Positions two = Positions::Random(2, 3), ten = Positions::Random(10, 3);
  EXPECT_THROW(align_icp(two, ten), InputError);
  EXPECT_THROW(align_icp(Positions::Ones(10, 3), ten), InputError);
  IcpOptions o;
  o.trim_fraction = 0;
  EXPECT_THROW(align_icp(ten, ten, o), UsageError);
}

// ---------------------------------------------------------------- point-to-plane refinement

namespace {

// The bench torus (bench/bench_sync.cpp) as a smooth surface: bumps cos 3u · sin 2v on the tube
// radius and a tilt 0.15 cos u. A half-turn about the y axis maps it onto itself (u → π − u,
// v → −v); the turns by 120° about z and the half-turns about the other in-plane axes only
// nearly do (the tilt breaks them).
Eigen::Vector3d torus_point(double u, double v) {
  const double r = 0.35 * (1 + 0.25 * std::cos(3 * u) * std::sin(2 * v));
  return {(1 + r * std::cos(v)) * std::cos(u), (1 + r * std::cos(v)) * std::sin(u),
          r * std::sin(v) + 0.15 * std::cos(u)};
}

Positions torus_samples(std::uint64_t seed, int n) {
  DetRng rng(seed);
  Positions p(n, 3);
  for (int i = 0; i < n; ++i) {
    const double u = rng.uniform(0, 2 * kPi), v = rng.uniform(0, 2 * kPi);
    p.row(i) = torus_point(u, v).transpose();
  }
  return p;
}

double angle_between(const Similarity& a, const Similarity& b) {
  return rotation_angle(a.R * b.R.transpose());
}

}  // namespace

TEST(EstimateNormals, AreRadialOnASphere) {
  DetRng rng(77);
  Positions p(4000, 3);
  for (Eigen::Index i = 0; i < p.rows(); ++i)
    p.row(i) = Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal()).normalized().transpose();
  const PointIndex index(p);
  const Positions n = estimate_normals(index);
  double worst = 0, sum = 0;
  for (Eigen::Index i = 0; i < p.rows(); ++i) {
    EXPECT_NEAR(n.row(i).norm(), 1.0, 1e-12);
    const double e = std::acos(std::min(1.0, std::abs(n.row(i).dot(p.row(i)))));
    worst = std::max(worst, e);
    sum += e;
  }
  // 12 neighbours of 4000 random points span ~6° of the sphere; their plane tilts by a fraction.
  EXPECT_LT(sum / static_cast<double>(p.rows()), 1.0 * kPi / 180)
      << "mean " << sum / p.rows() * 180 / kPi << " deg";
  EXPECT_LT(worst, 6.0 * kPi / 180) << "worst normal error " << worst * 180 / kPi << " deg";
}

// A pose 3° off about the torus's axis (where point-to-point ICP creeps) and 1 % of the size
// off in translation: point-to-plane refinement lands within 0.1° and 0.2 % of the truth, with
// and without the scale (started 1 % off when it is refined).
TEST(PlaneIcp, RefinesATurnAboutTheAxisOfANearSurfaceOfRevolution) {
  const Positions fixed = torus_samples(1, 10000);
  DetRng rng(5);
  const Similarity truth = random_pose(rng, 1.0);  // maps fixed's frame onto moving's
  const Positions moving = truth.apply(torus_samples(2, 3000));
  const Similarity want = truth.inverse();  // moving → fixed
  Similarity off;
  off.R = Eigen::AngleAxisd(3 * kPi / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  off.t = Eigen::Vector3d(0.01, -0.01, 0.005);
  const PointIndex index(fixed);
  const Positions normals = estimate_normals(index);
  for (bool scale : {false, true}) {
    Similarity start = compose(off, want);
    if (scale) start.s *= 1.01;  // refined back; without fit_scale the start's (true) scale stays
    PlaneIcpOptions o;
    o.fit_scale = scale;
    const PlaneIcpResult r = refine_point_to_plane(moving, index, normals, start, o);
    EXPECT_GT(r.iterations, 0);
    EXPECT_LT(angle_between(r.transform, want), 0.1 * kPi / 180)
        << "scale " << scale << ": " << angle_between(r.transform, want) * 180 / kPi << " deg";
    EXPECT_NEAR(r.transform.s / want.s, 1.0, 2e-3) << "scale " << scale;
    const Eigen::Vector3d c = moving.colwise().mean().transpose();
    EXPECT_LT((r.transform.apply(c) - want.apply(c)).norm(), scale ? 4e-3 : 2e-2)
        << "scale " << scale;
    EXPECT_LT(r.rms, 5e-3) << "scale " << scale;
  }
  PlaneIcpOptions o;
  EXPECT_THROW(refine_point_to_plane(moving, index, normals.topRows(10), want, o), InputError);
}

// The coarse-to-fine search with the point-to-plane finish (IcpOptions::refine_points,
// plane_iterations; not yet enabled in sync/pose_search.cpp) on a moved torus: the true pose
// within 0.5°, the half-turn the surface is symmetric under within 1° among the alternatives,
// and nothing else but a near-duplicate (the 120° turns and the other half-turns fit only
// nearly as well and are dropped by their point-to-plane score).
TEST(AlignIcp, MovedTorusSamplesGiveTheTruePoseAndItsHalfTurnOnly) {
  const Positions fixed = torus_samples(3, 10000);
  const Eigen::Matrix3d half_turn =
      Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitY()).toRotationMatrix();
  DetRng rng(31);
  for (int trial = 0; trial < 2; ++trial) {
    const Similarity truth = random_pose(rng, 1.0);
    const Positions moving =
        truth.apply(torus_samples(4 + static_cast<std::uint64_t>(trial), 3000));
    const Similarity want = truth.inverse();
    Similarity twin = want;
    twin.R = half_turn * want.R;
    twin.t = half_turn * want.t;
    IcpOptions o;
    o.tolerance = 1e-7;
    o.alternative_ratio = 1.25;
    o.coarse_points = 600;
    o.refine_points = 1000;
    o.plane_iterations = 30;
    const IcpResult r = align_icp(moving, fixed, o);
    std::vector<Similarity> poses{r.transform};
    for (const auto& a : r.alternatives) poses.push_back(a.transform);
    double to_truth = kPi, to_twin = kPi;
    for (const Similarity& p : poses) {
      const double a = angle_between(p, want), b = angle_between(p, twin);
      to_truth = std::min(to_truth, a);
      to_twin = std::min(to_twin, b);
      EXPECT_LT(std::min(a, b), 1.0 * kPi / 180)
          << "trial " << trial << ": a pose " << a * 180 / kPi << " deg from the truth, "
          << b * 180 / kPi << " from its twin";
      EXPECT_NEAR(p.s / want.s, 1.0, 5e-3) << "trial " << trial;
    }
    EXPECT_LT(to_truth, 0.5 * kPi / 180)
        << "trial " << trial << ": " << to_truth * 180 / kPi << " deg";
    EXPECT_LT(to_twin, 1.0 * kPi / 180)
        << "trial " << trial << ": " << to_twin * 180 / kPi << " deg";
    EXPECT_LE(poses.size(), 3u) << "trial " << trial;
    std::printf("trial %d: %zu poses, %.3f deg from the truth, %.3f deg from its half-turn twin\n",
                trial, poses.size(), to_truth * 180 / kPi, to_twin * 180 / kPi);
  }
}

// align_icp probes its many starts for two iterations and resumes only the promising ones: that
// is only the unpruned screen if a run resumed from its pose is the uninterrupted run.
TEST(TrimmedIcp, ResumedFromItsPoseIsTheUninterruptedRun) {
  const Positions fixed = torus_samples(3, 4000);
  DetRng rng(57);
  const Similarity truth = random_pose(rng, 1.0);
  const Positions moving = truth.apply(torus_samples(4, 1000));
  const PointIndex index(fixed);
  // A start 20 degrees off the answer: ICP needs many iterations from there.
  Similarity start = truth.inverse();
  start.R =
      Eigen::AngleAxisd(20 * kPi / 180, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix() *
      start.R;
  for (int probe : {1, 2, 4}) {
    const detail::IcpRun whole = detail::trimmed_icp(moving, index, start, 10, 0.9, 1e-7);
    const detail::IcpRun first = detail::trimmed_icp(moving, index, start, probe, 0.9, 1e-7);
    ASSERT_EQ(first.iterations, probe);
    EXPECT_FALSE(first.converged);
    detail::IcpRun rest =
        detail::trimmed_icp(moving, index, first.transform, 10 - probe, 0.9, 1e-7);
    EXPECT_EQ(first.iterations + rest.iterations, whole.iterations) << "probe " << probe;
    EXPECT_TRUE(rest.transform.R == whole.transform.R && rest.transform.t == whole.transform.t &&
                rest.transform.s == whole.transform.s && rest.rms == whole.rms)
        << "probe " << probe;
    EXPECT_GT(rotation_angle(first.transform.R * whole.transform.R.transpose()), 1e-3)
        << "probe " << probe;
  }
  // converged: set when the run stops on its own, not at its cap.
  const detail::IcpRun done = detail::trimmed_icp(moving, index, start, 500, 0.9, 1e-7);
  EXPECT_TRUE(done.converged);
  EXPECT_LT(done.iterations, 500);
  // (Point-to-point ICP stops a few degrees short on a torus, which slides along itself: the
  // point-to-plane finish of align_icp takes the rest.)
  EXPECT_LT(rotation_angle(compose(done.transform, truth).R), 5 * kPi / 180);
}

// The trimmed statistics keep the kept_count(n, trim) closest pairs (ties at the cut by row)
// and take the median among them by distance, whatever order the pairs come in.
TEST(TrimmedIcp, TrimmedStatisticsKeepTheClosestPairs) {
  // Squared distances of 10 pairs, shuffled, with a tie at the cut (two 16s).
  const std::vector<double> d2 = {16, 1, 81, 4, 100, 0, 16, 9, 49, 25};
  std::vector<PointIndex::Neighbour> nb;
  for (std::size_t i = 0; i < d2.size(); ++i) nb.push_back({static_cast<std::uint32_t>(i), d2[i]});
  // trim 0.5: the 5 closest (0, 1, 4, 9 and one 16): sum 30.
  EXPECT_EQ(detail::kept_count(nb.size(), 0.5), 5u);
  EXPECT_NEAR(detail::trimmed_rms(nb, 0.5), std::sqrt(30.0 / 5), 1e-15);
  // Their median by distance is the third closest (squared 4), in moving's units (s = 2).
  EXPECT_NEAR(detail::median_kept_distance(nb, 2.0, 0.5), 1.0, 1e-15);
  // trim 0.6: both 16s (sum 46); the median of 6 is the 4th closest (9).
  EXPECT_NEAR(detail::trimmed_rms(nb, 0.6), std::sqrt(46.0 / 6), 1e-15);
  EXPECT_NEAR(detail::median_kept_distance(nb, 1.0, 0.6), 3.0, 1e-15);
  // Everything kept: the RMS of all and the median of all (the 6th closest of 10: the second 16).
  EXPECT_NEAR(detail::trimmed_rms(nb, 1.0), std::sqrt(301.0 / 10), 1e-13);
  EXPECT_NEAR(detail::median_kept_distance(nb, 1.0, 1.0), 4.0, 1e-15);
}
