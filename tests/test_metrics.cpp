// Tests of src/metrics: closest points against brute force, barycentrics, and the paper's
// distortion measure on shapes whose answer is known in closed form.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>

#include "core/error.h"
#include "core/prf.h"
#include "mesh/mesh.h"
#include "metrics/closest_point.h"
#include "metrics/distortion.h"
#include "subdiv/subdivide.h"

using namespace cagemark;

namespace {

Cage make_cube() {
  Cage c;
  c.positions.resize(8, 3);
  for (int i = 0; i < 8; ++i)
    c.positions.row(i) << ((i & 1) ? 1 : -1), ((i & 2) ? 1 : -1), ((i & 4) ? 1 : -1);
  c.topology.num_vertices = 8;
  c.topology.face_sizes.assign(6, 4);
  c.topology.face_vertices = {0, 2, 3, 1, 4, 5, 7, 6, 0, 1, 5, 4,
                              2, 6, 7, 3, 0, 4, 6, 2, 1, 3, 7, 5};
  return c;
}

// Flat n x n quad grid in the z = 0 plane (open surface; its subdivision stays in the plane).
Cage make_flat_grid(int n) {
  Cage c;
  const int w = n + 1;
  c.topology.num_vertices = static_cast<std::size_t>(w * w);
  c.positions.resize(w * w, 3);
  for (int j = 0; j < w; ++j)
    for (int i = 0; i < w; ++i) c.positions.row(j * w + i) << i, j, 0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const auto a = static_cast<std::uint32_t>(j * w + i), uw = static_cast<std::uint32_t>(w);
      c.topology.face_sizes.push_back(4);
      c.topology.face_vertices.insert(c.topology.face_vertices.end(),
                                      {a, a + 1, a + 1 + uw, a + uw});
    }
  return c;
}

// Closed quad torus cage with nu x nv vertices (R = 2, r = 0.7).
Cage make_torus(int nu, int nv) {
  Cage c;
  c.topology.num_vertices = static_cast<std::size_t>(nu * nv);
  c.positions.resize(nu * nv, 3);
  const double pi = std::acos(-1.0);
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const double u = 2 * pi * i / nu, v = 2 * pi * j / nv;
      c.positions.row(i * nv + j) << (2 + 0.7 * std::cos(v)) * std::cos(u),
          (2 + 0.7 * std::cos(v)) * std::sin(u), 0.7 * std::sin(v);
    }
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      auto id = [&](int a, int b) { return static_cast<std::uint32_t>((a % nu) * nv + (b % nv)); };
      c.topology.face_sizes.push_back(4);
      c.topology.face_vertices.insert(c.topology.face_vertices.end(),
                                      {id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return c;
}

Positions random_displacement(Eigen::Index rows, std::uint64_t seed) {
  DetRng rng(seed);
  Positions d(rows, 3);
  for (Eigen::Index i = 0; i < rows; ++i)
    for (int k = 0; k < 3; ++k) d(i, k) = rng.uniform(-1, 1);
  return d;
}

// Independent brute force: project onto the plane; inside -> that point, else nearest of the
// three edges (clamped segment projections).
double brute_distance(const Eigen::Vector3d& q, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                      const Eigen::Vector3d& c) {
  auto seg = [&](const Eigen::Vector3d& p0, const Eigen::Vector3d& p1) {
    const Eigen::Vector3d e = p1 - p0;
    const double t = std::clamp((q - p0).dot(e) / e.squaredNorm(), 0.0, 1.0);
    return (p0 + t * e - q).norm();
  };
  const Eigen::Vector3d e0 = b - a, e1 = c - a;
  Eigen::Matrix2d g;
  g << e0.dot(e0), e0.dot(e1), e0.dot(e1), e1.dot(e1);
  const Eigen::Vector2d st = g.ldlt().solve(Eigen::Vector2d(e0.dot(q - a), e1.dot(q - a)));
  if (st[0] >= 0 && st[1] >= 0 && st[0] + st[1] <= 1)
    return (a + st[0] * e0 + st[1] * e1 - q).norm();
  return std::min({seg(a, b), seg(b, c), seg(c, a)});
}

struct Soup {
  Positions v;
  std::vector<std::array<std::uint32_t, 3>> t;
};

// A subdivided cube surface plus loose random triangles (a soup, not a manifold).
Soup make_soup() {
  const Cage cube = make_cube();
  const Refinement r = refine(cube, 2);
  Soup s;
  const Positions surf = apply(r, cube.positions);
  s.t = fan_triangulate(r.topology);
  DetRng rng(99);
  const Eigen::Index n0 = surf.rows();
  s.v.resize(n0 + 60, 3);
  s.v.topRows(n0) = surf;
  for (Eigen::Index i = n0; i < s.v.rows(); ++i)
    s.v.row(i) << rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-2, 2);
  for (std::uint32_t k = 0; k < 20; ++k) {
    const auto b = static_cast<std::uint32_t>(n0) + 3 * k;
    s.t.push_back({b, b + 1, b + 2});
  }
  return s;
}

}  // namespace

