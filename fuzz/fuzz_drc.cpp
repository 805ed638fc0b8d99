// libFuzzer target: Draco .drc bitstreams (formats/draco: decode, weld, polygon recovery), then
// the re-encoding write-back, decoded again.
#include "formats/draco/drc.h"
#include "fuzz/fuzz_asset.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  cagemark::fuzz::fuzz_asset(data, size, ".drc", [](const std::string& p, const std::string& b) {
    return cagemark::detail::read_drc_asset(p, b);
  });
  return 0;
}
