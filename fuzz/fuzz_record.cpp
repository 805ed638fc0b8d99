// libFuzzer target: reference records (fuzz_record.h).
#include "fuzz/fuzz_record.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  cagemark::fuzz::fuzz_record(data, size);
  return 0;
}
