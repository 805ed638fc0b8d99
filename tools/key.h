#pragma once
/// \file key.h
/// Where the secret key comes from: `--key-file PATH` or the CAGEMARK_KEY environment variable,
/// never a plain command-line value (it would show in `ps` and shell history). Keys are never
/// printed, logged, or written into records — only their key id (record/record.h).
#include <ostream>
#include <string>

#include "core/key_text.h"
#include "core/prf.h"

namespace cagemark {

/// Loads the key: the file's bytes with trailing newlines/whitespace removed, or the
/// environment variable's value. Warns on `warn` when the key file is readable by group/others.
/// UsageError when neither is given, the file is unreadable, or the key is shorter than 16 bytes.
Bytes load_key(const std::string& key_file, std::ostream& warn);

}  // namespace cagemark
