#pragma once
/// \file gltf_accessor.h
/// Internal to formats/gltf: reading and writing accessor elements — component types, the
/// `normalized` flag, byte strides, interleaved views and sparse substitution — over tinygltf's
/// accessor and buffer-view records and a set of buffer bytes (the file's, or the copies being
/// written).
#include <string_view>
#include <vector>

#include "formats/gltf/tinygltf.h"

namespace cagemark::gltf {

/// The bytes of every buffer, by buffer index.
using BufferBytes = std::vector<std::string_view>;
/// Views of the model's own buffers (including the ones tinygltf added for decoded Draco data).
BufferBytes model_buffers(const tinygltf::Model& m);

/// Where the bytes of one element live: buffer index and byte offset (-1: nowhere, the
/// element is zero by the sparse rule "no bufferView: initialised to zeros").
struct Slot {
  int buffer = -1;
  std::size_t offset = 0;
};

/// Components per element of a tinygltf TINYGLTF_TYPE_* (1 .. 16).
int components_of(int type);
/// Bytes per component of a component type (1, 2, 4); InputError for unknown types.
int component_size(int component_type);

/// Slots of every element of accessor `a` (sparse substitutions point into the values view).
/// Every range is checked against its view and buffer: InputError names the accessor.
std::vector<Slot> element_slots(const tinygltf::Model& m, int a, const BufferBytes& buffers);

/// Element values of accessor `a`, count × components row-major. Raw component values, or,
/// with `normalize` and a normalized integer accessor, the floats they stand for (glTF 2.0
/// §3.11: max(c / 127, −1) for BYTE, c / 255 for UNSIGNED_BYTE, ... ).
std::vector<double> read_accessor(const tinygltf::Model& m, int a, const BufferBytes& buffers,
                                  bool normalize);

/// The raw stored value for a float `v` in a component of this type: the float32 rounding for
/// FLOAT, else round(v · scale) clamped to the type's range (scale = the normalisation divisor
/// for normalized types, 1 otherwise).
double quantize_component(double v, int component_type, bool normalized);
/// The float a raw component value stands for (inverse of the normalisation; identity for
/// FLOAT and non-normalized integers).
double dequantize_component(double raw, int component_type, bool normalized);

/// Stores raw value `raw` (already representable) as one component at `dst`.
void store_component(char* dst, int component_type, double raw);

/// Tightly packed bytes of `values` (count × components) in the component type.
std::string pack(const std::vector<double>& raw_values, int component_type);

}  // namespace cagemark::gltf
