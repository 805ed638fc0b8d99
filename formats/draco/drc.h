#pragma once
/// \file drc.h
/// Internal to formats/ (asset.cpp dispatches here): Draco `.drc` files as assets.
///
/// Read: a Draco mesh stream (any bitstream version Draco 1.5 decodes: 1.x, 2.0, 2.2;
/// edgebreaker or sequential). Points at the same position are welded into one cage vertex
/// (Draco splits vertices at attribute seams); polygons come back where the stream carries
/// Draco's polygon-preservation attribute (`added_edges`, from `draco_encoder
/// -preserve_polygons`), else the cage is the triangles. A point cloud is an InputError.
/// Draco carries no subdivision tags (scheme_given = false).
///
/// Write-back: the stream is decoded again, every point moves with its cage vertex, and it is
/// re-encoded with the input's method and per-attribute quantisation bits (other attributes and
/// the metadata are kept); AssetWriteOptions::draco_bits overrides the position bits, and
/// no_draco writes positions without quantisation (a .drc is always Draco; "uncompressed"
/// here means lossless positions). With no position changed the input bytes are returned.
#include <memory>
#include <string>

#include "formats/asset.h"

namespace cagemark::detail {

std::unique_ptr<Asset> read_drc_asset(const std::string& path, const std::string& bytes);

/// A fresh .drc of one cage: edgebreaker, positions stored losslessly (float32, no
/// quantisation), polygons fan-triangulated with the `added_edges` attribute so that they are
/// recovered on read. UsageError for other than exactly one cage.
std::string serialize_drc(const std::vector<Cage>& cages);

}  // namespace cagemark::detail
