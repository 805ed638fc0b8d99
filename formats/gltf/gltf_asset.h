#pragma once
/// \file gltf_asset.h
/// Internal to formats/gltf: the glTF Asset and what the write-back needs to know about how
/// each glTF vertex maps onto a cage vertex.
#include <cstdint>
#include <vector>

#include "formats/asset.h"
#include "formats/gltf/gltf_document.h"

namespace cagemark::gltf {

/// One glTF primitive.
struct PrimitivePart {
  int mesh = 0, primitive = 0;
  int position_accessor = -1;
  int indices_accessor = -1;               ///< -1: not indexed
  int draco_view = -1;                     ///< KHR_draco_mesh_compression buffer view, or -1
  int cage = -1;                           ///< index into Asset::meshes, or -1
  std::vector<std::uint32_t> cage_vertex;  ///< per glTF vertex: cage vertex or detail::kNoVertex
};

class GltfAsset final : public Asset {
 public:
  GltfAsset(Document doc);
  std::vector<WrittenFile> write(const std::string& output, const std::vector<Positions>& positions,
                                 const AssetWriteOptions& options) const override;

 private:
  Document doc_;
  std::vector<PrimitivePart> prims_;  ///< every primitive of every mesh, in file order
  std::vector<std::vector<std::vector<std::uint32_t>>> coincident_;  ///< per cage: split bow-ties
};

/// Serialises a document (edited JSON + buffer bytes) as `output`: GLB when the output's
/// extension is .glb, else glTF JSON with external buffers and images as sibling files.
/// `changed[i]` says whether buffer i differs from the source (unchanged data: URIs keep their
/// text). `source` is the document read (empty path for a fresh one).
std::vector<WrittenFile> write_container(const Document& source, Json json,
                                         std::vector<std::string> buffers,
                                         const std::vector<bool>& changed,
                                         const std::string& output);

}  // namespace cagemark::gltf
