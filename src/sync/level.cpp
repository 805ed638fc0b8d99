#include "sync/level.h"

#include <algorithm>
#include <string>

#include "mesh/mesh.h"

namespace cagemark {

namespace {

LevelCandidate refined(const Cage& c, const char* name, int level, bool limit) {
  LevelCandidate k;
  k.name = name;
  k.level = level;
  k.limit = limit;
  Refinement r = refine(c, level, limit);
  k.triangles = fan_triangulate(r.topology);
  k.forward_rows = r.S.rows();
  k.mesh_rows.swap(r.S);
  return k;
}

LevelCandidate cage_candidate(const Cage& reference) {
  LevelCandidate cage;
  cage.name = "cage";
  cage.mesh_rows.resize(static_cast<Eigen::Index>(reference.num_vertices()),
                        static_cast<Eigen::Index>(reference.num_vertices()));
  cage.mesh_rows.setIdentity();
  cage.forward_rows = cage.mesh_rows.rows();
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
      kept.face_vertices.insert(
          kept.face_vertices.end(),
          shown.face_vertices.begin() + static_cast<std::ptrdiff_t>(off[f]),
          shown.face_vertices.begin() + static_cast<std::ptrdiff_t>(off[f + 1]));
    }
    shown = kept;
  }
  cage.triangles = fan_triangulate(shown);
  return cage;
}

}  // namespace

LevelCandidate make_candidate(const Cage& reference, int level, bool limit) {
  if (level == 0) return cage_candidate(reference);
  const std::string name =
      limit ? (level == 2 ? std::string("limit") : "limit " + std::to_string(level))
            : std::to_string(level);
  return refined(reference, name.c_str(), level, limit);
}

std::vector<std::size_t> refined_vertex_counts(const Cage& reference, int max_level) {
  const Topology& t = reference.topology;
  std::size_t v = t.num_vertices, e = unique_edges(t).size(), f = t.num_faces(),
              corners = t.face_vertices.size();
  std::vector<std::size_t> out{v};
  for (int l = 1; l <= max_level; ++l) {
    if (reference.tags.scheme == Scheme::Loop) {
      // Every triangle splits in 4; every edge gains a midpoint.
      const std::size_t v2 = v + e, e2 = 2 * e + 3 * f, f2 = 4 * f;
      v = v2, e = e2, f = f2;
    } else {
      // A face of k corners becomes k quads around its face point.
      const std::size_t v2 = v + e + f, e2 = 2 * e + corners, f2 = corners;
      v = v2, e = e2, f = f2;
      corners = 4 * f2;
    }
    out.push_back(v);
  }
  return out;
}

std::vector<LevelCandidate> level_candidates(const Cage& reference, int max_level, bool limit) {
  std::vector<LevelCandidate> out;
  out.push_back(cage_candidate(reference));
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
      out.back().forward_rows = out[out.size() - 2].mesh_rows.rows();
    }
  }
  if (limit) out.push_back(refined(reference, "limit", 2, true));
  return out;
}

}  // namespace cagemark
