#include "core/error.h"

namespace cagemark {

const char* exit_code_name(ExitCode code) noexcept {
  switch (code) {
    case ExitCode::Ok:
      return "ok";
    case ExitCode::NotDetected:
      return "not_detected";
    case ExitCode::Usage:
      return "usage";
    case ExitCode::Input:
      return "input";
    case ExitCode::Record:
      return "record";
    case ExitCode::Capacity:
      return "capacity";
    case ExitCode::Output:
      return "output";
    case ExitCode::Internal:
      return "internal";
  }
  return "unknown";
}

}  // namespace cagemark
