// Tests of src/subdiv: S built from OpenSubdiv's stencils against OpenSubdiv's own primvar
// refinement, counts, creases, limit masks, holes, and real regression cages with tags.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "core/error.h"
#include "core/prf.h"
#include "mesh/mesh.h"
#include "subdiv/stencil_table.h"
#include "subdiv/subdivide.h"

using namespace cagemark;

namespace {

Cage make_cube() {
  Cage c;
  c.name = "cube";
  c.positions.resize(8, 3);
  for (int i = 0; i < 8; ++i)
    c.positions.row(i) << ((i & 1) ? 1 : -1), ((i & 2) ? 1 : -1), ((i & 4) ? 1 : -1);
  c.topology.num_vertices = 8;
  // Outward counter-clockwise quads (vertex bit 0 = x, bit 1 = y, bit 2 = z).
  c.topology.face_sizes.assign(6, 4);
  c.topology.face_vertices = {0, 2, 3, 1, 4, 5, 7, 6, 0, 1, 5, 4,
                              2, 6, 7, 3, 0, 4, 6, 2, 1, 3, 7, 5};
  return c;
}

Cage make_octahedron() {
  Cage c;
  c.name = "octahedron";
  c.tags.scheme = Scheme::Loop;
  c.positions.resize(6, 3);
  c.positions << 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1;
  c.topology.num_vertices = 6;
  c.topology.face_sizes.assign(8, 3);
  c.topology.face_vertices = {0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4,
                              2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5};
  return c;
}

// (n+1) x (n+1) vertices of a quad grid in the xy plane with random heights.
Cage make_grid(int n, std::uint64_t seed) {
  Cage c;
  DetRng rng(seed);
  c.topology.num_vertices = static_cast<std::size_t>((n + 1) * (n + 1));
  c.positions.resize((n + 1) * (n + 1), 3);
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) c.positions.row(j * (n + 1) + i) << i, j, rng.uniform(-0.5, 0.5);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const std::uint32_t a = static_cast<std::uint32_t>(j * (n + 1) + i);
      c.topology.face_sizes.push_back(4);
      c.topology.face_vertices.insert(c.topology.face_vertices.end(),
                                      {a, a + 1, a + 1 + static_cast<std::uint32_t>(n + 1),
                                       a + static_cast<std::uint32_t>(n + 1)});
    }
  return c;
}

Positions jitter(const Positions& p, double amount, std::uint64_t seed) {
  DetRng rng(seed);
  Positions q = p;
  for (Eigen::Index i = 0; i < q.rows(); ++i)
    for (int k = 0; k < 3; ++k) q(i, k) += rng.uniform(-amount, amount);
  return q;
}

double max_row_sum_error(const SparseRows& S) {
  double worst = 0;
  for (Eigen::Index r = 0; r < S.outerSize(); ++r) {
    double s = 0;
    for (SparseRows::InnerIterator it(S, r); it; ++it) s += it.value();
    worst = std::max(worst, std::abs(s - 1.0));
  }
  return worst;
}

// Tiny OpenSubdiv-shape OBJ reader for this test only: v, f (1-based, v/vt/vn corners) and
// `t crease|corner|hole|interpolateboundary` tags (0-based indices). Scheme from the file name.
Cage read_shape_obj(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError("cannot open " + path);
  Cage c;
  c.name = std::filesystem::path(path).stem().string();
  c.tags.scheme = c.name.rfind("loop_", 0) == 0       ? Scheme::Loop
                  : c.name.rfind("bilinear_", 0) == 0 ? Scheme::Bilinear
                                                      : Scheme::CatmullClark;
  std::vector<Eigen::Vector3d> pts;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    std::string tag;
    s >> tag;
    if (tag == "v") {
      Eigen::Vector3d p;
      s >> p.x() >> p.y() >> p.z();
      pts.push_back(p);
    } else if (tag == "f") {
      std::string corner;
      std::uint32_t n = 0;
      while (s >> corner) {
        c.topology.face_vertices.push_back(static_cast<std::uint32_t>(std::stoul(corner) - 1));
        ++n;
      }
      c.topology.face_sizes.push_back(n);
    } else if (tag == "t") {
      std::string name, counts;
      s >> name >> counts;
      if (name == "crease") {
        Crease cr;
        s >> cr.v0 >> cr.v1 >> cr.sharpness;
        c.tags.creases.push_back(cr);
      } else if (name == "corner") {
        Corner co;
        s >> co.v >> co.sharpness;
        c.tags.corners.push_back(co);
      } else if (name == "hole") {
        std::uint32_t f;
        while (s >> f) c.tags.holes.push_back(f);
      } else if (name == "interpolateboundary") {
        int k = 0;
        s >> k;  // OBJ dialect: 0 none, 1 edge-and-corner, 2 edge-only
        c.tags.boundary = k == 0   ? BoundaryInterpolation::None
                          : k == 1 ? BoundaryInterpolation::EdgeAndCorner
                                   : BoundaryInterpolation::EdgeOnly;
      }
    }
  }
  c.topology.num_vertices = pts.size();
  c.positions.resize(static_cast<Eigen::Index>(pts.size()), 3);
  for (std::size_t i = 0; i < pts.size(); ++i)
    c.positions.row(static_cast<Eigen::Index>(i)) = pts[i];
  return c;
}

