#pragma once
/// \file cage.h
/// A subdivision control cage: polygon topology (kept apart from positions), #V×3 positions,
/// and the subdivision tags that OpenSubdiv understands.
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace cagemark {

/// #V by 3 vertex positions, one row per vertex (x, y, z), double precision.
using Positions = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;

/// Polygon connectivity: face f has face_sizes[f] vertices, listed consecutively (in order,
/// counter-clockwise seen from outside) in face_vertices starting at face_offset(f).
struct Topology {
  std::size_t num_vertices = 0;
  std::vector<std::uint32_t> face_sizes;
  std::vector<std::uint32_t> face_vertices;

  std::size_t num_faces() const { return face_sizes.size(); }
  /// Offsets of every face into face_vertices (size num_faces()+1).
  std::vector<std::size_t> face_offsets() const;
  bool operator==(const Topology& o) const {
    return num_vertices == o.num_vertices && face_sizes == o.face_sizes &&
           face_vertices == o.face_vertices;
  }
  bool operator!=(const Topology& o) const { return !(*this == o); }
};

enum class Scheme { CatmullClark, Loop, Bilinear };
/// Vertex boundary interpolation, as OpenSubdiv's Sdc::Options (OBJ tag values differ:
/// `t interpolateboundary` 0 = none, 1 = edge-and-corner, 2 = edge-only).
enum class BoundaryInterpolation { None, EdgeOnly, EdgeAndCorner };

struct Crease {
  std::uint32_t v0 = 0, v1 = 0;
  double sharpness = 0;  ///< OpenSubdiv sharpness; >= 10 is infinitely sharp
};
struct Corner {
  std::uint32_t v = 0;
  double sharpness = 0;
};

/// Subdivision tags. Defaults follow OpenSubdiv's Sdc::Options defaults where a file says nothing.
struct SubdivTags {
  Scheme scheme = Scheme::CatmullClark;
  bool scheme_given = false;  ///< false when the file did not say (e.g. plain OFF/PLY)
  BoundaryInterpolation boundary = BoundaryInterpolation::EdgeOnly;
  bool smooth_triangles = false;  ///< Catmull-Clark: OpenSubdiv TRI_SUB_SMOOTH rule
  std::vector<Crease> creases;
  std::vector<Corner> corners;
  std::vector<std::uint32_t> holes;  ///< face indices
  bool operator==(const SubdivTags& o) const;
};

struct Cage {
  std::string name;  ///< e.g. file stem, glTF mesh name
  Topology topology;
  Positions positions;  ///< topology.num_vertices rows
  SubdivTags tags;
  std::size_t num_vertices() const { return topology.num_vertices; }
};

const char* scheme_name(Scheme s);          ///< "catmull-clark", "loop", "bilinear"
Scheme parse_scheme(const std::string& s);  ///< accepts the names above (UsageError otherwise)

/// Where the file said nothing about subdivision (OFF, PLY, glTF, Draco, an OBJ without tag or
/// OpenSubdiv name): Loop for an all-triangle cage, Catmull-Clark otherwise (what OpenSubdiv does
/// with mixed quad/triangle cages). A scheme the file gave is left alone. embed, subdivide, attack
/// and the benches all resolve it this way, so a record's scheme and a refinement's agree.
void resolve_default_scheme(Cage& cage);
const char* boundary_name(BoundaryInterpolation b);  ///< "none", "edge-only", "edge-and-corner"
BoundaryInterpolation parse_boundary(const std::string& s);

}  // namespace cagemark
