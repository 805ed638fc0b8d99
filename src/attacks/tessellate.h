#pragma once
/// \file tessellate.h
/// Attacks that change the connectivity of a mesh the way content pipelines do (paper Sec. 4.4:
/// "attacks against the limit surface"): subdivision, triangulation, simplification, Laplacian
/// smoothing and isotropic remeshing. All deterministic (no randomness at all).
///
/// Inputs and outputs are Cages: topology, #V by 3 positions, tags. Every attack except
/// subdivide() drops creases, corners and holes (their indices would refer to vertices, edges or
/// faces that no longer exist) and keeps the scheme, as an exporter would. Meshes must be valid
/// polygon meshes (InputError otherwise, with the problem named).
#include <cstddef>

#include "mesh/cage.h"

namespace cagemark {

/// `levels` uniform subdivision steps with the cage's own scheme and tags (OpenSubdiv through
/// refine_positions: creases, corners, boundary rule, holes); `limit` places every vertex on the
/// limit surface. The result has no tags (a dense export). 1 <= levels <= kMaxRefinementLevel.
Cage subdivide_mesh(const Cage& cage, int levels, bool limit = false);

/// Triangles only: each quad split along its shorter diagonal, n-gons fanned from their first
/// vertex, triangles kept. Same vertices.
Cage triangulate_mesh(const Cage& mesh);

/// Uniform Laplacian smoothing, `iterations` times p ← p + λ (mean of neighbours − p). Boundary
/// vertices average over their boundary neighbours only, so open borders slide along themselves
/// instead of shrinking across the surface. iterations >= 0, 0 < λ <= 1 (UsageError otherwise).
Cage smooth_mesh(const Cage& mesh, int iterations, double lambda = 0.5);

/// Quadric-error simplification (OpenMesh DecimaterT with ModQuadricT, no error bound, plus
/// ModNormalFlippingT so that no face flips) of the triangulated mesh down to `target_vertices`
/// vertices (or as close as the decimater can get without breaking the mesh). Halfedge
/// collapses: surviving vertices keep their positions. target_vertices >= 4 (UsageError).
Cage simplify_mesh(const Cage& mesh, std::size_t target_vertices);

/// The same decimation with the kept vertex of every collapse moved to the optimum of the two
/// vertices' summed plane quadrics (Garland & Heckbert; how Blender's decimate and most DCC
/// tools place it) where that optimum is defined and within the collapsed edge's length: the
/// result's vertices sit off the input's. target_vertices >= 4 (UsageError).
Cage simplify_mesh_placed(const Cage& mesh, std::size_t target_vertices);

/// Isotropic remeshing (Botsch & Kobbelt 2004): `iterations` rounds of splitting edges longer
/// than 4/3 L, collapsing edges shorter than 4/5 L, flipping edges towards valence 6 (4 on
/// borders), tangential relaxation towards the neighbours' centroid, and projection back onto
/// the input surface (closest point). `target_edge` L <= 0 means the input's mean edge length
/// (after triangulation), so the vertex count stays about the same while every vertex moves.
/// Border vertices stay where they are; border edges are split but never collapsed.
Cage remesh_mesh(const Cage& mesh, double target_edge = 0, int iterations = 5);

/// Mean edge length of the mesh's polygon edges (units of the positions).
double mean_edge_length(const Topology& t, const Positions& p);

}  // namespace cagemark
