#include <gtest/gtest.h>
#include <unistd.h>  // getpid: a temporary folder per test process (ctest -j runs tests at once)

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "core/bits.h"
#include "core/error.h"
#include "core/file_io.h"
#include "core/heap_policy.h"
#include "core/prf.h"

using namespace cagemark;

TEST(Sha256, KnownVectors) {
  // FIPS 180-2 test vectors.
  EXPECT_EQ(to_hex(sha256(std::string("abc"))),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(to_hex(sha256(std::string(""))),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
}

TEST(Hmac, Rfc4231Case2) {
  Bytes key{'J', 'e', 'f', 'e'};
  EXPECT_EQ(to_hex(hmac_sha256(key, std::string("what do ya want for nothing?"))),
            "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843");
}

TEST(KeyedStream, DeterministicAndKeyed) {
  Bytes k1{1, 2, 3}, k2{1, 2, 4};
  KeyedStream a(k1, "x"), b(k1, "x"), c(k2, "x"), d(k1, "y");
  for (int i = 0; i < 20; ++i) {
    std::uint64_t va = a.next_u64();
    EXPECT_EQ(va, b.next_u64());
    EXPECT_NE(va, c.next_u64());
    EXPECT_NE(va, d.next_u64());
  }
}

TEST(KeyedStream, UniformBelowIsUnbiased) {
  KeyedStream s(Bytes{9}, "u");
  std::vector<int> counts(6, 0);
  const int n = 60000;
  for (int i = 0; i < n; ++i) counts[s.uniform_below(6)]++;
  for (int c : counts) EXPECT_NEAR(c, n / 6.0, 5 * std::sqrt(n / 6.0));  // 5 sigma
}

TEST(KeyedPermutation, ValidAndGolden) {
  auto p = keyed_permutation(Bytes{'k', 'e', 'y'}, "perm", 10);
  std::set<std::uint32_t> s(p.begin(), p.end());
  EXPECT_EQ(s.size(), 10u);
  EXPECT_EQ(*s.rbegin(), 9u);
  // Golden value, cross-checked with an independent Python implementation of the documented
  // rule (HMAC-SHA256(key, label || 0 || be64(counter)), 8 little-endian bytes per draw,
  // rejection sampling, Fisher–Yates from the top): a change breaks every existing record.
  EXPECT_EQ(p, (std::vector<std::uint32_t>{4, 5, 8, 6, 3, 7, 1, 0, 9, 2}));
}

TEST(DetRng, GoldenAndRanges) {
  DetRng r(42);
  DetRng r2(42);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(r.next_u64(), r2.next_u64());
  DetRng g(1);
  // SplitMix64-seeded xoshiro256** (cross-checked in Python): pinned so attacks and benches
  // stay reproducible across builds.
  EXPECT_EQ(g.next_u64(), 12966619160104079557ULL);
  double sum = 0, sq = 0;
  const int n = 100000;
  for (int i = 0; i < n; ++i) {
    double u = r.uniform01();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    double z = r.normal();
    sum += z;
    sq += z * z;
  }
  EXPECT_NEAR(sum / n, 0.0, 0.02);
  EXPECT_NEAR(sq / n, 1.0, 0.02);
}

TEST(Bits, ParseTextAndHex) {
  Bits b = parse_message("hex:0f", 8);
  EXPECT_EQ(b, (Bits{0, 0, 0, 0, 1, 1, 1, 1}));
  EXPECT_EQ(bits_to_hex(parse_message("0xdeadbeef", 32)), "deadbeef");
  EXPECT_EQ(bits_to_hex(parse_message("AB", 16)), "4142");         // text: UTF-8 bytes
  EXPECT_EQ(bits_to_hex(parse_message("hex:5", 32)), "00000005");  // left-padded
  EXPECT_EQ(bits_to_hex(hex_to_bits("1f", 5)), "1f");
  EXPECT_THROW(parse_message("hex:1ff", 8), UsageError);  // needs 9 bits
  EXPECT_THROW(parse_message("hex:xyz", 8), UsageError);
  EXPECT_THROW(parse_message("cagemark!", 64), UsageError);  // 72 bits of text
  EXPECT_EQ(count_equal(Bits{1, 0, 1}, Bits{1, 1, 1}), 2u);
}

TEST(FileIo, AtomicWriteAndLimits) {
  namespace fs = std::filesystem;
  fs::path dir = fs::temp_directory_path() / ("cagemark_test_core_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string p = (dir / "a.txt").string();
  write_file_atomic(p, "hello");
  EXPECT_EQ(read_file(p), "hello");
  write_file_atomic(p, "world!");
  EXPECT_EQ(read_file(p), "world!");
  EXPECT_THROW(read_file(p, 3), InputError);
  EXPECT_THROW(read_file((dir / "missing").string()), InputError);
  EXPECT_THROW(write_file_atomic((dir / "no/such/dir/x").string(), "x"), OutputError);
  // No temporary files left behind.
  int n = 0;
  for (auto& e : fs::directory_iterator(dir))
    n += e.path().filename().string().rfind(".a.txt.tmp", 0) == 0;
  EXPECT_EQ(n, 0);
  EXPECT_TRUE(same_file(p, (dir / "." / "a.txt").string()));
  EXPECT_FALSE(same_file(p, (dir / "b.txt").string()));
  fs::remove_all(dir);
}

#if defined(__linux__) && defined(__GLIBC__)
namespace {
// The VmFlags line of the mapping of /proc/self/smaps holding address a ("" if none).
std::string vm_flags_at(const void* a) {
  std::ifstream smaps("/proc/self/smaps");
  const auto x = reinterpret_cast<std::uintptr_t>(a);
  bool inside = false;
  for (std::string line; std::getline(smaps, line);) {
    unsigned long lo = 0, hi = 0;
    char dash = 0;
    std::istringstream head(line);
    if (line.find("VmFlags:") == 0) {
      if (inside) return line;
      continue;
    }
    if ((head >> std::hex >> lo >> dash >> hi) && dash == '-') inside = lo <= x && x < hi;
  }
  return "";
}
}  // namespace

#if defined(CAGEMARK_TEST_SANITIZED) || defined(__SANITIZE_ADDRESS__)
#define CAGEMARK_TEST_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define CAGEMARK_TEST_ASAN 1
#endif
#endif

TEST(HeapPolicy, KeepsBlocksOnTheHeapAdvisedForHugePages) {
#ifdef CAGEMARK_TEST_ASAN
  // AddressSanitizer replaces malloc: its mallopt refuses every setting, so the policy (rightly)
  // reports itself not applied.
  EXPECT_FALSE(apply_heap_policy().applied);
  return;
#endif
  setenv("CAGEMARK_HEAP", "default", 1);
  const HeapPolicy off = apply_heap_policy();
  unsetenv("CAGEMARK_HEAP");
  EXPECT_FALSE(off.applied);
  EXPECT_NE(off.note.find("CAGEMARK_HEAP=default"), std::string::npos);
  // glibc's default would mmap an 8 MiB block (above its 128 KiB threshold), outside the heap.
  const HeapPolicy p = apply_heap_policy();
  ASSERT_TRUE(p.applied) << p.note;
  EXPECT_GE(p.huge_page_bytes, std::size_t{512} << 20) << p.note;
  void* block = std::malloc(std::size_t{8} << 20);
  ASSERT_NE(block, nullptr);
  // Its start may lie below the first 2 MiB boundary of the grown range; its end does not.
  const std::string flags = vm_flags_at(static_cast<char*>(block) + (std::size_t{6} << 20));
  std::free(block);
  EXPECT_NE(flags.find(" hg"), std::string::npos)
      << "the block is not in the advised heap: " << flags;
}
#endif
