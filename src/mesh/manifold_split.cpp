#include "mesh/manifold_split.h"

#include <algorithm>
#include <numeric>
#include <utility>

#include "core/error.h"
#include "mesh/half_edges.h"
#include "mesh/mesh.h"

namespace cagemark {

namespace {

std::uint64_t edge_key(std::uint32_t a, std::uint32_t b) {
  return (static_cast<std::uint64_t>(std::min(a, b)) << 32) | std::max(a, b);
}

/// Sorted keys of the undirected edges that are neither manifold nor boundary.
std::vector<std::uint64_t> cut_edges(const Topology& t, const detail::HalfEdges& he) {
  std::vector<std::uint64_t> cut;
  for (std::size_t c = 0; c < t.face_vertices.size(); ++c) {
    const std::uint32_t a = t.face_vertices[c], b = he.next_of[c];
    if (he.count(a, b) > 1 || he.count(b, a) > 1) cut.push_back(edge_key(a, b));
  }
  std::sort(cut.begin(), cut.end());
  cut.erase(std::unique(cut.begin(), cut.end()), cut.end());
  return cut;
}

}  // namespace

// Why the split is always a consistently oriented 2-manifold (for faces that pass check_faces):
// every copy's corners form one fan by construction, and two faces traversing an input edge in
// the same direction never share a fan at either end (walking around a vertex pairs one face's
// incoming edge with the next face's outgoing edge, so a walk from a face's incoming edge only
// reaches faces through their outgoing edges, never through the cut edge). A split edge is
// therefore traversed at most once in each direction. Faces keep distinct vertices (distinct
// inputs get distinct copies).
ManifoldSplit manifold_split(const Topology& t) {
  const detail::HalfEdges he(t);
  const std::size_t corners = t.face_vertices.size();
  // Corners at one vertex join across their incoming edge (prev, v) when it is manifold: the
  // face across it traverses (v, prev) and owns the corner at v there.
  detail::UnionFind fans(corners);  // a fan's root is its lowest corner
  for (std::size_t c = 0; c < corners; ++c) {
    const std::uint32_t v = t.face_vertices[c], prev = he.prev_of[c];
    if (he.manifold_edge(v, prev))
      fans.unite(static_cast<std::uint32_t>(c), static_cast<std::uint32_t>(he.find(v, prev)));
  }
  ManifoldSplit s;
  s.original_vertices = t.num_vertices;
  s.origin.resize(t.num_vertices);
  std::iota(s.origin.begin(), s.origin.end(), 0u);
  s.topology.face_sizes = t.face_sizes;
  s.topology.face_vertices.resize(corners);
  std::vector<std::uint32_t> copy_of_root(corners, UINT32_MAX);
  std::vector<std::uint32_t> fans_at(t.num_vertices, 0);
  for (std::size_t c = 0; c < corners; ++c) {
    const std::uint32_t v = t.face_vertices[c], r = fans.find(static_cast<std::uint32_t>(c));
    if (copy_of_root[r] == UINT32_MAX) {
      // Roots are lowest corners, met in increasing order: the first fan of v keeps index v.
      copy_of_root[r] = fans_at[v]++ == 0 ? v : static_cast<std::uint32_t>(s.origin.size());
      if (copy_of_root[r] != v) s.origin.push_back(v);
    }
    s.topology.face_vertices[c] = copy_of_root[r];
  }
  s.topology.num_vertices = s.origin.size();
  const std::vector<std::uint64_t> cut = cut_edges(t, he);
  s.non_manifold_edges = cut.size();
  std::vector<bool> on_cut(t.num_vertices, false);
  for (std::uint64_t k : cut) {
    on_cut[k >> 32] = true;
    on_cut[k & 0xffffffffu] = true;
  }
  for (std::size_t v = 0; v < t.num_vertices; ++v)
    if (fans_at[v] > 1) {
      ++s.split_vertices;
      s.bow_tie_vertices += !on_cut[v];
    }
  return s;
}

Positions split_rows(const Positions& p, const ManifoldSplit& s) {
  if (static_cast<std::size_t>(p.rows()) != s.original_vertices)
    throw InternalError("split_rows: " + std::to_string(p.rows()) + " rows for a split of " +
                        std::to_string(s.original_vertices) + " vertices");
  Positions out(static_cast<Eigen::Index>(s.origin.size()), 3);
  for (std::size_t v = 0; v < s.origin.size(); ++v)
    out.row(static_cast<Eigen::Index>(v)) = p.row(s.origin[v]);
  return out;
}

Positions merge_rows(const Positions& p, const ManifoldSplit& s) {
  if (static_cast<std::size_t>(p.rows()) != s.origin.size())
    throw InternalError("merge_rows: " + std::to_string(p.rows()) + " rows for a split of " +
                        std::to_string(s.origin.size()) + " vertices");
  Positions out = Positions::Zero(static_cast<Eigen::Index>(s.original_vertices), 3);
  std::vector<double> copies(s.original_vertices, 0);
  for (std::size_t v = 0; v < s.origin.size(); ++v) {
    out.row(s.origin[v]) += p.row(static_cast<Eigen::Index>(v));
    copies[s.origin[v]] += 1;
  }
  for (std::size_t v = 0; v < s.original_vertices; ++v)
    if (copies[v] > 1) out.row(static_cast<Eigen::Index>(v)) /= copies[v];
  return out;
}

namespace {

/// Every split edge (v0 < v1, sorted) over each input crease, with the crease's sharpness.
std::vector<Crease> split_creases(const std::vector<Crease>& creases, const ManifoldSplit& s) {
  std::vector<std::pair<std::uint64_t, std::size_t>> wanted;  // input edge -> crease index
  for (std::size_t i = 0; i < creases.size(); ++i)
    wanted.emplace_back(edge_key(creases[i].v0, creases[i].v1), i);
  std::sort(wanted.begin(), wanted.end());
  std::vector<std::pair<std::size_t, std::uint64_t>> found;  // crease index -> split edge
  const Topology& t = s.topology;
  const auto off = t.face_offsets();
  for (std::size_t f = 0; f < t.num_faces(); ++f)
    for (std::size_t i = 0; i < t.face_sizes[f]; ++i) {
      const std::uint32_t x = t.face_vertices[off[f] + i],
                          y = t.face_vertices[off[f] + (i + 1) % t.face_sizes[f]];
      const std::uint64_t k = edge_key(s.origin[x], s.origin[y]);
      auto it = std::lower_bound(wanted.begin(), wanted.end(), std::make_pair(k, std::size_t{0}));
      for (; it != wanted.end() && it->first == k; ++it)
        found.emplace_back(it->second, edge_key(x, y));
    }
  std::sort(found.begin(), found.end());
  found.erase(std::unique(found.begin(), found.end()), found.end());
  std::vector<Crease> out;
  out.reserve(found.size());
  for (const auto& [i, k] : found)
    out.push_back({static_cast<std::uint32_t>(k >> 32), static_cast<std::uint32_t>(k & 0xffffffffu),
                   creases[i].sharpness});
  return out;
}

}  // namespace

Cage split_cage(const Cage& cage, const ManifoldSplit& s) {
  if (s.identity()) return cage;
  Cage out;
  out.name = cage.name;
  out.topology = s.topology;
  out.positions = split_rows(cage.positions, s);
  out.tags = cage.tags;
  out.tags.creases = split_creases(cage.tags.creases, s);
  std::vector<std::vector<std::uint32_t>> copies(s.original_vertices);
  for (std::size_t v = 0; v < s.origin.size(); ++v)
    copies[s.origin[v]].push_back(static_cast<std::uint32_t>(v));
  out.tags.corners.clear();
  for (const Corner& c : cage.tags.corners)
    for (std::uint32_t v : copies.at(c.v)) out.tags.corners.push_back({v, c.sharpness});
  return out;
}

MarkingCage marking_cage(const Cage& cage) {
  const std::string problem = manifold_problem(cage.topology);
  if (problem.empty()) return {cage, nullptr};
  auto s = std::make_shared<ManifoldSplit>(manifold_split(cage.topology));
  Cage split = split_cage(cage, *s);
  const std::string left = manifold_problem(split.topology);
  if (!left.empty())  // impossible by construction (manifold_split); a guard against a bug
    throw InternalError("the manifold split of a mesh that is " + problem +
                        " is not a 2-manifold: " + left);
  return {std::move(split), std::move(s)};
}

}  // namespace cagemark
