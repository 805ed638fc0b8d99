#pragma once
/// \file surface.h
/// The suspect as a triangle mesh with the adjacency that curvature estimation and cage fitting
/// need: face normals and areas, area-weighted vertex normals, the faces around each vertex and
/// the face across each edge. Built once per suspect; read-only afterwards (thread-safe reads).
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <limits>
#include <vector>

#include "mesh/cage.h"

namespace cagemark {

/// Marks "no face" in SurfaceMesh::across (boundary or non-manifold edge).
constexpr std::uint32_t kNoFace = std::numeric_limits<std::uint32_t>::max();

struct SurfaceMesh {
  Positions vertices;                                   ///< #V by 3 (model units)
  std::vector<std::array<std::uint32_t, 3>> triangles;  ///< #T index triples, counter-clockwise
  Positions face_normals;      ///< #T by 3, unit (zero for zero-area faces)
  Eigen::VectorXd face_areas;  ///< #T (units²)
  Positions vertex_normals;    ///< #V by 3, unit, area-weighted (zero if isolated)
  /// across[t][k]: the face on the other side of edge (corner k, corner k+1 mod 3) of triangle t,
  /// kNoFace on a boundary or on an edge shared by more than two faces.
  std::vector<std::array<std::uint32_t, 3>> across;
  /// Faces around each vertex (CSR): faces of v are vertex_faces[vertex_face_offsets[v] ..
  /// vertex_face_offsets[v+1]).
  std::vector<std::uint32_t> vertex_face_offsets, vertex_faces;
  double mean_edge_length = 0;  ///< over the triangles' edges (model units)

  std::size_t num_vertices() const { return static_cast<std::size_t>(vertices.rows()); }
  std::size_t num_triangles() const { return triangles.size(); }
};

/// Builds the mesh from polygons (fanned from each face's first vertex) and #V by 3 positions.
/// Throws InputError when there are no faces, an index is out of range, a face has fewer than 3
/// vertices, the row count differs from topology.num_vertices or a coordinate is not finite.
SurfaceMesh make_surface(const Topology& topology, const Positions& positions);

/// Same from triangles directly (indices < positions.rows()).
SurfaceMesh make_surface(Positions positions, std::vector<std::array<std::uint32_t, 3>> triangles);

/// SurfaceMesh::across of a triangle list alone (no positions needed): the edge-adjacent
/// triangles of each, kNoFace on boundary and non-manifold edges.
std::vector<std::array<std::uint32_t, 3>> triangle_adjacency(
    const std::vector<std::array<std::uint32_t, 3>>& triangles);

}  // namespace cagemark
