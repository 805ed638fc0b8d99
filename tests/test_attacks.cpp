// Tests of src/attacks: statistical properties with fixed seeds, exact invariants.
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "attacks/attacks.h"
#include "core/error.h"
#include "core/prf.h"
#include "mesh/mesh.h"

using namespace cagemark;

namespace {

constexpr double kPi = 3.14159265358979323846;

// A point set with unequal extents per axis (size = largest side = 4, along y).
Positions test_points(int n, std::uint64_t seed) {
  DetRng rng(seed);
  Positions p(n, 3);
  for (int i = 0; i < n; ++i) {
    p(i, 0) = rng.uniform(-1.0, 2.0);
    p(i, 1) = rng.uniform(-3.0, 1.0);
    p(i, 2) = rng.uniform(0.5, 1.5);
  }
  // Pin the box exactly so that size is known: x in [-1, 2], y in [-3, 1], z in [0.5, 1.5].
  p.row(0) << -1.0, -3.0, 0.5;
  p.row(1) << 2.0, 1.0, 1.5;
  return p;
}

// A small closed polygon mesh with mixed face sizes: a cube with one face split into a triangle
// fan around a centre vertex (5 quads + 4 triangles, 9 vertices).
Topology test_topology() {
  Topology t;
  t.num_vertices = 9;
  const std::vector<std::vector<std::uint32_t>> faces = {{0, 3, 2, 1}, {0, 1, 5, 4}, {1, 2, 6, 5},
                                                         {2, 3, 7, 6}, {3, 0, 4, 7}, {4, 5, 8},
                                                         {5, 6, 8},    {6, 7, 8},    {7, 4, 8}};
  for (const auto& f : faces) {
    t.face_sizes.push_back(static_cast<std::uint32_t>(f.size()));
    t.face_vertices.insert(t.face_vertices.end(), f.begin(), f.end());
  }
  return t;
}

// A face as a canonical cyclic sequence: rotated so its smallest vertex comes first (a rotation
// keeps orientation; a reversal would not match).
std::vector<std::uint32_t> canonical(std::vector<std::uint32_t> f) {
  std::rotate(f.begin(), std::min_element(f.begin(), f.end()), f.end());
  return f;
}

}  // namespace

TEST(NoisePaper, OffsetsAreUniformInZeroToESize) {
  const Positions p = test_points(4000, 1);
  DetRng rng(2);
  const double E = 0.01, size = 4.0;
  const Positions q = noise_paper(p, E, rng);
  const Eigen::ArrayXXd d = (q - p).array();
  EXPECT_GE(d.minCoeff(), 0.0);
  EXPECT_LE(d.maxCoeff(), E * size);
  // 12000 uniform offsets: the extremes come within 0.1 % of the ends, the mean within 4σ/√N of
  // E·size/2 (σ = E·size/√12), the variance within 5 % of σ².
  EXPECT_LT(d.minCoeff(), 1e-3 * E * size);
  EXPECT_GT(d.maxCoeff(), (1 - 1e-3) * E * size);
  const double mean = d.mean(), sigma = E * size / std::sqrt(12.0);
  EXPECT_NEAR(mean, E * size / 2, 4 * sigma / std::sqrt(12000.0));
  EXPECT_NEAR((d - mean).square().mean(), sigma * sigma, 0.05 * sigma * sigma);
  // Per axis too: the offsets do not depend on the axis extent, only on the largest side.
  for (int c = 0; c < 3; ++c)
    EXPECT_NEAR(d.col(c).mean(), E * size / 2, 4 * sigma / std::sqrt(4000.0));
}