TEST(ClosestPoint, MatchesBruteForce) {
  const Soup s = make_soup();
  const TriangleIndex fast(s.v, s.t, true);
  const TriangleIndex plain(s.v, s.t, false);
  EXPECT_EQ(fast.size(), s.t.size());
  DetRng rng(1);
  for (int k = 0; k < 400; ++k) {
    const Eigen::Vector3d q(rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-3, 3));
    double best = 1e300;
    for (const auto& t : s.t)
      best = std::min(best, brute_distance(q, s.v.row(t[0]).transpose(), s.v.row(t[1]).transpose(),
                                           s.v.row(t[2]).transpose()));
    const auto h = fast.closest(q);
    EXPECT_NEAR(h.distance, best, 1e-12);
    EXPECT_NEAR(plain.closest(q).distance, best, 1e-12);
    const auto hint = static_cast<std::uint32_t>(rng.below(s.t.size()));
    EXPECT_NEAR(plain.closest(q, hint).distance, best, 1e-12);
    // The reported triangle really is at that distance.
    const auto& t = s.t[h.triangle];
    EXPECT_NEAR(brute_distance(q, s.v.row(t[0]).transpose(), s.v.row(t[1]).transpose(),
                               s.v.row(t[2]).transpose()),
                best, 1e-12);
  }
  EXPECT_THROW(plain.closest(Eigen::Vector3d::Zero(), static_cast<std::uint32_t>(s.t.size())),
               UsageError);
}

// The triangle grid answers hinted queries with exactly CGAL's hit: the same triangle (also
// where several are equally near: the subdivided cube's flat faces meet at edges and corners, and
// queries on a lattice are often equidistant from two or more triangles; those go to the tree),
// distance, point and barycentrics. Hints near (the previous query's triangle, a small move
// away, as in the fit's and the turn sweep's searches) and random.
TEST(ClosestPoint, GridAnswersHintedQueriesAsTheTreeDoes) {
  const Soup s = make_soup();
  const TriangleIndex tree_only(s.v, s.t, false, /*grid=*/false);
  const TriangleIndex with_grid(s.v, s.t, false, /*grid=*/true);
  DetRng rng(3);
  std::uint32_t previous = 0;
  Eigen::Vector3d q = Eigen::Vector3d::Zero();
  for (int k = 0; k < 6000; ++k) {
    if (k % 3 == 0) {
      // Lattice points (multiples of 1/8 inside and around the cube): many exact ties.
      for (int c = 0; c < 3; ++c)
        q(c) = static_cast<double>(static_cast<int>(rng.below(29)) - 14) / 8.0;
    } else {
      q += Eigen::Vector3d(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)) *
           (k % 3 == 1 ? 0.01 : 0.3);
    }
    const std::uint32_t hint =
        k % 5 == 0 ? static_cast<std::uint32_t>(rng.below(s.t.size())) : previous;
    const TriangleIndex::Hit a = tree_only.closest(q, hint), b = with_grid.closest(q, hint);
    ASSERT_EQ(a.triangle, b.triangle) << "query " << k;
    ASSERT_EQ(a.distance, b.distance) << "query " << k;
    ASSERT_EQ(a.point, b.point) << "query " << k;
    ASSERT_EQ(a.barycentric, b.barycentric) << "query " << k;
    previous = b.triangle;
    if (q.norm() > 3) q = Eigen::Vector3d::Zero();
  }
  // Far queries: clamped onto the grid's border, then the tree (the ball spans every cell).
  for (const double far : {1e6, -1e20}) {
    const Eigen::Vector3d x(0.25, far, 0.5);
    const TriangleIndex::Hit a = tree_only.closest(x, 3), b = with_grid.closest(x, 3);
    EXPECT_EQ(a.triangle, b.triangle);
    EXPECT_EQ(a.distance, b.distance);
  }
}

