// libFuzzer target: USD crate layers (formats/usd: bootstrap, table of contents, LZ4 framing,
// integer coding, the six structural sections, value reads, Mesh attributes, cage validation),
// then the in-place points write, read again.
#include "formats/usd/crate.h"
#include "fuzz/fuzz_asset.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  cagemark::fuzz::fuzz_asset(data, size, ".usdc", [](const std::string& p, const std::string& b) {
    return cagemark::read_crate_asset(b, p);
  });
  return 0;
}
