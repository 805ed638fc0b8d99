// Exact-position welding: positions are compared by their bits (after folding -0 into +0), so
// a weld never merges two vertices a renderer would draw apart.
#include "formats/gltf/weld.h"

#include <algorithm>
#include <cstring>

namespace cagemark::detail {

namespace {

std::uint64_t bits_of(double v) {
  if (v == 0) v = 0;  // -0 and +0 are one position
  std::uint64_t b;
  std::memcpy(&b, &v, sizeof b);
  return b;
}

std::uint64_t mix(std::uint64_t h, std::uint64_t v) {
  h ^= v + 0x9e3779b97f4a7c15ULL + (h << 6) + (h >> 2);
  return h;
}

}  // namespace

std::size_t PositionWelder::KeyHash::operator()(const Key& k) const {
  return static_cast<std::size_t>(mix(mix(mix(0, k.x), k.y), k.z));
}

std::uint32_t PositionWelder::add(double x, double y, double z) {
  const Key k{bits_of(x), bits_of(y), bits_of(z)};
  auto [it, fresh] = index_.emplace(k, static_cast<std::uint32_t>(size()));
  if (fresh) points_.insert(points_.end(), {x == 0 ? 0.0 : x, y == 0 ? 0.0 : y, z == 0 ? 0.0 : z});
  return it->second;
}

Positions PositionWelder::positions() const {
  Positions p(static_cast<Eigen::Index>(size()), 3);
  for (std::size_t i = 0; i < points_.size(); ++i)
    p(static_cast<Eigen::Index>(i / 3), static_cast<Eigen::Index>(i % 3)) = points_[i];
  return p;
}

bool FaceCollector::add(const std::uint32_t* v, const std::uint64_t* src, std::size_t n) {
  std::vector<std::uint32_t> sorted(v, v + n);
  std::sort(sorted.begin(), sorted.end());
  if (n < 3 || std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end()) {
    ++dropped_;
    return false;
  }
  std::uint64_t h = n;
  for (std::uint32_t x : sorted) h = mix(h, x);
  auto& same = by_hash_[h];
  for (std::size_t f : same) {
    if (sizes_[f] != n) continue;
    std::vector<std::uint32_t> other(verts_.begin() + static_cast<std::ptrdiff_t>(offsets_[f]),
                                     verts_.begin() + static_cast<std::ptrdiff_t>(offsets_[f] + n));
    std::sort(other.begin(), other.end());
    if (other == sorted) {
      ++dropped_;
      return false;
    }
  }
  same.push_back(sizes_.size());
  offsets_.push_back(verts_.size());
  sizes_.push_back(static_cast<std::uint32_t>(n));
  verts_.insert(verts_.end(), v, v + n);
  srcs_.insert(srcs_.end(), src, src + n);
  return true;
}

Topology FaceCollector::topology(std::size_t num_vertices) const {
  Topology t;
  t.num_vertices = num_vertices;
  t.face_sizes = sizes_;
  t.face_vertices = verts_;
  return t;
}

std::vector<std::vector<std::uint32_t>> split_bowties(Topology& t, Positions& p) {
  const std::vector<std::size_t> off = t.face_offsets();
  std::vector<std::vector<std::size_t>> corners(t.num_vertices);
  std::vector<std::size_t> face_of(t.face_vertices.size());
  for (std::size_t f = 0; f < t.num_faces(); ++f)
    for (std::size_t i = off[f]; i < off[f + 1]; ++i) {
      corners[t.face_vertices[i]].push_back(i);
      face_of[i] = f;
    }
  std::vector<std::vector<std::uint32_t>> split;
  for (std::uint32_t v = 0; v < corners.size(); ++v) {
    const auto& cs = corners[v];
    if (cs.size() < 2) continue;
    // Corners around v are in one fan when their faces share an edge (v, w).
    std::vector<std::size_t> parent(cs.size());
    for (std::size_t k = 0; k < cs.size(); ++k) parent[k] = k;
    auto find = [&](std::size_t x) {
      while (parent[x] != x) x = parent[x] = parent[parent[x]];
      return x;
    };
    std::unordered_map<std::uint32_t, std::size_t> by_neighbour;
    for (std::size_t k = 0; k < cs.size(); ++k) {
      const std::size_t f = face_of[cs[k]], n = off[f + 1] - off[f], j = cs[k] - off[f];
      for (std::size_t w : {off[f] + (j + n - 1) % n, off[f] + (j + 1) % n}) {
        auto [it, fresh] = by_neighbour.emplace(t.face_vertices[w], k);
        if (!fresh) parent[find(k)] = find(it->second);
      }
    }
    std::unordered_map<std::size_t, std::size_t> group_of_root;
    std::vector<std::size_t> group(cs.size());
    for (std::size_t k = 0; k < cs.size(); ++k)
      group[k] = group_of_root.emplace(find(k), group_of_root.size()).first->second;
    if (group_of_root.size() < 2) continue;
    std::vector<std::uint32_t> id(group_of_root.size(), v);
    for (std::size_t g = 1; g < id.size(); ++g) {
      id[g] = static_cast<std::uint32_t>(t.num_vertices++);
      p.conservativeResize(p.rows() + 1, 3);
      p.row(p.rows() - 1) = p.row(v);
    }
    for (std::size_t k = 0; k < cs.size(); ++k) t.face_vertices[cs[k]] = id[group[k]];
    split.push_back(std::move(id));
  }
  return split;
}

std::vector<std::uint32_t> drop_unused_vertices(Topology& t, Positions& p) {
  std::vector<std::uint32_t> remap(t.num_vertices, kNoVertex);
  for (std::uint32_t v : t.face_vertices) remap[v] = 0;
  std::uint32_t n = 0;
  for (auto& r : remap)
    if (r == 0) r = n++;
  Positions q(static_cast<Eigen::Index>(n), 3);
  for (std::size_t v = 0; v < remap.size(); ++v)
    if (remap[v] != kNoVertex) q.row(remap[v]) = p.row(static_cast<Eigen::Index>(v));
  for (auto& v : t.face_vertices) v = remap[v];
  t.num_vertices = n;
  p = std::move(q);
  return remap;
}

void unify_coincident(Positions& p, const std::vector<std::vector<std::uint32_t>>& groups) {
  for (const auto& g : groups) {
    Eigen::RowVector3d mean = Eigen::RowVector3d::Zero();
    for (std::uint32_t v : g) mean += p.row(v);
    mean /= static_cast<double>(g.size());
    for (std::uint32_t v : g) p.row(v) = mean;
  }
}

std::uint32_t FinishedCage::cage_vertex(std::uint64_t source, std::uint32_t welded) const {
  if (welded == kNoVertex) return kNoVertex;
  auto it = by_source.find(source);
  const std::uint32_t v = it != by_source.end() ? it->second : welded;
  return v < remap.size() ? remap[v] : kNoVertex;
}

FinishedCage finish_cage(const FaceCollector& faces, const PositionWelder& welder) {
  FinishedCage c;
  c.topology = faces.topology(welder.size());
  c.positions = welder.positions();
  const auto& src = faces.corner_sources();
  std::vector<std::vector<std::uint32_t>> split = split_bowties(c.topology, c.positions);
  for (std::size_t i = 0; i < src.size(); ++i)
    c.by_source.emplace(src[i], c.topology.face_vertices[i]);
  c.remap = drop_unused_vertices(c.topology, c.positions);
  for (auto& g : split) {
    for (auto& v : g) v = c.remap[v];  // every member is used by a face: none is dropped
    c.coincident.push_back(std::move(g));
  }
  return c;
}

}  // namespace cagemark::detail
