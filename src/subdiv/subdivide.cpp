#include "subdiv/subdivide.h"

#include <string>
#include <utility>

#include "core/error.h"
#include "subdiv/osd_refiner.h"
#include "subdiv/weight_rows.h"

namespace cagemark {

Refinement refine(const Cage& cage, int level, bool limit) {
  using namespace subdiv_detail;
  check_request(cage, level, limit);
  Refinement r;
  r.level = level;
  r.limit = limit;
  auto refiner = make_refiner(cage, level, /*full_topology=*/limit);
  // Each vertex's row of weights over the cage vertices is carried through OpenSubdiv's own
  // Interpolate, level by level, then Limit: the same numbers Far::StencilTableFactory gives
  // (the tests compare both), built ~3x faster and with far less memory, since refine() sits
  // on the embed/verify path.
  const auto nc = static_cast<Eigen::Index>(cage.topology.num_vertices);
  SparseRows rows(nc, nc);
  rows.setIdentity();
  for (int l = 1; l <= level; ++l) interpolate_rows(*refiner, l, rows);
  if (limit) limit_rows(*refiner, rows);
  r.S.swap(rows);
  r.topology = last_level_topology(*refiner);
  return r;
}

Positions apply(const Refinement& r, const Positions& cage_positions) {
  if (cage_positions.rows() != r.S.cols())
    throw InputError("positions have " + std::to_string(cage_positions.rows()) +
                     " rows but the refinement was built for a cage of " +
                     std::to_string(r.S.cols()) + " vertices; they must match");
  Positions out = r.S * cage_positions;
  return out;
}

Topology triangulated(const Topology& t) {
  Topology out;
  out.num_vertices = t.num_vertices;
  std::size_t tris = 0;
  for (auto s : t.face_sizes) tris += s >= 3 ? s - 2 : 0;
  out.face_sizes.assign(tris, 3);
  out.face_vertices.reserve(tris * 3);
  std::size_t at = 0;
  for (auto s : t.face_sizes) {
    // Quads split 0-2 are the same as a fan from vertex 0, so one rule covers both.
    for (std::uint32_t i = 1; i + 1 < s; ++i) {
      out.face_vertices.push_back(t.face_vertices[at]);
      out.face_vertices.push_back(t.face_vertices[at + i]);
      out.face_vertices.push_back(t.face_vertices[at + i + 1]);
    }
    at += s;
  }
  return out;
}

}  // namespace cagemark
