#pragma once
/// \file error.h
/// The one exception type of the public API.
#include <stdexcept>
#include <string>

namespace cagemark::api {

/// A failure the caller can act on. exit_code() is the CLI's exit code for the same failure:
/// 2 usage (bad argument), 3 bad input file or invalid cage, 4 record refused (not a record,
/// tampered, another key, newer version, different basis), 5 cage too small for the payload or
/// self-check failed, 6 output not written (nothing partial is left), 7 internal error.
class __attribute__((visibility("default"))) Error : public std::runtime_error {
 public:
  Error(int exit_code, std::string kind, const std::string& message)
      : std::runtime_error(message), exit_code_(exit_code), kind_(std::move(kind)) {}
  /// The CLI's exit code for this failure (2..7).
  int exit_code() const noexcept { return exit_code_; }
  /// Short name: "usage", "input", "record", "capacity", "output", "internal".
  const std::string& kind() const noexcept { return kind_; }

 private:
  int exit_code_;
  std::string kind_;
};

}  // namespace cagemark::api
