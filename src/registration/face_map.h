#pragma once
/// \file face_map.h
/// Internal to match_vertices: face adjacency of a polygon mesh, and face-by-face propagation of
/// a vertex map between two meshes of the same connectivity (with an undo log, so candidate seeds
/// can be tried and rolled back). Not part of the public API.
#include <array>
#include <cstdint>
#include <limits>
#include <unordered_map>
#include <vector>

#include "mesh/cage.h"

namespace cagemark::detail {

constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();

std::uint64_t undirected_edge_key(std::uint32_t a, std::uint32_t b);

/// Faces, their edge adjacency and the faces around each vertex. Throws InputError for indices
/// out of range or face sizes that do not add up; sets `manifold` false when an edge has more
/// than two faces.
struct FaceGraph {
  FaceGraph(const Topology& topology, const char* which);

  const Topology& t;
  std::vector<std::size_t> off;
  std::unordered_map<std::uint64_t, std::array<std::uint32_t, 2>> edge_faces;
  std::vector<std::vector<std::uint32_t>> vertex_faces;
  /// Per corner (off[f] + i): the face across edge (corner i, corner i + 1) of f, kNone on a
  /// boundary (and on a non-manifold edge's third face). Lets across() skip the edge hash.
  std::vector<std::uint32_t> corner_across;
  bool manifold = true;

  std::uint32_t size(std::uint32_t f) const { return t.face_sizes[f]; }
  std::uint32_t vertex(std::uint32_t f, std::uint32_t i) const {
    return t.face_vertices[off[f] + i];
  }
  /// Corner index of v in face f, or −1.
  int corner_of(std::uint32_t f, std::uint32_t v) const;
  /// The face across edge (a, b) from f; kNone on a boundary or when (a, b) is not an edge of f.
  std::uint32_t across(std::uint32_t f, std::uint32_t a, std::uint32_t b) const;
  /// Faces of each edge-connected component, in order of their smallest face.
  std::vector<std::vector<std::uint32_t>> components() const;
};

/// Vertex and face maps between a reference R and a suspect S, grown by propagation.
class Propagator {
 public:
  Propagator(const FaceGraph& r, const FaceGraph& s);

  /// Maps ref face fr onto suspect face fs (ref corner i ↦ suspect corner (o + d·i) mod n,
  /// d = ±1) and spreads across every shared edge until the component is covered. Returns false
  /// at the first contradiction (sizes, boundary vs interior edge, or a vertex/face already
  /// mapped elsewhere); the partial work stays logged until undo() or commit().
  bool propagate(std::uint32_t fr, std::uint32_t fs, int o, int d);
  /// The same, but stops (returning true) once at least `vertex_limit` ref vertices are mapped
  /// since the last commit; resume() then carries on to the end (same result as propagate()).
  bool propagate_partly(std::uint32_t fr, std::uint32_t fs, int o, int d, std::size_t vertex_limit);
  /// Continues a propagate_partly() that stopped early; true when nothing was pending.
  bool resume();
  /// Pairs one ref vertex with one suspect vertex (both unmapped), logged like propagate.
  void pair_vertices(std::uint32_t r, std::uint32_t s);
  /// Rolls back everything since the last commit.
  void undo();
  /// Keeps everything assigned so far.
  void commit();

  const FaceGraph& R;
  const FaceGraph& S;
  std::vector<std::uint32_t> r2s, s2r;         ///< vertex maps (kNone: unmapped)
  std::vector<std::uint32_t> fr2s, fs2r;       ///< face maps
  std::vector<std::uint32_t> logged_vertices;  ///< ref vertices assigned since the last commit

 private:
  bool assign(std::uint32_t fr, std::uint32_t fs, int o, int d, std::vector<std::uint32_t>& queue);
  bool spread(std::size_t vertex_limit);
  std::vector<std::uint32_t> logged_faces_;
  std::vector<std::uint32_t> queue_;  // faces whose neighbours are still to visit
};

}  // namespace cagemark::detail
