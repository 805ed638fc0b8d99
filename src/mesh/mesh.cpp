#include "mesh/mesh.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <sstream>
#include <unordered_map>

#include "core/error.h"
#include "mesh/half_edges.h"

namespace cagemark {

namespace {

std::uint64_t edge_key(std::uint32_t a, std::uint32_t b) {
  return (static_cast<std::uint64_t>(a) << 32) | b;
}

using detail::UnionFind;

void check_faces(const Topology& t) {
  std::size_t total = 0;
  for (std::size_t f = 0; f < t.face_sizes.size(); ++f) {
    if (t.face_sizes[f] < 3)
      throw InputError("face " + std::to_string(f) + " has " + std::to_string(t.face_sizes[f]) +
                       " vertices; every face needs at least 3");
    total += t.face_sizes[f];
  }
  if (total != t.face_vertices.size())
    throw InputError("face index list has " + std::to_string(t.face_vertices.size()) +
                     " entries but the face sizes add up to " + std::to_string(total));
  const auto off = t.face_offsets();
  // The last face that used each vertex: a repeat is found in time linear in the face size (a
  // pairwise test is quadratic: one 60000-gon took a second, a hostile 6M-gon would take hours).
  std::vector<std::size_t> used_by(t.num_vertices, SIZE_MAX);
  for (std::size_t f = 0; f < t.num_faces(); ++f) {
    for (std::size_t i = off[f]; i < off[f + 1]; ++i) {
      if (t.face_vertices[i] >= t.num_vertices)
        throw InputError("face " + std::to_string(f) + " references vertex " +
                         std::to_string(t.face_vertices[i]) + " but the cage has only " +
                         std::to_string(t.num_vertices) + " vertices (0-based)");
      if (used_by[t.face_vertices[i]] == f)
        throw InputError("face " + std::to_string(f) + " is degenerate: it uses vertex " +
                         std::to_string(t.face_vertices[i]) +
                         " twice; every face needs distinct vertices");
      used_by[t.face_vertices[i]] = f;
    }
  }
}

/// The first manifold defect of a topology whose faces passed check_faces, as the message
/// validate_mesh throws; empty when the topology is a consistently oriented 2-manifold.
std::string first_manifold_problem(const Topology& t) {
  const detail::HalfEdges he(t);
  const std::size_t corners = t.face_vertices.size();
  // Directed half-edges: each may appear once; the undirected edge at most twice. The error is
  // the one a pass over the corners in order meets first: the earliest second use of a half-edge.
  std::size_t repeat = SIZE_MAX, first_use = 0;
  for (std::size_t v = 0; v < t.num_vertices; ++v)
    for (std::size_t k = he.row[v] + 1; k < he.row[v + 1]; ++k)
      if (he.next_of[he.out[k]] == he.next_of[he.out[k - 1]] && he.out[k] < repeat) {
        repeat = he.out[k];
        first_use = he.out[k - 1];
      }
  if (repeat != SIZE_MAX) {
    const std::uint32_t a = t.face_vertices[repeat], b = he.next_of[repeat];
    const bool reverse_exists = he.find(b, a, repeat) != SIZE_MAX;
    const std::string e = "(" + std::to_string(a) + ", " + std::to_string(b) + ")";
    if (reverse_exists)
      return "cage is non-manifold: edge " + e + " is shared by more than two faces (" +
             std::to_string(he.face_of[first_use]) + ", " + std::to_string(he.face_of[repeat]) +
             ", ...); a cage must be a 2-manifold";
    return "faces " + std::to_string(he.face_of[first_use]) + " and " +
           std::to_string(he.face_of[repeat]) + " both traverse edge " + e +
           " in the same direction: the faces are duplicated or inconsistently "
           "oriented; a cage must be a consistently oriented 2-manifold";
  }
  // Bow-tie vertices: the corners around a vertex must form one fan, i.e. be connected through
  // the edges incident to the vertex. Corner c's incoming edge is (prev, v); the neighbouring
  // face across it traverses (v, prev) and owns the corner at v there.
  UnionFind uf(corners);
  for (std::size_t c = 0; c < corners; ++c) {
    const std::size_t other = he.find(t.face_vertices[c], he.prev_of[c]);
    if (other != SIZE_MAX)
      uf.unite(static_cast<std::uint32_t>(c), static_cast<std::uint32_t>(other));
  }
  std::vector<std::int64_t> root_of_vertex(t.num_vertices, -1);
  for (std::size_t c = 0; c < corners; ++c) {
    std::uint32_t v = t.face_vertices[c];
    std::int64_t r = uf.find(static_cast<std::uint32_t>(c));
    if (root_of_vertex[v] < 0)
      root_of_vertex[v] = r;
    else if (root_of_vertex[v] != r)
      return "cage is non-manifold at vertex " + std::to_string(v) +
             ": its faces form more than one fan (a bow-tie vertex); a cage must be a 2-manifold";
  }
  return {};
}

void check_mesh_values(const Topology& t, const Positions& p) {
  if (static_cast<std::size_t>(p.rows()) != t.num_vertices)
    throw InputError("cage has " + std::to_string(t.num_vertices) + " vertices but " +
                     std::to_string(p.rows()) + " positions");
  if (t.num_vertices == 0) throw InputError("cage has no vertices");
  if (t.num_faces() == 0) throw InputError("cage has no faces (a point cloud is not a cage)");
  for (Eigen::Index i = 0; i < p.rows(); ++i)
    for (int c = 0; c < 3; ++c)
      if (!std::isfinite(p(i, c)))
        throw InputError("vertex " + std::to_string(i) + " has a non-finite coordinate (" +
                         (std::isnan(p(i, c)) ? std::string("NaN") : std::string("Inf")) +
                         "); every coordinate must be a finite number");
}

void check_tags(const Cage& cage) {
  const Topology& t = cage.topology;
  const auto edges = unique_edges(t);
  for (const Crease& c : cage.tags.creases) {
    if (c.v0 >= t.num_vertices || c.v1 >= t.num_vertices)
      throw InputError("crease (" + std::to_string(c.v0) + ", " + std::to_string(c.v1) +
                       ") references a vertex beyond the cage's " + std::to_string(t.num_vertices));
    auto key = std::make_pair(std::min(c.v0, c.v1), std::max(c.v0, c.v1));
    if (!std::binary_search(edges.begin(), edges.end(), key))
      throw InputError("crease (" + std::to_string(c.v0) + ", " + std::to_string(c.v1) +
                       ") is not an edge of the cage");
    if (!std::isfinite(c.sharpness) || c.sharpness < 0)
      throw InputError("crease (" + std::to_string(c.v0) + ", " + std::to_string(c.v1) +
                       ") has an invalid sharpness; it must be a finite number >= 0");
  }
  for (const Corner& c : cage.tags.corners) {
    if (c.v >= t.num_vertices)
      throw InputError("corner tag references vertex " + std::to_string(c.v) +
                       " but the cage has only " + std::to_string(t.num_vertices) + " vertices");
    if (!std::isfinite(c.sharpness) || c.sharpness < 0)
      throw InputError("corner at vertex " + std::to_string(c.v) +
                       " has an invalid sharpness; it must be a finite number >= 0");
  }
  for (std::uint32_t h : cage.tags.holes)
    if (h >= t.num_faces())
      throw InputError("hole tag references face " + std::to_string(h) + " but the cage has only " +
                       std::to_string(t.num_faces()) + " faces");
}

}  // namespace

std::vector<std::pair<std::uint32_t, std::uint32_t>> unique_edges(const Topology& t) {
  std::vector<std::pair<std::uint32_t, std::uint32_t>> e;
  e.reserve(t.face_vertices.size());
  const auto off = t.face_offsets();
  for (std::size_t f = 0; f < t.num_faces(); ++f) {
    const std::size_t n = t.face_sizes[f];
    for (std::size_t i = 0; i < n; ++i) {
      std::uint32_t a = t.face_vertices[off[f] + i], b = t.face_vertices[off[f] + (i + 1) % n];
      if (a == b) continue;
      e.emplace_back(std::min(a, b), std::max(a, b));
    }
  }
  std::sort(e.begin(), e.end());
  e.erase(std::unique(e.begin(), e.end()), e.end());
  return e;
}

std::size_t connected_components(const Topology& t) {
  UnionFind uf(t.num_vertices);
  for (auto [a, b] : unique_edges(t)) uf.unite(a, b);
  std::size_t n = 0;
  for (std::size_t v = 0; v < t.num_vertices; ++v) n += uf.find(static_cast<std::uint32_t>(v)) == v;
  return n;
}

void validate_polygon_mesh(const Topology& t, const Positions& p) {
  check_mesh_values(t, p);
  check_faces(t);
}

void validate_mesh(const Topology& t, const Positions& p) {
  validate_polygon_mesh(t, p);
  const std::string problem = first_manifold_problem(t);
  if (!problem.empty()) throw InputError(problem);
}

std::string manifold_problem(const Topology& t) { return first_manifold_problem(t); }

void validate_polygon_cage(const Cage& cage) {
  validate_polygon_mesh(cage.topology, cage.positions);
  check_tags(cage);
}

void validate_cage(const Cage& cage) {
  validate_mesh(cage.topology, cage.positions);
  check_tags(cage);
}

Positions even_stride(const Positions& p, Eigen::Index count) {
  if (p.rows() <= count) return p;
  Positions out(count, 3);
  for (Eigen::Index i = 0; i < count; ++i) out.row(i) = p.row((i * p.rows()) / count);
  return out;
}

BoundingBox bounding_box(const Positions& p) {
  BoundingBox b;
  if (p.rows() == 0) {
    b.min = b.max = Eigen::Vector3d::Zero();
    return b;
  }
  b.min = p.colwise().minCoeff().transpose();
  b.max = p.colwise().maxCoeff().transpose();
  return b;
}

Normalisation normalisation_of(const Positions& p) {
  BoundingBox b = bounding_box(p);
  Normalisation n;
  n.center = b.center();
  double side = b.largest_side();
  if (!(side > 0) || !std::isfinite(side))
    throw InputError("cage has zero extent (all vertices coincide); it cannot be normalised");
  n.scale = 1.0 / side;
  return n;
}

Positions normalise(const Positions& p, const Normalisation& n) {
  Positions out = p;
  out.rowwise() -= n.center.transpose();
  out *= n.scale;
  return out;
}

Positions denormalise(const Positions& p, const Normalisation& n) {
  Positions out = p / n.scale;
  out.rowwise() += n.center.transpose();
  return out;
}

Digest topology_hash(const Topology& t) {
  Sha256 h;
  h.update("cagemark-topology-v1", 20);
  h.update_u64(t.num_vertices);
  h.update_u64(t.face_sizes.size());
  for (auto s : t.face_sizes) h.update_u64(s);
  for (auto v : t.face_vertices) h.update_u64(v);
  return h.finish();
}

Digest cage_hash(const Cage& c) {
  Sha256 h;
  h.update("cagemark-cage-v1", 16);
  Digest th = topology_hash(c.topology);
  h.update(th.data(), th.size());
  for (Eigen::Index i = 0; i < c.positions.rows(); ++i)
    for (int k = 0; k < 3; ++k) h.update_double(c.positions(i, k));
  h.update_u64(static_cast<std::uint64_t>(c.tags.scheme));
  h.update_u64(static_cast<std::uint64_t>(c.tags.boundary));
  h.update_u64(c.tags.smooth_triangles);
  for (auto& cr : c.tags.creases) {
    h.update_u64(cr.v0);
    h.update_u64(cr.v1);
    h.update_double(cr.sharpness);
  }
  for (auto& co : c.tags.corners) {
    h.update_u64(co.v);
    h.update_double(co.sharpness);
  }
  for (auto f : c.tags.holes) h.update_u64(f);
  return h.finish();
}

std::vector<std::array<std::uint32_t, 3>> fan_triangulate(const Topology& t) {
  std::vector<std::array<std::uint32_t, 3>> tris;
  tris.reserve(t.face_vertices.size());
  const auto off = t.face_offsets();
  for (std::size_t f = 0; f < t.num_faces(); ++f)
    for (std::size_t i = 1; i + 1 < t.face_sizes[f]; ++i)
      tris.push_back(
          {t.face_vertices[off[f]], t.face_vertices[off[f] + i], t.face_vertices[off[f] + i + 1]});
  return tris;
}

std::string describe(const Topology& t) {
  std::size_t tri = 0, quad = 0, ngon = 0;
  for (auto s : t.face_sizes) (s == 3 ? tri : s == 4 ? quad : ngon)++;
  const auto edges = unique_edges(t);
  // boundary edges: undirected edges used by one face
  std::unordered_map<std::uint64_t, int> uses;
  const auto off = t.face_offsets();
  for (std::size_t f = 0; f < t.num_faces(); ++f)
    for (std::size_t i = 0; i < t.face_sizes[f]; ++i) {
      std::uint32_t a = t.face_vertices[off[f] + i],
                    b = t.face_vertices[off[f] + (i + 1) % t.face_sizes[f]];
      uses[edge_key(std::min(a, b), std::max(a, b))]++;
    }
  std::size_t boundary = 0;
  for (auto& [k, n] : uses) boundary += n == 1;
  std::ostringstream s;
  s << t.num_vertices << " vertices, " << t.num_faces() << " faces (" << tri << " tri, " << quad
    << " quad, " << ngon << " n-gon), " << edges.size() << " edges, " << boundary
    << " boundary edges";
  return s.str();
}

}  // namespace cagemark