// Vertex/face counts of uniform refinement from Euler-style recurrences (no OpenSubdiv).
struct Counts {
  std::size_t v, e, f, corners;
};
Counts counts_of(const Topology& t) {
  std::size_t corners = 0;
  for (auto s : t.face_sizes) corners += s;
  return {t.num_vertices, unique_edges(t).size(), t.num_faces(), corners};
}
Counts refine_counts(Counts c, Scheme scheme, int levels) {
  for (int l = 0; l < levels; ++l) {
    if (scheme == Scheme::Loop)
      c = {c.v + c.e, 2 * c.e + 3 * c.f, 4 * c.f, 12 * c.f};
    else  // Catmull-Clark and Bilinear split faces the same way
      c = {c.v + c.e + c.f, 2 * c.e + c.corners, c.corners, 4 * c.corners};
  }
  return c;
}

}  // namespace

TEST(Subdiv, CubeCatmullClarkCounts) {
  const Cage cube = make_cube();
  const Refinement r1 = refine(cube, 1);
  EXPECT_EQ(r1.S.rows(), 26);
  EXPECT_EQ(r1.S.cols(), 8);
  EXPECT_EQ(r1.topology.num_vertices, 26u);
  EXPECT_EQ(r1.topology.num_faces(), 24u);
  for (auto s : r1.topology.face_sizes) EXPECT_EQ(s, 4u);
  const Refinement r2 = refine(cube, 2);
  EXPECT_EQ(r2.S.rows(), 98);
  EXPECT_EQ(r2.topology.num_faces(), 96u);
  EXPECT_NO_THROW(validate_mesh(r2.topology, apply(r2, cube.positions)));
}

TEST(Subdiv, OctahedronLoopCounts) {
  const Cage oct = make_octahedron();
  const Refinement r = refine(oct, 2);
  EXPECT_EQ(r.S.rows(), 66);
  EXPECT_EQ(r.topology.num_faces(), 128u);
  for (auto s : r.topology.face_sizes) EXPECT_EQ(s, 3u);
}

TEST(Subdiv, RowsSumToOne) {
  Cage cube = make_cube();
  cube.tags.creases = {{0, 1, 2.0}, {1, 3, 10.0}};
  cube.tags.corners = {{7, 3.0}};
  Cage oct = make_octahedron();
  oct.tags.creases = {{0, 2, 3.0}, {2, 1, 3.0}, {1, 3, 3.0}, {3, 0, 3.0}};
  for (const Cage* c : {&cube, &oct})
    for (int level = 0; level <= 4; ++level)
      for (bool limit : {false, true}) {
        const Refinement r = refine(*c, level, limit);
        EXPECT_LT(max_row_sum_error(r.S), 1e-12)
            << c->name << " level " << level << " limit " << limit;
      }
}

