#pragma once
/// \file text_scan.h
/// Line and token scanning over an in-memory text source, with byte offsets (for in-place
/// rewrites) and 1-based line numbers (for messages). Shared by the OBJ, OFF and ASCII PLY readers.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace cagemark::detail {

/// One line of the source without its end-of-line bytes ("\n", "\r\n" or a lone "\r").
struct Line {
  std::string_view text;
  std::size_t offset = 0;  ///< byte offset of text[0] in the source
  std::size_t number = 0;  ///< 1-based line number
};

/// A whitespace-separated token and its byte offset in the source.
struct Token {
  std::string_view text;
  std::size_t offset = 0;
};

/// Iterates the lines of source from byte `start` (line numbers count from first_line).
class LineReader {
 public:
  explicit LineReader(std::string_view source, std::size_t start = 0, std::size_t first_line = 1);
  /// Next line; false at the end of the source.
  bool next(Line& line);
  /// Byte offset just after the last line returned (after its end-of-line bytes).
  std::size_t position() const { return pos_; }

 private:
  std::string_view src_;
  std::size_t pos_;
  std::size_t line_;
};

/// Splits a line into tokens separated by spaces, tabs, \v or \f (out is cleared first).
void split_tokens(const Line& line, std::vector<Token>& out);

/// Whole-token decimal parse (std::from_chars, plus a leading '+', "inf"/"nan" in any case).
/// Overflow gives ±infinity and underflow ±0, so non-finite input is refused by validation with
/// its own message. nullopt when the token is not a number.
std::optional<double> parse_double(std::string_view token);
/// Whole-token decimal integer (optional sign); nullopt when not an integer or out of int64 range.
std::optional<std::int64_t> parse_int(std::string_view token);

/// Offset of the first byte that a text format must not contain (NUL and other C0 controls but
/// \t \n \v \f \r, and DEL), or npos. A cheap test that a "text" file is not binary garbage.
std::size_t find_binary_byte(std::string_view text);

/// The token for a message: quoted, cut to 40 characters, non-printable bytes as \xHH.
std::string quote(std::string_view token);

/// Prefix for messages: "<name> (<FORMAT>)".
std::string source_label(const std::string& name, const char* format);
/// Throws InputError("<label>, line <n>: <what>").
[[noreturn]] void fail_at_line(const std::string& label, std::size_t line, const std::string& what);
/// Throws InputError("<label>: <what>").
[[noreturn]] void fail(const std::string& label, const std::string& what);

/// Skips a UTF-8 byte-order mark: returns 3 when source starts with one, else 0.
std::size_t bom_length(std::string_view source);

}  // namespace cagemark::detail
