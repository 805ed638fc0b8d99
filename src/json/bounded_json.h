#pragma once
/// \file bounded_json.h
/// One linear, bounded pass over untrusted JSON text, shared by the record reader and the glTF
/// guard: it runs before anything builds a document from the text, so nesting, size and
/// duplicate keys are refused in time and memory linear in the input.
///
/// The pass is nlohmann's SAX parser with a handler that keeps only a stack of open containers
/// (the keys of each open object, for duplicates) — never a document. On request it also writes
/// the canonical text of the document (what nlohmann's compact `dump()` of the parsed document
/// gives: object members sorted by key, numbers and strings as its serializer writes them), so
/// a MAC over that text can be checked before the document is built, and it returns the scalar
/// values found at a few object-key paths (a record's format, version, key id, MAC).
///
/// A refusal is a result (JsonScan::refusal), not an exception: each caller turns it into its
/// own error (a record refusal, exit 4; an input error, exit 3) with its own wording.
#include <cstddef>
#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace cagemark {

/// Limits and products of one scan.
struct JsonScanOptions {
  /// Deepest nesting accepted (1 = a flat object or array). Deeper: Refusal::Depth.
  std::size_t max_depth = 64;
  /// Most values (scalars, arrays and objects) accepted; bounds the document a caller builds
  /// afterwards (a nlohmann value costs 16 bytes, an empty object ~80).
  std::size_t max_values = SIZE_MAX;
  /// Refuse an object that names a key twice (parsers disagree on which value wins; RFC 8259
  /// says names SHOULD be unique, glTF 2.0 says they must be).
  bool refuse_duplicate_keys = true;
  /// Write JsonScan::canonical.
  bool canonical = false;
  /// Members of the root object left out of the canonical text (a record's "mac", and its
  /// signature and timestamp token, which the MAC does not cover).
  std::vector<std::string> canonical_skip_root_keys;
  /// Bytes the canonical text starts with (a MAC's domain label: the text is then MACed as it
  /// is, without a copy).
  std::string canonical_prefix;
  /// Canonical text longer than this is refused (Refusal::Canonical): numbers can grow when
  /// written canonically ("1e14" is "100000000000000.0"), so the text is bounded on its own.
  std::size_t max_canonical_bytes = SIZE_MAX;
  /// Object-key paths (from the root) whose scalar values are returned in JsonScan::captured.
  std::vector<std::vector<std::string>> capture;
};

/// Why a text was refused.
struct JsonRefusal {
  enum class Kind { Syntax, Depth, DuplicateKey, Values, Canonical } kind = Kind::Syntax;
  std::string detail;     ///< the parser's message, the duplicated key, ...
  std::string where;      ///< JSON pointer of the offending object or value ("" = root)
  std::size_t count = 0;  ///< depth or value count reached (Depth, Values, Canonical)
};

struct JsonScan {
  std::optional<JsonRefusal> refusal;  ///< set when the text was refused
  std::size_t values = 0;              ///< values seen (up to the refusal)
  std::size_t depth = 0;               ///< deepest nesting seen
  bool root_is_object = false;
  std::string canonical;  ///< canonical_prefix + the text, when requested and not refused
  /// capture path joined with '/' -> its scalar value (only scalars; paths through arrays
  /// are not followed).
  std::map<std::string, nlohmann::json> captured;
};

/// The scan of `text` (see the file comment). Linear time; memory: the canonical text (when
/// asked for), the keys of the open objects and the nesting stack. The canonical text equals
/// `nlohmann::json::parse(text).dump()` (without the skipped root member) for every text the
/// scan accepts — tests/test_json.cpp and the record fuzz target check it.
JsonScan scan_json(std::string_view text, const JsonScanOptions& options);

}  // namespace cagemark
