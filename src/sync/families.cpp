#include "sync/families.h"

#include <algorithm>

namespace cagemark {

namespace {

// Faces triangulated: quads along the shorter diagonal (a DCC tool's default), other polygons
// fanned from their first corner; hole tags follow their faces.
Cage triangulated_cage(const Cage& reference, const Positions& p) {
  Cage out = reference;
  const Topology& t = reference.topology;
  Topology tri;
  tri.num_vertices = t.num_vertices;
  std::vector<std::uint8_t> hole(t.num_faces(), 0);
  for (auto f : reference.tags.holes)
    if (f < hole.size()) hole[f] = 1;
  std::vector<std::uint32_t> holes;
  const auto off = t.face_offsets();
  auto emit = [&](std::size_t f, std::uint32_t a, std::uint32_t b, std::uint32_t c) {
    if (hole[f]) holes.push_back(static_cast<std::uint32_t>(tri.face_sizes.size()));
    tri.face_sizes.push_back(3);
    tri.face_vertices.insert(tri.face_vertices.end(), {a, b, c});
  };
  for (std::size_t f = 0; f < t.num_faces(); ++f) {
    const std::uint32_t* v = t.face_vertices.data() + off[f];
    const std::size_t n = off[f + 1] - off[f];
    if (n == 4) {
      const double d02 = (p.row(v[0]) - p.row(v[2])).squaredNorm(),
                   d13 = (p.row(v[1]) - p.row(v[3])).squaredNorm();
      if (d02 <= d13) {
        emit(f, v[0], v[1], v[2]);
        emit(f, v[0], v[2], v[3]);
      } else {
        emit(f, v[1], v[2], v[3]);
        emit(f, v[1], v[3], v[0]);
      }
    } else {
      for (std::size_t k = 1; k + 1 < n; ++k) emit(f, v[0], v[k], v[k + 1]);
    }
  }
  out.topology = std::move(tri);
  out.tags.holes = std::move(holes);
  return out;
}

}  // namespace

const char* family_suffix(Family f) {
  switch (f) {
    case Family::Own:
      return "";
    case Family::Untagged:
      return " untagged";
    case Family::Bilinear:
      return " bilinear";
    case Family::Loop:
      return " loop";
  }
  return "";
}

Cage family_cage(const Cage& reference, Family f, const Positions* diagonals_by) {
  Cage out = f == Family::Loop
                 ? triangulated_cage(reference, diagonals_by ? *diagonals_by : reference.positions)
                 : reference;
  if (f == Family::Own) return out;
  out.tags.creases.clear();
  out.tags.corners.clear();
  if (f == Family::Bilinear) out.tags.scheme = Scheme::Bilinear;
  if (f == Family::Loop) {
    out.tags.scheme = Scheme::Loop;
    out.tags.smooth_triangles = false;
  }
  return out;
}

std::vector<Family> other_families(const Cage& reference) {
  std::vector<Family> out;
  if (!reference.tags.creases.empty() || !reference.tags.corners.empty())
    out.push_back(Family::Untagged);
  if (reference.tags.scheme != Scheme::Bilinear) out.push_back(Family::Bilinear);
  if (reference.tags.scheme != Scheme::Loop) out.push_back(Family::Loop);
  return out;
}

}  // namespace cagemark
