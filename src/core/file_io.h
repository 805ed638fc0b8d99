#pragma once
/// \file file_io.h
/// Whole-file reads with a size limit, and atomic writes (temporary file in the same folder +
/// fsync + rename), so a crash or kill mid-write leaves either the old file or the new one.
#include <cstddef>
#include <string>

namespace cagemark {

/// Default upper bound on any input file (bytes): 2 GiB.
constexpr std::size_t kDefaultMaxFileBytes = std::size_t(2) << 30;

/// Reads a whole file; InputError if missing/unreadable or larger than max_bytes.
std::string read_file(const std::string& path, std::size_t max_bytes = kDefaultMaxFileBytes);

/// Writes bytes to path atomically; OutputError on failure (the temporary file is removed).
void write_file_atomic(const std::string& path, const std::string& bytes);

/// Writes a new file atomically with permission bits `mode` (e.g. 0600 for private keys): the
/// bytes go to a temporary file in the same folder (created 0600), fsynced, then linked to
/// `path`, which fails when `path` exists — an existing file is never replaced. OutputError
/// (naming the existing file) when it exists or cannot be written.
void write_file_new(const std::string& path, const std::string& bytes, unsigned mode);

/// True when both paths name the same existing file (same device and inode), or are equal
/// after lexical normalisation when one does not exist yet.
bool same_file(const std::string& a, const std::string& b);

}  // namespace cagemark
