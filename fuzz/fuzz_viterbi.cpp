// libFuzzer target: the Viterbi decoders' input (fuzz_viterbi.h).
#include "fuzz/fuzz_viterbi.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  cagemark::fuzz::fuzz_viterbi(data, size);
  return 0;
}
