// libFuzzer target: binary glTF (.glb): header and chunk lengths, the JSON chunk, the BIN
// chunk, Draco primitives in it; then the write-back (GLB stays GLB and is read again).
#include "formats/gltf/gltf.h"
#include "fuzz/fuzz_asset.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  cagemark::fuzz::fuzz_asset(data, size, ".glb", [](const std::string& p, const std::string& b) {
    return cagemark::detail::read_gltf_asset(p, b);
  });
  return 0;
}
