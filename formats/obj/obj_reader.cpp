// OBJ reader: v / f / t lines build the cage; every other line is left alone in the source so a
// rewrite reproduces it. Scheme comes from our own comment or OpenSubdiv's file-name prefix.
#include <cctype>

#include "core/error.h"
#include "core/limits.h"
#include "formats/cage_io.h"
#include "formats/obj/obj_tags.h"
#include "formats/parsed_cage.h"
#include "formats/text/text_scan.h"

namespace cagemark::detail {

namespace {

constexpr std::string_view kSchemeComment = "cagemark scheme:";

bool is_keyword(std::string_view t) {
  if (t.empty() || !(std::isalpha(static_cast<unsigned char>(t[0])) || t[0] == '_')) return false;
  for (char ch : t)
    if (!(std::isalnum(static_cast<unsigned char>(ch)) || ch == '_')) return false;
  return true;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

// "# cagemark scheme: loop" -> Scheme; other comments -> nullopt.
std::optional<Scheme> scheme_comment(std::string_view comment, std::size_t line,
                                     const std::string& label) {
  std::string_view body = trim(comment.substr(1));
  if (body.substr(0, kSchemeComment.size()) != kSchemeComment) return std::nullopt;
  const std::string value(trim(body.substr(kSchemeComment.size())));
  try {
    return parse_scheme(value);
  } catch (const UsageError&) {
    fail_at_line(label, line,
                 "unknown scheme " + quote(value) +
                     " in '# cagemark scheme:' comment; use catmull-clark, loop or "
                     "bilinear");
  }
}

// One `f` corner "a", "a/b", "a//c" or "a/b/c"; returns the 0-based vertex index.
std::int64_t face_corner(std::string_view t, std::size_t num_vertices, std::size_t line,
                         const std::string& label) {
  std::string_view parts[3];
  std::size_t n = 0;
  std::size_t start = 0;
  while (true) {
    const std::size_t slash = t.find('/', start);
    if (n == 3) fail_at_line(label, line, "face corner " + quote(t) + " has more than 3 '/' parts");
    parts[n++] = t.substr(start, slash == std::string_view::npos ? slash : slash - start);
    if (slash == std::string_view::npos) break;
    start = slash + 1;
  }
  const bool ok_uv = n < 2 || (parts[1].empty() ? n == 3 : parse_int(parts[1]).has_value());
  const bool ok_normal = n < 3 || parse_int(parts[2]).has_value();
  const auto v = parse_int(parts[0]);
  if (!v || !ok_uv || !ok_normal)
    fail_at_line(label, line,
                 "face corner " + quote(t) +
                     " is not of the form v, v/vt, v//vn or v/vt/vn with integer "
                     "indices");
  if (*v == 0) fail_at_line(label, line, "face uses vertex index 0; OBJ indices start at 1");
  if (*v < 0) {
    // Relative index: -1 is the last vertex defined so far.
    const std::int64_t abs = static_cast<std::int64_t>(num_vertices) + *v;
    if (abs < 0)
      fail_at_line(label, line,
                   "relative face index " + std::to_string(*v) +
                       " points before the "
                       "first vertex (only " +
                       std::to_string(num_vertices) + " vertices are defined so far)");
    return abs;
  }
  return *v - 1;
}

}  // namespace

ParsedCage parse_obj(const std::string& bytes, const std::string& name) {
  const std::string label = source_label(name, "OBJ");
  ParsedCage out;
  Cage& cage = out.cage;
  cage.name = name;
  std::vector<double> coords;
  std::vector<std::int64_t> corners;
  std::vector<std::size_t> face_lines;
  std::optional<Scheme> comment_scheme;

  LineReader reader(bytes, bom_length(bytes));
  Line line;
  std::vector<Token> tok;
  while (reader.next(line)) {
    const std::size_t bad = find_binary_byte(line.text);
    if (bad != std::string_view::npos)
      fail_at_line(label, line.number,
                   "contains the control byte " + quote(line.text.substr(bad, 1)) +
                       "; an OBJ file is text (is this a binary file with the wrong extension?)");
    split_tokens(line, tok);
    if (tok.empty()) continue;
    if (tok[0].text[0] == '#') {
      if (auto s =
              scheme_comment(line.text.substr(tok[0].offset - line.offset), line.number, label))
        comment_scheme = s;
      continue;
    }
    // A trailing "# ..." is a comment, not data.
    for (std::size_t i = 1; i < tok.size(); ++i)
      if (tok[i].text[0] == '#') {
        tok.resize(i);
        break;
      }
    if (tok.back().text.back() == '\\')
      fail_at_line(label, line.number,
                   "ends with '\\' (a line continuation), which is not supported; join the lines");
    const std::string_view kw = tok[0].text;
    if (kw == "v") {
      check_vertex_limit(label, coords.size() / 3 + 1);
      if (tok.size() < 4 || tok.size() > 8)
        fail_at_line(label, line.number,
                     "vertex line needs 'v x y z' with at most 4 extra values "
                     "(w, or r g b); it has " +
                         std::to_string(tok.size() - 1) + " values");
      for (std::size_t i = 1; i < tok.size(); ++i) {
        auto v = parse_double(tok[i].text);
        if (!v)
          fail_at_line(label, line.number,
                       "vertex value " + quote(tok[i].text) + " is not a number");
        if (i <= 3) {
          coords.push_back(*v);
          out.slots.push_back({tok[i].offset, static_cast<std::uint32_t>(tok[i].text.size()),
                               ScalarType::Float64, true, false});
        }
      }
    } else if (kw == "f") {
      if (tok.size() < 4)
        fail_at_line(label, line.number,
                     "face has " + std::to_string(tok.size() - 1) +
                         " vertices; every face needs at least 3");
      check_face_limit(label, cage.topology.face_sizes.size() + 1);
      check_face_index_limit(label, corners.size() + tok.size() - 1);
      const std::size_t nv = coords.size() / 3;
      for (std::size_t i = 1; i < tok.size(); ++i)
        corners.push_back(face_corner(tok[i].text, nv, line.number, label));
      cage.topology.face_sizes.push_back(static_cast<std::uint32_t>(tok.size() - 1));
      face_lines.push_back(line.number);
    } else if (kw == "t") {
      apply_obj_tag(tok, line.number, label, cage.tags);
    } else if (!is_keyword(kw)) {
      fail_at_line(label, line.number,
                   quote(kw) +
                       " is not an OBJ statement (expected v, f, t, "
                       "vt, vn, g, o, s, usemtl, ... or a '#' comment)");
    }
  }

  const std::size_t nv = coords.size() / 3;
  if (nv > UINT32_MAX) fail(label, "has more than 2^32-1 vertices");
  cage.topology.num_vertices = nv;
  cage.topology.face_vertices.reserve(corners.size());
  std::size_t k = 0;
  for (std::size_t f = 0; f < cage.topology.face_sizes.size(); ++f)
    for (std::uint32_t i = 0; i < cage.topology.face_sizes[f]; ++i, ++k) {
      if (corners[k] >= static_cast<std::int64_t>(nv))
        fail_at_line(label, face_lines[f],
                     "face references vertex " + std::to_string(corners[k] + 1) +
                         " but the file has " + std::to_string(nv) +
                         " vertices ('v' lines); OBJ indices are 1-based");
      cage.topology.face_vertices.push_back(static_cast<std::uint32_t>(corners[k]));
    }
  cage.positions.resize(static_cast<Eigen::Index>(nv), 3);
  for (std::size_t i = 0; i < coords.size(); ++i)
    cage.positions(static_cast<Eigen::Index>(i / 3), static_cast<Eigen::Index>(i % 3)) = coords[i];

  const auto prefix = obj_scheme_from_name(name);
  if (comment_scheme || prefix) {
    cage.tags.scheme = comment_scheme ? *comment_scheme : *prefix;
    cage.tags.scheme_given = true;
    out.scheme_from_name = !comment_scheme;
  }
  return out;
}

}  // namespace cagemark::detail

namespace cagemark {

std::optional<Scheme> obj_scheme_from_name(const std::string& name) {
  auto starts = [&](const char* p) { return name.rfind(p, 0) == 0; };
  if (starts("catmark_")) return Scheme::CatmullClark;
  if (starts("loop_")) return Scheme::Loop;
  if (starts("bilinear_")) return Scheme::Bilinear;
  return std::nullopt;
}

}  // namespace cagemark
