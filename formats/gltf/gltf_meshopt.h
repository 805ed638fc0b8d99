#pragma once
/// \file gltf_meshopt.h
/// Internal to formats/gltf: EXT_meshopt_compression (what gltfpack -c/-cc and glTF-Transform's
/// `meshopt` write). A compressed buffer view keeps its ordinary fields, which describe the
/// decoded data inside a *fallback* buffer (usually without a URI and without bytes), and names
/// in its extension the compressed bytes (buffer, byteOffset, byteLength), the element count and
/// stride, the mode (ATTRIBUTES, TRIANGLES, INDICES) and a filter (NONE, OCTAHEDRAL, QUATERNION,
/// EXPONENTIAL). Decoding is libmeshoptimizer's (meshopt_decodeVertexBuffer, ...IndexBuffer,
/// ...IndexSequence and the filters); every field is checked before it is used.
///
/// Read: the decoded data are put into the fallback buffers at the views' offsets, so every
/// accessor reads as if the file were uncompressed. Write-back: a view whose decoded bytes
/// changed (marked POSITION data) is encoded again with the same mode, stride and filter
/// (EXPONENTIAL with the mantissa bits the input used) and its compressed range replaced; the
/// accessors' bounds are taken from a decode of the new stream.
#include <cstddef>
#include <map>
#include <string>
#include <vector>

#include "formats/gltf/gltf_document.h"

namespace cagemark::gltf {

constexpr const char* kMeshopt = "EXT_meshopt_compression";

struct MeshoptView {
  enum class Mode { Attributes, Triangles, Indices };
  enum class Filter { None, Octahedral, Quaternion, Exponential };
  int view = -1;
  int source_buffer = -1;  ///< the compressed bytes: extension's buffer / byteOffset / byteLength
  std::size_t source_offset = 0, source_length = 0;
  int target_buffer = -1;  ///< the decoded bytes: the view's own buffer / byteOffset / byteLength
  std::size_t target_offset = 0, target_length = 0;
  std::size_t count = 0, stride = 0;
  Mode mode = Mode::Attributes;
  Filter filter = Filter::None;
};

/// The compressed views of a document (empty when it uses no EXT_meshopt_compression), checked:
/// InputError names the view and the field for unknown modes/filters, strides the mode does not
/// allow, count × stride different from the view's byteLength, ranges outside their buffers.
std::vector<MeshoptView> meshopt_views(const Json& json, const std::string& where);

/// Buffers marked `"EXT_meshopt_compression": {"fallback": true}` that carry no URI: they exist
/// only to hold decoded data and are never written as files.
std::vector<bool> meshopt_fallback_without_data(const Json& json);

/// Decodes view `v` from `source` (the bytes of its source buffer) into `target` (the bytes of
/// its target buffer, at least target_offset + target_length long). InputError when the stream
/// does not decode (corrupt, or a codec version libmeshoptimizer does not know).
void decode_meshopt_view(const MeshoptView& v, const std::string& source, std::string& target,
                         const std::string& where);

/// Encodes the decoded bytes `data` (count × stride) of an ATTRIBUTES view again with its filter;
/// `previous` is its current compressed stream (EXPONENTIAL takes its mantissa bits from it).
/// InputError for filters that cannot be re-applied to changed data (OCTAHEDRAL, QUATERNION:
/// never POSITION data) and for index views.
std::string encode_meshopt_view(const MeshoptView& v, const std::string& data,
                                const std::string& previous, const std::string& where);

}  // namespace cagemark::gltf
