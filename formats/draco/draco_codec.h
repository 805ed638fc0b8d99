#pragma once
/// \file draco_codec.h
/// Internal to formats/: Draco bitstream decoding and re-encoding, shared by the .drc asset, the
/// glTF KHR_draco_mesh_compression write-back and the Draco attack. Draco types stay behind
/// this header (only formats/ includes it).
#include <draco/compression/decode.h>
#include <draco/mesh/mesh.h>

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "mesh/cage.h"

namespace cagemark::detail {

/// How a Draco stream was encoded: what a re-encoding needs to reproduce "the same pipeline".
struct DracoSettings {
  bool edgebreaker = true;  ///< else sequential (which keeps face order)
  std::map<std::uint32_t, int>
      bits;                       ///< attribute unique id -> quantisation bits (absent: lossless)
  int position_bits() const;      ///< bits of the first POSITION attribute seen (0: lossless)
  std::uint32_t position_id = 0;  ///< unique id of the POSITION attribute
};

/// Decodes a Draco mesh stream. `what` names the source in messages ("'a.drc'", "mesh 0
/// primitive 1 of 'x.glb'"). InputError for point clouds (no faces: not a cage), streams that do
/// not decode, and meshes without a 3-component POSITION attribute.
std::unique_ptr<draco::Mesh> decode_draco_mesh(std::string_view bytes, const std::string& what);

/// The settings of a stream (method from the header, quantisation bits per attribute, read by a
/// second decode that skips the attribute transforms). Call after decode_draco_mesh succeeded.
DracoSettings read_draco_settings(std::string_view bytes);

/// One position quantisation grid shared by several streams (the primitives of one glTF mesh):
/// with it, equal positions in different primitives quantise to the same value, so what was
/// welded stays welded (Draco's own grid is per stream and opens cracks at primitive seams).
struct DracoGrid {
  float origin[3] = {0, 0, 0};  ///< minimum corner of every position quantised on the grid
  float range = 0;              ///< largest side of their bounding box (> 0)
};

/// Encodes `mesh` with the given settings; `position_bits` > 0 overrides the POSITION bits
/// (draco_bits / the attack's Q); `grid` (optional) fixes the POSITION grid. Encoder speed 3
/// (draco_encoder's default -cl 7). InternalError when Draco refuses the mesh.
std::string encode_draco_mesh(const draco::Mesh& mesh, const DracoSettings& settings,
                              int position_bits, const DracoGrid* grid = nullptr);

/// Position of every point (num_points by 3), as doubles (dequantised by the decoder).
Positions draco_point_positions(const draco::Mesh& mesh);

/// Sets the position of every point: rows of `p` (num_points by 3). Points sharing a position
/// value must be given the same row (they are one vertex); UsageError otherwise.
void set_draco_point_positions(draco::Mesh& mesh, const Positions& p);

/// A Draco mesh of `triangles` over float32 positions (one value per row of `vertices`), built as
/// Draco's own OBJ loader does: a point per corner, then duplicate points merged. With
/// `added_edges` (one flag per corner, 3 per triangle: 1 when the edge opposite that corner is a
/// diagonal added by triangulation) it also carries Draco's polygon-preservation attribute
/// (GENERIC uint8 with metadata name = "added_edges"), so polygons survive the stream.
std::unique_ptr<draco::Mesh> make_draco_mesh(
    const Positions& vertices, const std::vector<std::array<std::uint32_t, 3>>& triangles,
    const std::vector<std::uint8_t>* added_edges = nullptr);

/// Polygons recovered from a mesh carrying the "added_edges" attribute: triangles joined across
/// flagged edges, as loops of welded vertices (`vertex_of_point` maps Draco points to them);
/// `corner_points` gets the Draco point of every corner (parallel to t.face_vertices). A group
/// whose outline is not one simple loop stays as its triangles. Returns false (and leaves both
/// alone) when the mesh has no such attribute.
bool draco_polygons(const draco::Mesh& mesh, const std::vector<std::uint32_t>& vertex_of_point,
                    Topology& t, std::vector<std::uint32_t>& corner_points);

}  // namespace cagemark::detail
