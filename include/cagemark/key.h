#pragma once
/// \file key.h
/// The secret watermark key.
#include <cstdint>
#include <string>
#include <vector>

namespace cagemark::api {

/// A secret key: at least 16 bytes. Never printed, logged or stored (records carry its key id).
struct Key {
  std::vector<std::uint8_t> bytes;

  /// The bytes of a key file with trailing newlines and blanks removed (as `--key-file`).
  /// Error (exit code 2) when the file is unreadable or shorter than 16 bytes.
  static Key from_file(const std::string& path);
  /// A key given as text (its bytes). Error (exit code 2) when shorter than 16 bytes.
  static Key from_text(const std::string& text);
};

/// The public identifier of a key (16 hex digits), as records and `registry list` show it.
std::string key_id(const Key& key);

}  // namespace cagemark::api
