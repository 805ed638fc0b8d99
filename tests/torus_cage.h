#pragma once
/// \file torus_cage.h
/// The bumpy torus cage of the synchronisation tests (test_sync, test_vertex_subset): nu x nv
/// quads, Catmull-Clark, its bumps and tilt leave it no symmetry.
#include <cmath>
#include <cstdint>
#include <utility>

#include "mesh/cage.h"

namespace cagemark_test {

inline cagemark::Cage torus_cage(int nu, int nv) {
  using cagemark::Cage;
  constexpr double kPi = 3.14159265358979323846;
  Cage c;
  c.name = "torus";
  c.topology.num_vertices = static_cast<std::size_t>(nu * nv);
  c.positions.resize(nu * nv, 3);
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const double u = 2 * kPi * i / nu, v = 2 * kPi * j / nv;
      const double r = 0.35 * (1 + 0.25 * std::cos(3 * u) * std::sin(v));
      c.positions.row(i * nv + j) << (1 + r * std::cos(v)) * std::cos(u),
          (1 + r * std::cos(v)) * std::sin(u), r * std::sin(v) + 0.15 * std::cos(u);
    }
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      c.topology.face_sizes.push_back(4);
      for (auto [a, b] : {std::pair{i, j}, {i + 1, j}, {i + 1, j + 1}, {i, j + 1}})
        c.topology.face_vertices.push_back(static_cast<std::uint32_t>((a % nu) * nv + (b % nv)));
    }
  c.tags.scheme = cagemark::Scheme::CatmullClark;
  return c;
}

}  // namespace cagemark_test
