// libFuzzer target: the folder walker of batch embed (fuzz_walker.h).
#include "fuzz/fuzz_walker.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  cagemark::fuzz::fuzz_walker(data, size);
  return 0;
}
