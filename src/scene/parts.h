#pragma once
/// \file parts.h
/// The connected pieces of a mesh (faces that share vertices), each as a mesh of its own, and
/// the pose-free numbers that describe a piece's shape (surface signature, area, centroid).
/// A scene whose meshes were merged, split or instanced keeps its pieces: they are what a
/// suspect scene is matched by (scene/assemble.h).
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "mesh/cage.h"
#include "registry/signature.h"

namespace cagemark {

/// One connected piece of a mesh. Vertices and faces keep the mesh's relative order, so the
/// pieces of a cage put back together in that order give the cage's own topology.
struct Part {
  Topology topology;                    ///< vertices numbered 0..n-1 in the mesh's order
  Positions positions;                  ///< n by 3
  std::vector<std::uint32_t> vertices;  ///< mesh vertex of each part vertex (ascending)
  std::vector<std::uint32_t> faces;     ///< mesh face of each part face (ascending)
};

/// The pieces of a mesh, ordered by their lowest vertex. Vertices that no face uses belong to
/// no piece. InputError when a face lists a vertex out of range or the rows do not match.
std::vector<Part> split_parts(const Topology& t, const Positions& p);

/// Pose-free description of a piece's surface.
struct PartShape {
  bool has_signature = false;  ///< false for a surface without area or extent
  SurfaceSignature signature;  ///< similarity-invariant moments (registry/signature.h)
  double area = 0;             ///< model units²
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  ///< area-weighted, model units
  double radius = 0;  ///< largest vertex distance from the centroid
  /// sqrt of the area-weighted mean squared distance of the surface from its centroid: a scale
  /// that noise barely changes (noise inflates the area of a fine mesh by tens of percent).
  double rms_radius = 0;
  std::size_t vertices = 0;
};

PartShape part_shape(const Topology& t, const Positions& p);

}  // namespace cagemark
