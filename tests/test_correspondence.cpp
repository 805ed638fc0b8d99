// Tests of src/registration/correspondence.h: vertex matching of relabelled, moved and noised
// copies, and the symmetries of cages made of equal components.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <vector>

#include "core/error.h"
#include "core/prf.h"
#include "mesh/mesh.h"
#include "registration/correspondence.h"
#include "registration/icp.h"
#include "registration/transform.h"
#include "registration_fixtures.h"

using namespace cagemark;
using namespace cagemark::registration_test;

namespace {

void expect_match_recovers(const Mesh& m, std::uint64_t seed, bool mark) {
  DetRng rng(seed);
  for (int trial = 0; trial < 3; ++trial) {
    const Positions moved =
        with_symmetric_noise(mark ? with_mark(m.positions) : m.positions, 0.005, rng);
    Relabelled r = relabel(Mesh{m.topology, moved}, rng);
    const auto map = match_vertices(m.topology, m.positions, r.mesh.topology, r.mesh.positions);
    ASSERT_EQ(map.size(), m.topology.num_vertices) << "trial " << trial;
    EXPECT_EQ(map, r.new_of_old) << "trial " << trial;
  }
}

}  // namespace

TEST(MatchVertices, RecoversARelabellingOfAGeneratedCage) {
  const Mesh m = generated_cage();
  ASSERT_NO_THROW(validate_mesh(m.topology, m.positions));
  expect_match_recovers(m, 50, false);
  expect_match_recovers(m, 51, true);
}

TEST(MatchVertices, RecoversRelabellingsOfRealCages) {
  ASSERT_TRUE(shared_data_present()) << "test data missing in " << CAGEMARK_TEST_DATA;
  std::uint64_t seed = 60;
  for (const char* name : {"catmark_bishop.obj", "catmark_rook.obj", "loop_icos_semisharp.obj"}) {
    SCOPED_TRACE(name);
    const Mesh m = shared_cage(name);
    // The noise (±0.5 % of the size) is far above the closest vertex spacing of these cages
    // (bishop: 0.07 % of its size), so nearest neighbours alone would mismatch.
    expect_match_recovers(m, seed++, false);
    expect_match_recovers(m, seed++, true);
  }
}

TEST(MatchVertices, AfterIcpOnAMovedSuspect) {
  const Mesh m = generated_cage();
  DetRng rng(70);
  const Similarity truth = random_pose(rng, size_of(m.positions));
  Relabelled r =
      relabel(Mesh{m.topology, with_symmetric_noise(with_mark(m.positions), 0.01, rng)}, rng);
  const Positions suspect = truth.apply(r.mesh.positions);
  const IcpResult icp = align_icp(suspect, m.positions);
  const auto map =
      match_vertices(m.topology, m.positions, r.mesh.topology, icp.transform.apply(suspect));
  EXPECT_EQ(map, r.new_of_old);
}

TEST(MatchVertices, EmptyForADifferentCage) {
  ASSERT_TRUE(shared_data_present()) << "test data missing in " << CAGEMARK_TEST_DATA;
  const Mesh bishop = shared_cage("catmark_bishop.obj"), rook = shared_cage("catmark_rook.obj");
  EXPECT_TRUE(
      match_vertices(bishop.topology, bishop.positions, rook.topology, rook.positions).empty());
  // Same counts everywhere, one edge flipped: connectivity differs, so no bijection exists.
  const Mesh icos = shared_cage("loop_icos_semisharp.obj");
  Topology flipped = icos.topology;
  // Faces 0 and 1 are (1, 9, 0) and (0, 10, 1) (0-based; the file says "f 2 10 1", "f 1 11 2"):
  // they share edge (0, 1). Flip it to the other diagonal (9, 10) of their quad, orientation kept.
  const std::vector<std::uint32_t> before{1, 9, 0, 0, 10, 1}, after{9, 0, 10, 10, 1, 9};
  ASSERT_TRUE(std::equal(before.begin(), before.end(), flipped.face_vertices.begin()));
  std::copy(after.begin(), after.end(), flipped.face_vertices.begin());
  ASSERT_NO_THROW(validate_mesh(flipped, icos.positions));
  EXPECT_EQ(unique_edges(flipped).size(), unique_edges(icos.topology).size());
  EXPECT_TRUE(match_vertices(icos.topology, icos.positions, flipped, icos.positions).empty());
  // And the unmodified topology matches itself exactly.
  const auto self = match_vertices(icos.topology, icos.positions, icos.topology, icos.positions);
  ASSERT_EQ(self.size(), 48u);
  for (std::uint32_t v = 0; v < 48; ++v) EXPECT_EQ(self[v], v);
  EXPECT_THROW(
      match_vertices(icos.topology, icos.positions.topRows(3), icos.topology, icos.positions),
      InputError);
}

