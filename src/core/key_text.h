#pragma once
/// \file key_text.h
/// The secret key from its text: a key file's bytes or an environment variable's value.
#include <string>

#include "core/prf.h"

namespace cagemark {

/// Minimum key length in bytes.
constexpr std::size_t kMinKeyBytes = 16;

/// The key bytes of `text` with trailing newlines and blanks removed; `origin` names where the
/// text came from in the UsageError thrown when fewer than kMinKeyBytes bytes remain.
Bytes key_from_text(std::string text, const std::string& origin);

/// The key held by a key file (at most 64 KiB). UsageError when it is missing or unreadable.
/// `group_readable` is set when group or others may read it.
Bytes read_key_file(const std::string& path, bool* group_readable = nullptr);

}  // namespace cagemark
