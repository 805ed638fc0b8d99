#pragma once
/// \file curvature.h
/// Principal curvatures and directions of a triangle mesh by the normal-cycle estimator
/// (Cohen-Steiner & Morvan, "Restricted Delaunay triangulations and normal cycle", SoCG 2003),
/// as the paper's synchronisation uses it (Lavoué et al. 2007, Sec. 3.4.2).
///
/// For a region B around a vertex, the curvature tensor is
///     T(B) = 1/|B| · Σ_edges β(e) · |e ∩ B| · ē ēᵀ
/// with β(e) the signed dihedral angle of edge e (positive where the surface is convex, i.e.
/// bends away from its normals), ē the unit edge direction and |B| the area of B. B is a
/// geodesic ball: the faces whose centroid lies within `radius` of the vertex and that are
/// reached from the vertex's own faces through shared edges (so the other side of a thin part
/// never leaks in); the vertex's own faces always count. |e ∩ B| is discretised per face: every
/// face carries half of each of its edges, so an edge inside B counts fully and an edge on B's
/// rim half. Eigen-decomposition: the eigenvector of the smallest |eigenvalue| is the normal;
/// the two others are κ_max, κ_min with their directions SWAPPED (an edge along the direction
/// of least curvature carries the largest bending). Units: curvature in 1/model unit.
/// Sign convention: κ > 0 where the surface bends away from the normal (a sphere with outward
/// normals has κ = +1/r).
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

#include "sync/surface.h"

namespace cagemark {

/// Principal curvatures (κ_max >= κ_min, 1/units) and unit directions; `normal` completes a
/// right-handed frame (d_max, d_min, normal).
struct Principal {
  double k_max = 0, k_min = 0;
  Eigen::Vector3d d_max = Eigen::Vector3d::UnitX(), d_min = Eigen::Vector3d::UnitY(),
                  normal = Eigen::Vector3d::UnitZ();
};

/// Cohen-Steiner–Morvan reading of a tensor: normal = eigenvector of the smallest |eigenvalue|
/// (sign: the one facing `orientation`, e.g. the mesh normal); the two others swapped as above.
/// Unreliable where the surface is flat (all eigenvalues ~0): use the overload below there.
Principal principal_curvatures(const Eigen::Matrix3d& tensor, const Eigen::Vector3d& orientation);

/// The tensor restricted to the tangent plane of a given unit `normal` (P T P, P = I − n nᵀ),
/// then read as above. This is what synchronisation uses: the mesh normal is reliable where the
/// tensor's third eigenvector is not (flat parts, noise).
Principal tangent_principal_curvatures(const Eigen::Matrix3d& tensor,
                                       const Eigen::Vector3d& normal);

/// Per-vertex normal-cycle tensors of a SurfaceMesh, computed on demand (a huge suspect only
/// pays for the vertices where footpoints land) and cached. The mesh must outlive the field.
class CurvatureField {
 public:
  /// `radius` (> 0, model units): radius of the geodesic ball B. Throws UsageError otherwise.
  CurvatureField(const SurfaceMesh& mesh, double radius);

  /// Computes the tensors of the listed vertices not computed yet (serially: the flood's scratch
  /// is the field's own). Call it before reading tensors from several threads.
  void prepare(const std::vector<std::uint32_t>& vertices);
  /// Computes every vertex on a face (serially, in the faces' spatial order: a flood then finds
  /// most of its faces in cache from the previous one). For a suspect most of whose vertices
  /// the fit's footpoints reach; a huge one does better on demand.
  void prepare_all();
  /// Same for the three corners of each listed triangle.
  void prepare_triangles(const std::vector<std::uint32_t>& triangles);

  /// 3×3 symmetric tensor of vertex v (1/units). Computes it if needed: not thread-safe unless
  /// v was prepared.
  const Eigen::Matrix3d& tensor(std::uint32_t v);
  /// Tensor at a point of triangle t, interpolated from its corners with barycentric weights
  /// (paper 3.4.2). Same thread-safety as tensor().
  Eigen::Matrix3d tensor_at(std::uint32_t t, const Eigen::Vector3d& barycentric);
  /// Unit normal of vertex v averaged over the same ball (area-weighted face normals): on a
  /// noisy or coarse suspect far steadier than the one-ring normal. Zero if the ball has no area.
  const Eigen::Vector3d& normal(std::uint32_t v);
  /// Ball normals interpolated at a point of triangle t (normalised; zero if they cancel).
  Eigen::Vector3d normal_at(std::uint32_t t, const Eigen::Vector3d& barycentric);

  double radius() const { return radius_; }
  std::size_t computed() const { return computed_count_; }  ///< vertices computed so far

 private:
  void compute(std::uint32_t v);

  const SurfaceMesh& mesh_;
  double radius_;
  // What a flood reads of a face, packed, in a spatially coherent order (faces sorted by the
  // Morton code of their centroids; slot_[f] is face f's place). A relabelled suspect's faces
  // lie in random memory order, and each flood's ~30 faces were as many cache misses per array.
  // The flood visits the same faces in the same order whatever their slots, so the sums are
  // those of the mesh's own order.
  struct Face {
    Eigen::Matrix3d tensor;  ///< ½ Σ_{edges of f} β |e| ē ēᵀ
    Eigen::Vector3d normal, centroid;
    double area;
    std::array<std::uint32_t, 3> across;  ///< neighbours' slots (kNoFace at a boundary)
  };
  std::vector<Face> faces_;
  std::vector<std::uint32_t> slot_;
  std::vector<Eigen::Matrix3d> vertex_tensor_;
  std::vector<Eigen::Vector3d> vertex_normal_;
  std::vector<std::uint8_t> done_;
  std::vector<std::uint32_t> seen_, stack_;
  std::uint32_t stamp_ = 0;
  std::size_t computed_count_ = 0;
};

}  // namespace cagemark
