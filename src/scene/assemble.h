#pragma once
/// \file assemble.h
/// Scene-level correspondence: the pieces of a suspect scene that together look like one
/// reference cage, whatever meshes they ended up in. A cage is a set of rigidly placed pieces
/// (a truck body with its windows, a pair of wheels); after a merge (gltf-transform join or
/// flatten, gltfpack), a split or new placements, its pieces are still in the scene, moved
/// together. An anchor piece (the reference's largest) is looked up by signature; the other
/// pieces must match their own signatures, the area scale the anchor set, and their distances
/// to the pieces already chosen (distances between centroids do not depend on the pose, so no
/// rotation is needed to check them). Each reference piece is compared with the few scene
/// pieces its signature finds in the index, so the cost grows with the pieces, not with their
/// product.
#include <cstddef>
#include <string>
#include <vector>

#include "scene/parts.h"
#include "scene/scene_parts.h"

namespace cagemark {

struct AssembleOptions {
  /// A scene piece denser than 1.5 x a reference piece
  /// (SignatureTolerance::subdivided_vertex_ratio) matches its refined levels within this many
  /// `subdivided` half-widths: twice the registry's box, which already leaves a factor 2 over what
  /// tessellation moves a signature by.
  double signature_distance = 2.0;
  /// A scene piece of about a reference piece's size matches the piece's cage within this many
  /// `cage` half-widths. Far wider than for a whole cage: the mark moves a small piece's
  /// vertices by a large share of its size (the Milk Truck's 24-vertex mirrors: 4 half-widths),
  /// and the counts, the area scale and the distances to the other pieces decide.
  double cage_signature_distance = 6.0;
  /// ... and has at least this share of the piece's vertices (a level of detail to 25 % and a
  /// Draco copy's welds stay above; a much coarser piece is another shape).
  double min_vertex_ratio = 0.2;
  /// Anchor matches tried per reference (nearest first): the copies of a cage in one scene (a
  /// wheel drawn four times) are few; more would be many equal bolts.
  std::size_t max_anchors = 8;
  /// Centroid distances must agree within this share of the two pieces' radii (scaled): the
  /// mark, Draco and noise move a centroid by far less, a tessellation by a few percent.
  double offset_tolerance = 0.08;
  /// ... plus this share of the whole reference's bounding-box side: the mark moves small
  /// pieces' centroids by up to ~1 % of the box, whatever their size.
  double offset_slack = 0.02;
  /// |ln(area ratio / the anchor's scale²)| allowed: tessellation and simplification change a
  /// piece's area by a few percent, noise of 0.1 % of a fine piece's size by up to ~30 %;
  /// another piece of the same shape differs by its scale.
  double area_tolerance = 0.5;
  /// An assembly is kept when the pieces found hold at least this share of the reference's
  /// vertices (a piece lost to a seam split or a simplifier does not hide the others).
  double min_coverage = 0.5;
  /// Refined levels of a reference piece are signed only up to this many faces (dense pieces
  /// look like their own tessellation anyway).
  std::size_t level_max_faces = 40000;
};

struct ReferencePart {
  Part part;
  PartShape shape;
  std::vector<LevelSignature> levels;  ///< "cage" first, then refined levels (reference_signatures)
};

/// A reference cage cut into pieces and signed, once per verify.
struct ReferenceParts {
  std::vector<ReferencePart> parts;
  std::size_t anchor = 0;  ///< the largest piece with a signature
  std::size_t vertices = 0;
  double side = 0;      ///< the whole cage's bounding-box side
  bool usable = false;  ///< false when no piece has a signature
};

ReferenceParts reference_parts(const Cage& cage, const AssembleOptions& options = {});

/// Scene pieces that together stand for one reference cage, put together as one mesh.
struct Assembly {
  Topology topology;               ///< vertices and faces in (mesh, placement, index) order
  Positions positions;             ///< in the scene's frame
  std::vector<std::size_t> parts;  ///< scene piece of each reference piece (SIZE_MAX: not found)
  std::size_t pieces_found = 0;
  double coverage = 0;                  ///< share of the reference's vertices whose piece was found
  double error = 0;                     ///< mean signature distance of the pieces found (ranking)
  std::string anchor_level;             ///< level the anchor matched at ("cage", "1", "2", "limit")
  std::size_t mesh = 0, placement = 0;  ///< the anchor piece's mesh and placement
  bool whole_mesh = false;              ///< exactly the pieces of one placed mesh, nothing else
};

/// Assemblies for `reference` among the scene's pieces, best first (coverage, then error);
/// duplicates (the same pieces) once.
std::vector<Assembly> assemble(const ReferenceParts& reference, const SceneParts& scene,
                               const AssembleOptions& options = {});

}  // namespace cagemark
