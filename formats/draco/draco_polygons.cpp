// Polygon recovery from Draco's polygon-preservation attribute ("added_edges", written by
// draco_encoder -preserve_polygons). The flag sits on a triangle corner and marks the edge
// opposite that corner as a diagonal added by fan triangulation; the edge is a diagonal when
// either of its two corners says so. Triangles joined across diagonals form one polygon, whose
// outline is the chain of its non-diagonal edges. A group whose outline is not one simple loop
// (Draco's own TODO: degenerate triangles dropped by the encoder break the flags) stays as
// triangles rather than becoming a wrong polygon.
#include <draco/metadata/geometry_metadata.h>

#include <algorithm>
#include <numeric>
#include <unordered_map>

#include "formats/draco/draco_codec.h"

namespace cagemark::detail {

namespace {

std::uint64_t edge_key(std::uint32_t a, std::uint32_t b) {
  if (a > b) std::swap(a, b);
  return (static_cast<std::uint64_t>(a) << 32) | b;
}

std::uint32_t find(std::vector<std::uint32_t>& parent, std::uint32_t x) {
  while (parent[x] != x) x = parent[x] = parent[parent[x]];
  return x;
}

/// The outline of one group of triangles as a vertex loop (and the Draco point of each loop
/// corner in `points`), or empty when it is not one loop.
std::vector<std::uint32_t> outline(const std::vector<std::uint32_t>& faces,
                                   const std::vector<std::array<std::uint32_t, 3>>& tri,
                                   const std::vector<std::array<std::uint32_t, 3>>& tri_points,
                                   const std::vector<std::array<bool, 3>>& diagonal,
                                   std::vector<std::uint32_t>& points) {
  std::unordered_map<std::uint32_t, std::uint32_t> next, point_of;
  std::uint32_t start = 0;
  bool first = true;
  for (std::uint32_t f : faces)
    for (int c = 0; c < 3; ++c) {
      if (diagonal[f][c]) continue;
      const std::uint32_t from = tri[f][(c + 1) % 3], to = tri[f][(c + 2) % 3];
      if (!next.emplace(from, to).second) return {};
      point_of[from] = tri_points[f][(c + 1) % 3];
      if (first) start = from, first = false;
    }
  std::vector<std::uint32_t> loop;
  points.clear();
  std::uint32_t v = start;
  do {
    loop.push_back(v);
    points.push_back(point_of[v]);
    auto it = next.find(v);
    if (it == next.end() || loop.size() > next.size()) return {};
    v = it->second;
  } while (v != start);
  if (loop.size() != next.size() || loop.size() != faces.size() + 2) return {};
  return loop;
}

}  // namespace

bool draco_polygons(const draco::Mesh& mesh, const std::vector<std::uint32_t>& vertex_of_point,
                    Topology& t, std::vector<std::uint32_t>& corner_points) {
  const draco::GeometryMetadata* md = mesh.GetMetadata();
  if (!md) return false;
  const draco::AttributeMetadata* am = md->GetAttributeMetadataByStringEntry("name", "added_edges");
  if (!am) return false;
  const draco::PointAttribute* flags = mesh.GetAttributeByUniqueId(am->att_unique_id());
  if (!flags || flags->num_components() != 1 || flags->data_type() != draco::DT_UINT8) return false;

  const std::uint32_t nf = mesh.num_faces();
  std::vector<std::array<std::uint32_t, 3>> tri(nf), tri_points(nf);
  std::vector<std::array<bool, 3>> flagged(nf), diagonal(nf);
  std::unordered_map<std::uint64_t, std::vector<std::pair<std::uint32_t, int>>> edge_corners;
  for (std::uint32_t f = 0; f < nf; ++f) {
    const draco::Mesh::Face& face = mesh.face(draco::FaceIndex(f));
    for (int c = 0; c < 3; ++c) {
      tri_points[f][c] = face[c].value();
      tri[f][c] = vertex_of_point[face[c].value()];
      std::uint8_t v = 0;
      flags->GetMappedValue(face[c], &v);
      flagged[f][c] = v != 0;
    }
    for (int c = 0; c < 3; ++c)
      edge_corners[edge_key(tri[f][(c + 1) % 3], tri[f][(c + 2) % 3])].push_back({f, c});
  }
  std::vector<std::uint32_t> parent(nf);
  std::iota(parent.begin(), parent.end(), 0u);
  for (const auto& [key, corners] : edge_corners) {
    (void)key;
    // A diagonal is an interior edge of exactly two triangles, flagged at either corner.
    if (corners.size() != 2) continue;
    const auto [f0, c0] = corners[0];
    const auto [f1, c1] = corners[1];
    if (!flagged[f0][c0] && !flagged[f1][c1]) continue;
    diagonal[f0][c0] = diagonal[f1][c1] = true;
    parent[find(parent, f0)] = find(parent, f1);
  }
  std::vector<std::vector<std::uint32_t>> groups;
  std::unordered_map<std::uint32_t, std::size_t> group_of_root;
  for (std::uint32_t f = 0; f < nf; ++f) {
    auto [it, fresh] = group_of_root.emplace(find(parent, f), groups.size());
    if (fresh) groups.emplace_back();
    groups[it->second].push_back(f);
  }
  Topology out;
  out.num_vertices = t.num_vertices;
  std::vector<std::uint32_t> out_points, points;
  for (const auto& g : groups) {
    std::vector<std::uint32_t> loop =
        g.size() > 1 ? outline(g, tri, tri_points, diagonal, points) : std::vector<std::uint32_t>{};
    if (!loop.empty()) {
      out.face_sizes.push_back(static_cast<std::uint32_t>(loop.size()));
      out.face_vertices.insert(out.face_vertices.end(), loop.begin(), loop.end());
      out_points.insert(out_points.end(), points.begin(), points.end());
      continue;
    }
    for (std::uint32_t f : g) {
      out.face_sizes.push_back(3);
      out.face_vertices.insert(out.face_vertices.end(), tri[f].begin(), tri[f].end());
      out_points.insert(out_points.end(), tri_points[f].begin(), tri_points[f].end());
    }
  }
  t = std::move(out);
  corner_points = std::move(out_points);
  return true;
}

}  // namespace cagemark::detail
