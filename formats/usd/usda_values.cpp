// List values of the Mesh attributes. Lists grow only as tokens arrive, so memory is bounded by
// the file's size; no count stated in the file is ever used to allocate.
#include "formats/usd/usda_values.h"

#include <cmath>
#include <limits>
#include <optional>

#include "formats/text/text_scan.h"

namespace cagemark::usd {

namespace {

/// After an element of a list: ',' or the closing ']' (which is not consumed).
void list_separator(Lexer& lx, const std::string& attr) {
  if (lx.accept(',')) return;
  if (!lx.peek().is(']'))
    lx.fail_at(lx.peek(), "expected ',' or ']' in the list of '" + attr + "'");
}

double number(Lexer& lx, const Tok& n, const std::string& attr) {
  std::optional<double> v;
  if (n.kind == TokKind::Number || n.is_word("inf") || n.is_word("nan"))
    v = detail::parse_double(n.text);
  if (!v) lx.fail_at(n, "expected a number in '" + attr + "'");
  return *v;
}

void open_list(Lexer& lx, const std::string& attr) {
  lx.expect('[', ("'[' to open the list of '" + attr + "'").c_str());
}

}  // namespace

double as_stored_float(double v) {
  if (std::isfinite(v) && std::abs(v) > static_cast<double>(std::numeric_limits<float>::max()))
    return std::copysign(std::numeric_limits<double>::infinity(), v);
  return static_cast<double>(static_cast<float>(v));
}

void read_int_list(Lexer& lx, const std::string& attr, std::vector<std::int64_t>& out) {
  open_list(lx, attr);
  while (!lx.accept(']')) {
    const Tok n = lx.next();
    std::optional<std::int64_t> v;
    if (n.kind == TokKind::Number) v = detail::parse_int(n.text);
    if (!v) lx.fail_at(n, "expected an integer in '" + attr + "'");
    out.push_back(*v);
    list_separator(lx, attr);
  }
}

void read_float_list(Lexer& lx, const std::string& attr, bool as_float, std::vector<double>& out) {
  open_list(lx, attr);
  while (!lx.accept(']')) {
    const double v = number(lx, lx.next(), attr);
    out.push_back(as_float ? as_stored_float(v) : v);
    list_separator(lx, attr);
  }
}

void read_point_list(Lexer& lx, RawPoints& points) {
  const bool as_float = points.type == ScalarType::Float32;
  open_list(lx, "points");
  while (!lx.accept(']')) {
    lx.expect('(', "'(' to open a point (x, y, z) in 'points'");
    for (int k = 0; k < 3; ++k) {
      const Tok n = lx.next();
      const double v = number(lx, n, "points");
      // USD parses the text as double and stores it as the declared float: so do we.
      points.values.push_back(as_float ? as_stored_float(v) : v);
      CoordinateSlot s;
      s.offset = n.offset;
      s.length = static_cast<std::uint32_t>(n.text.size());
      s.type = points.type;
      s.text = true;
      points.slots.push_back(s);
      if (k < 2) lx.expect(',', "',' between the coordinates of a point (x, y, z)");
    }
    lx.accept(',');
    lx.expect(')', "')' after the 3 coordinates of a point");
    list_separator(lx, "points");
  }
}

}  // namespace cagemark::usd
