// Property test of the folder walker of batch embed: the body of the fuzz_walker target
// (fuzz/fuzz_walker.h, built here with CAGEMARK_FUZZ_REPLAY so that a broken invariant is an
// exception) on random tree-building programs — links inside and outside the input folder,
// to the key, to folders, loops, FIFOs, hard links to the key and outputs already hard-linked
// to inputs — with and without --copy-links. Nothing from outside the folder and never the
// key may reach the output, and no input may change.
#include <gtest/gtest.h>

#include "core/prf.h"
#include "fuzz/fuzz_walker.h"

using namespace cagemark;

TEST(Walker, RandomTreesNeverLeakOrOverwrite) {
  const ScopedLimits limits(fuzz::fuzz_limits());
  DetRng rng(2007);
  for (int trial = 0; trial < 80; ++trial) {
    std::vector<std::uint8_t> program(1 + 3 * (4 + rng.next_u64() % 20));
    for (auto& b : program) b = static_cast<std::uint8_t>(rng.next_u64());
    try {
      fuzz::fuzz_walker(program.data(), program.size());
    } catch (const fuzz::Finding& e) {
      std::string hex;
      for (auto b : program) hex += to_hex(&b, 1);
      FAIL() << "trial " << trial << " (program " << hex << "): " << e.what();
    }
  }
}
