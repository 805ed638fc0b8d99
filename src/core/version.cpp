#include "core/version.h"
namespace cagemark {
const char* tool_version() noexcept { return CAGEMARK_VERSION_STRING; }
}  // namespace cagemark