// closest_any_tie is closest but where several triangles are (nearly) equally near: then any
// of them, at the same distance up to rounding. Lattice queries about the subdivided cube have
// many such ties; elsewhere the hit is closest's to the bit.
TEST(ClosestPoint, AnyTieGivesTheClosestDistanceAndTheHitElsewhere) {
  const Soup s = make_soup();
  const TriangleIndex index(s.v, s.t, false, /*grid=*/true);
  DetRng rng(5);
  std::uint32_t previous = 0;
  Eigen::Vector3d q = Eigen::Vector3d::Zero();
  int ties = 0, same = 0;
  for (int k = 0; k < 6000; ++k) {
    if (k % 3 == 0) {
      for (int c = 0; c < 3; ++c)
        q(c) = static_cast<double>(static_cast<int>(rng.below(29)) - 14) / 8.0;
    } else {
      q += Eigen::Vector3d(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)) *
           (k % 3 == 1 ? 0.01 : 0.3);
    }
    const TriangleIndex::Hit a = index.closest(q, previous), b = index.closest_any_tie(q, previous);
    ASSERT_NEAR(a.distance, b.distance, 1e-14 * (1 + a.distance)) << "query " << k;
    // b's triangle is at b's distance, and no triangle is nearer than it.
    const auto& t = s.t[b.triangle];
    const TrianglePoint tp = closest_on_triangle(
        q, s.v.row(t[0]).transpose(), s.v.row(t[1]).transpose(), s.v.row(t[2]).transpose());
    ASSERT_EQ((q - tp.point).norm(), b.distance) << "query " << k;
    if (a.triangle == b.triangle) {
      ++same;
      ASSERT_EQ(a.distance, b.distance) << "query " << k;
      ASSERT_EQ(a.point, b.point) << "query " << k;
    } else {
      ++ties;
    }
    previous = a.triangle;
    if (q.norm() > 3) q = Eigen::Vector3d::Zero();
  }
  EXPECT_GT(ties, 50);  // the lattice does produce ties the tree breaks otherwise
  EXPECT_GT(same, 4000);
  std::printf("closest_any_tie: %d of 6000 queries picked another of tied triangles\n", ties);
}

TEST(ClosestPoint, ConcurrentQueriesMatchSerial) {
  const Soup s = make_soup();
  const TriangleIndex index(s.v, s.t);
  std::vector<Eigen::Vector3d> queries;
  DetRng rng(3);
  for (int k = 0; k < 2000; ++k)
    queries.emplace_back(rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-3, 3));
  std::vector<double> serial(queries.size()), parallel(queries.size());
  for (std::size_t i = 0; i < queries.size(); ++i) serial[i] = index.closest(queries[i]).distance;
  std::vector<std::thread> workers;
  for (std::size_t w = 0; w < 4; ++w)
    workers.emplace_back([&, w] {
      for (std::size_t i = w; i < queries.size(); i += 4)
        parallel[i] = index.closest(queries[i]).distance;
    });
  for (auto& t : workers) t.join();
  EXPECT_EQ(serial, parallel);
}

