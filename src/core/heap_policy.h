#pragma once
/// \file heap_policy.h
/// The allocator policy of cagemark's executables (the CLI, the benchmarks). The library never
/// applies it itself: it changes process-wide state that an embedding application owns.
///
/// Why: a verify of a dense suspect allocates, frees and reallocates the same large arrays (one
/// set per fit, per pose trial, per level candidate). glibc's defaults hand blocks above 128 KiB
/// straight back to the kernel (mmap threshold, top-of-heap trimming), so every reuse faults its
/// pages in again; and each first touch of a 4 KiB page is a page fault (several µs each). The
/// moved 120k-triangle bishop took 44.5k page faults and 3.28 s; with this policy 1.2k and
/// 3.12 s (docs/development.md, "Runtime: heap policy"). Nothing computed depends on it: the
/// same bytes come out either way.
#include <cstddef>
#include <string>

namespace cagemark {

struct HeapPolicy {
  bool applied = false;             ///< false: not glibc/Linux, or disabled by the environment
  std::size_t huge_page_bytes = 0;  ///< heap address range advised for transparent huge pages
  std::string note;                 ///< what was done, in words (diagnostics, tests)
};

/// Applies the policy once, at the start of main() before any thread starts:
///  1. freed memory stays in the process (M_TRIM_THRESHOLD 2 GiB, M_MMAP_THRESHOLD 32 MiB:
///     blocks below 32 MiB come from the heap and are reused, not unmapped and faulted again);
///  2. the heap is grown once by 1 GiB of address space (not memory: pages are committed as
///     they are touched) and that range is advised MADV_HUGEPAGE, so the kernel backs what is
///     touched with 2 MiB pages where it can (transparent huge pages in "madvise" mode,
///     Debian's default; "never" leaves 4 KiB pages, and nothing else changes).
/// Peak memory grows by at most a few MiB (huge-page rounding); freed memory is not returned to
/// the system before exit. The environment variable CAGEMARK_HEAP=default skips it all.
HeapPolicy apply_heap_policy();

}  // namespace cagemark
