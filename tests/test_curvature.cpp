// Curvature (paper Sec. 3.4.2): the normal cycle's tensors against analytic values.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <map>
#include <utility>
#include <vector>

#include "core/error.h"
#include "core/prf.h"
#include "sync/curvature.h"
#include "sync/surface.h"

using namespace cagemark;

namespace {

constexpr double kPi = 3.14159265358979323846;

// Icosphere of radius r: an icosahedron split `levels` times (midpoints pushed to the sphere).
SurfaceMesh icosphere(double r, int levels) {
  const double g = (1 + std::sqrt(5.0)) / 2;
  std::vector<Eigen::Vector3d> v = {{-1, g, 0}, {1, g, 0}, {-1, -g, 0}, {1, -g, 0},
                                    {0, -1, g}, {0, 1, g}, {0, -1, -g}, {0, 1, -g},
                                    {g, 0, -1}, {g, 0, 1}, {-g, 0, -1}, {-g, 0, 1}};
  std::vector<std::array<std::uint32_t, 3>> f = {
      {0, 11, 5},  {0, 5, 1},  {0, 1, 7},  {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
      {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
      {3, 8, 9},   {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (auto& p : v) p = p.normalized();
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> mid;
    auto midpoint = [&](std::uint32_t a, std::uint32_t b) {
      auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      const auto id = static_cast<std::uint32_t>(v.size() - 1);
      mid.emplace(key, id);
      return id;
    };
    std::vector<std::array<std::uint32_t, 3>> next;
    for (const auto& t : f) {
      const auto a = midpoint(t[0], t[1]), b = midpoint(t[1], t[2]), c = midpoint(t[2], t[0]);
      next.push_back({t[0], a, c});
      next.push_back({t[1], b, a});
      next.push_back({t[2], c, b});
      next.push_back({a, b, c});
    }
    f = std::move(next);
  }
  Positions p(static_cast<Eigen::Index>(v.size()), 3);
  for (std::size_t i = 0; i < v.size(); ++i)
    p.row(static_cast<Eigen::Index>(i)) = r * v[i].transpose();
  return make_surface(std::move(p), std::move(f));
}

// Open cylinder of radius r about the z axis, height h: nv + 1 rings of nu vertices, every other
// ring turned by half a step, joined by triangles — so no edge runs along a principal direction
// except the ring chords, and every zig-zag edge carries bending.
SurfaceMesh cylinder(double r, double h, int nu, int nv) {
  Positions p((nv + 1) * nu, 3);
  for (int j = 0; j <= nv; ++j)
    for (int i = 0; i < nu; ++i) {
      const double a = 2 * kPi * (i + 0.5 * (j % 2)) / nu;
      p.row(j * nu + i) << r * std::cos(a), r * std::sin(a), h * j / nv - h / 2;
    }
  std::vector<std::array<std::uint32_t, 3>> f;
  auto id = [&](int j, int i) { return static_cast<std::uint32_t>(j * nu + (i % nu)); };
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      if (j % 2 == 0) {  // ring j+1 is turned forward: (j,i) (j,i+1) (j+1,i)
        f.push_back({id(j, i), id(j, i + 1), id(j + 1, i)});
        f.push_back({id(j, i + 1), id(j + 1, i + 1), id(j + 1, i)});
      } else {  // ring j is turned forward
        f.push_back({id(j, i), id(j + 1, i + 1), id(j + 1, i)});
        f.push_back({id(j, i), id(j, i + 1), id(j + 1, i + 1)});
      }
    }
  return make_surface(std::move(p), std::move(f));
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Curvature: normal cycle vs analytic values.

TEST(Curvature, SphereHasEqualPrincipalCurvaturesOneOverR) {
  const double r = 2.0;
  const SurfaceMesh m = icosphere(r, 4);  // 2562 vertices, edges ~0.1 r
  CurvatureField field(m, 0.25 * r);
  double worst = 0, worst_normal = 0;
  for (std::uint32_t v = 0; v < m.num_vertices(); v += 7) {
    const Eigen::Vector3d n = m.vertices.row(v).normalized();
    const Principal p = principal_curvatures(field.tensor(v), n);
    worst = std::max({worst, std::abs(p.k_max * r - 1), std::abs(p.k_min * r - 1)});
    worst_normal = std::max(worst_normal, std::acos(std::min(1.0, p.normal.dot(n))));
    const Principal t = tangent_principal_curvatures(field.tensor(v), n);
    worst = std::max({worst, std::abs(t.k_max * r - 1), std::abs(t.k_min * r - 1)});
  }
  EXPECT_LT(worst, 0.05);         // both curvatures within 5 % of 1/r
  EXPECT_LT(worst_normal, 0.05);  // the tensor's null direction within 3° of the normal
  EXPECT_GT(field.computed(), 300u);
}

TEST(Curvature, CylinderHasOneOverRAcrossAndZeroAlongTheAxis) {
  const double r = 1.5;
  const SurfaceMesh m = cylinder(r, 6.0, 96, 60);  // edges ~0.1 along both directions
  CurvatureField field(m, 0.4);
  double worst_max = 0, worst_min = 0, worst_dir = 0;
  int checked = 0;
  for (std::uint32_t v = 0; v < m.num_vertices(); v += 5) {
    if (std::abs(m.vertices(v, 2)) > 2.0) continue;  // keep away from the open ends
    const Eigen::Vector3d n(m.vertices(v, 0) / r, m.vertices(v, 1) / r, 0);
    for (const Principal& p : {principal_curvatures(field.tensor(v), n),
                               tangent_principal_curvatures(field.tensor(v), n)}) {
      worst_max = std::max(worst_max, std::abs(p.k_max * r - 1));
      worst_min = std::max(worst_min, std::abs(p.k_min * r));
      worst_dir = std::max(worst_dir, 1 - std::abs(p.d_min.z()));  // least curvature along z
    }
    ++checked;
  }
  EXPECT_GT(checked, 500);
  EXPECT_LT(worst_max, 0.05);  // κ_max within 5 % of 1/r
  EXPECT_LT(worst_min, 0.05);  // |κ_min| below 5 % of 1/r
  EXPECT_LT(worst_dir, 1e-3);  // κ_min direction within 2.6° of the axis
}

TEST(Curvature, InterpolatesTensorsAndFlipsSignWithOrientation) {
  const SurfaceMesh m = icosphere(1.0, 3);
  CurvatureField field(m, 0.3);
  // At a triangle's centroid the interpolated tensor is the mean of the corners'.
  const Eigen::Matrix3d mean = (field.tensor(m.triangles[5][0]) + field.tensor(m.triangles[5][1]) +
                                field.tensor(m.triangles[5][2])) /
                               3;
  EXPECT_LT((field.tensor_at(5, Eigen::Vector3d::Constant(1.0 / 3)) - mean).norm(), 1e-12);
  // Inward-facing triangles: the same sphere is now concave, κ = −1/r.
  auto flipped = m.triangles;
  for (auto& t : flipped) std::swap(t[1], t[2]);
  const SurfaceMesh inside = make_surface(m.vertices, flipped);
  CurvatureField field_in(inside, 0.3);
  const Eigen::Vector3d n = -inside.vertices.row(0).normalized();
  const Principal p = tangent_principal_curvatures(field_in.tensor(0), n);
  EXPECT_NEAR(p.k_max, -1.0, 0.05);
  EXPECT_NEAR(p.k_min, -1.0, 0.05);
  EXPECT_THROW(CurvatureField(m, 0.0), UsageError);
}

TEST(Curvature, PrepareAllGivesTheTensorsAndNormalsComputedOnDemand) {
  // A relabelled cylinder (faces in random memory order), open at both ends: prepare_all
  // visits the vertices in the faces' spatial order, and must give what each vertex computed on
  // its own gives, to the last bit.
  SurfaceMesh base = cylinder(1.0, 3.0, 40, 24);
  auto tris = base.triangles;
  DetRng rng(3);
  for (std::size_t i = tris.size(); i > 1; --i) std::swap(tris[i - 1], tris[rng.below(i)]);
  const SurfaceMesh m = make_surface(base.vertices, tris);
  CurvatureField lazy(m, 0.3), eager(m, 0.3);
  eager.prepare_all();
  EXPECT_EQ(eager.computed(), m.num_vertices());  // every vertex lies on a face
  std::size_t differing = 0;
  for (std::uint32_t v = m.num_vertices(); v-- > 0;)  // the other order
    if (lazy.tensor(v) != eager.tensor(v) || lazy.normal(v) != eager.normal(v)) ++differing;
  EXPECT_EQ(differing, 0u);
  EXPECT_EQ(eager.computed(), m.num_vertices());  // nothing computed twice
  EXPECT_GT(eager.tensor(7).norm(), 0.5);         // |κ| = 1 across the axis
}
