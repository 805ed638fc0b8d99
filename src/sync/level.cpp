#include "sync/level.h"

#include <algorithm>

#include "mesh/mesh.h"

namespace cagemark {

namespace {

// Vertices plus edge midpoints: on the cage polyhedron whatever diagonal a tool used to split
// its quads (a quad's centre is not), so a triangulated cage is fitted without bias.
SparseRows cage_rows(const Topology& t) {
  const auto edges = unique_edges(t);
  const auto n = static_cast<Eigen::Index>(t.num_vertices);
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(static_cast<std::size_t>(n) + 2 * edges.size());
  for (Eigen::Index v = 0; v < n; ++v) trip.emplace_back(v, v, 1.0);
  Eigen::Index row = n;
  for (const auto& [a, b] : edges) {
    trip.emplace_back(row, a, 0.5);
    trip.emplace_back(row, b, 0.5);
    ++row;
  }
  SparseRows S(row, n);
  S.setFromTriplets(trip.begin(), trip.end());
  return S;
}

LevelCandidate refined(const Cage& c, const char* name, int level, bool limit) {
  LevelCandidate k;
  k.name = name;
  k.level = level;
  k.limit = limit;
  Refinement r = refine(c, level, limit);
  k.triangles = fan_triangulate(r.topology);
  k.rows = r.S;
  k.mesh_rows.swap(r.S);
  return k;
}

}  // namespace

std::vector<LevelCandidate> level_candidates(const Cage& reference, int max_level, bool limit) {
  std::vector<LevelCandidate> out;
  LevelCandidate cage;
  cage.name = "cage";
  cage.rows = cage_rows(reference.topology);
  cage.mesh_rows.resize(static_cast<Eigen::Index>(reference.num_vertices()),
                        static_cast<Eigen::Index>(reference.num_vertices()));
  cage.mesh_rows.setIdentity();
  // Hole faces are not part of the surface (refine() drops them too).
  Topology shown = reference.topology;
  if (!reference.tags.holes.empty()) {
    std::vector<std::uint8_t> hole(shown.num_faces(), 0);
    for (auto f : reference.tags.holes)
      if (f < hole.size()) hole[f] = 1;
    Topology kept;
    kept.num_vertices = shown.num_vertices;
    const auto off = shown.face_offsets();
    for (std::size_t f = 0; f < shown.num_faces(); ++f) {
      if (hole[f]) continue;
      kept.face_sizes.push_back(shown.face_sizes[f]);
      kept.face_vertices.insert(kept.face_vertices.end(), shown.face_vertices.begin() + static_cast<std::ptrdiff_t>(off[f]),
                                shown.face_vertices.begin() + static_cast<std::ptrdiff_t>(off[f + 1]));
    }
    shown = kept;
  }
  cage.triangles = fan_triangulate(shown);
  out.push_back(std::move(cage));
  if (reference.tags.scheme == Scheme::Bilinear) {
    out.push_back(refined(reference, "1", 1, false));
    return out;
  }
  static const char* kNames[] = {"cage", "1", "2", "3"};
  for (int l = 1; l <= std::min(max_level, 3); ++l) {
    out.push_back(refined(reference, kNames[l], l, false));
    if (l == 3) {
      // Level 3 is sampled at the children of the level-2 vertices (OpenSubdiv numbers them
      // first): points exactly on the level-3 surface, as many as level 2 has — 4x cheaper.
      const Eigen::Index v2 = out[out.size() - 2].mesh_rows.rows();
      SparseRows top = out.back().mesh_rows.topRows(v2);
      out.back().rows.swap(top);
    }
  }
  if (limit) out.push_back(refined(reference, "limit", 2, true));
  return out;
}

}  // namespace cagemark
