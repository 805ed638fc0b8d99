#include "formats/asset.h"

#include <algorithm>
#include <cctype>
#include <filesystem>

#include "core/error.h"
#include "core/file_io.h"
#include "core/limits.h"
#include "formats/cage_io.h"
#include "formats/draco/drc.h"
#include "formats/gltf/gltf.h"
#include "formats/usd/crate.h"
#include "formats/usd/layer_stack.h"
#include "formats/usd/usda.h"
#include "formats/usd/usdz.h"

namespace cagemark {

namespace {

CageFormat to_cage_format(AssetFormat f) {
  switch (f) {
    case AssetFormat::Obj:
      return CageFormat::Obj;
    case AssetFormat::Off:
      return CageFormat::Off;
    case AssetFormat::Ply:
      return CageFormat::Ply;
    default:
      throw InternalError("not a cage format");
  }
}

AssetFormat from_cage_format(CageFormat f) {
  switch (f) {
    case CageFormat::Obj:
      return AssetFormat::Obj;
    case CageFormat::Off:
      return AssetFormat::Off;
    case CageFormat::Ply:
      return AssetFormat::Ply;
  }
  return AssetFormat::Obj;
}

std::string lower_extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

/// OBJ/OFF/PLY: one cage, written back through the lossless coordinate rewrite.
class CageAsset final : public Asset {
 public:
  explicit CageAsset(CageDocument doc) : doc_(std::move(doc)) {
    format = from_cage_format(doc_.format);
    AssetMesh m;
    m.cage = doc_.cage;
    m.label = doc_.cage.name;
    m.where = nlohmann::json::object();
    meshes.push_back(std::move(m));
  }
  std::vector<WrittenFile> write(const std::string& output, const std::vector<Positions>& positions,
                                 const AssetWriteOptions&) const override {
    std::string bytes = positions.empty() || positions[0].rows() == 0
                            ? doc_.source
                            : rewrite_positions(doc_, positions[0]);
    // An OBJ whose scheme only its name gave (OpenSubdiv's `loop_icos_semisharp.obj`) written
    // under a name that gives another (`marked.obj` reads as Catmull-Clark): the scheme comment
    // goes first, so the copy subdivides as its source did.
    if (doc_.format == CageFormat::Obj && doc_.scheme_from_name &&
        obj_scheme_from_name(std::filesystem::path(output).stem().string()) !=
            doc_.cage.tags.scheme)
      bytes =
          std::string("# cagemark scheme: ") + scheme_name(doc_.cage.tags.scheme) + "\n" + bytes;
    return {{output, std::move(bytes)}};
  }

