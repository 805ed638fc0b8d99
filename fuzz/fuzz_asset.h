#pragma once
/// \file fuzz_asset.h
/// The body of the scene-format targets (glTF, GLB, Draco, USDA): read the bytes as an asset
/// from a path in a folder that does not exist (so no external file can be found), and on
/// success run the write-back a marked asset takes (every cage moved) and read the written
/// main file again. Nothing touches the disk: Asset::write returns the files' bytes.
#include <memory>

#include "formats/asset.h"
#include "fuzz/fuzz_common.h"

namespace cagemark::fuzz {

/// Where fuzz inputs "live": a folder that does not exist.
constexpr const char* kFuzzDir = "/nonexistent-cagemark-fuzz/";

/// read(path, bytes) -> std::unique_ptr<Asset>; `ext` (".glb", ...) names input and output.
template <class Read>
void fuzz_asset(const std::uint8_t* data, std::size_t size, const std::string& ext, Read read) {
  init();
  const std::string bytes = as_string(data, size);
  const std::string in = kFuzzDir + std::string("in") + ext;
  const std::string out = kFuzzDir + std::string("out") + ext;
  guarded([&] {
    const std::unique_ptr<Asset> a = read(in, bytes);
    require(a != nullptr, "a reader returns an asset or throws");
    std::vector<Positions> moved;
    for (const AssetMesh& m : a->meshes) {
      require(static_cast<std::size_t>(m.cage.positions.rows()) == m.cage.num_vertices(),
              "one position row per cage vertex");
      moved.push_back(m.cage.positions);
      moved.back().array() += 0.25;
    }
    std::vector<WrittenFile> files;
    try {
      files = a->write(out, moved, {});
    } catch (const UsageError&) {
      return;  // a value the file's own storage cannot hold (quantised, float overflow): refused
    }
    require(!files.empty() && files[0].path == out, "the first written file is the output");
    // The written file is input again (a suspect); its siblings are not on disk, so only
    // self-contained outputs can be read back completely — all must at least not crash.
    (void)read(out, files[0].bytes);
  });
}

}  // namespace cagemark::fuzz