TEST(NoiseSymmetric, OffsetsAreUniformInPlusMinusESize) {
  const Positions p = test_points(4000, 3);
  DetRng rng(4);
  const double E = 0.02, size = 4.0;
  const Eigen::ArrayXXd d = (noise_symmetric(p, E, rng) - p).array();
  EXPECT_GE(d.minCoeff(), -E * size);
  EXPECT_LE(d.maxCoeff(), E * size);
  EXPECT_LT(d.minCoeff(), -(1 - 1e-3) * E * size);
  EXPECT_GT(d.maxCoeff(), (1 - 1e-3) * E * size);
  const double sigma = E * size / std::sqrt(3.0);
  EXPECT_NEAR(d.mean(), 0.0, 4 * sigma / std::sqrt(12000.0));
  EXPECT_NEAR(d.abs().mean(), E * size / 2, 0.02 * E * size);
}

TEST(Noise, DeterministicZeroIsIdentityAndBadAmplitudeThrows) {
  const Positions p = test_points(50, 5);
  DetRng a(7), b(7), c(8);
  EXPECT_EQ(noise_paper(p, 0.01, a), noise_paper(p, 0.01, b));
  EXPECT_NE(noise_paper(p, 0.01, a), noise_paper(p, 0.01, c));
  EXPECT_EQ(noise_symmetric(p, 0.0, a), p);
  EXPECT_THROW(noise_paper(p, -0.1, a), UsageError);
  EXPECT_THROW(noise_symmetric(p, std::nan(""), a), UsageError);
  Positions bad = p;
  bad(3, 1) = std::nan("");
  EXPECT_THROW(noise_paper(bad, 0.01, a), InputError);
}

TEST(ScaleAxes, FactorsStayWithinBoundsAndScaleAboutTheOrigin) {
  const Positions p = test_points(30, 9);
  const double S = 0.3;
  double lo = 2, hi = 0;
  for (std::uint64_t seed = 0; seed < 200; ++seed) {
    DetRng rng(seed);
    Eigen::Vector3d f;
    const Positions q = scale_axes(p, S, rng, &f);
    for (int c = 0; c < 3; ++c) {
      EXPECT_GE(f[c], 1 - S);
      EXPECT_LE(f[c], 1 + S);
      lo = std::min(lo, f[c]);
      hi = std::max(hi, f[c]);
      // Every coordinate of that axis multiplied by the same factor (about the origin).
      EXPECT_LT((q.col(c) - f[c] * p.col(c)).cwiseAbs().maxCoeff(), 1e-14);
    }
  }
  // 600 draws cover the interval: the extremes lie within 1 % of S of its ends.
  EXPECT_LT(lo, 1 - 0.99 * S);
  EXPECT_GT(hi, 1 + 0.99 * S);
  DetRng rng(1);
  EXPECT_EQ(scale_axes(p, 0.0, rng), p);
  EXPECT_THROW(scale_axes(p, 1.0, rng), UsageError);
  EXPECT_THROW(scale_axes(p, -0.1, rng), UsageError);
}

TEST(Quantize, LevelsErrorAndIdempotence) {
  const Positions p = test_points(3000, 11);
  for (int bits : {1, 3, 5, 8, 12}) {
    SCOPED_TRACE(bits);
    const Positions q = quantize(p, bits);
    const double top = std::ldexp(1.0, bits) - 1;
    for (int c = 0; c < 3; ++c) {
      const double lo = p.col(c).minCoeff(), hi = p.col(c).maxCoeff(), step = (hi - lo) / top;
      // Range kept exactly.
      EXPECT_EQ(q.col(c).minCoeff(), lo);
      EXPECT_EQ(q.col(c).maxCoeff(), hi);
      std::set<double> values;
      for (Eigen::Index i = 0; i < q.rows(); ++i) values.insert(q(i, c));
      EXPECT_LE(values.size(), static_cast<std::size_t>(top + 1));
      for (Eigen::Index i = 0; i < q.rows(); ++i) {
        // On a level min + i·step ...
        const double level = (q(i, c) - lo) / step;
        EXPECT_NEAR(level, std::round(level), 1e-9);
        // ... and the nearest one: at most half a step away.
        EXPECT_LE(std::abs(q(i, c) - p(i, c)), 0.5 * step * (1 + 1e-12));
      }
    }
    EXPECT_EQ(quantize(q, bits), q);  // exactly idempotent
    if (bits <= 8) {                  // 3000 points fill every level of a small grid
      std::set<double> xs;
      for (Eigen::Index i = 0; i < q.rows(); ++i) xs.insert(q(i, 0));
      EXPECT_EQ(xs.size(), static_cast<std::size_t>(top + 1));
    }
  }
  // With 12 bits on 3000 points nearly every point has its own level; with 1 bit only min/max.
  const Positions q1 = quantize(p, 1);
  for (Eigen::Index i = 0; i < p.rows(); ++i) EXPECT_TRUE(q1(i, 0) == -1.0 || q1(i, 0) == 2.0);
  // A flat axis is left alone; bad bit counts throw.
  Positions flat = p;
  flat.col(2).setConstant(0.25);
  EXPECT_TRUE((quantize(flat, 4).col(2).array() == 0.25).all());
  EXPECT_THROW(quantize(p, 0), UsageError);
  EXPECT_THROW(quantize(p, 31), UsageError);
}

