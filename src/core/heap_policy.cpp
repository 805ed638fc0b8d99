#include "core/heap_policy.h"

#include <cstdint>
#include <cstdlib>
#include <cstring>

#if defined(__linux__) && defined(__GLIBC__)
#include <malloc.h>
#include <sys/mman.h>
#include <unistd.h>
#define CAGEMARK_GLIBC_HEAP 1
#endif

namespace cagemark {

HeapPolicy apply_heap_policy() {
  HeapPolicy p;
  if (const char* e = std::getenv("CAGEMARK_HEAP"); e && std::strcmp(e, "default") == 0) {
    p.note = "CAGEMARK_HEAP=default: the C library's allocator defaults";
    return p;
  }
#ifdef CAGEMARK_GLIBC_HEAP
  constexpr int kTrimThreshold = 0x7fffffff;  // 2 GiB: the heap top is never trimmed
  constexpr int kMmapThreshold = 32 << 20;    // glibc's maximum on 64-bit systems
  constexpr int kReserve = 1 << 30;           // address space, not memory
  constexpr int kDefaultTopPad = 128 << 10;   // glibc's M_TOP_PAD default
  constexpr std::uintptr_t kHugePage = std::uintptr_t{2} << 20;
  if (mallopt(M_TRIM_THRESHOLD, kTrimThreshold) != 1 ||
      mallopt(M_MMAP_THRESHOLD, kMmapThreshold) != 1) {
    p.note = "mallopt refused the thresholds: allocator defaults kept";
    return p;
  }
  p.applied = true;
  // Grow the heap once: a 16 MiB block (below the mmap threshold, so from the heap) with a
  // 1 GiB top pad makes glibc extend the break by ~1 GiB; freeing it leaves that range as the
  // free top of the heap, where later allocations land.
  mallopt(M_TOP_PAD, kReserve);
  const auto lo = reinterpret_cast<std::uintptr_t>(sbrk(0));
  void* block = std::malloc(std::size_t{16} << 20);
  const auto hi = reinterpret_cast<std::uintptr_t>(sbrk(0));
  std::free(block);
  mallopt(M_TOP_PAD, kDefaultTopPad);
  const std::uintptr_t first = (lo + kHugePage - 1) & ~(kHugePage - 1),
                       last = hi & ~(kHugePage - 1);
  if (block && lo != static_cast<std::uintptr_t>(-1) && last > first &&
      madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE) == 0) {
    p.huge_page_bytes = last - first;
    p.note = "heap kept resident; " + std::to_string(p.huge_page_bytes >> 20) +
             " MiB advised for huge pages";
  } else {
    p.note = "heap kept resident; no huge-page range (the break did not grow, or madvise failed)";
  }
#else
  p.note = "not glibc on Linux: allocator defaults kept";
#endif
  return p;
}

}  // namespace cagemark
