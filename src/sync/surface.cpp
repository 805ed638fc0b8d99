#include "sync/surface.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <string>

#include "core/error.h"
#include "mesh/mesh.h"

namespace cagemark {

namespace {

struct HalfEdge {
  std::uint64_t key;  // undirected edge: min << 32 | max
  std::uint32_t face;
  std::uint32_t corner;
};

// Edge adjacency by sorting half-edges on their undirected key: ~10x faster than a hash map on
// million-triangle suspects and with a fixed, input-determined order. Calls `edge(i, j)` for each
// undirected edge, its half-edges he[i..j), after linking the faces of manifold ones in `across`.
template <class EdgeFn>
void link_faces(const std::vector<std::array<std::uint32_t, 3>>& triangles,
                std::vector<std::array<std::uint32_t, 3>>& across, EdgeFn&& edge) {
  const std::size_t nt = triangles.size();
  std::vector<HalfEdge> he;
  he.reserve(3 * nt);
  for (std::uint32_t t = 0; t < nt; ++t)
    for (std::uint32_t k = 0; k < 3; ++k) {
      const std::uint64_t a = triangles[t][k], b = triangles[t][(k + 1) % 3];
      he.push_back({std::min(a, b) << 32 | std::max(a, b), t, k});
    }
  std::sort(he.begin(), he.end(), [](const HalfEdge& x, const HalfEdge& y) {
    return x.key != y.key ? x.key < y.key : x.face < y.face;
  });
  across.assign(nt, {kNoFace, kNoFace, kNoFace});
  for (std::size_t i = 0; i < he.size();) {
    std::size_t j = i;
    while (j < he.size() && he[j].key == he[i].key) ++j;
    if (j - i == 2) {  // manifold interior edge; more than two faces: leave as boundary
      across[he[i].face][he[i].corner] = he[i + 1].face;
      across[he[i + 1].face][he[i + 1].corner] = he[i].face;
    }
    edge(he[i].key);
    i = j;
  }
}

void link_faces(SurfaceMesh& m) {
  double length_sum = 0;
  std::size_t edges = 0;
  link_faces(m.triangles, m.across, [&](std::uint64_t key) {
    const auto a = static_cast<Eigen::Index>(key >> 32),
               b = static_cast<Eigen::Index>(key & 0xffffffffu);
    length_sum += (m.vertices.row(a) - m.vertices.row(b)).norm();
    ++edges;
  });
  m.mean_edge_length = edges ? length_sum / static_cast<double>(edges) : 0.0;
}

void compute_normals(SurfaceMesh& m) {
  const auto nt = static_cast<Eigen::Index>(m.triangles.size());
  m.face_normals.setZero(nt, 3);
  m.face_areas.setZero(nt);
  m.vertex_normals.setZero(m.vertices.rows(), 3);
  for (Eigen::Index t = 0; t < nt; ++t) {
    const auto& f = m.triangles[static_cast<std::size_t>(t)];
    const Eigen::Vector3d a = m.vertices.row(f[0]), b = m.vertices.row(f[1]),
                          c = m.vertices.row(f[2]);
    const Eigen::Vector3d n = (b - a).cross(c - a);
    const double len = n.norm();
    m.face_areas(t) = 0.5 * len;
    if (len > 0) m.face_normals.row(t) = n.transpose() / len;
    // Unnormalised cross product = area-weighted normal.
    for (auto v : f) m.vertex_normals.row(v) += n.transpose();
  }
  for (Eigen::Index v = 0; v < m.vertex_normals.rows(); ++v) {
    const double len = m.vertex_normals.row(v).norm();
    if (len > 0) m.vertex_normals.row(v) /= len;
  }
}

void vertex_face_lists(SurfaceMesh& m) {
  const std::size_t nv = m.num_vertices();
  m.vertex_face_offsets.assign(nv + 1, 0);
  for (const auto& f : m.triangles)
    for (auto v : f) ++m.vertex_face_offsets[v + 1];
  for (std::size_t v = 0; v < nv; ++v) m.vertex_face_offsets[v + 1] += m.vertex_face_offsets[v];
  m.vertex_faces.resize(m.vertex_face_offsets[nv]);
  std::vector<std::uint32_t> fill(m.vertex_face_offsets.begin(), m.vertex_face_offsets.end() - 1);
  for (std::uint32_t t = 0; t < m.triangles.size(); ++t)
    for (auto v : m.triangles[t]) m.vertex_faces[fill[v]++] = t;
}

}  // namespace

std::vector<std::array<std::uint32_t, 3>> triangle_adjacency(
    const std::vector<std::array<std::uint32_t, 3>>& triangles) {
  std::vector<std::array<std::uint32_t, 3>> across;
  link_faces(triangles, across, [](std::uint64_t) {});
  return across;
}

SurfaceMesh make_surface(Positions positions, std::vector<std::array<std::uint32_t, 3>> triangles) {
  if (triangles.empty())
    throw InputError(
        "the suspect has no faces; synchronisation needs a surface (a mesh with "
        "triangles or polygons), not a point cloud");
  if (!positions.allFinite())
    throw InputError("the suspect has NaN or infinite coordinates; every vertex must be finite");
  const auto nv = static_cast<std::uint64_t>(positions.rows());
  for (const auto& t : triangles)
    for (auto v : t)
      if (v >= nv)
        throw InputError("a suspect face references vertex " + std::to_string(v) +
                         " but there are only " + std::to_string(nv) + " vertices");
  SurfaceMesh m;
  m.vertices = std::move(positions);
  m.triangles = std::move(triangles);
  compute_normals(m);
  link_faces(m);
  vertex_face_lists(m);
  return m;
}

SurfaceMesh make_surface(const Topology& topology, const Positions& positions) {
  if (positions.rows() != static_cast<Eigen::Index>(topology.num_vertices))
    throw InputError("the suspect has " + std::to_string(positions.rows()) + " positions for " +
                     std::to_string(topology.num_vertices) + " vertices; they must match");
  std::size_t total = 0;
  for (auto s : topology.face_sizes) {
    if (s < 3)
      throw InputError("a suspect face has " + std::to_string(s) +
                       " vertices; every face needs at least 3");
    total += s;
  }
  if (total != topology.face_vertices.size())
    throw InputError("the suspect's face sizes add up to " + std::to_string(total) +
                     " indices but " + std::to_string(topology.face_vertices.size()) +
                     " are listed");
  return make_surface(positions, fan_triangulate(topology));
}

}  // namespace cagemark