TEST(Quantize, FiveBitsOnTheUnitBox) {
  // The paper's 5-bit case on a known grid: 32 levels over [0, 1], step 1/31.
  Positions p(4, 3);
  p << 0, 0, 0, 1, 1, 1, 0.5, 0.016, 0.017, 0.3, 0.999, 0.04;
  const Positions q = quantize(p, 5);
  EXPECT_NEAR(q(2, 0), 16.0 / 31, 1e-15);  // 0.5·31 = 15.5 rounds up (ties away from min)
  EXPECT_NEAR(q(2, 1), 0.0, 1e-15);        // 0.016·31 = 0.496 → level 0
  EXPECT_NEAR(q(2, 2), 1.0 / 31, 1e-15);   // 0.017·31 = 0.527 → level 1
  EXPECT_NEAR(q(3, 0), 9.0 / 31, 1e-15);   // 0.3·31 = 9.3
  EXPECT_NEAR(q(3, 1), 1.0, 1e-15);        // 0.999·31 = 30.97 → the top level, exactly 1
}

TEST(RandomSimilarity, ProperOrthonormalBoundedAndUniform) {
  DetRng rng(21);
  const int n = 4000;
  Eigen::Matrix3d mean = Eigen::Matrix3d::Zero();
  int small_angles = 0;
  double smin = 10, smax = 0, tmax = 0;
  for (int i = 0; i < n; ++i) {
    const Similarity t = random_similarity(rng, 5.0);
    EXPECT_NEAR(t.R.determinant(), 1.0, 1e-12);
    EXPECT_LT((t.R.transpose() * t.R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
    smin = std::min(smin, t.s);
    smax = std::max(smax, t.s);
    tmax = std::max(tmax, t.t.cwiseAbs().maxCoeff());
    mean += t.R;
    const double angle = std::acos(std::clamp((t.R.trace() - 1) / 2, -1.0, 1.0));
    small_angles += angle < kPi / 2;
  }
  EXPECT_GE(smin, 0.5);
  EXPECT_LE(smax, 2.0);
  EXPECT_LT(smin, 0.51);
  EXPECT_GT(smax, 1.96);
  EXPECT_LE(tmax, 5.0);
  EXPECT_GT(tmax, 4.9);
  // Haar measure: E[R] = 0 (each entry has variance 1/3, so the mean of 4000 has σ ≈ 0.009),
  // and P(angle < π/2) = (π/2 − sin(π/2))/π ≈ 0.1817 (binomial σ ≈ 0.006).
  mean /= n;
  EXPECT_LT(mean.cwiseAbs().maxCoeff(), 0.04);
  EXPECT_NEAR(static_cast<double>(small_angles) / n, (kPi / 2 - 1) / kPi, 0.025);
}

TEST(Reorder, PreservesTheMeshUpToRelabelling) {
  const Topology t = test_topology();
  Positions p(9, 3);
  for (int i = 0; i < 9; ++i) p.row(i) << i, 2 * i + 1, -i;
  ASSERT_NO_THROW(validate_mesh(t, p));
  std::multiset<std::vector<std::uint32_t>> original;
  const auto off = t.face_offsets();
  for (std::size_t f = 0; f < t.num_faces(); ++f)
    original.insert(
        canonical({t.face_vertices.begin() + off[f], t.face_vertices.begin() + off[f + 1]}));

  int moved_vertices = 0, rotated_faces = 0, moved_faces = 0;
  for (std::uint64_t seed = 0; seed < 20; ++seed) {
    DetRng rng(seed);
    const Reordered r = reorder(t, p, rng);
    ASSERT_NO_THROW(validate_mesh(r.topology, r.positions));
    // A bijection on vertices carrying the positions along.
    std::vector<std::uint32_t> old_of_new(9, 99);
    for (std::uint32_t v = 0; v < 9; ++v) {
      old_of_new[r.new_of_old[v]] = v;
      EXPECT_EQ(r.positions.row(r.new_of_old[v]), p.row(v));
      moved_vertices += r.new_of_old[v] != v;
    }
    for (std::uint32_t v : old_of_new) ASSERT_LT(v, 9u);
    // The same faces, as oriented cycles, after mapping back.
    std::multiset<std::vector<std::uint32_t>> back;
    const auto roff = r.topology.face_offsets();
    for (std::size_t f = 0; f < r.topology.num_faces(); ++f) {
      std::vector<std::uint32_t> face;
      for (std::size_t i = roff[f]; i < roff[f + 1]; ++i)
        face.push_back(old_of_new[r.topology.face_vertices[i]]);
      back.insert(canonical(face));
    }
    EXPECT_EQ(back, original);
    // face_new_of_old points at the same face; count faces whose list was actually rotated.
    for (std::uint32_t f = 0; f < t.num_faces(); ++f) {
      const std::uint32_t g = r.face_new_of_old[f];
      moved_faces += g != f;
      ASSERT_EQ(r.topology.face_sizes[g], t.face_sizes[f]);
      rotated_faces += old_of_new[r.topology.face_vertices[roff[g]]] != t.face_vertices[off[f]];
    }
    EXPECT_EQ(unique_edges(r.topology).size(), unique_edges(t).size());
  }
  // Random, not the identity: of 20 × 9 vertices and faces, most move; most faces turn.
  EXPECT_GT(moved_vertices, 120);
  EXPECT_GT(moved_faces, 120);
  EXPECT_GT(rotated_faces, 100);
  DetRng a(3), b(3);
  EXPECT_EQ(reorder(t, p, a).topology, reorder(t, p, b).topology);
  EXPECT_THROW(reorder(t, p.topRows(5), a), InputError);
}

TEST(Reorder, TagsFollowTheRelabelling) {
  const Topology t = test_topology();
  Positions p = Positions::Zero(9, 3);
  SubdivTags tags;
  tags.creases.push_back({4, 5, 2.0});
  tags.corners.push_back({8, 3.0});
  tags.holes.push_back(6);
  DetRng rng(5);
  const Reordered r = reorder(t, p, rng);
  const SubdivTags moved = reorder_tags(tags, r);
  EXPECT_EQ(moved.creases[0].v0, r.new_of_old[4]);
  EXPECT_EQ(moved.creases[0].v1, r.new_of_old[5]);
  EXPECT_EQ(moved.creases[0].sharpness, 2.0);
  EXPECT_EQ(moved.corners[0].v, r.new_of_old[8]);
  EXPECT_EQ(moved.holes[0], r.face_new_of_old[6]);
  tags.corners.push_back({9, 1.0});
  EXPECT_THROW(reorder_tags(tags, r), InputError);
}
