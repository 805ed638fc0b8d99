#pragma once
/// \file gltf_writer.h
/// Internal to formats/gltf: the edits of one write-back — POSITION element changes, Draco
/// streams replaced or unpacked, new buffer views — collected first and laid into the buffers
/// at the end, so every other byte stays where it was.
#include <map>
#include <string>
#include <vector>

#include "formats/gltf/gltf_accessor.h"
#include "formats/draco/draco_codec.h"
#include "formats/gltf/gltf_asset.h"

namespace cagemark::gltf {

class Writer {
 public:
  explicit Writer(const Document& d);

  /// Moves the glTF vertices of a plain (not Draco) primitive with their cage vertices.
  /// InputError when the accessor is shared with another cage that moves it differently.
  void move_vertices(const PrimitivePart& part, const Positions& cage_positions);
  /// Re-encodes a Draco primitive with its vertices moved (`cage_positions` may be null) and the
  /// input's settings, POSITION bits overridden by `position_bits` > 0; the position grid is
  /// the one of draco_grid() over all the Draco primitives of the primitive's cage.
  void reencode_draco(const PrimitivePart& part, const Positions* cage_positions, int position_bits,
                      const std::vector<PrimitivePart>& all);
  /// The POSITION grid shared by the Draco primitives of one cage (their moved points' box).
  detail::DracoGrid draco_grid(const std::vector<PrimitivePart>& all, int cage, const Positions* cage_positions);
  /// Writes a Draco primitive uncompressed (vertices moved when `cage_positions` is given) and
  /// removes its KHR_draco_mesh_compression entry.
  void decompress_draco(const PrimitivePart& part, const Positions* cage_positions);
  /// Removes KHR_draco_mesh_compression from extensionsUsed / extensionsRequired.
  void drop_draco_extension();
  /// The files of the edited document written as `output`.
  std::vector<WrittenFile> finish(const std::string& output);

 private:
  struct Edit {
    std::vector<double> original, raw;  ///< raw component values, count × components
    std::vector<char> changed;          ///< per element
    std::vector<long long> owner;       ///< per element: cage << 32 | vertex, or -1
  };
  struct NewView {
    int index, buffer;
    std::string bytes;
  };
  Edit& edit_of(int accessor);
  void apply_edits();
  void set_min_max(int accessor, const std::vector<double>& raw);
  int new_view(int buffer, std::string bytes, int target);
  std::string view_bytes(int view) const;
  void place_views();
  Json& primitive_json(const PrimitivePart& part);

  const Document& d_;
  Json json_;
  std::vector<std::string> buffers_;
  std::vector<bool> changed_;
  BufferBytes model_bufs_;
  std::map<int, Edit> edits_;
  std::map<int, std::string> replaced_;  ///< buffer view -> its new bytes
  std::vector<NewView> new_views_;
};

}  // namespace cagemark::gltf
