#pragma once
/// \file asset.h
/// An asset file seen as a list of cages plus everything needed to write it back with only the
/// cages' positions changed. Cage formats (OBJ/OFF/PLY) hold one cage; scene formats (glTF/GLB,
/// Draco, USDA) may hold several (one per glTF mesh, USD Mesh prim, ...). Third-party document
/// types stay behind this interface, inside formats/.
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "mesh/cage.h"

namespace cagemark {

enum class AssetFormat { Obj, Off, Ply, Gltf, Glb, Drc, Usda, Usdc, Usdz };

/// "obj", "off", "ply", "gltf", "glb", "drc", "usda", "usdc", "usdz". A `.usd` file is USDA or
/// usdc by its first bytes; a USD layer stack reports its top layer's format.
const char* asset_format_name(AssetFormat f);
/// Format from the path's extension, corrected by magic bytes at the start of `prefix`
/// (UsageError listing the extensions when neither tells).
AssetFormat asset_format_from_path(const std::string& path, const std::string& prefix);
/// Every extension read_asset understands, for messages: ".obj, .off, .ply, .gltf, ...".
const char* asset_extensions();
/// True for OBJ/OFF/PLY (one cage per file).
bool is_cage_format(AssetFormat f);

/// One cage of an asset.
struct AssetMesh {
  Cage cage;             ///< welded polygon cage in the mesh's own coordinate space
  std::string label;     ///< human-readable location, e.g. "mesh 0 'Duck'" or "/World/Cube"
  nlohmann::json where;  ///< format-specific location stored in records, e.g. {"mesh_index": 0}
  /// Where the scene draws the mesh: one 4 by 4 world matrix (column vectors) per placement
  /// (glTF: every node referencing it). Empty: the format has no scene graph (drawn as it is).
  std::vector<Eigen::Matrix4d> placements;
};

/// A file to write: `path` is the output path itself or a sibling file (e.g. a glTF's .bin).
struct WrittenFile {
  std::string path;
  std::string bytes;
};

struct AssetWriteOptions {
  int draco_bits = 0;     ///< Draco position quantisation bits for re-encoding; 0 = the input's
  bool no_draco = false;  ///< write Draco-compressed input uncompressed
  /// Per mesh (index into Asset::meshes): Draco POSITION bits overriding draco_bits for that
  /// mesh's primitives (embed's per-mesh policy raises the bits of a mesh that needs them).
  std::map<std::size_t, int> mesh_draco_bits;
  /// When set, the writer adds what it did beyond moving positions, per mesh index (as a
  /// string key): e.g. {"draco": {"position_bits", "points_in", "points_out", "requantised"}}.
  nlohmann::json* notes = nullptr;
  /// The POSITION bits mesh `mesh` is re-encoded with (0: the input's).
  int draco_bits_for(std::size_t mesh) const {
    const auto it = mesh_draco_bits.find(mesh);
    return it != mesh_draco_bits.end() ? it->second : draco_bits;
  }
};

class Asset {
 public:
  virtual ~Asset() = default;
  AssetFormat format = AssetFormat::Obj;
  std::string source_path;
  std::vector<AssetMesh> meshes;
  /// What the reader found besides the cages, for `inspect`: meshes it does not mark and why,
  /// followed and missing USD layers, crate versions, animated points (empty for most formats).
  std::vector<std::string> notes;

  /// The files of this asset written as `output` (same format as the input), with meshes[i]'s
  /// positions replaced by positions[i] (#V_i × 3; an empty matrix keeps mesh i unchanged).
  /// The first file is `output` itself.
  virtual std::vector<WrittenFile> write(const std::string& output,
                                         const std::vector<Positions>& positions,
                                         const AssetWriteOptions& options) const = 0;
};

/// Reads any supported asset (format by extension and magic bytes). InputError on bad input.
std::unique_ptr<Asset> read_asset(const std::string& path);

/// The files an asset file refers to besides itself (a .gltf's or .glb's external buffers and
/// images that lie in its folder), as paths; best effort: empty for other formats and for a
/// file that cannot be parsed. Never throws.
std::vector<std::string> asset_references(const std::string& path);

/// Writes `cages` as a fresh file of format `f` at `output` (for format changes and `convert`).
/// Cage formats take exactly one cage (UsageError otherwise).
std::vector<WrittenFile> serialize_asset(const std::vector<Cage>& cages, AssetFormat f,
                                         const std::string& output);

/// The files of an asset written as `output`: asset.write() when the format is the asset's own,
/// else serialize_asset() of the cages with their new positions.
std::vector<WrittenFile> write_asset_as(const Asset& asset, const std::string& output,
                                        const std::vector<Positions>& positions,
                                        const AssetWriteOptions& options);

}  // namespace cagemark
