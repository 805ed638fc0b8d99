// libFuzzer target: glTF 2.0 JSON (.gltf) through formats/gltf (tinygltf + our checks), with
// data: URIs, accessors, sparse, quantisation, FB_ngon_encoding, Draco primitives; then the
// write-back. External URIs resolve in a folder that does not exist.
#include "formats/gltf/gltf.h"
#include "fuzz/fuzz_asset.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  cagemark::fuzz::fuzz_asset(data, size, ".gltf", [](const std::string& p, const std::string& b) {
    return cagemark::detail::read_gltf_asset(p, b);
  });
  return 0;
}