 private:
  CageDocument doc_;
};

}  // namespace

const char* asset_format_name(AssetFormat f) {
  switch (f) {
    case AssetFormat::Obj:
      return "obj";
    case AssetFormat::Off:
      return "off";
    case AssetFormat::Ply:
      return "ply";
    case AssetFormat::Gltf:
      return "gltf";
    case AssetFormat::Glb:
      return "glb";
    case AssetFormat::Drc:
      return "drc";
    case AssetFormat::Usda:
      return "usda";
    case AssetFormat::Usdc:
      return "usdc";
    case AssetFormat::Usdz:
      return "usdz";
  }
  return "?";
}

bool is_cage_format(AssetFormat f) {
  return f == AssetFormat::Obj || f == AssetFormat::Off || f == AssetFormat::Ply;
}

AssetFormat asset_format_from_path(const std::string& path, const std::string& prefix) {
  // Scene formats by magic first (an extension may lie), then by extension.
  if (prefix.size() >= 4 && prefix.compare(0, 4, "glTF") == 0) return AssetFormat::Glb;
  if (prefix.size() >= 5 && prefix.compare(0, 5, "DRACO") == 0) return AssetFormat::Drc;
  if (prefix.rfind("#usda", 0) == 0) return AssetFormat::Usda;
  if (prefix.size() >= 8 && prefix.compare(0, 8, "PXR-USDC") == 0) return AssetFormat::Usdc;
  const std::string ext = lower_extension(path);
  if (ext == ".usdz") {
    if (prefix.empty() || prefix.compare(0, 4, std::string("PK\x03\x04", 4)) == 0)
      return AssetFormat::Usdz;
    throw InputError("'" + path + "' is not a USDZ package: it does not start with a zip header");
  }
  if (ext == ".usdc") {
    if (prefix.empty()) return AssetFormat::Usdc;
    throw InputError("'" + path + "' is not a USD crate layer: it does not start with 'PXR-USDC'");
  }
  if (prefix.empty()) {
    if (ext == ".gltf") return AssetFormat::Gltf;
    if (ext == ".glb") return AssetFormat::Glb;
    if (ext == ".drc") return AssetFormat::Drc;
    if (ext == ".usda" || ext == ".usd")
      return AssetFormat::Usda;  // text .usd: see formats/usd/usda.h
  } else {
    const auto first = prefix.find_first_not_of(" \t\r\n\xef\xbb\xbf");
    if (ext == ".gltf" || (first != std::string::npos && prefix[first] == '{' && ext != ".obj"))
      return AssetFormat::Gltf;
    if (ext == ".usda" || ext == ".usd") return AssetFormat::Usda;
    // The magic decides for binary containers: a .glb or .drc without it is broken, not unknown.
    if (ext == ".glb")
      throw InputError("'" + path + "' is not a GLB file: it does not start with the magic 'glTF'");
    if (ext == ".drc")
      throw InputError("'" + path +
                       "' is not a Draco file: it does not start with the magic 'DRACO'");
  }
  try {
    return from_cage_format(format_from_path(path, prefix));
  } catch (const UsageError&) {  // the cage formats' message would name only theirs
    throw UsageError("cannot tell the format of '" + path + "': the extension '" + ext +
                     "' is not one of " + asset_extensions() +
                     " and the content starts with no known magic");
  }
}

const char* asset_extensions() { return ".obj, .off, .ply, .gltf, .glb, .drc, .usda, .usd"; }

std::unique_ptr<Asset> read_asset(const std::string& path) {
  std::string bytes = read_file(path, limits().max_file_bytes);
  const AssetFormat f = asset_format_from_path(path, bytes.substr(0, 4096));
  if (is_cage_format(f)) {
    auto a = std::make_unique<CageAsset>(
        parse_cage(bytes, to_cage_format(f), std::filesystem::path(path).stem().string()));
    a->source_path = path;
    return a;
  }
  if (f == AssetFormat::Usda || f == AssetFormat::Usdc) return read_usd_layer_asset(bytes, path);
  if (f == AssetFormat::Usdz) return read_usdz_asset(bytes, path);
  if (f == AssetFormat::Gltf || f == AssetFormat::Glb) return detail::read_gltf_asset(path, bytes);
  if (f == AssetFormat::Drc) return detail::read_drc_asset(path, bytes);
  throw InputError("'" + path + "' is " + asset_format_name(f) +
                   ", which this build of cagemark cannot read (supported: " + asset_extensions() +
                   ")");
}

std::vector<std::string> asset_references(const std::string& path) {
  try {
    const AssetFormat f =
        asset_format_from_path(path, read_file(path, limits().max_file_bytes).substr(0, 4096));
    if (f == AssetFormat::Gltf || f == AssetFormat::Glb) return detail::gltf_references(path);
  } catch (const std::exception&) {
  }
  return {};
}

std::vector<WrittenFile> serialize_asset(const std::vector<Cage>& cages, AssetFormat f,
                                         const std::string& output) {
  if (is_cage_format(f)) {
    if (cages.size() != 1)
      throw UsageError(std::string("a .") + asset_format_name(f) +
                       " file holds one cage; the asset has " + std::to_string(cages.size()) +
                       " (write it as glTF or USDA instead)");
    return {{output, serialize_cage(cages[0], to_cage_format(f))}};
  }
  if (f == AssetFormat::Usda) return {{output, serialize_usda(cages)}};
  if (f == AssetFormat::Usdc || f == AssetFormat::Usdz)
    throw UsageError(std::string("cagemark writes .") + asset_format_name(f) +
                     " only as a marked copy of a ." + asset_format_name(f) +
                     " input; write a fresh USD layer as .usda");
  if (f == AssetFormat::Gltf || f == AssetFormat::Glb)
    return detail::serialize_gltf(cages, f == AssetFormat::Glb, output);
  if (f == AssetFormat::Drc) return {{output, detail::serialize_drc(cages)}};
  throw UsageError(std::string("writing ") + asset_format_name(f) +
                   " is not supported by this build (supported: " + asset_extensions() + ")");
}

std::vector<WrittenFile> write_asset_as(const Asset& asset, const std::string& output,
                                        const std::vector<Positions>& positions,
                                        const AssetWriteOptions& options) {
  const AssetFormat f = asset_format_from_path(output, "");
  // .gltf and .glb are one document in two containers: the asset's own writer keeps everything.
  const auto gltf = [](AssetFormat x) { return x == AssetFormat::Gltf || x == AssetFormat::Glb; };
  // A .usd file is text or crate by content: a USD input keeps its own container under .usd.
  const auto usd = [](AssetFormat x) { return x == AssetFormat::Usda || x == AssetFormat::Usdc; };
  const bool dot_usd = lower_extension(output) == ".usd" && usd(asset.format);
  if (f == asset.format || (gltf(f) && gltf(asset.format)) || dot_usd)
    return asset.write(output, positions, options);
  std::vector<Cage> cages;
  for (std::size_t i = 0; i < asset.meshes.size(); ++i) {
    Cage c = asset.meshes[i].cage;
    if (i < positions.size() && positions[i].rows() > 0) c.positions = positions[i];
    cages.push_back(std::move(c));
  }
  return serialize_asset(cages, f, output);
}

}  // namespace cagemark
