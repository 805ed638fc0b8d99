#pragma once
namespace cagemark {
/// Tool version, e.g. "0.1.0" (from CMake's project version).
const char* tool_version() noexcept;
}  // namespace cagemark