// Two copies of the asymmetric generated cage: A moved 10 along x, B = A turned half a turn
// about z. The half turn maps A onto B and B onto A, so the whole cage has exactly one symmetry
// besides the identity, while each component alone has none.
Mesh two_component_cage() {
  const Mesh a = generated_cage();
  const auto n = static_cast<std::uint32_t>(a.topology.num_vertices);
  const Eigen::Matrix3d half = Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  Mesh m;
  m.topology = a.topology;
  m.topology.num_vertices = 2 * n;
  for (std::uint32_t v : a.topology.face_vertices) m.topology.face_vertices.push_back(v + n);
  m.topology.face_sizes.insert(m.topology.face_sizes.end(), a.topology.face_sizes.begin(),
                               a.topology.face_sizes.end());
  m.positions.resize(2 * n, 3);
  for (std::uint32_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p = a.positions.row(i).transpose() + Eigen::Vector3d(10, 0, 0);
    m.positions.row(i) = p.transpose();
    m.positions.row(i + n) = (half * p).transpose();
  }
  return m;
}

TEST(ComponentSymmetries, FindTheHalfTurnThatSwapsTwoEqualComponents) {
  const Mesh m = two_component_cage();
  const std::uint32_t n = static_cast<std::uint32_t>(m.topology.num_vertices / 2);
  const double side = size_of(m.positions);
  const auto maps = component_symmetries(m.topology, m.positions, 0.05 * side, 8);
  ASSERT_EQ(maps.size(), 2u);
  for (std::uint32_t i = 0; i < 2 * n; ++i) {
    EXPECT_EQ(maps[0][i], i);                           // the identity first (RMS 0)
    EXPECT_EQ(maps[1][i], i < n ? i + n : i - n) << i;  // the swap
  }
  // Noise of ±0.2 % of the size (a tenth of the vertex spacing) breaks the symmetry by less
  // than the tolerance: still found; a tolerance below it finds the identity alone.
  DetRng rng(5);
  const Positions marked = with_symmetric_noise(m.positions, 0.002, rng);
  EXPECT_EQ(component_symmetries(m.topology, marked, 0.05 * side, 8).size(), 2u);
  EXPECT_EQ(component_symmetries(m.topology, marked, 1e-4 * side, 8).size(), 1u);
  EXPECT_EQ(component_symmetries(m.topology, m.positions, 0.05 * side, 1).size(), 1u);
  // B moved along the turn's axis (a shift across it would only move the axis): no symmetry but
  // the identity.
  Positions shifted = m.positions;
  shifted.bottomRows(n).col(2).array() += 0.2 * side;
  EXPECT_EQ(component_symmetries(m.topology, shifted, 0.05 * side, 8).size(), 1u);
  // One component: none listed (match_vertex_candidates lists those automorphisms).
  const Mesh one = generated_cage();
  EXPECT_TRUE(component_symmetries(one.topology, one.positions, 0.05 * side, 8).empty());
  EXPECT_THROW(component_symmetries(m.topology, m.positions.topRows(5), 0.05 * side, 8),
               InputError);
}

