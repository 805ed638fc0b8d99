#include "attacks/tessellate.h"

#include <string>
#include <vector>

#include "core/error.h"
#include "mesh/mesh.h"
#include "subdiv/subdivide.h"

namespace cagemark {

namespace {

// Tags that survive a change of connectivity: the scheme and the boundary rule, nothing indexed.
SubdivTags plain_tags(const SubdivTags& t) {
  SubdivTags out;
  out.scheme = t.scheme;
  out.scheme_given = t.scheme_given;
  out.boundary = t.boundary;
  out.smooth_triangles = t.smooth_triangles;
  return out;
}

}  // namespace

double mean_edge_length(const Topology& t, const Positions& p) {
  const auto edges = unique_edges(t);
  double s = 0;
  for (const auto& [a, b] : edges) s += (p.row(a) - p.row(b)).norm();
  return edges.empty() ? 0.0 : s / static_cast<double>(edges.size());
}

Cage subdivide_mesh(const Cage& cage, int levels, bool limit) {
  if (levels < 1 || levels > kMaxRefinementLevel)
    throw UsageError("--subdivide takes 1.." + std::to_string(kMaxRefinementLevel) +
                     " levels, got " + std::to_string(levels));
  RefinedPositions r = refine_positions(cage, {cage.positions}, levels, limit);
  Cage out;
  out.name = cage.name;
  out.topology = std::move(r.topology);
  out.positions = std::move(r.positions.front());
  out.tags = plain_tags(cage.tags);
  return out;
}

Cage triangulate_mesh(const Cage& mesh) {
  validate_mesh(mesh.topology, mesh.positions);
  const Topology& t = mesh.topology;
  Cage out = mesh;
  out.tags = plain_tags(mesh.tags);
  out.topology.face_sizes.clear();
  out.topology.face_vertices.clear();
  std::size_t at = 0;
  auto tri = [&](std::uint32_t a, std::uint32_t b, std::uint32_t c) {
    out.topology.face_sizes.push_back(3);
    out.topology.face_vertices.insert(out.topology.face_vertices.end(), {a, b, c});
  };
  for (auto s : t.face_sizes) {
    const std::uint32_t* f = t.face_vertices.data() + at;
    if (s == 4) {
      // The shorter diagonal gives the flatter, better-shaped pair of triangles.
      const double d02 = (mesh.positions.row(f[0]) - mesh.positions.row(f[2])).squaredNorm();
      const double d13 = (mesh.positions.row(f[1]) - mesh.positions.row(f[3])).squaredNorm();
      if (d02 <= d13) {
        tri(f[0], f[1], f[2]);
        tri(f[0], f[2], f[3]);
      } else {
        tri(f[0], f[1], f[3]);
        tri(f[1], f[2], f[3]);
      }
    } else {
      for (std::uint32_t i = 1; i + 1 < s; ++i) tri(f[0], f[i], f[i + 1]);
    }
    at += s;
  }
  return out;
}

Cage smooth_mesh(const Cage& mesh, int iterations, double lambda) {
  if (iterations < 0) throw UsageError("--smooth needs a number of iterations >= 0");
  if (!(lambda > 0 && lambda <= 1)) throw UsageError("smoothing λ must be in (0, 1]");
  validate_mesh(mesh.topology, mesh.positions);
  const std::size_t nv = mesh.topology.num_vertices;
  // Edge use counts tell border edges (one face) from interior ones.
  const auto edges = unique_edges(mesh.topology);
  std::vector<int> uses(edges.size(), 0);
  {
    const auto off = mesh.topology.face_offsets();
    for (std::size_t f = 0; f < mesh.topology.num_faces(); ++f)
      for (std::size_t i = 0; i < mesh.topology.face_sizes[f]; ++i) {
        std::uint32_t a = mesh.topology.face_vertices[off[f] + i],
                      b = mesh.topology
                              .face_vertices[off[f] + (i + 1) % mesh.topology.face_sizes[f]];
        if (a > b) std::swap(a, b);
        const auto it = std::lower_bound(edges.begin(), edges.end(), std::make_pair(a, b));
        ++uses[static_cast<std::size_t>(it - edges.begin())];
      }
  }
  std::vector<std::vector<std::uint32_t>> all(nv), border(nv);
  for (std::size_t e = 0; e < edges.size(); ++e) {
    const auto [a, b] = edges[e];
    all[a].push_back(b);
    all[b].push_back(a);
    if (uses[e] == 1) {
      border[a].push_back(b);
      border[b].push_back(a);
    }
  }
  Cage out = mesh;
  out.tags = plain_tags(mesh.tags);
  Positions next = out.positions;
  for (int it = 0; it < iterations; ++it) {
    for (std::size_t v = 0; v < nv; ++v) {
      const auto& nb = border[v].empty() ? all[v] : border[v];
      if (nb.empty()) continue;
      Eigen::RowVector3d mean = Eigen::RowVector3d::Zero();
      for (auto u : nb) mean += out.positions.row(u);
      mean /= static_cast<double>(nb.size());
      next.row(static_cast<Eigen::Index>(v)) =
          out.positions.row(static_cast<Eigen::Index>(v)) +
          lambda * (mean - out.positions.row(static_cast<Eigen::Index>(v)));
    }
    out.positions = next;
  }
  return out;
}

}  // namespace cagemark
