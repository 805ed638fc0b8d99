// PLY body reader. One element loop serves ASCII and binary through two small cursors with the
// same interface. Declared counts are checked against the bytes that remain before anything is
// allocated or looped over, so a header claiming 10^12 vertices in a tiny file is an InputError.
#include <cctype>
#include <limits>

#include "core/limits.h"
#include "formats/parsed_cage.h"
#include "formats/ply/ply.h"
#include "formats/text/text_scan.h"

namespace cagemark::detail {

namespace {

struct AsciiCursor {
  std::string_view s;
  std::size_t pos;
  std::size_t line;
  const std::string& label;

  static constexpr bool kBinary = false;

  std::string where() const { return "line " + std::to_string(line); }
  std::size_t remaining() const { return s.size() - pos; }

  void skip_space() {
    while (pos < s.size()) {
      const char c = s[pos];
      if (c == '\n' || (c == '\r' && (pos + 1 >= s.size() || s[pos + 1] != '\n')))
        ++line;
      else if (c != ' ' && c != '\t' && c != '\r' && c != '\v' && c != '\f')
        break;
      ++pos;
    }
  }
  Token token(const char* what) {
    skip_space();
    if (pos >= s.size())
      fail(label, std::string("ends early: expected ") + what + " at " + where());
    std::size_t end = pos;
    while (end < s.size() && !std::isspace(static_cast<unsigned char>(s[end]))) ++end;
    Token t{s.substr(pos, end - pos), pos};
    pos = end;
    return t;
  }
  double scalar(ScalarType type, CoordinateSlot* slot) {
    const Token t = token("a number");
    auto v = parse_double(t.text);
    if (!v) fail_at_line(label, line, quote(t.text) + " is not a number");
    if (slot) *slot = {t.offset, static_cast<std::uint32_t>(t.text.size()), type, true, false};
    return *v;
  }
  std::int64_t integer(ScalarType) {
    const Token t = token("an integer");
    auto v = parse_int(t.text);
    if (!v) fail_at_line(label, line, quote(t.text) + " is not an integer");
    return *v;
  }
  void skip(ScalarType, std::uint64_t n) {
    for (std::uint64_t i = 0; i < n; ++i) token("a value");
  }
  void finish() {
    skip_space();
    if (pos < s.size())
      fail_at_line(label, line,
                   "unexpected data " + quote(s.substr(pos, 20)) +
                       " after the last declared element (do the element counts match?)");
  }
};

struct BinaryCursor {
  std::string_view s;
  std::size_t pos;
  bool big_endian;
  const std::string& label;

  static constexpr bool kBinary = true;

  std::string where() const { return "byte " + std::to_string(pos); }
  std::size_t remaining() const { return s.size() - pos; }

