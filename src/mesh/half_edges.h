#pragma once
/// \file half_edges.h
/// Directed half-edges of a polygon topology in compressed rows (internal to src/mesh): corner c
/// (vertex face_vertices[c]) starts the half-edge (face_vertices[c], next_of[c]); per vertex, its
/// outgoing corners sorted by (next, corner). Compressed rows instead of hash maps: two maps of
/// every half-edge were ~0.3 s of reading a 120k-triangle suspect.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "mesh/cage.h"

namespace cagemark::detail {

struct HalfEdges {
  std::vector<std::uint32_t> next_of, face_of, prev_of;  ///< per corner
  std::vector<std::size_t> row;                          ///< #V + 1 offsets into `out`
  std::vector<std::uint32_t> out;  ///< corner indices grouped by vertex, sorted by (next, corner)

  /// Requires faces with in-range indices (check_faces in mesh.cpp).
  explicit HalfEdges(const Topology& t);
  /// Corner of the first half-edge (a, b) among the corners before `before` (all when SIZE_MAX),
  /// or SIZE_MAX.
  std::size_t find(std::uint32_t a, std::uint32_t b, std::size_t before = SIZE_MAX) const;
  /// Number of half-edges (a, b).
  std::size_t count(std::uint32_t a, std::uint32_t b) const;
  /// The undirected edge {a, b} is used by exactly two faces in opposite directions.
  bool manifold_edge(std::uint32_t a, std::uint32_t b) const {
    return count(a, b) == 1 && count(b, a) == 1;
  }
};

/// Disjoint sets of 0..n-1 with path halving; a set's root is its lowest element.
struct UnionFind {
  std::vector<std::uint32_t> parent;
  explicit UnionFind(std::size_t n) : parent(n) {
    for (std::size_t i = 0; i < n; ++i) parent[i] = static_cast<std::uint32_t>(i);
  }
  std::uint32_t find(std::uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void unite(std::uint32_t a, std::uint32_t b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[a < b ? b : a] = a < b ? a : b;
  }
};

}  // namespace cagemark::detail
