// libFuzzer target: the PLY reader (formats/cage_io.h parse_cage) and its write-back paths.
#include "fuzz/fuzz_cage.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  cagemark::fuzz::fuzz_cage(data, size, cagemark::CageFormat::Ply);
  return 0;
}