TEST(ClosestPoint, BarycentricsReproduceThePoint) {
  const Soup s = make_soup();
  const TriangleIndex index(s.v, s.t);
  DetRng rng(2);
  for (int k = 0; k < 400; ++k) {
    const Eigen::Vector3d q(rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-3, 3));
    const auto h = index.closest(q);
    const auto& t = s.t[h.triangle];
    const Eigen::Vector3d rebuilt = h.barycentric[0] * s.v.row(t[0]).transpose() +
                                    h.barycentric[1] * s.v.row(t[1]).transpose() +
                                    h.barycentric[2] * s.v.row(t[2]).transpose();
    EXPECT_LT((rebuilt - h.point).norm(), 1e-12);
    EXPECT_NEAR(h.barycentric.sum(), 1.0, 1e-12);
    EXPECT_GE(h.barycentric.minCoeff(), -1e-15);
    EXPECT_NEAR((q - h.point).norm(), h.distance, 1e-12);
  }
}

TEST(ClosestPoint, DegenerateTrianglesAndBadInput) {
  Positions v(4, 3);
  v << 0, 0, 0, 1, 0, 0, 2, 0, 0, 0, 0, 0;  // collinear, and a repeated point
  const auto tp = closest_on_triangle(Eigen::Vector3d(1.5, 1, 0), v.row(0).transpose(),
                                      v.row(1).transpose(), v.row(2).transpose());
  EXPECT_LT((tp.point - Eigen::Vector3d(1.5, 0, 0)).norm(), 1e-15);
  const auto pt = closest_on_triangle(Eigen::Vector3d(0, 0, 3), v.row(0).transpose(),
                                      v.row(3).transpose(), v.row(0).transpose());
  EXPECT_LT(pt.point.norm(), 1e-15);
  EXPECT_NEAR(pt.barycentric.sum(), 1.0, 1e-15);
  EXPECT_THROW(TriangleIndex(v, {}), InputError);
  EXPECT_THROW(TriangleIndex(v, {{0, 1, 4}}), InputError);
}

TEST(Distortion, SelfIsZero) {
  const Cage cube = make_cube();
  const Distortion d = surface_distortion(cube, cube.positions);
  EXPECT_EQ(d.level, 3);
  EXPECT_EQ(d.samples, 386u);  // CC cube level 3
  EXPECT_LT(d.linf, 1e-15);
  EXPECT_LT(d.l1, 1e-15);
  EXPECT_LT(d.l2, 1e-15);
}

TEST(Distortion, HoleOnlyVerticesAreNotSampled) {
  Cage cube = make_cube();
  cube.tags.holes = {0};
  const Distortion d = surface_distortion(cube, cube.positions, 1);
  EXPECT_EQ(d.samples, 25u);  // 26 level-1 vertices, minus the hole's face point
  EXPECT_EQ(d.linf, 0.0);
  EXPECT_EQ(surface_distortion(make_cube(), make_cube().positions, 1).samples, 26u);
}

TEST(Distortion, TranslationAlongTheNormalOfAPlaneIsDelta) {
  // Every limit point of a flat grid moved by δ·side along the plane's normal is exactly δ·side
  // from the plane, so L1 = L2 = L∞ = δ.
  const Cage grid = make_flat_grid(6);
  const double side = bounding_box(grid.positions).largest_side();
  for (double delta : {1e-4, 3e-3, 0.02}) {
    Positions marked = grid.positions;
    marked.col(2).array() += delta * side;
    for (bool symmetric : {false, true}) {
      const Distortion d = surface_distortion(grid, marked, 3, symmetric);
      EXPECT_NEAR(d.l1, delta, 1e-9);
      EXPECT_NEAR(d.l2, delta, 1e-9);
      EXPECT_NEAR(d.linf, delta, 1e-9);
    }
  }
}

TEST(Distortion, TranslatedClosedCube) {
  // A closed surface shifted by δ·side along x: no point moves further than δ·side from the
  // surface, and the +x face centre (normal exactly +x, convex surface) is exactly that far, so
  // L∞ = δ; points whose normal is across x barely move off the surface, so 0 < L1 < L2 < δ.
  const Cage cube = make_cube();
  const double side = bounding_box(cube.positions).largest_side();
  for (double delta : {1e-4, 1e-3, 1e-2}) {
    Positions marked = cube.positions;
    marked.col(0).array() += delta * side;
    const Distortion d = surface_distortion(cube, marked, 3);
    EXPECT_NEAR(d.linf, delta, 1e-9);
    EXPECT_GT(d.l1, 0.3 * delta);
    EXPECT_LT(d.l1, d.l2);
    EXPECT_LT(d.l2, d.linf);
    const Distortion s = surface_distortion(cube, marked, 3, true);
    EXPECT_GE(s.l1, d.l1);
    EXPECT_NEAR(s.linf, delta, 1e-9);
  }
}

