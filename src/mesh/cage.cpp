#include "mesh/cage.h"

#include "core/error.h"

namespace cagemark {

std::vector<std::size_t> Topology::face_offsets() const {
  std::vector<std::size_t> off(face_sizes.size() + 1, 0);
  for (std::size_t f = 0; f < face_sizes.size(); ++f) off[f + 1] = off[f] + face_sizes[f];
  return off;
}

bool SubdivTags::operator==(const SubdivTags& o) const {
  auto same_creases = [&] {
    if (creases.size() != o.creases.size()) return false;
    for (std::size_t i = 0; i < creases.size(); ++i)
      if (creases[i].v0 != o.creases[i].v0 || creases[i].v1 != o.creases[i].v1 ||
          creases[i].sharpness != o.creases[i].sharpness)
        return false;
    return true;
  };
  auto same_corners = [&] {
    if (corners.size() != o.corners.size()) return false;
    for (std::size_t i = 0; i < corners.size(); ++i)
      if (corners[i].v != o.corners[i].v || corners[i].sharpness != o.corners[i].sharpness)
        return false;
    return true;
  };
  return scheme == o.scheme && boundary == o.boundary && smooth_triangles == o.smooth_triangles &&
         holes == o.holes && same_creases() && same_corners();
}

const char* scheme_name(Scheme s) {
  switch (s) {
    case Scheme::CatmullClark:
      return "catmull-clark";
    case Scheme::Loop:
      return "loop";
    case Scheme::Bilinear:
      return "bilinear";
  }
  return "?";
}

void resolve_default_scheme(Cage& cage) {
  if (cage.tags.scheme_given) return;
  bool all_tris = true;
  for (auto s : cage.topology.face_sizes) all_tris = all_tris && s == 3;
  cage.tags.scheme = all_tris ? Scheme::Loop : Scheme::CatmullClark;
}

Scheme parse_scheme(const std::string& s) {
  if (s == "catmull-clark" || s == "catmark" || s == "catmullClark") return Scheme::CatmullClark;
  if (s == "loop") return Scheme::Loop;
  if (s == "bilinear") return Scheme::Bilinear;
  throw UsageError("unknown subdivision scheme '" + s +
                   "' (expected catmull-clark, loop or bilinear)");
}

const char* boundary_name(BoundaryInterpolation b) {
  switch (b) {
    case BoundaryInterpolation::None:
      return "none";
    case BoundaryInterpolation::EdgeOnly:
      return "edge-only";
    case BoundaryInterpolation::EdgeAndCorner:
      return "edge-and-corner";
  }
  return "?";
}

BoundaryInterpolation parse_boundary(const std::string& s) {
  if (s == "none") return BoundaryInterpolation::None;
  if (s == "edge-only") return BoundaryInterpolation::EdgeOnly;
  if (s == "edge-and-corner") return BoundaryInterpolation::EdgeAndCorner;
  throw UsageError("unknown boundary interpolation '" + s +
                   "' (expected none, edge-only, edge-and-corner)");
}

}  // namespace cagemark
