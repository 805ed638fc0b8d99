#pragma once
/// \file usda_lexer.h
/// Tokenizer for USD ASCII layers (the lexical rules of OpenUSD's sdf/textFileFormat.ll, as far
/// as a cage reader needs them). Internal to formats/usd/.
///
/// Tokens: identifiers (namespaced with ':', e.g. `primvars:st:indices`; bytes >= 0x80 are
/// accepted as identifier characters, as USD allows UTF-8 names), numbers (`-1`, `2.5e-3`,
/// `-inf`; `inf`/`nan` come as identifiers), strings ("…", '…', """…""", '''…'''), asset paths
/// (@…@, @@@…@@@), scene paths (<…>) and the punctuation `= , ; ( ) [ ] { } : & .`.
/// Skipped: whitespace, newlines, `#…` and `//…` comments to the end of the line, `/* … */`.
/// The first line must be the magic `#usda <version>`. Every failure is an InputError naming
/// the line.
#include <cstddef>
#include <string>
#include <string_view>

namespace cagemark::usd {

enum class TokKind { End, Ident, Number, String, Asset, Path, Punct };

struct Tok {
  TokKind kind = TokKind::End;
  std::string_view text;   ///< the token's bytes in the source (strings with their quotes)
  std::size_t offset = 0;  ///< byte offset of text[0] in the source
  std::size_t line = 0;    ///< 1-based line of the token's first byte
  bool is(char c) const { return kind == TokKind::Punct && text.size() == 1 && text[0] == c; }
  bool is_word(std::string_view w) const { return kind == TokKind::Ident && text == w; }
};

class Lexer {
 public:
  /// `label` prefixes every message ("<name> (USDA)"). Checks the magic line and the absence of
  /// binary bytes (InputError otherwise).
  Lexer(std::string_view source, std::string label);

  /// The next token without consuming it.
  const Tok& peek();
  /// Consumes and returns the next token.
  Tok next();
  /// Consumes the next token when it is the punctuation c.
  bool accept(char c);
  /// Consumes the punctuation c or fails with "expected <what>".
  Tok expect(char c, const char* what);

  /// Throws InputError("<label>, line <line>: <what>").
  [[noreturn]] void fail(std::size_t line, const std::string& what) const;
  /// Same, for a token: "<what>, found <token>".
  [[noreturn]] void fail_at(const Tok& t, const std::string& what) const;
  const std::string& label() const { return label_; }
  std::string_view source() const { return src_; }

 private:
  Tok scan();
  void skip_blank();
  Tok make(TokKind k, std::size_t begin, std::size_t line);
  void newline_at(std::size_t i);
  void scan_string(std::size_t line);
  void scan_delimited(char close, const char* what, std::size_t line);
  void scan_number();

  std::string_view src_;
  std::string label_;
  std::size_t pos_ = 0;
  std::size_t line_ = 1;
  Tok peek_;
  bool has_peek_ = false;
};

/// A message-friendly rendering of a token ("end of file", or the quoted text).
std::string describe(const Tok& t);

/// The value of a string token with its quotes removed and the escapes \\ \" \' \n \t \r
/// resolved (other escaped characters stand for themselves).
std::string unquote(const Tok& t);

/// Appends the shortest decimal text that USD reads back (as a double, then cast to float when
/// as_float) as exactly v; v must already be float-representable when as_float.
void append_number(std::string& out, double v, bool as_float);

/// True when s is a valid USD identifier ([A-Za-z_][A-Za-z0-9_]*, UTF-8 bytes allowed).
bool is_identifier(std::string_view s);

}  // namespace cagemark::usd
