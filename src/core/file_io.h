#pragma once
/// \file file_io.h
/// Whole-file reads with a size limit, and atomic writes (temporary file in the same folder +
/// fsync + rename), so a crash or kill mid-write leaves either the old file or the new one;
/// the permissions outputs get, and the files (key, inputs) no output may be.
#include <cstddef>
#include <string>

namespace cagemark {

/// Default upper bound on any input file (bytes): 2 GiB.
constexpr std::size_t kDefaultMaxFileBytes = std::size_t(2) << 30;

/// Reads a whole file; InputError if missing/unreadable or larger than max_bytes.
std::string read_file(const std::string& path, std::size_t max_bytes = kDefaultMaxFileBytes);

/// Who may read a file cagemark writes. The process umask always applies; nothing is widened.
enum class FileAccess {
  Umask,    ///< 0666 minus the umask, as any program creates files: assets, reports, JSONL
  Private,  ///< 0600 minus the umask: records and registries, which hold the original cages
};

/// The process umask, read without changing it (Linux: /proc/self/status).
unsigned process_umask();

/// Writes bytes to path atomically, with the permissions `access` gives; OutputError on
/// failure (the temporary file is removed); UsageError when `path` is a protected file
/// (check_output_path).
void write_file_atomic(const std::string& path, const std::string& bytes,
                       FileAccess access = FileAccess::Umask);

/// Writes a new file atomically with permission bits `mode` (e.g. 0600 for private keys): the
/// bytes go to a temporary file in the same folder (created 0600), fsynced, then linked to
/// `path`, which fails when `path` exists — an existing file is never replaced. OutputError
/// (naming the existing file) when it exists or cannot be written.
void write_file_new(const std::string& path, const std::string& bytes, unsigned mode);

/// True when both paths name the same existing file (same device and inode), or are equal
/// after lexical normalisation when one does not exist yet.
bool same_file(const std::string& a, const std::string& b);

/// Files no output may be, replace or alias: while a FileProtection is alive (the CLI holds one
/// per command), protect_file() records the key file and every input by device and inode, and
/// check_output_path() — called by write_file_atomic, by embed before it renames its staged
/// files into place and by the registry before it creates a file — refuses an output path that
/// is one of them, a hard link to one or a symbolic link to one. Without a FileProtection
/// (library use) nothing is recorded. Thread-safe.
class FileProtection {
 public:
  FileProtection();
  ~FileProtection();
  FileProtection(const FileProtection&) = delete;
  FileProtection& operator=(const FileProtection&) = delete;
};

/// Roles of protected files, as messages name them.
constexpr const char* kKeyFileRole = "the key file";
constexpr const char* kInputRole = "an input";

/// Records `path` (when it exists) as protected; `role` names it in messages ("the key file",
/// "an input").
void protect_file(const std::string& path, const std::string& role);
/// The role of the protected file `path` is (or links to), or "" when none.
std::string protected_role(const std::string& path);
/// UsageError "output 'P' is the key file (or a link to it)..." when `path` is protected.
void check_output_path(const std::string& path);

}  // namespace cagemark