  const char* take(std::size_t n) {
    if (n > remaining())
      fail(label, "is truncated: needs " + std::to_string(n) + " more bytes at byte " +
                      std::to_string(pos) + " but the file ends at byte " +
                      std::to_string(s.size()));
    const char* p = s.data() + pos;
    pos += n;
    return p;
  }
  double scalar(ScalarType type, CoordinateSlot* slot) {
    const std::size_t at = pos;
    const char* p = take(scalar_size(type));
    if (slot) *slot = {at, static_cast<std::uint32_t>(scalar_size(type)), type, false, big_endian};
    return read_binary_scalar(p, type, big_endian);
  }
  std::int64_t integer(ScalarType type) {
    return read_binary_integer(take(scalar_size(type)), type, big_endian);
  }
  void skip(ScalarType type, std::uint64_t n) {
    if (n > remaining() / scalar_size(type)) take(remaining() + 1);  // reports the truncation
    pos += static_cast<std::size_t>(n) * scalar_size(type);
  }
  void finish() {}  // trailing bytes after a binary body are kept, not judged
};

// Least bytes one element instance can occupy: binary sizes (lists count their count field),
// or one byte per ASCII token.
std::size_t min_instance_bytes(const PlyElement& e, bool binary) {
  std::size_t n = 0;
  for (const auto& p : e.properties)
    n += binary ? scalar_size(p.is_list ? p.count_type : p.value_type) : 1;
  return n;
}

int find_property(const PlyElement& e, std::string_view name) {
  for (std::size_t i = 0; i < e.properties.size(); ++i)
    if (e.properties[i].name == name) return static_cast<int>(i);
  return -1;
}

template <typename Cursor>
void read_body(Cursor& cur, const PlyHeader& h, const std::string& label, ParsedCage& out) {
  Cage& cage = out.cage;
  bool seen_vertex = false, seen_face = false;
  for (const PlyElement& e : h.elements) {
    if (e.properties.empty()) continue;  // occupies no bytes whatever its count
    const bool is_vertex = e.name == "vertex", is_face = e.name == "face";
    if ((is_vertex && seen_vertex) || (is_face && seen_face))
      fail(label, "declares the '" + e.name + "' element twice");
    const std::size_t min_bytes = min_instance_bytes(e, Cursor::kBinary);
    if (e.count > cur.remaining() / min_bytes)
      fail(label, "declares " + std::to_string(e.count) + " '" + e.name +
                      "' elements of at least " + std::to_string(min_bytes) +
                      " bytes each, but only " + std::to_string(cur.remaining()) +
                      " bytes follow the header");
    int xyz[3] = {-1, -1, -1};
    int indices = -1;
    if (is_vertex) {
      seen_vertex = true;
      const char* names[3] = {"x", "y", "z"};
      for (int c = 0; c < 3; ++c) {
        xyz[c] = find_property(e, names[c]);
        if (xyz[c] < 0 || e.properties[xyz[c]].is_list)
          fail(label, std::string("the vertex element needs a scalar '") + names[c] + "' property");
      }
      if (e.count > UINT32_MAX) fail(label, "has more than 2^32-1 vertices");
      check_vertex_limit(label, e.count);
      cage.topology.num_vertices = e.count;
      cage.positions.resize(static_cast<Eigen::Index>(e.count), 3);
      out.slots.resize(e.count * 3);
    }
    if (is_face) {
      seen_face = true;
      check_face_limit(label, e.count);
      indices = find_property(e, "vertex_indices");
      if (indices < 0) indices = find_property(e, "vertex_index");
      if (indices < 0 || !e.properties[indices].is_list ||
          !scalar_is_integer(e.properties[indices].value_type))
        fail(
            label,
            "the face element needs an integer list property 'vertex_indices' (or 'vertex_index')");
    }
    for (std::uint64_t i = 0; i < e.count; ++i) {
      for (std::size_t pi = 0; pi < e.properties.size(); ++pi) {
        const PlyProperty& p = e.properties[pi];
        if (!p.is_list) {
          int c = is_vertex ? (static_cast<int>(pi) == xyz[0]   ? 0
                               : static_cast<int>(pi) == xyz[1] ? 1
                               : static_cast<int>(pi) == xyz[2] ? 2
                                                                : -1)
                            : -1;
          if (c >= 0)
            cage.positions(static_cast<Eigen::Index>(i), c) =
                cur.scalar(p.value_type, &out.slots[3 * i + c]);
          else
            cur.skip(p.value_type, 1);
          continue;
        }
        const std::int64_t n = cur.integer(p.count_type);
        if (n < 0)
          fail(label, "element '" + e.name + "' " + std::to_string(i) +
                          " has a negative list length at " + cur.where());
        if (static_cast<int>(pi) != indices) {
          cur.skip(p.value_type, static_cast<std::uint64_t>(n));
          continue;
        }
        const std::size_t per = Cursor::kBinary ? scalar_size(p.value_type) : 1;
        if (static_cast<std::uint64_t>(n) > cur.remaining() / per)
          fail(label, "face " + std::to_string(i) + " declares " + std::to_string(n) +
                          " vertices but the file ends first (at " + cur.where() + ")");
        check_face_index_limit(label,
                               cage.topology.face_vertices.size() + static_cast<std::size_t>(n));
        for (std::int64_t k = 0; k < n; ++k) {
          const std::int64_t v = cur.integer(p.value_type);
          if (v < 0 || v > static_cast<std::int64_t>(UINT32_MAX))
            fail(label, "face " + std::to_string(i) + " has the invalid vertex index " +
                            std::to_string(v) + " (at " + cur.where() +
                            "); PLY indices are 0-based");
          cage.topology.face_vertices.push_back(static_cast<std::uint32_t>(v));
        }
        cage.topology.face_sizes.push_back(static_cast<std::uint32_t>(n));
      }
    }
  }
  cur.finish();
  if (!seen_vertex) fail(label, "has no 'vertex' element with x, y, z");
  const auto off = cage.topology.face_offsets();
  for (std::size_t f = 0; f < cage.topology.num_faces(); ++f)
    for (std::size_t k = off[f]; k < off[f + 1]; ++k)
      if (cage.topology.face_vertices[k] >= cage.topology.num_vertices)
        fail(label, "face " + std::to_string(f) + " references vertex " +
                        std::to_string(cage.topology.face_vertices[k]) + " but the file has " +
                        std::to_string(cage.topology.num_vertices) + " vertices (0-based)");
}

}  // namespace

ParsedCage parse_ply(const std::string& bytes, const std::string& name) {
  const std::string label = source_label(name, "PLY");
  const PlyHeader h = parse_ply_header(bytes, label);
  ParsedCage out;
  out.cage.name = name;
  if (h.encoding == PlyEncoding::Ascii) {
    AsciiCursor cur{bytes, h.body_offset, h.body_line, label};
    read_body(cur, h, label, out);
  } else {
    BinaryCursor cur{bytes, h.body_offset, h.encoding == PlyEncoding::BinaryBigEndian, label};
    read_body(cur, h, label, out);
  }
  return out;
}

}  // namespace cagemark::detail
