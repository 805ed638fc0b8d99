#include "formats/text/text_scan.h"

#include <cctype>
#include <charconv>
#include <cmath>
#include <limits>

#include "core/error.h"

namespace cagemark::detail {

LineReader::LineReader(std::string_view source, std::size_t start, std::size_t first_line)
    : src_(source), pos_(start), line_(first_line) {}

bool LineReader::next(Line& line) {
  if (pos_ >= src_.size()) return false;
  std::size_t end = pos_;
  while (end < src_.size() && src_[end] != '\n' && src_[end] != '\r') ++end;
  line.text = src_.substr(pos_, end - pos_);
  line.offset = pos_;
  line.number = line_++;
  // A lone CR is a line end too (old Mac files, Draco's Box.ply); CRLF counts once.
  if (end < src_.size()) {
    if (src_[end] == '\r' && end + 1 < src_.size() && src_[end + 1] == '\n') ++end;
    ++end;
  }
  pos_ = end;
  return true;
}

namespace {
bool is_space(char c) { return c == ' ' || c == '\t' || c == '\v' || c == '\f'; }

bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(a[i])) !=
        std::tolower(static_cast<unsigned char>(b[i])))
      return false;
  return true;
}
}  // namespace

void split_tokens(const Line& line, std::vector<Token>& out) {
  out.clear();
  const std::string_view s = line.text;
  std::size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && is_space(s[i])) ++i;
    if (i >= s.size()) break;
    std::size_t j = i;
    while (j < s.size() && !is_space(s[j])) ++j;
    out.push_back({s.substr(i, j - i), line.offset + i});
    i = j;
  }
}

std::optional<double> parse_double(std::string_view t) {
  bool negative = false;
  std::string_view body = t;
  // from_chars takes no leading '+'; OBJ writers emit "+inf" and "+1.5".
  if (!body.empty() && (body[0] == '+' || body[0] == '-')) {
    negative = body[0] == '-';
    body.remove_prefix(1);
  }
  if (body.empty() || body[0] == '+' || body[0] == '-') return std::nullopt;
  if (iequals(body, "inf") || iequals(body, "infinity"))
    return negative ? -std::numeric_limits<double>::infinity()
                    : std::numeric_limits<double>::infinity();
  if (iequals(body, "nan") || iequals(body, "nan(ind)") || iequals(body, "nan(snan)"))
    return std::numeric_limits<double>::quiet_NaN();
  double v = 0;
  auto res = std::from_chars(body.data(), body.data() + body.size(), v, std::chars_format::general);
  if (res.ptr != body.data() + body.size()) return std::nullopt;
  if (res.ec == std::errc::result_out_of_range) {
    // Overflow or underflow: tell them apart by the exponent's sign.
    const auto e = body.find_first_of("eE");
    const bool tiny = e != std::string_view::npos && e + 1 < body.size() && body[e + 1] == '-';
    v = tiny ? 0.0 : std::numeric_limits<double>::infinity();
  } else if (res.ec != std::errc()) {
    return std::nullopt;
  }
  return negative ? -v : v;
}

std::optional<std::int64_t> parse_int(std::string_view t) {
  if (!t.empty() && t[0] == '+') t.remove_prefix(1);
  if (t.empty()) return std::nullopt;
  std::int64_t v = 0;
  auto res = std::from_chars(t.data(), t.data() + t.size(), v, 10);
  if (res.ec != std::errc() || res.ptr != t.data() + t.size()) return std::nullopt;
  return v;
}

std::size_t find_binary_byte(std::string_view s) {
  for (std::size_t i = 0; i < s.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if ((c < 0x20 && c != '\t' && c != '\n' && c != '\v' && c != '\f' && c != '\r') || c == 0x7f)
      return i;
  }
  return std::string_view::npos;
}

std::string quote(std::string_view t) {
  static const char* hex = "0123456789abcdef";
  std::string q = "'";
  const std::size_t n = std::min<std::size_t>(t.size(), 40);
  for (std::size_t i = 0; i < n; ++i) {
    const unsigned char c = static_cast<unsigned char>(t[i]);
    if (c >= 0x20 && c < 0x7f) {
      q += static_cast<char>(c);
    } else {
      q += "\\x";
      q += hex[c >> 4];
      q += hex[c & 15];
    }
  }
  if (t.size() > n) q += "...";
  q += "'";
  return q;
}

std::string source_label(const std::string& name, const char* format) {
  return (name.empty() ? std::string("<unnamed>") : name) + " (" + format + ")";
}

void fail_at_line(const std::string& label, std::size_t line, const std::string& what) {
  throw InputError(label + ", line " + std::to_string(line) + ": " + what);
}

void fail(const std::string& label, const std::string& what) {
  throw InputError(label + ": " + what);
}

std::size_t bom_length(std::string_view s) {
  return s.size() >= 3 && s[0] == '\xEF' && s[1] == '\xBB' && s[2] == '\xBF' ? 3 : 0;
}

}  // namespace cagemark::detail
