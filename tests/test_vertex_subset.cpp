// fit_vertex_subset (sync/vertex_subset.h): suspects simplified by edge collapses that keep every
// survivor where it was (OpenMesh's decimater, meshoptimizer) hold a subset of a refinement's
// vertices; the subset fit pairs them with the refined vertices of a start cage that slid along
// the surface and solves the cage exactly, and refuses vertex sets that are not refined vertices.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "core/prf.h"
#include "mesh/mesh.h"
#include "registration/point_index.h"
#include "subdiv/subdivide.h"
#include "sync/vertex_match.h"
#include "sync/vertex_subset.h"
#include "torus_cage.h"

using namespace cagemark;

namespace {

constexpr double kPi = 3.14159265358979323846;

using cagemark_test::torus_cage;

// The cage turned by `deg` degrees about the z axis (the torus's axis: its refined vertices
// slide along the surface, as a surface fit's do on a coarse suspect).
Positions turned(const Positions& p, double deg) {
  const double a = deg * kPi / 180, c = std::cos(a), s = std::sin(a);
  Positions out = p;
  for (Eigen::Index i = 0; i < p.rows(); ++i) {
    out(i, 0) = c * p(i, 0) - s * p(i, 1);
    out(i, 1) = s * p(i, 0) + c * p(i, 1);
  }
  return out;
}

struct Fixture {
  Cage cage = torus_cage(10, 6);  // 60 control points
  Refinement level2 = refine(cage, 2);
  Positions marked;
  double side = 0, spacing = 0;
  Fixture() {
    // A smooth displacement of ~0.5 % of the side, as a mark of strength 0.005 moves the cage.
    DetRng rng(7);
    marked = cage.positions;
    for (Eigen::Index i = 0; i < marked.rows(); ++i)
      for (int k = 0; k < 3; ++k)
        marked(i, k) +=
            0.012 * std::sin(3.0 * cage.positions(i, (k + 1) % 3) + k) + 0.004 * rng.uniform(-1, 1);
    side = bounding_box(marked).largest_side();
    spacing = median_spacing(level2.S * marked);
  }
  // Every `stride`-th refined vertex of the marked cage at `level`, as the suspect's vertices.
  Positions subset(int level, int stride) const {
    const Refinement r = refine(cage, level);
    const Positions all = r.S * marked;
    Positions out((all.rows() + stride - 1) / stride, 3);
    for (Eigen::Index i = 0, k = 0; i < all.rows(); i += stride, ++k) out.row(k) = all.row(i);
    return out;
  }
};

}  // namespace

// 240 of the 960 level-2 vertices (every 4th; 4x the control points), the start the UNMARKED
// cage turned by 2.5 degrees: its refined vertices sit 0.45-0.77 of their spacing from the
// suspect's, where a fixed pairing radius of a quarter spacing paired 15 % of them (the helmet
// decimated to 1.3x, before the shrinking radius). Every vertex is paired, the cage recovered to
// rounding.
TEST(VertexSubset, RecoversTheCageFromAQuarterOfTheRefinedVerticesFromASlidStart) {
  const Fixture f;
  const Positions suspect = f.subset(2, 4);
  ASSERT_EQ(suspect.rows(), 240);
  const Positions start = turned(f.cage.positions, 2.5);
  {  // the premise: the start's refined vertices are far from the suspect's
    const PointIndex refined(f.level2.S * start);
    std::vector<double> d;
    for (Eigen::Index i = 0; i < suspect.rows(); ++i)
      d.push_back(std::sqrt(refined.nearest(suspect.row(i).transpose()).squared_distance) /
                  f.spacing);
    std::sort(d.begin(), d.end());
    EXPECT_GT(d[d.size() / 2], 0.3);
    std::printf(
        "start: nearest refined vertex at %.2f / %.2f / %.2f of the spacing (10/50/90 %%)\n",
        d[d.size() / 10], d[d.size() / 2], d[9 * d.size() / 10]);
  }
  const SubsetFit s = fit_vertex_subset(f.level2.S, start, suspect);
  EXPECT_TRUE(s.accepted);
  EXPECT_EQ(s.pairs, 240u);
  EXPECT_DOUBLE_EQ(s.fraction, 1.0);
  EXPECT_GT(s.rounds, 7);  // the annealing rounds, then at least one exact solve
  EXPECT_EQ(s.exact, 240u);
  EXPECT_TRUE(s.exact_evidence);
  EXPECT_LT(s.rms, 1e-9 * f.side);
  EXPECT_LT((s.cage - f.marked).cwiseAbs().maxCoeff(), 1e-7 * f.side);
  EXPECT_NEAR(s.spacing, f.spacing, 0.1 * f.spacing);  // measured on the start's refined vertices
}

