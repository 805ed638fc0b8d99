#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "core/error.h"
#include "mesh/manifold_split.h"
#include "mesh/mesh.h"

using namespace cagemark;

namespace {

Cage cube() {
  Cage c;
  c.topology.num_vertices = 8;
  c.topology.face_sizes = {4, 4, 4, 4, 4, 4};
  c.topology.face_vertices = {0, 3, 2, 1, 4, 5, 6, 7, 0, 1, 5, 4,
                              1, 2, 6, 5, 2, 3, 7, 6, 3, 0, 4, 7};
  c.positions.resize(8, 3);
  c.positions << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 0, 0, 1, 1, 0, 1, 1, 1, 1, 0, 1, 1;
  return c;
}

std::string message_of(const Cage& c) {
  try {
    validate_cage(c);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Mesh, CubeIsValid) {
  Cage c = cube();
  EXPECT_EQ(message_of(c), "");
  EXPECT_EQ(unique_edges(c.topology).size(), 12u);
  EXPECT_EQ(connected_components(c.topology), 1u);
  EXPECT_EQ(fan_triangulate(c.topology).size(), 12u);
  EXPECT_EQ(describe(c.topology),
            "8 vertices, 6 faces (0 tri, 6 quad, 0 n-gon), 12 edges, 0 boundary edges");
}

TEST(Mesh, RefusesBadCages) {
  {
    Cage c = cube();
    c.topology.face_vertices[3] = 8;
    EXPECT_NE(message_of(c).find("references vertex 8 but the cage has only 8"), std::string::npos);
  }
  {
    Cage c = cube();
    c.topology.face_vertices[1] = 0;
    EXPECT_NE(message_of(c).find("degenerate"), std::string::npos);
  }
  {
    Cage c = cube();
    c.positions(2, 1) = std::numeric_limits<double>::quiet_NaN();
    EXPECT_NE(message_of(c).find("vertex 2 has a non-finite coordinate (NaN)"), std::string::npos);
  }
  {
    Cage c = cube();
    c.positions(5, 0) = std::numeric_limits<double>::infinity();
    EXPECT_NE(message_of(c).find("(Inf)"), std::string::npos);
  }
  {
    Cage c = cube();  // flip one face: inconsistent orientation
    std::swap(c.topology.face_vertices[1], c.topology.face_vertices[3]);
    EXPECT_NE(message_of(c).find("same direction"), std::string::npos);
  }
  {
    Cage c = cube();  // a third face on edge (0,1): non-manifold
    c.topology.face_sizes.push_back(3);
    c.positions.conservativeResize(9, 3);
    c.positions.row(8) << 0.5, -1, 0;
    c.topology.num_vertices = 9;
    for (std::uint32_t v : {0u, 8u, 1u}) c.topology.face_vertices.push_back(v);
    EXPECT_NE(message_of(c).find("non-manifold"), std::string::npos);
  }
  {
    Cage c = cube();
    c.tags.creases.push_back({0, 6, 2.0});  // a diagonal, not an edge
    EXPECT_NE(message_of(c).find("is not an edge"), std::string::npos);
  }
  {
    Cage c = cube();
    c.tags.holes.push_back(6);
    EXPECT_NE(message_of(c).find("hole tag references face 6"), std::string::npos);
  }
}

TEST(Mesh, BowTieVertexRefused) {
  // Two triangles sharing only vertex 0.
  Cage c;
  c.topology.num_vertices = 5;
  c.topology.face_sizes = {3, 3};
  c.topology.face_vertices = {0, 1, 2, 0, 3, 4};
  c.positions.resize(5, 3);
  c.positions << 0, 0, 0, 1, 0, 0, 0, 1, 0, -1, 0, 0, 0, -1, 0;
  EXPECT_NE(message_of(c).find("bow-tie"), std::string::npos);
}

TEST(Mesh, NormalisationIsTheUnitBox) {
  Cage c = cube();
  c.positions *= 4.0;
  c.positions.col(0).array() += 10.0;
  Normalisation n = normalisation_of(c.positions);
  EXPECT_DOUBLE_EQ(n.scale, 0.25);
  EXPECT_DOUBLE_EQ(n.center.x(), 12.0);
  Positions p = normalise(c.positions, n);
  BoundingBox b = bounding_box(p);
  EXPECT_NEAR(b.largest_side(), 1.0, 1e-15);
  EXPECT_NEAR(b.center().norm(), 0.0, 1e-15);
  EXPECT_LT((denormalise(p, n) - c.positions).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(Mesh, HashesSeeEveryChange) {
  Cage a = cube(), b = cube();
  EXPECT_EQ(cage_hash(a), cage_hash(b));
  b.positions(0, 0) = 1e-300;
  EXPECT_NE(cage_hash(a), cage_hash(b));
  b = cube();
  b.tags.creases.push_back({0, 1, 2.0});
  EXPECT_NE(cage_hash(a), cage_hash(b));
  EXPECT_EQ(topology_hash(a.topology), topology_hash(b.topology));
}

// ---- manifold split -----------------------------------------------------------------------------

namespace {

/// The cube with a third face (0, 8, 1) on edge {0, 1}: a fin.
Cage cube_with_fin() {
  Cage c = cube();
  c.topology.num_vertices = 9;
  c.topology.face_sizes.push_back(3);
  for (std::uint32_t v : {0u, 8u, 1u}) c.topology.face_vertices.push_back(v);
  c.positions.conservativeResize(9, 3);
  c.positions.row(8) << 0.5, -1, 0;
  return c;
}

std::vector<std::uint32_t> face(const Topology& t, std::size_t f) {
  const auto off = t.face_offsets();
  return {t.face_vertices.begin() + static_cast<std::ptrdiff_t>(off[f]),
          t.face_vertices.begin() + static_cast<std::ptrdiff_t>(off[f + 1])};
}

}  // namespace

TEST(ManifoldSplit, AManifoldCageIsReturnedUnchanged) {
  const Cage c = cube();
  EXPECT_EQ(manifold_problem(c.topology), "");
  const ManifoldSplit s = manifold_split(c.topology);
  EXPECT_TRUE(s.identity());
  EXPECT_EQ(s.topology, c.topology);
  EXPECT_EQ(s.origin, (std::vector<std::uint32_t>{0, 1, 2, 3, 4, 5, 6, 7}));
  EXPECT_EQ(s.non_manifold_edges + s.split_vertices + s.added_vertices(), 0u);
  const MarkingCage m = marking_cage(c);
  EXPECT_EQ(m.split, nullptr);
  EXPECT_EQ(m.cage.topology, c.topology);
  EXPECT_EQ(m.cage.positions, c.positions);
}

TEST(ManifoldSplit, AnEdgeOnThreeFacesIsCut) {
  Cage c = cube_with_fin();
  EXPECT_NE(manifold_problem(c.topology).find("edge (1, 0) is shared by more than two faces"),
            std::string::npos)
      << manifold_problem(c.topology);
  const ManifoldSplit s = manifold_split(c.topology);
  // The cube keeps vertices 0 and 1 (their fans have the lowest corners); the fin gets copies.
  EXPECT_EQ(s.non_manifold_edges, 1u);
  EXPECT_EQ(s.split_vertices, 2u);
  EXPECT_EQ(s.bow_tie_vertices, 0u);
  EXPECT_EQ(s.added_vertices(), 2u);
  EXPECT_EQ(s.origin, (std::vector<std::uint32_t>{0, 1, 2, 3, 4, 5, 6, 7, 8, 0, 1}));
  for (std::size_t f = 0; f < 6; ++f) EXPECT_EQ(face(s.topology, f), face(c.topology, f));
  EXPECT_EQ(face(s.topology, 6), (std::vector<std::uint32_t>{9, 8, 10}));
  EXPECT_EQ(connected_components(s.topology), 2u);
  EXPECT_NO_THROW(validate_mesh(s.topology, split_rows(c.positions, s)));
  // Tags: a crease on the cut edge lies on both sheets; a corner tag on every copy.
  c.tags.creases = {{1, 0, 2.5}, {4, 5, 1.0}};
  c.tags.corners = {{0, 3.0}};
  c.tags.holes = {6};
  const Cage sc = split_cage(c, s);
  EXPECT_NO_THROW(validate_cage(sc));
  ASSERT_EQ(sc.tags.creases.size(), 3u);
  EXPECT_EQ(sc.tags.creases[0].v0, 0u);
  EXPECT_EQ(sc.tags.creases[0].v1, 1u);
  EXPECT_EQ(sc.tags.creases[1].v0, 9u);
  EXPECT_EQ(sc.tags.creases[1].v1, 10u);
  EXPECT_EQ(sc.tags.creases[1].sharpness, 2.5);
  EXPECT_EQ(sc.tags.creases[2].v0, 4u);
  EXPECT_EQ(sc.tags.creases[2].v1, 5u);
  ASSERT_EQ(sc.tags.corners.size(), 2u);
  EXPECT_EQ(sc.tags.corners[1].v, 9u);
  EXPECT_EQ(sc.tags.corners[1].sharpness, 3.0);
  EXPECT_EQ(sc.tags.holes, (std::vector<std::uint32_t>{6}));
}

TEST(ManifoldSplit, ABowTieVertexGetsOneCopyPerFan) {
  Topology t;  // two triangles sharing only vertex 0
  t.num_vertices = 5;
  t.face_sizes = {3, 3};
  t.face_vertices = {0, 1, 2, 0, 3, 4};
  EXPECT_NE(manifold_problem(t).find("bow-tie"), std::string::npos);
  const ManifoldSplit s = manifold_split(t);
  EXPECT_EQ(s.non_manifold_edges, 0u);
  EXPECT_EQ(s.split_vertices, 1u);
  EXPECT_EQ(s.bow_tie_vertices, 1u);
  EXPECT_EQ(s.topology.face_vertices, (std::vector<std::uint32_t>{0, 1, 2, 5, 3, 4}));
  EXPECT_EQ(s.origin, (std::vector<std::uint32_t>{0, 1, 2, 3, 4, 0}));
  EXPECT_EQ(manifold_problem(s.topology), "");
}

TEST(ManifoldSplit, TwoFacesInTheSameDirectionAreCutApart) {
  Cage c = cube();  // face 0 flipped: each of its edges is traversed twice in one direction
  std::swap(c.topology.face_vertices[1], c.topology.face_vertices[3]);
  EXPECT_NE(manifold_problem(c.topology).find("same direction"), std::string::npos);
  const ManifoldSplit s = manifold_split(c.topology);
  EXPECT_EQ(s.non_manifold_edges, 4u);
  EXPECT_EQ(s.split_vertices, 4u);
  EXPECT_EQ(s.added_vertices(), 4u);
  // Face 0 holds the lowest corners: it keeps 0..3, the open box gets copies 8..11.
  EXPECT_EQ(face(s.topology, 0), (std::vector<std::uint32_t>{0, 1, 2, 3}));
  EXPECT_EQ(s.origin, (std::vector<std::uint32_t>{0, 1, 2, 3, 4, 5, 6, 7, 0, 1, 2, 3}));
  EXPECT_EQ(connected_components(s.topology), 2u);
  EXPECT_EQ(manifold_problem(s.topology), "");
  EXPECT_NO_THROW(validate_mesh(s.topology, split_rows(c.positions, s)));
}

TEST(ManifoldSplit, RowsExpandAndMergeByTheMeanOfTheCopies) {
  const Cage c = cube_with_fin();
  const ManifoldSplit s = manifold_split(c.topology);
  Positions p = split_rows(c.positions, s);
  ASSERT_EQ(p.rows(), 11);
  EXPECT_EQ(p.row(9), c.positions.row(0));
  EXPECT_EQ(p.row(10), c.positions.row(1));
  EXPECT_EQ(merge_rows(p, s), c.positions);
  p(0, 2) += 0.25;  // one copy of vertex 0 moved up, the other down
  p(9, 2) -= 0.75;
  const Positions m = merge_rows(p, s);
  EXPECT_DOUBLE_EQ(m(0, 2), c.positions(0, 2) - 0.25);
  EXPECT_EQ(m.row(5), c.positions.row(5));
  EXPECT_THROW(split_rows(p, s), InternalError);  // 11 rows where 9 are expected
}

TEST(ManifoldSplit, DegenerateFacesKeepTheirError) {
  Cage c = cube_with_fin();
  c.topology.face_vertices[25] = 0;  // the fin (0, 0, 1): a repeated vertex
  try {
    validate_polygon_cage(c);
    FAIL() << "a degenerate face was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("degenerate"), std::string::npos) << e.what();
  }
  // Non-manifold but otherwise sound: the polygon checks pass, the manifold ones do not.
  EXPECT_NO_THROW(validate_polygon_cage(cube_with_fin()));
  EXPECT_THROW(validate_cage(cube_with_fin()), InputError);
}
