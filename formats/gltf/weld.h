#pragma once
/// \file weld.h
/// Internal to formats/: welding of scene-format vertices into cage vertices. glTF and Draco
/// split a surface vertex wherever an attribute (UV, normal) has a seam, and a glTF mesh spreads
/// its surface over several primitives; the cage is the surface itself, so vertices at the same
/// position become one cage vertex ("exact position equality": the same doubles, +0 = -0).
#include <cstdint>
#include <unordered_map>
#include <vector>

#include "mesh/cage.h"

namespace cagemark::detail {

class PositionWelder {
 public:
  /// The cage vertex of a position (a new one the first time the position is seen).
  std::uint32_t add(double x, double y, double z);
  std::size_t size() const { return points_.size() / 3; }
  /// #cage vertices by 3, in order of first appearance.
  Positions positions() const;

 private:
  struct Key {
    std::uint64_t x, y, z;
    bool operator==(const Key& o) const { return x == o.x && y == o.y && z == o.z; }
  };
  struct KeyHash {
    std::size_t operator()(const Key& k) const;
  };
  std::unordered_map<Key, std::uint32_t, KeyHash> index_;
  std::vector<double> points_;
};

/// Collects the faces of a welded cage. A face whose corners weld together (a triangle with
/// two corners at one position) has no area in the cage and is left out; so is a second copy
/// of a face already there (same vertex cycle, either orientation, e.g. double-sided geometry):
/// the glTF data keeps both, and they still move with their vertices on write.
class FaceCollector {
 public:
  /// Adds polygon v[0..n), whose corners came from source vertices src[0..n) (a glTF
  /// primitive's vertex, a Draco point: any id the caller maps back); returns false when it
  /// was left out.
  bool add(const std::uint32_t* v, const std::uint64_t* src, std::size_t n);
  /// Source vertex of each entry of topology().face_vertices.
  const std::vector<std::uint64_t>& corner_sources() const { return srcs_; }
  std::size_t dropped() const { return dropped_; }
  /// The faces collected, with `num_vertices` vertices.
  Topology topology(std::size_t num_vertices) const;

 private:
  std::vector<std::uint32_t> sizes_, verts_;
  std::vector<std::uint64_t> srcs_;
  std::unordered_map<std::uint64_t, std::vector<std::size_t>>
      by_hash_;  ///< canonical-cycle hash -> faces
  std::vector<std::size_t> offsets_;
  std::size_t dropped_ = 0;
};

/// Welding can make parts that merely touch at a point share a vertex whose faces form two
/// or more separate fans (a bow-tie), which no cage may have; real assets have them (the
/// Cesium Milk Truck does, even within one primitive). Such a vertex is split into one vertex
/// per fan, at the same position. Appends the new vertices' rows to `p` and returns, for each
/// vertex split, the group of vertices it became (the original first).
std::vector<std::vector<std::uint32_t>> split_bowties(Topology& t, Positions& p);

/// Where split bow-tie vertices are written back: every glTF/Draco vertex at the old position
/// goes to the mean of the group's new positions, so that what was at one position stays at
/// one position (no cracks), whichever fan a source vertex belongs to. Applied to a copy of the
/// marked positions; the self-check then verifies the mark that is really written.
void unify_coincident(Positions& p, const std::vector<std::vector<std::uint32_t>>& groups);

/// Marks a glTF/Draco vertex that is not part of the cage (no face of the cage uses it).
constexpr std::uint32_t kNoVertex = 0xffffffffu;

/// Drops the vertices no face of `t` uses (they would be isolated cage vertices, which a cage
/// cannot have) and renumbers: returns, for each old vertex, its new index or kNoVertex.
/// `p` (#old by 3) becomes #new by 3.
std::vector<std::uint32_t> drop_unused_vertices(Topology& t, Positions& p);

/// A cage finished from collected faces: bow-ties split, unused vertices dropped, and the way
/// back from each source vertex to its cage vertex.
struct FinishedCage {
  Topology topology;
  Positions positions;
  std::unordered_map<std::uint64_t, std::uint32_t> by_source;  ///< sources used by kept faces
  std::vector<std::uint32_t> remap;  ///< welded (or split) vertex -> cage vertex or kNoVertex
  std::vector<std::vector<std::uint32_t>> coincident;  ///< split bow-ties, as cage vertices
  /// The cage vertex of a source whose welded vertex is `welded`: the vertex its corners use,
  /// else (a source only in faces left out) its welded vertex if kept; kNoVertex otherwise.
  std::uint32_t cage_vertex(std::uint64_t source, std::uint32_t welded) const;
};
FinishedCage finish_cage(const FaceCollector& faces, const PositionWelder& welder);

}  // namespace cagemark::detail
