// USDA tokenizer. Tokens are views into the source (no copies), so the parser can record the
// byte range of every number it reads for the in-place rewrite of `points`.
#include "formats/usd/usda_lexer.h"

#include <algorithm>
#include <cctype>
#include <charconv>

#include "core/error.h"
#include "formats/text/text_scan.h"

namespace cagemark::usd {

namespace {

bool ident_start(unsigned char c) { return c == '_' || std::isalpha(c) || c >= 0x80; }
bool ident_char(unsigned char c) { return ident_start(c) || std::isdigit(c); }
bool digit(char c) { return c >= '0' && c <= '9'; }

std::size_t line_of(std::string_view s, std::size_t offset) {
  return 1 + static_cast<std::size_t>(
                 std::count(s.begin(), s.begin() + static_cast<long>(offset), '\n'));
}

}  // namespace

Lexer::Lexer(std::string_view source, std::string label) : src_(source), label_(std::move(label)) {
  const std::size_t bad = detail::find_binary_byte(src_);
  if (bad != std::string_view::npos)
    fail(line_of(src_, bad), "byte " + detail::quote(src_.substr(bad, 1)) +
                                 " is not text; a .usda layer is UTF-8 text (binary USD is .usdc, "
                                 "convert it with `usdcat --out file.usda`)");
  pos_ = detail::bom_length(src_);
  // Sdf's lexer turns a `#` comment on line 1 into the magic; the parser demands "#usda ".
  if (src_.compare(pos_, 6, "#usda ") != 0 && src_.compare(pos_, 6, "#usda\t") != 0)
    fail(1, "a USD ASCII layer must start with the line '#usda 1.0'");
  while (pos_ < src_.size() && src_[pos_] != '\n' && src_[pos_] != '\r') ++pos_;
}

void Lexer::fail(std::size_t line, const std::string& what) const {
  detail::fail_at_line(label_, line, what);
}

void Lexer::fail_at(const Tok& t, const std::string& what) const {
  fail(t.line, what + ", found " + describe(t));
}

const Tok& Lexer::peek() {
  if (!has_peek_) {
    peek_ = scan();
    has_peek_ = true;
  }
  return peek_;
}

Tok Lexer::next() {
  Tok t = peek();
  has_peek_ = false;
  return t;
}

bool Lexer::accept(char c) {
  if (!peek().is(c)) return false;
  has_peek_ = false;
  return true;
}

Tok Lexer::expect(char c, const char* what) {
  if (!peek().is(c)) fail_at(peek(), std::string("expected ") + what);
  return next();
}

void Lexer::newline_at(std::size_t i) {
  // "\n", "\r\n" and a lone "\r" each end one line.
  if (src_[i] == '\n' || (src_[i] == '\r' && (i + 1 >= src_.size() || src_[i + 1] != '\n')))
    ++line_;
}

void Lexer::skip_blank() {
  while (pos_ < src_.size()) {
    const char c = src_[pos_];
    if (c == ' ' || c == '\t' || c == '\v' || c == '\f' || c == '\n' || c == '\r') {
      newline_at(pos_);
      ++pos_;
    } else if (c == '#' || (c == '/' && pos_ + 1 < src_.size() && src_[pos_ + 1] == '/')) {
      while (pos_ < src_.size() && src_[pos_] != '\n' && src_[pos_] != '\r') ++pos_;
    } else if (c == '/' && pos_ + 1 < src_.size() && src_[pos_ + 1] == '*') {
      const std::size_t start_line = line_;
      const std::size_t end = src_.find("*/", pos_ + 2);
      if (end == std::string_view::npos) fail(start_line, "unterminated /* comment");
      for (std::size_t i = pos_; i < end; ++i) newline_at(i);
      pos_ = end + 2;
    } else {
      return;
    }
  }
}

Tok Lexer::make(TokKind k, std::size_t begin, std::size_t line) {
  Tok t;
  t.kind = k;
  t.text = src_.substr(begin, pos_ - begin);
  t.offset = begin;
  t.line = line;
  return t;
}

void Lexer::scan_string(std::size_t line) {
  const char q = src_[pos_];
  const bool triple = src_.compare(pos_, 3, std::string(3, q)) == 0;
  pos_ += triple ? 3 : 1;
  while (pos_ < src_.size()) {
    const char c = src_[pos_];
    if (c == '\\' && pos_ + 1 < src_.size()) {
      newline_at(pos_ + 1);
      pos_ += 2;
      continue;
    }
    if (c == q && (!triple || src_.compare(pos_, 3, std::string(3, q)) == 0)) {
      pos_ += triple ? 3 : 1;
      return;
    }
    if (c == '\n' || c == '\r') {
      if (!triple)
        fail(line,
             "unterminated string (a quoted string ends on its own line; multi-line "
             "strings use triple quotes)");
      newline_at(pos_);
    }
    ++pos_;
  }
  fail(line, "unterminated string");
}

void Lexer::scan_delimited(char close, const char* what, std::size_t line) {
  // @@@…@@@ asset paths may contain a single '@'.
  if (close == '@' && src_.compare(pos_, 3, "@@@") == 0) {
    const std::size_t end = src_.find("@@@", pos_ + 3);
    if (end == std::string_view::npos ||
        src_.substr(pos_, end - pos_).find('\n') != std::string_view::npos)
      fail(line, std::string("unterminated ") + what);
    pos_ = end + 3;
    return;
  }
  for (std::size_t i = pos_ + 1; i < src_.size(); ++i) {
    if (src_[i] == close) {
      pos_ = i + 1;
      return;
    }
    if (src_[i] == '\n' || src_[i] == '\r') break;
  }
  fail(line, std::string("unterminated ") + what + " (it must end on the same line)");
}

void Lexer::scan_number() {
  if (src_[pos_] == '-' || src_[pos_] == '+') ++pos_;
  if (src_.compare(pos_, 3, "inf") == 0) {
    pos_ += 3;
    return;
  }
  while (pos_ < src_.size() && digit(src_[pos_])) ++pos_;
  if (pos_ < src_.size() && src_[pos_] == '.') {
    ++pos_;
    while (pos_ < src_.size() && digit(src_[pos_])) ++pos_;
  }
  if (pos_ < src_.size() && (src_[pos_] == 'e' || src_[pos_] == 'E')) {
    std::size_t j = pos_ + 1;
    if (j < src_.size() && (src_[j] == '-' || src_[j] == '+')) ++j;
    if (j < src_.size() && digit(src_[j])) {
      pos_ = j;
      while (pos_ < src_.size() && digit(src_[pos_])) ++pos_;
    }
  }
}

Tok Lexer::scan() {
  skip_blank();
  const std::size_t begin = pos_;
  const std::size_t line = line_;
  if (pos_ >= src_.size()) return make(TokKind::End, begin, line);
  const char c = src_[pos_];
  const auto at = [&](std::size_t i) { return pos_ + i < src_.size() ? src_[pos_ + i] : '\0'; };
  if (c == '"' || c == '\'') {
    scan_string(line);
    return make(TokKind::String, begin, line);
  }
  if (c == '@') {
    scan_delimited('@', "asset path @...@", line);
    return make(TokKind::Asset, begin, line);
  }
  if (c == '<') {
    scan_delimited('>', "scene path <...>", line);
    return make(TokKind::Path, begin, line);
  }
  if (ident_start(static_cast<unsigned char>(c))) {
    while (true) {
      while (pos_ < src_.size() && ident_char(static_cast<unsigned char>(src_[pos_]))) ++pos_;
      if (at(0) == ':' && ident_start(static_cast<unsigned char>(at(1)))) {
        ++pos_;
        continue;
      }
      break;
    }
    return make(TokKind::Ident, begin, line);
  }
  const bool signed_number =
      (c == '-' || c == '+') &&
      (digit(at(1)) || (at(1) == '.' && digit(at(2))) || src_.compare(pos_ + 1, 3, "inf") == 0);
  if (digit(c) || (c == '.' && digit(at(1))) || signed_number) {
    scan_number();
    return make(TokKind::Number, begin, line);
  }
  if (std::string_view("=,;()[]{}:&.").find(c) != std::string_view::npos) {
    ++pos_;
    return make(TokKind::Punct, begin, line);
  }
  fail(line, "unexpected character " + detail::quote(src_.substr(pos_, 1)));
}

std::string describe(const Tok& t) {
  if (t.kind == TokKind::End) return "the end of the file";
  return detail::quote(t.text);
}

std::string unquote(const Tok& t) {
  std::string_view s = t.text;
  const std::size_t q = s.size() >= 6 && s.compare(0, 3, std::string(3, s[0])) == 0 ? 3 : 1;
  s = s.substr(q, s.size() - 2 * q);
  std::string out;
  out.reserve(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] != '\\' || i + 1 >= s.size()) {
      out += s[i];
      continue;
    }
    const char e = s[++i];
    out += e == 'n' ? '\n' : e == 't' ? '\t' : e == 'r' ? '\r' : e;
  }
  return out;
}

void append_number(std::string& out, double v, bool as_float) {
  char buf[64];
  if (!as_float) {
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    out.append(buf, r.ptr);
    return;
  }
  const float f = static_cast<float>(v);
  auto r = std::to_chars(buf, buf + sizeof buf, f);
  double back = 0;
  std::from_chars(buf, r.ptr, back);
  // The shortest float text could in principle sit so near a float rounding boundary that
  // USD's decimal -> double -> float path lands elsewhere; the double's own text never does.
  if (static_cast<float>(back) != f)
    r = std::to_chars(buf, buf + sizeof buf, static_cast<double>(f));
  out.append(buf, r.ptr);
}

bool is_identifier(std::string_view s) {
  if (s.empty() || !ident_start(static_cast<unsigned char>(s[0]))) return false;
  return std::all_of(s.begin(), s.end(),
                     [](char c) { return ident_char(static_cast<unsigned char>(c)); });
}

}  // namespace cagemark::usd
