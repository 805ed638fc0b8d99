#include "pipeline/convert.h"

#include <memory>

#include "core/error.h"
#include "core/file_io.h"
#include "formats/asset.h"

namespace cagemark {

namespace {

/// Only OBJ and USDA carry subdivision tags (and every format carries its own).
bool drops_tags(const Asset& asset, AssetFormat to) {
  if (to == AssetFormat::Obj || to == AssetFormat::Usda || to == asset.format) return false;
  for (const AssetMesh& m : asset.meshes)
    if (!m.cage.tags.creases.empty() || !m.cage.tags.corners.empty() || !m.cage.tags.holes.empty())
      return true;
  return false;
}

}  // namespace

ConvertReport convert_file(const std::string& input, const std::string& output) {
  if (same_file(input, output))
    throw UsageError("output '" + output +
                     "' is the input file; cagemark never overwrites its input");
  const AssetFormat to = asset_format_from_path(output, "");
  const std::unique_ptr<Asset> asset = read_asset(input);
  ConvertReport r;
  r.input = input;
  r.output = output;
  r.format = asset_format_name(to);
  r.cages = asset->meshes.size();
  r.tags_dropped = drops_tags(*asset, to);
  for (const WrittenFile& f : write_asset_as(*asset, output, {}, {})) {
    write_file_atomic(f.path, f.bytes);
    r.files.push_back(f.path);
  }
  return r;
}

}  // namespace cagemark
