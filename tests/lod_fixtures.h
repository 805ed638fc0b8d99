#pragma once
// Levels of detail for tests/test_lod_meshopt.cpp and bench_lod: a mesh simplified by
// meshoptimizer's own simplifier (libmeshoptimizer-dev), the one `gltf-transform simplify` and
// gltfpack -si run, with the positions stored as floats as a glTF stores them.
#include <meshoptimizer.h>

#include <cstdint>
#include <vector>

#include "attacks/tessellate.h"
#include "mesh/cage.h"

namespace cagemark::bench {

/// `mesh` triangulated and simplified by meshopt_simplify to `ratio` of its index count, with
/// `target_error` (meshoptimizer's relative error bound; 1 = none); vertices no triangle uses
/// are dropped. Survivors keep their positions (rounded to float).
inline Cage meshopt_simplified(const Cage& mesh, double ratio, float target_error = 1.0f) {
  const Cage tri = triangulate_mesh(mesh);
  std::vector<float> pos(static_cast<std::size_t>(tri.positions.size()));
  for (Eigen::Index v = 0; v < tri.positions.rows(); ++v)
    for (int c = 0; c < 3; ++c)
      pos[static_cast<std::size_t>(3 * v + c)] = static_cast<float>(tri.positions(v, c));
  std::vector<unsigned> idx(tri.topology.face_vertices.begin(), tri.topology.face_vertices.end()),
      out(idx.size());
  const std::size_t target =
      static_cast<std::size_t>(ratio * static_cast<double>(idx.size())) / 3 * 3;
  out.resize(meshopt_simplify(out.data(), idx.data(), idx.size(), pos.data(),
                              static_cast<std::size_t>(tri.positions.rows()), 3 * sizeof(float),
                              target, target_error));
  std::vector<std::uint32_t> id(static_cast<std::size_t>(tri.positions.rows()), UINT32_MAX);
  Cage c;
  c.name = mesh.name;
  c.tags.scheme = mesh.tags.scheme;
  std::vector<Eigen::Index> rows;
  for (unsigned i : out) {
    if (id[i] == UINT32_MAX) {
      id[i] = static_cast<std::uint32_t>(rows.size());
      rows.push_back(i);
    }
    c.topology.face_vertices.push_back(id[i]);
  }
  c.topology.face_sizes.assign(out.size() / 3, 3);
  c.topology.num_vertices = rows.size();
  c.positions.resize(static_cast<Eigen::Index>(rows.size()), 3);
  for (std::size_t i = 0; i < rows.size(); ++i)
    for (int k = 0; k < 3; ++k)
      c.positions(static_cast<Eigen::Index>(i), k) = pos[static_cast<std::size_t>(3 * rows[i] + k)];
  return c;
}

}  // namespace cagemark::bench