// Vertices moved off the refined ones (an optimal-placement decimation, quantisation): uniform
// noise of ±8 % of the spacing leaves a median residual above the 2 % acceptance after the
// solve, and no exact pairs beyond what the unknowns can fit.
TEST(VertexSubset, RefusesVerticesMovedOffTheRefinedOnes) {
  const Fixture f;
  Positions suspect = f.subset(2, 4);
  DetRng rng(11);
  for (Eigen::Index i = 0; i < suspect.rows(); ++i)
    for (int k = 0; k < 3; ++k) suspect(i, k) += 0.08 * f.spacing * rng.uniform(-1, 1);
  const SubsetFit s = fit_vertex_subset(f.level2.S, f.marked, suspect);
  EXPECT_FALSE(s.accepted);
  EXPECT_GT(s.median, 0.02 * s.spacing);
  EXPECT_FALSE(s.exact_evidence);  // no more exact pairs than the unknowns fit of any vertex set
  EXPECT_LE(s.exact, 60u);
}

// The vertices of another level: level-3 vertices (every 16th: 240 of 3840) are no rows of the
// level-2 refinement; most are not within a tenth of the spacing of any once the solve has settled.
TEST(VertexSubset, RefusesAnotherLevelsVertices) {
  const Fixture f;
  const SubsetFit s = fit_vertex_subset(f.level2.S, f.marked, f.subset(3, 16));
  EXPECT_FALSE(s.accepted);
}

// A suspect with no more vertices than 1.1 x the control points is not tried (the solve has
// 3n unknowns: so few pairs could be fitted by a wrong level too).
TEST(VertexSubset, TooFewVerticesAreNotTried) {
  const Fixture f;
  const Positions suspect = f.subset(2, 15);  // 64 for 60 control points
  ASSERT_EQ(suspect.rows(), 64);
  const SubsetFit s = fit_vertex_subset(f.level2.S, f.marked, suspect);
  EXPECT_FALSE(s.accepted);
  EXPECT_EQ(s.rounds, 0);
  EXPECT_EQ(s.cage, f.marked);
}

// A few vertices off their rows (another implementation's rules near a boundary, a vertex a
// tool nudged): 12 of 240 moved by 7 % of the spacing, still paired with their rows. The exact
// solve alone bends the cage to absorb them; reweighted (Cauchy), the other 228 pairs stay
// exact (median residual ~0) and the cage is recovered to a small fraction of the mark.
TEST(VertexSubset, AFewVerticesOffTheirRowsDoNotBendTheCage) {
  const Fixture f;
  Positions suspect = f.subset(2, 4);
  DetRng rng(5);
  for (Eigen::Index i = 0; i < suspect.rows(); i += 20) {
    Eigen::Vector3d d(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
    suspect.row(i) += 0.07 * f.spacing * d.normalized().transpose();
  }
  const SubsetFit s = fit_vertex_subset(f.level2.S, f.marked, suspect);
  std::printf("median %.3g, rms %.3g of the spacing; cage error %.3g of the side\n",
              s.median / s.spacing, s.rms / s.spacing,
              (s.cage - f.marked).cwiseAbs().maxCoeff() / f.side);
  EXPECT_TRUE(s.accepted);
  EXPECT_EQ(s.pairs, 240u);
  EXPECT_LT(s.median, 1e-4 * s.spacing);
  EXPECT_GT(s.rms, 1e-2 * s.spacing);  // the 12 keep their offsets
  EXPECT_GE(s.exact, 228u);
  EXPECT_LT((s.cage - f.marked).cwiseAbs().maxCoeff(), 1e-3 * f.side);
}
