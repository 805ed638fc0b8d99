#pragma once
/// \file case_subset.h
/// Where the sanitizer build (CMake option CAGEMARK_SANITIZE) runs the full tests
/// (scripts/ci-hardening.sh with ASAN_FULL_STRIDE), ASan + UBSan make the synchronisation code
/// 10-16x slower than in Release
/// (IndependentSync.OpenMeshCatmullClarkTwoLevelsOfRookAndBishop: 46 s in Release, 742 s under
/// the sanitizers at -O2). There, the long robustness tests that repeat one verify over many
/// suspects (poses, levels, tools) run every 4th of their cases (CAGEMARK_TEST_CASE_STRIDE), the
/// first included: the cases differ in data and pose, not in the code they run, and the Release
/// stage runs them all. CAGEMARK_TEST_ALL_CASES=1 runs every case under the sanitizers too. The
/// stride is tests/CMakeLists.txt's CAGEMARK_TEST_CASE_STRIDE (4 with CAGEMARK_SANITIZE, else 1),
/// the same value independent_tools gets in its environment.
#include <cstddef>
#include <cstdlib>

#ifndef CAGEMARK_TEST_CASE_STRIDE
#define CAGEMARK_TEST_CASE_STRIDE 1
#endif

namespace cagemark_test {

/// The stride between the cases that run: 1 (all) except in the sanitizer build.
inline std::size_t case_stride() {
  constexpr std::size_t stride = CAGEMARK_TEST_CASE_STRIDE;
  static_assert(stride >= 1, "CAGEMARK_TEST_CASE_STRIDE must be at least 1");
  const char* all = std::getenv("CAGEMARK_TEST_ALL_CASES");
  if (stride > 1 && all && all[0] == '1' && all[1] == '\0') return 1;
  return stride;
}

/// Whether case `index` (0-based, in the test's own order) runs in this build.
inline bool run_case(std::size_t index) { return index % case_stride() == 0; }

/// Counts a test's cases in order: `next()` is run_case(0), run_case(1), ... on each call.
class CaseCounter {
 public:
  bool next() { return run_case(seen_++); }
  std::size_t seen() const { return seen_; }

 private:
  std::size_t seen_ = 0;
};

}  // namespace cagemark_test
