// libFuzzer target: USD ASCII layers (formats/usd: lexer, scanner, Mesh attributes, cage
// validation), then the in-place points rewrite, read again.
#include "formats/usd/usda.h"
#include "fuzz/fuzz_asset.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  cagemark::fuzz::fuzz_asset(data, size, ".usda", [](const std::string& p, const std::string& b) {
    return cagemark::read_usda_asset(b, p);
  });
  return 0;
}
