// OFF reader and writer. OFF is read line by line (one vertex or face per line, as every common
// writer emits it) so that extra values on a line (colours, normals) stay verbatim on rewrite.
#include <string>

#include "core/limits.h"
#include "formats/parsed_cage.h"
#include "formats/text/text_scan.h"
#include "mesh/mesh.h"

namespace cagemark::detail {

namespace {

// Reads the next line that has tokens after '#' comments are cut; false at the end.
bool next_content(LineReader& r, Line& line, std::vector<Token>& tok, const std::string& label) {
  while (r.next(line)) {
    const std::size_t bad = find_binary_byte(line.text);
    if (bad != std::string_view::npos)
      fail_at_line(label, line.number,
                   "contains the control byte " + quote(line.text.substr(bad, 1)) +
                       "; only ASCII OFF is supported (binary OFF is not)");
    const std::size_t hash = line.text.find('#');
    if (hash != std::string_view::npos) line.text = line.text.substr(0, hash);
    split_tokens(line, tok);
    if (!tok.empty()) return true;
  }
  return false;
}

// True when k is an OFF header keyword, [ST][C][N][4][n]OFF; refusal is set for the 4D and
// n-dimensional variants, which are recognised but cannot hold a 3D cage.
bool is_off_keyword(std::string_view k, std::string& refusal) {
  if (k.size() < 3 || k.substr(k.size() - 3) != "OFF") return false;
  std::string_view p = k.substr(0, k.size() - 3);
  if (p.substr(0, 2) == "ST") p.remove_prefix(2);
  if (!p.empty() && p[0] == 'C') p.remove_prefix(1);
  if (!p.empty() && p[0] == 'N') p.remove_prefix(1);
  bool dim = false;
  if (!p.empty() && (p[0] == '4' || p[0] == 'n')) {
    dim = true;
    p.remove_prefix(1);
  }
  if (!p.empty() && p[0] == 'n') {
    dim = true;
    p.remove_prefix(1);
  }
  if (!p.empty()) return false;
  if (dim)
    refusal = "'" + std::string(k) +
              "' (4D or n-dimensional OFF) is not supported; a cage needs 3D 'OFF'";
  return true;
}

std::uint64_t count_value(const Token& t, const char* what, std::size_t line,
                          const std::string& label) {
  auto v = parse_int(t.text);
  if (!v || *v < 0)
    fail_at_line(
        label, line,
        std::string("the ") + what + " count " + quote(t.text) + " is not a non-negative integer");
  return static_cast<std::uint64_t>(*v);
}

}  // namespace

ParsedCage parse_off(const std::string& bytes, const std::string& name) {
  const std::string label = source_label(name, "OFF");
  ParsedCage out;
  Cage& cage = out.cage;
  cage.name = name;
  LineReader reader(bytes, bom_length(bytes));
  Line line;
  std::vector<Token> tok;

  if (!next_content(reader, line, tok, label))
    fail(label, "is empty; an OFF file starts with 'OFF'");
  std::string refusal;
  if (!is_off_keyword(tok[0].text, refusal))
    fail_at_line(label, line.number,
                 "starts with " + quote(tok[0].text) + ", not 'OFF' (or COFF, NOFF, ...)");
  if (!refusal.empty()) fail_at_line(label, line.number, refusal);
  std::size_t first = 1;
  if (tok.size() > 1 && tok[1].text == "BINARY")
    fail_at_line(label, line.number,
                 "binary OFF is not supported; convert it to ASCII OFF, OBJ or PLY");
  if (tok.size() == 1) {  // counts on their own line
    if (!next_content(reader, line, tok, label))
      fail(label, "ends before the vertex/face counts line");
    first = 0;
  }
  if (tok.size() - first < 2 || tok.size() - first > 3)
    fail_at_line(label, line.number, "needs the counts '<vertices> <faces> [<edges>]'");
  const std::uint64_t nv = count_value(tok[first], "vertex", line.number, label);
  const std::uint64_t nf = count_value(tok[first + 1], "face", line.number, label);
  // Every vertex line takes at least 6 bytes ("0 0 0\n"): a larger count cannot be backed by the
  // file, so refuse it before allocating anything for it.
  const std::size_t left = bytes.size() - reader.position();
  if (nv > left / 6 + 1 || nv > UINT32_MAX)
    fail_at_line(label, line.number,
                 "declares " + std::to_string(nv) + " vertices but only " + std::to_string(left) +
                     " bytes follow");
  if (nf > left / 6 + 1)
    fail_at_line(label, line.number,
                 "declares " + std::to_string(nf) + " faces but only " + std::to_string(left) +
                     " bytes follow");
  check_vertex_limit(label, nv);
  check_face_limit(label, nf);

  cage.topology.num_vertices = nv;
  cage.positions.resize(static_cast<Eigen::Index>(nv), 3);
  out.slots.reserve(nv * 3);
  for (std::uint64_t i = 0; i < nv; ++i) {
    if (!next_content(reader, line, tok, label))
      fail(label, "ends after " + std::to_string(i) + " of the " + std::to_string(nv) +
                      " declared vertices");
    if (tok.size() < 3)
      fail_at_line(label, line.number,
                   "vertex line needs 'x y z'; it has " + std::to_string(tok.size()) + " values");
    for (int c = 0; c < 3; ++c) {
      auto v = parse_double(tok[c].text);
      if (!v)
        fail_at_line(label, line.number,
                     "vertex coordinate " + quote(tok[c].text) + " is not a number");
      cage.positions(static_cast<Eigen::Index>(i), c) = *v;
      out.slots.push_back({tok[c].offset, static_cast<std::uint32_t>(tok[c].text.size()),
                           ScalarType::Float64, true, false});
    }
  }
  for (std::uint64_t f = 0; f < nf; ++f) {
    if (!next_content(reader, line, tok, label))
      fail(label,
           "ends after " + std::to_string(f) + " of the " + std::to_string(nf) + " declared faces");
    auto n = parse_int(tok[0].text);
    if (!n || *n < 3)
      fail_at_line(label, line.number,
                   "face line must start with its vertex count (>= 3), not " + quote(tok[0].text));
    if (static_cast<std::uint64_t>(*n) > tok.size() - 1)
      fail_at_line(label, line.number,
                   "face declares " + std::to_string(*n) + " vertices but lists " +
                       std::to_string(tok.size() - 1));
    check_face_index_limit(label,
                           cage.topology.face_vertices.size() + static_cast<std::size_t>(*n));
    for (std::int64_t k = 1; k <= *n; ++k) {
      auto v = parse_int(tok[k].text);
      if (!v || *v < 0 || static_cast<std::uint64_t>(*v) >= nv)
        fail_at_line(label, line.number,
                     "face vertex " + quote(tok[k].text) + " is not an index in [0, " +
                         std::to_string(nv) + "); OFF indices are 0-based");
      cage.topology.face_vertices.push_back(static_cast<std::uint32_t>(*v));
    }
    cage.topology.face_sizes.push_back(static_cast<std::uint32_t>(*n));
  }
  return out;
}

std::string write_off(const Cage& cage) {
  const auto& t = cage.topology;
  std::string out = "OFF\n" + std::to_string(t.num_vertices) + ' ' + std::to_string(t.num_faces()) +
                    ' ' + std::to_string(unique_edges(t).size()) + '\n';
  for (Eigen::Index i = 0; i < cage.positions.rows(); ++i) {
    for (int c = 0; c < 3; ++c) {
      if (c) out += ' ';
      append_shortest(out, cage.positions(i, c));
    }
    out += '\n';
  }
  std::size_t k = 0;
  for (std::size_t f = 0; f < t.num_faces(); ++f) {
    out += std::to_string(t.face_sizes[f]);
    for (std::uint32_t i = 0; i < t.face_sizes[f]; ++i, ++k)
      out += ' ' + std::to_string(t.face_vertices[k]);
    out += '\n';
  }
  return out;
}

}  // namespace cagemark::detail
