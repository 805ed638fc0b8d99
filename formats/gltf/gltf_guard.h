#pragma once
/// \file gltf_guard.h
/// Internal to formats/gltf: what stands between a hostile glTF file and tinygltf 2.7.
///
/// 1. Paths. tinygltf opens external files through callbacks; ConfinedFs is ours: only regular
///    files whose canonical path is inside the asset's folder (symbolic links that leave it are
///    refused), at most --max-file-bytes / --max-buffer-bytes each, never `~` or environment
///    expansion, never a write. Every buffer and image URI is checked before tinygltf sees the
///    document: `data:` or a relative path inside the folder; absolute paths, `..` escapes (also
///    percent-encoded), `~`, backslashes and every other scheme (file:, http:, ...) are refused.
/// 2. Limits. JSON nesting (--max-json-depth; tinygltf converts extras recursively), values
///    (--max-json-values) and duplicate keys, in one linear scan before any document is built;
///    meshes
///    (--max-meshes), declared buffer sizes and accessor data (--max-buffer-bytes), POSITION and
///    index accessor counts (--max-vertices, --max-face-indices) — before anything is allocated
///    for them (accessor reading allocates per element before its range checks).
/// 3. tinygltf's Draco path (KHR_draco_mesh_compression) indexes buffer views, buffers and
///    accessors without bounds checks, takes component sizes of unknown types as -1, follows
///    attribute ids Draco may not have and copies up to 4 components into a 4-value array. Every
///    such index, range and type is checked on our parse of the JSON, and every Draco stream is
///    decoded once here (its attribute ids, component counts and sizes checked) before
///    tinygltf decodes it again.
/// Every refusal is an InputError naming the file, the object and what is needed.
#include <map>
#include <string>
#include <vector>

#include "formats/gltf/gltf_document.h"

namespace cagemark::gltf {

/// tinygltf's file-system callbacks, confined to one folder. Keep the object alive while the
/// loader uses callbacks(); files read are cached, so the guard and tinygltf read each once.
class ConfinedFs {
 public:
  /// `asset_path`: the .gltf/.glb; its folder ("." when none) is the only one files come from.
  explicit ConfinedFs(const std::string& asset_path);
  tinygltf::FsCallbacks callbacks();
  /// The bytes of `path` (as tinygltf names it: folder + '/' + decoded URI), or nullptr with
  /// `why` set when it is outside the folder, not a regular file, over the limits or unreadable.
  const std::vector<unsigned char>* read(const std::string& path, std::string* why);
  /// True when `path` names a regular file inside the folder.
  bool allowed(const std::string& path) const;

 private:
  std::string folder_;  ///< canonical
  std::map<std::string, std::vector<unsigned char>> cache_;
};

/// Parses glTF JSON text after a linear bounded scan: InputError naming --max-json-depth or
/// --max-json-values, a duplicated key, or the syntax error.
Json parse_json_limited(const std::string& text, const std::string& where);

/// The checks of items 1–3 on the document's JSON, before tinygltf loads it. `glb` is the
/// whole GLB file (empty for .gltf): its BIN chunk backs buffer 0 when that has no URI.
/// `path` is the asset's path (its folder resolves URIs; messages name it).
void check_before_tinygltf(const Json& json, const std::string& glb, ConfinedFs& files,
                           const std::string& path);

/// After tinygltf loaded the document (Draco decoded): decoded POSITION and index counts
/// against --max-vertices / --max-face-indices, and buffer sizes against --max-buffer-bytes.
void check_after_tinygltf(const tinygltf::Model& model, const std::string& where);

}  // namespace cagemark::gltf
