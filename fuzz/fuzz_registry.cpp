// libFuzzer target: registry files (fuzz_registry.h).
#include "fuzz/fuzz_registry.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  cagemark::fuzz::fuzz_registry(data, size);
  return 0;
}