TEST(Subdiv, MatchesPrimvarRefiner) {
  Cage cube = make_cube();
  cube.tags.creases = {{0, 1, 2.0}, {1, 3, 10.0}, {3, 2, 0.5}};
  cube.tags.corners = {{4, 10.0}};
  Cage oct = make_octahedron();
  oct.tags.creases = {{0, 2, 3.0}, {2, 1, 3.0}, {1, 3, 3.0}, {3, 0, 3.0}};
  Cage bil = make_cube();
  bil.tags.scheme = Scheme::Bilinear;
  Cage tri = make_octahedron();  // triangles under Catmull-Clark with the smooth-triangle rule
  tri.tags.scheme = Scheme::CatmullClark;
  tri.tags.smooth_triangles = true;
  for (Cage* c : {&cube, &oct, &bil, &tri}) {
    const Positions p = jitter(c->positions, 0.2, 7);
    for (int level = 1; level <= 3; ++level)
      for (bool limit : {false, true}) {
        const Refinement r = refine(*c, level, limit);
        const RefinedPositions two = refine_positions(*c, {p, c->positions}, level, limit);
        ASSERT_EQ(two.positions.size(), 2u);
        EXPECT_EQ(two.topology, r.topology);
        const Positions& direct = two.positions[0];
        ASSERT_EQ(direct.rows(), r.S.rows());
        EXPECT_LT((apply(r, c->positions) - two.positions[1]).cwiseAbs().maxCoeff(), 1e-12);
        EXPECT_LT((apply(r, p) - direct).cwiseAbs().maxCoeff(), 1e-12)
            << c->name << " level " << level << " limit " << limit;
        if (!limit) {  // and S itself equals Far::StencilTableFactory's stencils
          const SparseRows table = stencil_table_matrix(*c, level);
          ASSERT_EQ(table.rows(), r.S.rows());
          EXPECT_LT(SparseRows(table - r.S).coeffs().cwiseAbs().maxCoeff(), 1e-12) << c->name;
        }
      }
  }
  // The smooth-triangle rule changes the result (it is not ignored).
  Cage tri_plain = tri;
  tri_plain.tags.smooth_triangles = false;
  EXPECT_GT((apply(refine(tri, 2), tri.positions) - apply(refine(tri_plain, 2), tri.positions))
                .cwiseAbs()
                .maxCoeff(),
            1e-3);
}

