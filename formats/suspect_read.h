#pragma once
/// \file suspect_read.h
/// Reading a suspect (`cagemark verify`). A suspect is never written back, so it need not be a
/// file cagemark could mark: it is any asset read_asset() reads, and also an OBJ/OFF/PLY file
/// that read_asset() refuses for its topology alone — the mesh of a marked .drc written out by
/// `draco_decoder`, of a glTF by a converter: one vertex per Draco point or glTF vertex, so
/// seams split the surface, and vertices where parts touch at a point are bow-ties. Such a file
/// is read as the glTF and Draco readers read meshes (formats/gltf/weld.h): vertices welded by
/// exact position, faces whose corners weld together and second copies of a face left out,
/// bow-tie vertices split into one vertex per fan, vertices no face uses dropped. What is still
/// not a valid cage after that (an edge shared by three faces, NaN) is refused with the strict
/// reader's message. A valid OBJ/OFF/PLY mesh with several vertices at one position (seams
/// split) is read as it is, followed by the same mesh welded that way as a second mesh: its
/// connected pieces are then the cage's (scene-level matching splits a suspect into pieces).
#include <memory>
#include <string>

#include "formats/asset.h"

namespace cagemark {

std::unique_ptr<Asset> read_suspect_asset(const std::string& path);

}  // namespace cagemark
