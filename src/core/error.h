#pragma once
/// \file error.h
/// The one error model of cagemark: a small typed exception hierarchy. Every failure that a
/// user can cause is one of these, with a message that says what was wrong and what is needed.
/// "No watermark found" is never an error: it is a verification result with numbers.
/// The CLI maps each type to a distinct, documented process exit code.
#include <stdexcept>
#include <string>

namespace cagemark {

/// Process exit codes (documented in the README and `cagemark --help`).
enum class ExitCode : int {
  Ok = 0,           ///< success; for `verify`: the mark was detected
  NotDetected = 1,  ///< `verify` ran and found no mark (not an error)
  Usage = 2,        ///< bad command line
  Input = 3,        ///< an input file is unreadable, malformed, or holds an invalid cage
  Record = 4,       ///< the reference record is missing, tampered, of another key or version
  Capacity = 5,     ///< the cage is too small for the requested payload / code
  Output = 6,       ///< an output could not be written (nothing partial is left behind)
  Internal = 7,     ///< a bug or a numerical failure (e.g. an eigensolver did not converge)
};

class Error : public std::runtime_error {
 public:
  Error(ExitCode code, const std::string& message) : std::runtime_error(message), code_(code) {}
  ExitCode code() const noexcept { return code_; }

 private:
  ExitCode code_;
};

struct UsageError : Error {
  explicit UsageError(const std::string& m) : Error(ExitCode::Usage, m) {}
};
struct InputError : Error {
  explicit InputError(const std::string& m) : Error(ExitCode::Input, m) {}
};
struct RecordError : Error {
  explicit RecordError(const std::string& m) : Error(ExitCode::Record, m) {}
};
/// The record was made with another key (its key id differs from the caller's): under this key
/// no mark can be shown, so `verify` reports "not detected" with the reason, not an error.
struct ForeignKeyError : RecordError {
  explicit ForeignKeyError(const std::string& m) : RecordError(m) {}
};
struct CapacityError : Error {
  explicit CapacityError(const std::string& m) : Error(ExitCode::Capacity, m) {}
};
struct OutputError : Error {
  explicit OutputError(const std::string& m) : Error(ExitCode::Output, m) {}
};
struct InternalError : Error {
  explicit InternalError(const std::string& m) : Error(ExitCode::Internal, m) {}
};

/// Short name of an exit code ("input", "record", ...), used in JSON error reports.
const char* exit_code_name(ExitCode code) noexcept;

}  // namespace cagemark