TEST(Subdiv, LevelZeroIsIdentityAndBadInputsThrow) {
  Cage cube = make_cube();
  cube.tags.holes = {2};
  const Refinement r0 = refine(cube, 0);
  EXPECT_EQ(r0.S.rows(), 8);
  EXPECT_EQ((Eigen::MatrixXd(r0.S) - Eigen::MatrixXd::Identity(8, 8)).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(r0.topology.num_faces(), 5u);  // the hole's face is gone
  EXPECT_EQ(r0.topology.num_vertices, 8u);
  EXPECT_THROW(refine(cube, -1), UsageError);
  EXPECT_THROW(refine(cube, kMaxRefinementLevel + 1), UsageError);
  Cage tri = make_octahedron();
  tri.tags.scheme = Scheme::CatmullClark;
  EXPECT_THROW(refine(tri, 0, true), UsageError);  // CC limit at level 0 needs quads
  Cage loop_quads = make_cube();
  loop_quads.tags.scheme = Scheme::Loop;
  EXPECT_THROW(refine(loop_quads, 1), InputError);
  Cage bad_crease = make_cube();
  bad_crease.tags.creases = {{0, 7, 1.0}};  // a diagonal, not an edge
  EXPECT_THROW(refine(bad_crease, 1), InputError);
  Cage bad_index = make_cube();
  bad_index.topology.face_vertices[3] = 8;
  EXPECT_THROW(refine(bad_index, 1), InputError);
  Cage repeated = make_cube();
  repeated.topology.face_vertices[3] = repeated.topology.face_vertices[1];
  EXPECT_THROW(refine(repeated, 1), InputError);
  Cage bad_sharpness = make_cube();
  bad_sharpness.tags.corners = {{0, -1.0}};
  EXPECT_THROW(refine(bad_sharpness, 1), InputError);
  EXPECT_THROW(apply(refine(make_cube(), 1), Positions::Zero(7, 3)), InputError);
  EXPECT_THROW(refine_positions(make_cube(), {Positions::Zero(7, 3)}, 1), InputError);
  EXPECT_THROW(refine_positions(make_cube(), {}, 7), UsageError);
}

TEST(Subdiv, InfinitelySharpCreaseStaysOnTheEdge) {
  // Edge (0,1) infinitely sharp with corner endpoints: every refined vertex of that edge
  // depends on vertices 0 and 1 only and lies on the straight segment between them.
  Cage cube = make_cube();
  cube.tags.creases = {{0, 1, 10.0}};
  cube.tags.corners = {{0, 10.0}, {1, 10.0}};
  const Positions p = jitter(cube.positions, 0.1, 3);
  const Eigen::Vector3d a = p.row(0).transpose(), b = p.row(1).transpose();
  for (int level = 1; level <= 4; ++level) {
    const Refinement r = refine(cube, level);
    const Positions q = apply(r, p);
    int on_edge = 0;
    for (Eigen::Index row = 0; row < r.S.rows(); ++row) {
      bool only_ends = true;
      for (SparseRows::InnerIterator it(r.S, row); it; ++it)
        only_ends = only_ends && (it.col() == 0 || it.col() == 1);
      if (!only_ends) continue;
      ++on_edge;
      const Eigen::Vector3d x = q.row(row).transpose();
      const double t = (x - a).dot(b - a) / (b - a).squaredNorm();
      EXPECT_GE(t, -1e-12);
      EXPECT_LE(t, 1 + 1e-12);
      EXPECT_LT((a + t * (b - a) - x).norm(), 1e-12);
    }
    EXPECT_EQ(on_edge, (1 << level) + 1) << "level " << level;
  }
  // Without tags no refined vertex stays on the edge: the tags are honoured, not ignored.
  const Refinement smooth = refine(make_cube(), 2);
  const Positions qs = apply(smooth, p);
  const Eigen::Vector3d mid = 0.5 * (a + b);
  double nearest = 1e9;
  for (Eigen::Index row = 0; row < qs.rows(); ++row)
    nearest = std::min(nearest, (qs.row(row).transpose() - mid).norm());
  EXPECT_GT(nearest, 0.05);
}

TEST(Subdiv, CreaseSharpnessIsMonotone) {
  // With corner endpoints, the refined point nearest the middle of edge (0,1) moves toward it as
  // the edge's sharpness grows (sharpness s acts for s levels, so 2 and 10 differ at level 3).
  Cage base = make_cube();
  base.tags.corners = {{0, 10.0}, {1, 10.0}};
  const Eigen::Vector3d mid = 0.5 * (base.positions.row(0) + base.positions.row(1)).transpose();
  double previous = 1e9;
  for (double s : {0.0, 0.5, 1.0, 2.0, 10.0}) {
    Cage c = base;
    c.tags.creases = {{0, 1, s}};
    const Positions q = apply(refine(c, 3), c.positions);
    double nearest = 1e9;
    for (Eigen::Index row = 0; row < q.rows(); ++row)
      nearest = std::min(nearest, (q.row(row).transpose() - mid).norm());
    EXPECT_LT(nearest, previous - 1e-6) << "sharpness " << s;
    previous = nearest;
  }
  EXPECT_LT(previous, 1e-12);  // infinitely sharp: the edge midpoint is a refined vertex
}

TEST(Subdiv, BoundaryInterpolationRules) {
  // Flat grid, corner vertex 0 at the origin with boundary neighbours (1,0,0) and (0,1,0).
  // Its level-1 child is row 0. Edge-and-corner pins it; edge-only smooths it along the boundary
  // with the crease rule 3/4 v + 1/8 (e0 + e1) = (1/8, 1/8, 0).
  Cage grid = make_grid(3, 1);
  grid.positions.col(2).setZero();
  grid.tags.boundary = BoundaryInterpolation::EdgeAndCorner;
  const Positions pinned = apply(refine(grid, 1), grid.positions);
  EXPECT_LT(pinned.row(0).norm(), 1e-15);
  grid.tags.boundary = BoundaryInterpolation::EdgeOnly;
  const Positions smoothed = apply(refine(grid, 1), grid.positions);
  EXPECT_LT((smoothed.row(0) - Eigen::RowVector3d(0.125, 0.125, 0)).norm(), 1e-15);
  grid.tags.boundary = BoundaryInterpolation::None;
  // None: OpenSubdiv treats faces on boundary vertices as holes (they only support the
  // interior), so of the 3x3 grid only the middle face's 4 children remain.
  EXPECT_EQ(refine(grid, 1).topology.num_faces(), 4u);
  EXPECT_EQ(refine(make_grid(3, 1), 1).topology.num_faces(), 36u);
  // A sharp corner tag pins cube vertex 7 likewise.
  Cage cube = make_cube();
  cube.tags.corners = {{7, 10.0}};
  const Refinement r = refine(cube, 2);
  EXPECT_LT((apply(r, cube.positions).row(7) - cube.positions.row(7)).norm(), 1e-15);
  EXPECT_GT((apply(refine(make_cube(), 2), cube.positions).row(7) - cube.positions.row(7)).norm(),
            0.1);
}

TEST(Subdiv, AllEdgesSharpKeepTheCube) {
  Cage cube = make_cube();
  for (auto [v0, v1] : unique_edges(cube.topology)) cube.tags.creases.push_back({v0, v1, 10.0});
  const Positions q = apply(refine(cube, 3), cube.positions);
  for (Eigen::Index row = 0; row < q.rows(); ++row)
    EXPECT_NEAR(q.row(row).cwiseAbs().maxCoeff(), 1.0, 1e-12);
}

TEST(Subdiv, CubeLimitPointsInsideRefinedHull) {
  const Cage cube = make_cube();
  const Positions refined = apply(refine(cube, 2), cube.positions);
  const Positions lim = apply(refine(cube, 2, true), cube.positions);
  // Support-function test over many directions: max_d(limit) <= max_d(refined hull).
  DetRng rng(11);
  for (int k = 0; k < 500; ++k) {
    Eigen::Vector3d d(rng.normal(), rng.normal(), rng.normal());
    d.normalize();
    const double hull = (refined * d).maxCoeff();
    const double limit = (lim * d).maxCoeff();
    EXPECT_LE(limit, hull + 1e-12);
  }
  // Limit points are strictly inside where the refined mesh has corners (cage corner vertex 0).
  EXPECT_LT(lim.row(0).norm(), refined.row(0).norm() - 1e-3);
  // Vertex i of every level descends from cage vertex i, so its limit position is the same.
  const Positions lim1 = apply(refine(cube, 1, true), cube.positions);
  const Positions lim3 = apply(refine(cube, 3, true), cube.positions);
  EXPECT_LT((lim1.topRows(26) - lim3.topRows(26)).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((lim1.topRows(26) - lim.topRows(26)).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(Subdiv, RegularLimitStencil) {
  const int n = 6;
  const Cage grid = make_grid(n, 5);
  // Level 0: the interior vertex (3,3) has the regular mask 1/36 (16 centre, 4 edge, 1 diagonal).
  const Refinement r0 = refine(grid, 0, true);
  const int c = 3 * (n + 1) + 3;
  std::map<int, double> row;
  for (SparseRows::InnerIterator it(r0.S, c); it; ++it)
    row[static_cast<int>(it.col())] = it.value();
  ASSERT_EQ(row.size(), 9u);
  const int w = n + 1;
  EXPECT_NEAR(row[c], 16.0 / 36, 1e-12);
  for (int e : {c - 1, c + 1, c - w, c + w}) EXPECT_NEAR(row[e], 4.0 / 36, 1e-12);
  for (int d : {c - w - 1, c - w + 1, c + w - 1, c + w + 1}) EXPECT_NEAR(row[d], 1.0 / 36, 1e-12);

  // Level 1: limit rows equal the 1/36 stencil applied to the level-1 points of every regular
  // interior vertex (found from the refined quads).
  const Refinement r1 = refine(grid, 1);
  const Positions p1 = apply(r1, grid.positions);
  const Positions l1 = apply(refine(grid, 1, true), grid.positions);
  std::vector<std::set<std::uint32_t>> edge_nb(r1.topology.num_vertices),
      diag_nb(r1.topology.num_vertices);
  std::vector<int> valence_faces(r1.topology.num_vertices, 0);
  for (std::size_t f = 0; f < r1.topology.num_faces(); ++f) {
    const std::uint32_t* q = &r1.topology.face_vertices[4 * f];
    for (int k = 0; k < 4; ++k) {
      valence_faces[q[k]]++;
      edge_nb[q[k]].insert(q[(k + 1) % 4]);
      edge_nb[q[k]].insert(q[(k + 3) % 4]);
      diag_nb[q[k]].insert(q[(k + 2) % 4]);
    }
  }
  int checked = 0;
  for (std::size_t v = 0; v < r1.topology.num_vertices; ++v) {
    if (valence_faces[v] != 4 || edge_nb[v].size() != 4) continue;
    // Interior vertices only (4 faces, 4 edge neighbours); the mask uses just their own ring.
    Eigen::RowVector3d expect = 16.0 * p1.row(static_cast<Eigen::Index>(v));
    for (auto e : edge_nb[v]) expect += 4.0 * p1.row(e);
    for (auto d : diag_nb[v]) expect += p1.row(d);
    expect /= 36.0;
    EXPECT_LT((expect - l1.row(static_cast<Eigen::Index>(v))).cwiseAbs().maxCoeff(), 1e-12);
    ++checked;
  }
  EXPECT_EQ(checked, (2 * n - 1) * (2 * n - 1));  // every interior vertex of the 12x12 grid
}

TEST(Subdiv, HolesRemoveFaces) {
  Cage cube = make_cube();
  cube.tags.holes = {0};
  const Refinement r1 = refine(cube, 1);
  EXPECT_EQ(r1.S.rows(), 26);  // vertices stay
  EXPECT_EQ(r1.topology.num_faces(), 20u);
  const Refinement r2 = refine(cube, 2);
  EXPECT_EQ(r2.topology.num_faces(), 80u);
  // The hole's face point (centre of the z = -1 face) is no longer used by any face.
  const Positions q = apply(r1, cube.positions);
  std::set<std::uint32_t> used(r1.topology.face_vertices.begin(), r1.topology.face_vertices.end());
  int found = 0;
  for (Eigen::Index v = 0; v < q.rows(); ++v) {
    if ((q.row(v) - Eigen::RowVector3d(0, 0, -1)).norm() < 1e-12) {
      ++found;
      EXPECT_EQ(used.count(static_cast<std::uint32_t>(v)), 0u);
    }
  }
  EXPECT_EQ(found, 1);
  EXPECT_EQ(used.size(), 25u);
}

TEST(Subdiv, Triangulated) {
  Topology t;
  t.num_vertices = 9;
  t.face_sizes = {4, 3, 5};
  t.face_vertices = {0, 1, 2, 3, 3, 2, 4, 4, 5, 6, 7, 8};
  const Topology tri = triangulated(t);
  EXPECT_EQ(tri.num_vertices, 9u);
  EXPECT_EQ(tri.face_sizes, std::vector<std::uint32_t>(6, 3));
  EXPECT_EQ(tri.face_vertices,
            (std::vector<std::uint32_t>{0, 1, 2, 0, 2, 3, 3, 2, 4, 4, 5, 6, 4, 6, 7, 4, 7, 8}));
}

TEST(Subdiv, RealCagesWithCreases) {
  const std::filesystem::path dir = std::filesystem::path(CAGEMARK_TEST_DATA) / "opensubdiv";
  ASSERT_TRUE(std::filesystem::exists(dir)) << "test data missing: " << dir;
  struct Case {
    const char* file;
    std::size_t creases, corners;
  };
  for (const Case& k :
       {Case{"catmark_helmet.obj", 38, 0}, Case{"loop_icos_semisharp.obj", 15, 2}}) {
    const Cage cage = read_shape_obj((dir / k.file).string());
    ASSERT_NO_THROW(validate_cage(cage)) << k.file;
    EXPECT_EQ(cage.tags.creases.size(), k.creases);
    EXPECT_EQ(cage.tags.corners.size(), k.corners);
    const auto t0 = std::chrono::steady_clock::now();
    const Refinement r = refine(cage, 3);
    const Refinement rl = refine(cage, 3, true);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    const Counts want = refine_counts(counts_of(cage.topology), cage.tags.scheme, 3);
    EXPECT_EQ(static_cast<std::size_t>(r.S.rows()), want.v) << k.file;
    EXPECT_EQ(r.topology.num_faces(), want.f) << k.file;
    EXPECT_LT(max_row_sum_error(r.S), 1e-12);
    EXPECT_LT(max_row_sum_error(rl.S), 1e-12);
    EXPECT_LT(SparseRows(stencil_table_matrix(cage, 3) - r.S).coeffs().cwiseAbs().maxCoeff(),
              1e-12);
    const double side = bounding_box(cage.positions).largest_side();
    EXPECT_LT((apply(r, cage.positions) - refine_positions(cage, {cage.positions}, 3).positions[0])
                  .cwiseAbs()
                  .maxCoeff(),
              1e-12 * side);
    EXPECT_LT(
        (apply(rl, cage.positions) - refine_positions(cage, {cage.positions}, 3, true).positions[0])
            .cwiseAbs()
            .maxCoeff(),
        1e-12 * side);
    // The crease tags change the surface: without them it differs by more than rounding.
    Cage plain = cage;
    plain.tags.creases.clear();
    plain.tags.corners.clear();
    EXPECT_GT(
        (apply(refine(plain, 3), cage.positions) - apply(r, cage.positions)).cwiseAbs().maxCoeff(),
        1e-3 * side);
    EXPECT_LT(ms, 2000.0) << k.file;
  }
}
