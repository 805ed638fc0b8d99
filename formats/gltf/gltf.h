#pragma once
/// \file gltf.h
/// Internal to formats/ (asset.cpp dispatches here): glTF 2.0 (.gltf) and GLB assets.
///
/// Read. Every mesh with TRIANGLES primitives becomes one cage: all its primitives together,
/// vertices at the same position (after dequantisation) welded into one cage vertex, so seams
/// of UVs/normals and primitive borders do not split the surface. A primitive of another mode
/// is an InputError naming the mesh, the primitive and the mode. FB_ngon_encoding primitives
/// give back their quads and n-gons (runs of consecutive triangles sharing their first index
/// are one polygon; a run whose triangles do not chain as a fan is split). Read too:
/// KHR_draco_mesh_compression (decoded by tinygltf with Draco; FB_ngon_encoding is then
/// ignored, since Draco reorders triangles), KHR_mesh_quantization (normalized or integer
/// POSITION taken through the accessor; the node transform is NOT applied: the cage is in the
/// mesh's own space), sparse accessors, interleaved buffer views, data: URIs and external files.
/// Faces whose corners weld together and second copies of a face are left out of the cage
/// (they stay in the file, their vertices move with the cage vertices they are welded to), and
/// so are vertices no face uses (those stay where they are). A welded vertex whose faces form
/// separate fans (parts touching at a point) is split into one cage vertex per fan, since a
/// cage must be a 2-manifold; on write every glTF vertex there goes to the mean of the fans'
/// new positions, so what shared a position still does. Each cage's record location is
/// {"mesh_index", "mesh_name", "nodes": [nodes using the mesh]}; its label "mesh 0 'Duck'".
/// glTF carries no subdivision tags (scheme_given = false).
///
/// Write-back. Only POSITION data of marked meshes changes: every glTF vertex welded into a
/// cage vertex gets that vertex's new position (no cracks at seams); accessor min/max are
/// recomputed for the accessors written; all other JSON (materials, textures, animations,
/// skins, extras, unknown extensions) and all other buffer bytes are kept. Morph targets are
/// kept unchanged: they are displacements relative to the base positions, so they still apply
/// (to the marked base). Quantized POSITION (KHR_mesh_quantization) is written back in its own
/// component type: round(v · 32767) for normalized SHORT etc., clamped to the type's range, so
/// the precision is the input's (1/32767 of the unit range for normalized SHORT, 1/127 for
/// BYTE). An accessor whose changed elements have no storage (sparse without a buffer view) is
/// rewritten as a plain accessor. Draco input goes out as Draco: each marked primitive is
/// re-encoded with the Draco encoder (edgebreaker or the input's method, the input's
/// quantisation bits per attribute, or AssetWriteOptions::draco_bits for POSITION; the Draco
/// primitives of one cage share one position grid over the cage's box, so seams welded between
/// primitives stay welded, where Draco's own per-primitive grids would crack them), and the
/// accessors' counts and min/max follow the new stream; a Draco primitive with morph targets
/// cannot be re-encoded (Draco reorders vertices) and needs no_draco. With no_draco every
/// Draco primitive is written uncompressed and KHR_draco_mesh_compression is removed.
/// GLB stays GLB; .gltf keeps its external files: buffers and images are written next to the
/// output under their URIs (returned as extra WrittenFile entries). A changed buffer whose
/// sibling would be the input's own file (output in the input's folder) is renamed
/// `<output stem>.bin` (or `<output stem>_<i>.bin`) so the input is never overwritten. A .gltf
/// asset written as .glb (or the reverse) keeps everything too: the first buffer moves into
/// (out of) the BIN chunk.
#include <memory>
#include <string>
#include <vector>

#include "formats/asset.h"

namespace cagemark::detail {

std::unique_ptr<Asset> read_gltf_asset(const std::string& path, const std::string& bytes);

/// The external buffer and image files of a .gltf/.glb (relative URIs inside its folder), as
/// paths; InputError when its JSON cannot be read.
std::vector<std::string> gltf_references(const std::string& path);

/// A fresh glTF (binary: GLB) of `cages`: one node and one mesh per cage, one TRIANGLES
/// primitive each with float32 POSITION and UNSIGNED_INT indices; polygons are fanned with
/// FB_ngon_encoding (anchors alternating so that consecutive polygons never share one), so
/// the reader gives the quads and n-gons back. Positions are rounded to float32. A .gltf gets
/// its buffer as a sibling `<stem>.bin`.
std::vector<WrittenFile> serialize_gltf(const std::vector<Cage>& cages, bool binary,
                                        const std::string& output);

}  // namespace cagemark::detail
