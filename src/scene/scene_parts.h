#pragma once
/// \file scene_parts.h
/// Every connected piece of every mesh of a suspect scene, placed where the scene draws it
/// (each placement of a mesh — glTF nodes, instances — is a piece set of its own), indexed by
/// surface signature so that the pieces that may be a reference's are found without comparing
/// every piece with every reference piece.
#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <map>
#include <memory>
#include <vector>

#include "registration/point_index.h"
#include "scene/parts.h"

namespace cagemark {

/// A 4 by 4 affine placement (column vectors: world = M · [x y z 1]ᵀ).
using Placement = Eigen::Matrix4d;

/// One mesh of the scene and where it is drawn (an empty list: once, as it is).
struct SceneMeshView {
  const Topology* topology = nullptr;
  const Positions* positions = nullptr;
  std::vector<Placement> placements;
};

struct ScenePart {
  std::size_t mesh = 0;       ///< index of the scene mesh
  std::size_t placement = 0;  ///< which of its placements (0 when it has none)
  Part part;                  ///< positions placed in the scene's frame
  PartShape shape;
};

/// A piece found near a signature: its index and its distance in half-widths (max norm).
struct NearPart {
  std::size_t part = 0;
  double distance = 0;
};

class SceneParts {
 public:
  /// Splits and describes every mesh (and placement). Meshes with more than `max_placements`
  /// placements keep the first ones only (a forest of instances adds copies, not new shapes).
  explicit SceneParts(const std::vector<SceneMeshView>& meshes, std::size_t max_placements = 16);

  const std::vector<ScenePart>& parts() const { return parts_; }

  /// Pieces whose signature lies within `max_distance` half-widths of `s` (signature_distance),
  /// nearest first. Pieces without a signature are never returned.
  std::vector<NearPart> near(const SurfaceSignature& s,
                             const std::array<double, kSignatureDims>& half_widths,
                             double max_distance) const;

  /// Pieces whose centroid lies within `radius` of `centre` (ascending index).
  std::vector<std::size_t> within(const Eigen::Vector3d& centre, double radius) const;

  /// Number of pieces of one placed mesh.
  std::size_t pieces_of(std::size_t mesh, std::size_t placement) const;

 private:
  std::vector<ScenePart> parts_;
  std::vector<std::size_t> by_first_;      ///< pieces with a signature, by signature f[0]
  std::unique_ptr<PointIndex> centroids_;  ///< of every piece, row = piece index
  std::map<std::pair<std::size_t, std::size_t>, std::size_t> per_placement_;
};

/// Positions moved by a placement.
Positions placed(const Positions& p, const Placement& m);

}  // namespace cagemark