TEST(Distortion, MonotoneInDisplacementScale) {
  const Cage torus = make_torus(8, 6);
  const Positions dir = random_displacement(torus.positions.rows(), 17);
  const Refinement r = refine(torus, 3, true);
  Distortion prev{};
  for (double scale : {1e-4, 2e-4, 5e-4, 1e-3, 3e-3, 1e-2}) {
    const Distortion d = surface_distortion(r, torus.positions, torus.positions + scale * dir);
    EXPECT_GT(d.l1, prev.l1) << scale;
    EXPECT_GT(d.l2, prev.l2) << scale;
    EXPECT_GT(d.linf, prev.linf) << scale;
    EXPECT_LE(d.l1, d.l2);
    EXPECT_LE(d.l2, d.linf);
    prev = d;
  }
}

TEST(Distortion, MeshDistanceAgreesWithSurfaceDistortion) {
  // Hinted queries (surface_distortion) and kd-tree queries (mesh_distance) give the same
  // distances; only the normalising side differs (cage bbox vs refined-surface bbox).
  const Cage torus = make_torus(8, 6);
  const Positions marked = torus.positions + 0.01 * random_displacement(torus.positions.rows(), 5);
  const Refinement r = refine(torus, 2, true);
  const Distortion ds = surface_distortion(r, torus.positions, marked);
  const Positions pb = apply(r, torus.positions), pa = apply(r, marked);
  const Distortion dm = mesh_distance(r.topology, pa, r.topology, pb);
  const double ratio =
      bounding_box(pb).largest_side() / bounding_box(torus.positions).largest_side();
  EXPECT_EQ(dm.samples, ds.samples);
  EXPECT_NEAR(dm.linf * ratio, ds.linf, 1e-12);
  EXPECT_NEAR(dm.l1 * ratio, ds.l1, 1e-12);
  EXPECT_NEAR(dm.l2 * ratio, ds.l2, 1e-12);
  EXPECT_EQ(mesh_distance(r.topology, pb, r.topology, pb).linf, 0.0);
}

TEST(Distortion, BadInputsThrow) {
  const Cage cube = make_cube();
  EXPECT_THROW(surface_distortion(cube, Positions::Zero(7, 3)), InputError);
  EXPECT_THROW(surface_distortion(cube, cube.positions, 9), UsageError);
  Positions nan = cube.positions;
  nan(0, 0) = std::nan("");
  EXPECT_THROW(surface_distortion(cube, nan), InputError);
  Cage flat = cube;
  flat.positions.setZero();
  EXPECT_THROW(surface_distortion(flat, flat.positions), InputError);
  EXPECT_THROW(mesh_distance(cube.topology, cube.positions, cube.topology, Positions::Zero(8, 3)),
               InputError);
}

TEST(Distortion, TwoHundredVertexCageIsFast) {
  const Cage torus = make_torus(10, 20);  // 200 vertices, 200 quads -> 12800 samples at level 3
  const Positions marked = torus.positions + 0.002 * random_displacement(torus.positions.rows(), 9);
  surface_distortion(torus, marked);  // warm up TBB's thread pool
  const auto t0 = std::chrono::steady_clock::now();
  const Distortion d = surface_distortion(torus, marked);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::printf("[ timing ] surface_distortion, 200-vertex cage, level 3, %zu samples: %.1f ms\n",
              d.samples, ms);
  EXPECT_EQ(d.samples, 12800u);
  EXPECT_GT(d.l1, 0);
#ifdef NDEBUG
  EXPECT_LT(ms, 1000.0);  // loose bound for loaded machines; ~20-40 ms on 2 cores (see bench)
#endif
}
