// What a test may assume about its environment.
// - Test data: CAGEMARK_TEST_DATA (tests/data in the source tree). A test whose data is missing
//   fails: the data are part of the repository.
// - Optional tools (node, chromium, python3, clang...): in CI (the environment variable CI is set,
//   as .ci/run does) a missing tool fails the test, since the install script installs it; on a
//   developer's machine the test skips with a message naming the tool.
#pragma once
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

namespace cagemark::test {

/// tests/data/<rel>; fails the calling test (fatally) when the file is missing.
inline std::string data_path(const std::string& rel) {
  return (std::filesystem::path(CAGEMARK_TEST_DATA) / rel).string();
}

inline bool in_ci() {
  const char* ci = std::getenv("CI");
  return ci != nullptr && *ci != '\0' && std::string(ci) != "0" && std::string(ci) != "false";
}

}  // namespace cagemark::test

/// Asserts that tests/data/<rel> exists (a missing file is a broken checkout, never a skip).
#define CAGEMARK_REQUIRE_DATA(rel)                                       \
  ASSERT_TRUE(std::filesystem::exists(::cagemark::test::data_path(rel))) \
      << "test data missing: " << ::cagemark::test::data_path(rel)

/// For a missing optional tool: fails in CI (the install script installs it), skips elsewhere.
#define CAGEMARK_NEEDS_TOOL(present, what)                                               \
  do {                                                                                   \
    if (!(present)) {                                                                    \
      if (::cagemark::test::in_ci()) FAIL() << "CI: " << what << " is missing";          \
      GTEST_SKIP() << what << " is not installed (scripts/install-deps.sh installs it)"; \
    }                                                                                    \
  } while (0)
