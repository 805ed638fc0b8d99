#include "sync/sampling.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <string>

#include "core/error.h"
#include "core/prf.h"

namespace cagemark {

namespace {

double triangle_area(const Positions& v, const std::array<std::uint32_t, 3>& t) {
  const Eigen::Vector3d a = v.row(t[0]), b = v.row(t[1]), c = v.row(t[2]);
  return 0.5 * (b - a).cross(c - a).norm();
}

void check_indices(const Positions& v, const std::vector<std::array<std::uint32_t, 3>>& tris) {
  for (const auto& t : tris)
    for (auto i : t)
      if (static_cast<Eigen::Index>(i) >= v.rows())
        throw InputError("area sampling: a triangle references vertex " + std::to_string(i) +
                         " but there are only " + std::to_string(v.rows()));
}

}  // namespace

double total_area(const Positions& vertices,
                  const std::vector<std::array<std::uint32_t, 3>>& triangles) {
  check_indices(vertices, triangles);
  double s = 0;
  for (const auto& t : triangles) s += triangle_area(vertices, t);
  return s;
}

Positions area_samples(const Positions& vertices,
                       const std::vector<std::array<std::uint32_t, 3>>& triangles,
                       std::size_t count, std::uint64_t seed) {
  check_indices(vertices, triangles);
  std::vector<double> cdf(triangles.size());
  double sum = 0;
  for (std::size_t t = 0; t < triangles.size(); ++t) {
    sum += triangle_area(vertices, triangles[t]);
    cdf[t] = sum;
  }
  if (!(sum > 0))
    throw InputError("area sampling: the surface has zero area (every triangle is degenerate)");
  DetRng rng(seed);
  Positions out(static_cast<Eigen::Index>(count), 3);
  for (std::size_t i = 0; i < count; ++i) {
    const double u = rng.uniform01() * sum;
    // First triangle whose cumulative area exceeds u: zero-area triangles add no width.
    auto it = std::upper_bound(cdf.begin(), cdf.end(), u);
    if (it == cdf.end()) --it;
    const auto& t = triangles[static_cast<std::size_t>(it - cdf.begin())];
    const double r1 = std::sqrt(rng.uniform01()), r2 = rng.uniform01();
    const Eigen::Vector3d a = vertices.row(t[0]), b = vertices.row(t[1]), c = vertices.row(t[2]);
    out.row(static_cast<Eigen::Index>(i)) =
        ((1 - r1) * a + r1 * (1 - r2) * b + r1 * r2 * c).transpose();
  }
  return out;
}

}  // namespace cagemark