// nx × ny × nz unit cubes (quads, outward), 3 apart, centred on the origin.
Mesh cube_grid(int nx, int ny, int nz) {
  Mesh m;
  const int corner[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                            {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  std::vector<Eigen::Vector3d> p;
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j)
      for (int k = 0; k < nz; ++k) {
        const auto base = static_cast<std::uint32_t>(p.size());
        const Eigen::Vector3d c(3.0 * i - 1.5 * (nx - 1), 3.0 * j - 1.5 * (ny - 1),
                                3.0 * k - 1.5 * (nz - 1));
        for (int v = 0; v < 8; ++v)
          p.push_back(c +
                      Eigen::Vector3d(v & 1 ? 0.5 : -0.5, v & 2 ? 0.5 : -0.5, v & 4 ? 0.5 : -0.5));
        for (const auto& f : corner) {
          for (int v : f) m.topology.face_vertices.push_back(base + static_cast<std::uint32_t>(v));
          m.topology.face_sizes.push_back(4);
        }
      }
  m.topology.num_vertices = p.size();
  m.positions.resize(static_cast<Eigen::Index>(p.size()), 3);
  for (std::size_t i = 0; i < p.size(); ++i)
    m.positions.row(static_cast<Eigen::Index>(i)) = p[i].transpose();
  return m;
}

// A 4 × 4 grid of equal cubes in a plane: the square's eight turns (four about its normal, four
// half turns in its plane), each one a symmetry of every cube too. Poses that only shift the
// grid by one (mapping one cube onto its neighbour) fit 12 of the 16 cubes and are refused.
TEST(ComponentSymmetries, GridOfEqualCubesHasTheSquaresEightTurns) {
  const Mesh m = cube_grid(4, 4, 1);
  const auto maps = component_symmetries(m.topology, m.positions, 0.05 * size_of(m.positions), 16);
  ASSERT_EQ(maps.size(), 8u);
  for (const auto& map : maps) {
    Positions image(m.positions.rows(), 3);
    for (std::size_t i = 0; i < map.size(); ++i)
      image.row(static_cast<Eigen::Index>(i)) = m.positions.row(static_cast<Eigen::Index>(map[i]));
    const Similarity g = fit_similarity(m.positions, image);
    EXPECT_LT((g.apply(m.positions) - image).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LT(g.t.norm(), 1e-9);  // about the grid's centre: no shift
  }
}

// OpenSubdiv's loop_icos_semisharp: four equal icosahedra at the corners of a square in the XZ
// plane (their creases differ, their positions do not). Whole-cage symmetries: the identity and
// the half turns about x, y and z, each swapping the icosahedra in pairs.
TEST(ComponentSymmetries, FourEqualIcosahedraHaveTheThreeHalfTurns) {
  ASSERT_TRUE(shared_data_present()) << "test data missing in " << CAGEMARK_TEST_DATA;
  const Mesh icos = shared_cage("loop_icos_semisharp.obj");
  const double side = size_of(icos.positions);
  const auto maps = component_symmetries(icos.topology, icos.positions, 0.05 * side, 8);
  ASSERT_EQ(maps.size(), 4u);
  std::vector<double> angles;
  for (const auto& map : maps) {
    Positions image(icos.positions.rows(), 3);
    for (std::size_t i = 0; i < map.size(); ++i)
      image.row(static_cast<Eigen::Index>(i)) =
          icos.positions.row(static_cast<Eigen::Index>(map[i]));
    const Similarity g = fit_similarity(icos.positions, image);
    EXPECT_LT((g.apply(icos.positions) - image).cwiseAbs().maxCoeff(), 1e-9 * side);
    EXPECT_NEAR(g.s, 1.0, 1e-12);
    angles.push_back(rotation_angle(g.R));
    // Every vertex goes to another icosahedron (12 vertices each, in file order), or all stay.
    std::size_t moved = 0;
    for (std::size_t i = 0; i < map.size(); ++i) moved += map[i] / 12 != i / 12;
    EXPECT_TRUE(moved == 0 || moved == 48) << moved;
  }
  std::sort(angles.begin(), angles.end());
  EXPECT_NEAR(angles[0], 0.0, 1e-9);
  for (int k = 1; k < 4; ++k) EXPECT_NEAR(angles[static_cast<std::size_t>(k)], kPi, 1e-9);
}
