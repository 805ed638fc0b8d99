#pragma once
/// \file asset.h
/// Reading and converting assets (every format the CLI reads).
#include <cstddef>
#include <string>
#include <vector>

namespace cagemark::api {

/// One mesh (cage) of an asset.
struct MeshInfo {
  std::string label;         ///< "mesh 0 'Duck'", "/World/Cube", the file name for OBJ/OFF/PLY
  std::size_t vertices = 0;  ///< welded cage vertices
  std::size_t faces = 0;
  std::string scheme;  ///< "catmull-clark", "loop" or "bilinear"
  std::size_t creases = 0;
  std::size_t corners = 0;
  std::size_t holes = 0;
};

struct AssetInfo {
  std::string format;  ///< "obj", "off", "ply", "gltf", "glb", "drc", "usda", ...
  std::vector<MeshInfo> meshes;
};

/// Reads an asset (format by extension, corrected by magic bytes). Error (exit code 3) on a bad
/// file.
AssetInfo read_asset_info(const std::string& path);

/// Writes `input` as `output` in the format of output's extension (`cagemark convert`).
/// Returns every file written, output first.
std::vector<std::string> convert_asset(const std::string& input, const std::string& output);

}  // namespace cagemark::api
