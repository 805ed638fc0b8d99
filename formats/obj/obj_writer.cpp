// Fresh OBJ: our scheme comment (OpenSubdiv's OBJ has no scheme field), v and f lines, then the
// tags as OpenSubdiv tag lines so OpenSubdiv's own tools read the same cage.
#include "formats/obj/obj_tags.h"
#include "formats/parsed_cage.h"
#include "formats/scalar.h"

namespace cagemark::detail {

std::string write_obj(const Cage& cage) {
  std::string out;
  out.reserve(static_cast<std::size_t>(cage.positions.rows()) * 40 +
              cage.topology.face_vertices.size() * 8 + 128);
  out += "# written by cagemark\n";
  if (cage.tags.scheme_given) {
    out += "# cagemark scheme: ";
    out += scheme_name(cage.tags.scheme);
    out += '\n';
  }
  for (Eigen::Index i = 0; i < cage.positions.rows(); ++i) {
    out += 'v';
    for (int c = 0; c < 3; ++c) {
      out += ' ';
      append_shortest(out, cage.positions(i, c));
    }
    out += '\n';
  }
  const auto& t = cage.topology;
  std::size_t k = 0;
  for (std::size_t f = 0; f < t.num_faces(); ++f) {
    out += 'f';
    for (std::uint32_t i = 0; i < t.face_sizes[f]; ++i, ++k) {
      out += ' ';
      out += std::to_string(static_cast<std::uint64_t>(t.face_vertices[k]) + 1);
    }
    out += '\n';
  }
  append_obj_tags(out, cage.tags);
  return out;
}

}  // namespace cagemark::detail
