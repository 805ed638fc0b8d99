// PLY header parser. The header's own line ends decide where the binary body starts, so a CR-only
// header (Draco's Box.ply) must not swallow a body byte that happens to be '\n'.
#include "formats/ply/ply.h"
#include "formats/text/text_scan.h"

namespace cagemark::detail {

bool has_ply_magic(std::string_view b) {
  return b.size() >= 4 && b.substr(0, 3) == "ply" && (b[3] == '\n' || b[3] == '\r');
}

namespace {

ScalarType type_or_fail(std::string_view name, std::size_t line, const std::string& label) {
  auto t = parse_scalar_name(name);
  if (!t)
    fail_at_line(label, line,
                 "unknown PLY property type " + quote(name) +
                     "; expected char, uchar, short, ushort, int, uint, float, double "
                     "(or int8 ... float64)");
  return *t;
}

}  // namespace

PlyHeader parse_ply_header(std::string_view bytes, const std::string& label) {
  if (!has_ply_magic(bytes)) fail(label, "does not start with the PLY magic 'ply' and a line end");
  const bool cr_only = bytes[3] == '\r' && (bytes.size() < 5 || bytes[4] != '\n');
  const char eol = cr_only ? '\r' : '\n';
  PlyHeader h;
  bool have_format = false;
  std::size_t pos = 0, number = 0;
  std::vector<Token> tok;
  while (true) {
    if (pos >= bytes.size()) fail(label, "header has no 'end_header' line");
    std::size_t end = bytes.find(eol, pos);
    if (end == std::string_view::npos) end = bytes.size();
    Line line{bytes.substr(pos, end - pos), pos, ++number};
    if (!cr_only && !line.text.empty() && line.text.back() == '\r') line.text.remove_suffix(1);
    pos = end + 1;
    const std::size_t bad = find_binary_byte(line.text);
    if (bad != std::string_view::npos)
      fail_at_line(label, number,
                   "header contains the control byte " + quote(line.text.substr(bad, 1)));
    split_tokens(line, tok);
    if (number == 1) continue;  // "ply"
    if (tok.empty()) continue;
    const std::string_view kw = tok[0].text;
    if (kw == "comment" || kw == "obj_info") continue;
    if (kw == "end_header") break;
    if (kw == "format") {
      if (tok.size() != 3 || (tok[2].text != "1.0" && tok[2].text != "1"))
        fail_at_line(label, number,
                     "needs 'format <ascii|binary_little_endian|binary_big_endian> 1.0'");
      if (tok[1].text == "ascii")
        h.encoding = PlyEncoding::Ascii;
      else if (tok[1].text == "binary_little_endian")
        h.encoding = PlyEncoding::BinaryLittleEndian;
      else if (tok[1].text == "binary_big_endian")
        h.encoding = PlyEncoding::BinaryBigEndian;
      else
        fail_at_line(label, number,
                     "unknown PLY format " + quote(tok[1].text) +
                         "; expected ascii, binary_little_endian or binary_big_endian");
      have_format = true;
    } else if (kw == "element") {
      auto n = tok.size() == 3 ? parse_int(tok[2].text) : std::nullopt;
      if (!n || *n < 0)
        fail_at_line(label, number, "needs 'element <name> <count>' with a non-negative count");
      h.elements.push_back({std::string(tok[1].text), static_cast<std::uint64_t>(*n), {}});
    } else if (kw == "property") {
      if (h.elements.empty()) fail_at_line(label, number, "property declared before any element");
      PlyProperty p;
      if (tok.size() == 5 && tok[1].text == "list") {
        p.is_list = true;
        p.count_type = type_or_fail(tok[2].text, number, label);
        p.value_type = type_or_fail(tok[3].text, number, label);
        p.name = std::string(tok[4].text);
        if (!scalar_is_integer(p.count_type))
          fail_at_line(label, number,
                       "list count type must be an integer type, not " + quote(tok[2].text));
      } else if (tok.size() == 3 && tok[1].text != "list") {
        p.value_type = type_or_fail(tok[1].text, number, label);
        p.name = std::string(tok[2].text);
      } else {
        fail_at_line(label, number,
                     "needs 'property <type> <name>' or 'property list <count type> "
                     "<value type> <name>'");
      }
      h.elements.back().properties.push_back(std::move(p));
    } else {
      fail_at_line(label, number,
                   "unknown PLY header line " + quote(kw) +
                       "; expected format, element, property, comment, obj_info or "
                       "end_header");
    }
  }
  if (!have_format) fail(label, "header has no 'format' line");
  h.body_offset = std::min(pos, bytes.size());
  h.body_line = number + 1;
  return h;
}

}  // namespace cagemark::detail
