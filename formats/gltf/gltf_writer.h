#pragma once
/// \file gltf_writer.h
/// Internal to formats/gltf: the edits of one write-back — POSITION element changes, Draco
/// streams replaced or unpacked, new buffer views — collected first and laid into the buffers
/// at the end, so every other byte stays where it was.
#include <map>
#include <string>
#include <vector>

#include "formats/draco/draco_codec.h"
#include "formats/gltf/gltf_accessor.h"
#include "formats/gltf/gltf_asset.h"
#include "formats/gltf/gltf_meshopt.h"

namespace cagemark::gltf {

/// bufferView targets (glTF 2.0).
constexpr int kArrayBuffer = 34962, kElementArrayBuffer = 34963;

/// What re-encoding a Draco primitive did besides moving positions (reported by embed).
struct DracoNote {
  std::size_t points_in = 0,
              points_out = 0;         ///< Draco points before / after (it merges and splits)
  int position_bits = 0;              ///< POSITION bits written
  Json requantised = Json::object();  ///< other quantised attributes -> their bits (the input's)
};

class Writer {
 public:
  explicit Writer(const Document& d);

  /// Moves the glTF vertices of a plain (not Draco) primitive with their cage vertices.
  /// InputError when the accessor is shared with another cage that moves it differently.
  void move_vertices(const PrimitivePart& part, const Positions& cage_positions);
  /// Re-encodes a Draco primitive with its vertices moved (`cage_positions` may be null) and the
  /// input's settings, POSITION bits overridden by `position_bits` > 0; the position grid is
  /// the one of draco_grid() over all the Draco primitives of the primitive's cage.
  DracoNote reencode_draco(const PrimitivePart& part, const Positions* cage_positions,
                           int position_bits, const std::vector<PrimitivePart>& all);
  /// The POSITION grid shared by the Draco primitives of one cage (their moved points' box).
  detail::DracoGrid draco_grid(const std::vector<PrimitivePart>& all, int cage,
                               const Positions* cage_positions);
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
  /// The bytes element writes go to: the decoded copy of a meshopt target buffer, else the buffer.
  std::string& storage(int buffer);
  /// Re-encodes the meshopt views whose decoded bytes changed; their decoded bytes are then
  /// those of the new stream (an EXPONENTIAL filter rounds), which the bounds are taken from.
  void reencode_meshopt();
  void set_min_max(int accessor, const std::vector<double>& raw);
  int new_view(int buffer, std::string bytes, int target);
  /// A byte range of the source: a buffer view's own, or (meshopt) its compressed range.
  struct Range {
    int view;
    bool meshopt;
  };
  std::string view_bytes(int view) const;
  std::string range_bytes(const Range& r) const;
  Json& range_json(const Range& r);
  void place_views();
  Json& primitive_json(const PrimitivePart& part);

  const Document& d_;
  Json json_;
  std::vector<std::string> buffers_;
  std::vector<bool> changed_;
  BufferBytes model_bufs_;
  std::map<int, Edit> edits_;
  std::map<int, std::string> replaced_;          ///< buffer view -> its new bytes
  std::map<int, std::string> replaced_meshopt_;  ///< buffer view -> its new compressed stream
  std::vector<MeshoptView> meshopt_;
  std::vector<bool> no_data_;           ///< per buffer: a meshopt fallback without bytes
  std::map<int, std::string> decoded_;  ///< meshopt target buffer -> decoded bytes
  std::vector<char> meshopt_dirty_;     ///< per meshopt_ entry
  std::vector<NewView> new_views_;
};

}  // namespace cagemark::gltf
