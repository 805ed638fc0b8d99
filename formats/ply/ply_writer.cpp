// Fresh PLY: double coordinates (so a round trip is exact), faces as a vertex_indices list with a
// uchar count when every face has at most 255 corners (what most readers expect), uint otherwise.
#include <algorithm>
#include <cstring>

#include "formats/parsed_cage.h"
#include "formats/scalar.h"

namespace cagemark::detail {

namespace {

void append_binary(std::string& out, ScalarType t, double v) {
  char buf[8];
  write_binary_scalar(buf, t, false, v);
  out.append(buf, scalar_size(t));
}

}  // namespace

std::string write_ply(const Cage& cage, bool binary) {
  const auto& t = cage.topology;
  const std::uint32_t max_size =
      t.face_sizes.empty() ? 0 : *std::max_element(t.face_sizes.begin(), t.face_sizes.end());
  const ScalarType count_type = max_size <= 255 ? ScalarType::UInt8 : ScalarType::UInt32;
  const ScalarType index_type =
      t.num_vertices <= 0x7fffffffu ? ScalarType::Int32 : ScalarType::UInt32;
  std::string out = "ply\nformat ";
  out += binary ? "binary_little_endian" : "ascii";
  out += " 1.0\ncomment written by cagemark\n";
  out += "element vertex " + std::to_string(t.num_vertices) + "\n";
  out += "property double x\nproperty double y\nproperty double z\n";
  out += "element face " + std::to_string(t.num_faces()) + "\n";
  out += std::string("property list ") + scalar_name(count_type) + ' ' + scalar_name(index_type) +
         " vertex_indices\nend_header\n";
  for (Eigen::Index i = 0; i < cage.positions.rows(); ++i)
    for (int c = 0; c < 3; ++c) {
      if (binary) {
        append_binary(out, ScalarType::Float64, cage.positions(i, c));
      } else {
        append_shortest(out, cage.positions(i, c));
        out += c < 2 ? ' ' : '\n';
      }
    }
  std::size_t k = 0;
  for (std::size_t f = 0; f < t.num_faces(); ++f) {
    if (binary)
      append_binary(out, count_type, t.face_sizes[f]);
    else
      out += std::to_string(t.face_sizes[f]);
    for (std::uint32_t i = 0; i < t.face_sizes[f]; ++i, ++k) {
      if (binary) {
        append_binary(out, index_type, t.face_vertices[k]);
      } else {
        out += ' ';
        out += std::to_string(t.face_vertices[k]);
      }
    }
    if (!binary) out += '\n';
  }
  return out;
}

}  // namespace cagemark::detail
