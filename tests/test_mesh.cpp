#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "core/error.h"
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
