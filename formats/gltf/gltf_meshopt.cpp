// EXT_meshopt_compression decoding and re-encoding through libmeshoptimizer. The JSON is input
// from anywhere: every mode, filter, stride, count and range is checked against the extension's
// rules and the buffers before a decoder sees it.
#include "formats/gltf/gltf_meshopt.h"

#include <meshoptimizer.h>

#include <algorithm>
#include <cstdint>
#include <cstring>

#include "core/error.h"

namespace cagemark::gltf {

namespace {

using Mode = MeshoptView::Mode;
using Filter = MeshoptView::Filter;

/// A non-negative integer field of `o` (or `fallback` when absent); InputError otherwise.
std::size_t size_field(const Json& o, const char* key, std::size_t fallback, bool required,
                       const std::string& what) {
  if (!o.contains(key)) {
    if (required) throw InputError(what + " has no \"" + key + "\"");
    return fallback;
  }
  const Json& v = o[key];
  if (v.is_number_unsigned()) return v.get<std::size_t>();
  if (v.is_number_integer() && v.get<std::int64_t>() >= 0)
    return static_cast<std::size_t>(v.get<std::int64_t>());
  throw InputError(what + ": \"" + key + "\" must be a non-negative integer");
}

std::string string_field(const Json& o, const char* key, const std::string& fallback,
                         const std::string& what) {
  if (!o.contains(key)) return fallback;
  if (!o[key].is_string()) throw InputError(what + ": \"" + key + "\" must be a string");
  return o[key].get<std::string>();
}

void check_inside(std::size_t offset, std::size_t length, std::size_t buffer_length,
                  const std::string& what) {
  if (offset > buffer_length || length > buffer_length - offset)
    throw InputError(what + " reaches past the end of its buffer (" + std::to_string(offset) +
                     " + " + std::to_string(length) + " > " + std::to_string(buffer_length) +
                     " bytes)");
}

/// Mantissa bits an EXPONENTIAL stream used: the widest signed 24-bit mantissa of its raw values.
int exponent_filter_bits(const std::string& raw) {
  int bits = 1;
  for (std::size_t i = 0; i + 4 <= raw.size(); i += 4) {
    std::uint32_t u;
    std::memcpy(&u, raw.data() + i, 4);
    std::int32_t m = static_cast<std::int32_t>(u << 8) >> 8;  // sign-extended low 24 bits
    std::uint32_t a = m < 0 ? static_cast<std::uint32_t>(-static_cast<std::int64_t>(m))
                            : static_cast<std::uint32_t>(m);
    int width = 1;  // the sign
    while (a) ++width, a >>= 1;
    bits = std::max(bits, width);
  }
  return std::min(bits, 24);
}

}  // namespace

std::vector<MeshoptView> meshopt_views(const Json& j, const std::string& where) {
  std::vector<MeshoptView> out;
  if (!j.contains("bufferViews") || !j["bufferViews"].is_array()) return out;
  const std::size_t nbuf =
      j.contains("buffers") && j["buffers"].is_array() ? j["buffers"].size() : 0;
  auto buffer_length = [&](std::size_t b) {
    return size_field(j["buffers"][b], "byteLength", 0, true, "buffer " + std::to_string(b));
  };
  for (std::size_t v = 0; v < j["bufferViews"].size(); ++v) {
    const Json& bv = j["bufferViews"][v];
    if (!bv.is_object() || !bv.contains("extensions") || !bv["extensions"].is_object() ||
        !bv["extensions"].contains(kMeshopt))
      continue;
    const std::string what = where + ": buffer view " + std::to_string(v) + " (" + kMeshopt + ")";
    const Json& e = bv["extensions"][kMeshopt];
    if (!e.is_object()) throw InputError(what + ": the extension must be an object");
    MeshoptView m;
    m.view = static_cast<int>(v);
    const std::size_t src = size_field(e, "buffer", 0, true, what);
    const std::size_t dst = size_field(bv, "buffer", 0, true, "buffer view " + std::to_string(v));
    if (src >= nbuf || dst >= nbuf) throw InputError(what + " names a buffer that does not exist");
    m.source_buffer = static_cast<int>(src);
    m.target_buffer = static_cast<int>(dst);
    m.source_offset = size_field(e, "byteOffset", 0, false, what);
    m.source_length = size_field(e, "byteLength", 0, true, what);
    m.target_offset = size_field(bv, "byteOffset", 0, false, what);
    m.target_length = size_field(bv, "byteLength", 0, true, what);
    m.count = size_field(e, "count", 0, true, what);
    m.stride = size_field(e, "byteStride", 0, true, what);
    check_inside(m.source_offset, m.source_length, buffer_length(src), what + "'s compressed data");
    check_inside(m.target_offset, m.target_length, buffer_length(dst), what + "'s decoded data");
    const std::string mode = string_field(e, "mode", "", what);
    const std::string filter = string_field(e, "filter", "NONE", what);
    if (mode == "ATTRIBUTES")
      m.mode = Mode::Attributes;
    else if (mode == "TRIANGLES")
      m.mode = Mode::Triangles;
    else if (mode == "INDICES")
      m.mode = Mode::Indices;
    else
      throw InputError(what + " has mode '" + mode +
                       "'; the extension defines ATTRIBUTES, TRIANGLES and INDICES");
    if (filter == "NONE")
      m.filter = Filter::None;
    else if (filter == "OCTAHEDRAL")
      m.filter = Filter::Octahedral;
    else if (filter == "QUATERNION")
      m.filter = Filter::Quaternion;
    else if (filter == "EXPONENTIAL")
      m.filter = Filter::Exponential;
    else
      throw InputError(what + " has filter '" + filter +
                       "'; the extension defines NONE, OCTAHEDRAL, QUATERNION and EXPONENTIAL");
    const bool attributes = m.mode == Mode::Attributes;
    if (attributes ? (m.stride == 0 || m.stride % 4 != 0 || m.stride > 256)
                   : (m.stride != 2 && m.stride != 4))
      throw InputError(what + ": byteStride " + std::to_string(m.stride) +
                       (attributes ? " (ATTRIBUTES needs a multiple of 4, at most 256)"
                                   : " (indices need 2 or 4)"));
    if (m.mode == Mode::Triangles && m.count % 3 != 0)
      throw InputError(what + ": TRIANGLES count " + std::to_string(m.count) +
                       " is not a multiple of 3");
    if (m.filter != Filter::None && !attributes)
      throw InputError(what + ": a filter needs mode ATTRIBUTES");
    if ((m.filter == Filter::Octahedral && m.stride != 4 && m.stride != 8) ||
        (m.filter == Filter::Quaternion && m.stride != 8))
      throw InputError(what + ": byteStride " + std::to_string(m.stride) + " does not fit filter " +
                       filter);
    if (m.count > m.target_length / m.stride)
      throw InputError(what + ": count × byteStride (" + std::to_string(m.count) + " × " +
                       std::to_string(m.stride) + ") exceeds the view's byteLength " +
                       std::to_string(m.target_length));
    out.push_back(m);
  }
  return out;
}

std::vector<bool> meshopt_fallback_without_data(const Json& j) {
  std::vector<bool> out;
  if (!j.contains("buffers") || !j["buffers"].is_array()) return out;
  for (const Json& b : j["buffers"]) {
    bool fallback = b.is_object() && !b.contains("uri") && b.contains("extensions") &&
                    b["extensions"].is_object() && b["extensions"].contains(kMeshopt) &&
                    b["extensions"][kMeshopt].is_object() &&
                    b["extensions"][kMeshopt].value("fallback", false) == true;
    out.push_back(fallback);
  }
  return out;
}

void decode_meshopt_view(const MeshoptView& v, const std::string& source, std::string& target,
                         const std::string& where) {
  const std::string what =
      where + ": buffer view " + std::to_string(v.view) + " (" + kMeshopt + ")";
  check_inside(v.source_offset, v.source_length, source.size(), what + "'s compressed data");
  check_inside(v.target_offset, v.count * v.stride, target.size(), what + "'s decoded data");
  const auto* in = reinterpret_cast<const unsigned char*>(source.data() + v.source_offset);
  void* out = target.data() + v.target_offset;
  int rc = 0;
  switch (v.mode) {
    case Mode::Attributes:
      rc = meshopt_decodeVertexBuffer(out, v.count, v.stride, in, v.source_length);
      break;
    case Mode::Triangles:
      rc = meshopt_decodeIndexBuffer(out, v.count, v.stride, in, v.source_length);
      break;
    case Mode::Indices:
      rc = meshopt_decodeIndexSequence(out, v.count, v.stride, in, v.source_length);
      break;
  }
  if (rc != 0)
    throw InputError(
        what + " does not decode (meshoptimizer error " + std::to_string(rc) +
        "): a corrupt stream, or a codec version newer than this build's libmeshoptimizer " +
        std::to_string(MESHOPTIMIZER_VERSION / 1000) + "." +
        std::to_string(MESHOPTIMIZER_VERSION % 1000 / 10) + " reads");
  switch (v.filter) {
    case Filter::None:
      break;
    case Filter::Octahedral:
      meshopt_decodeFilterOct(out, v.count, v.stride);
      break;
    case Filter::Quaternion:
      meshopt_decodeFilterQuat(out, v.count, v.stride);
      break;
    case Filter::Exponential:
      meshopt_decodeFilterExp(out, v.count, v.stride);
      break;
  }
}

std::string encode_meshopt_view(const MeshoptView& v, const std::string& data,
                                const std::string& previous, const std::string& where) {
  const std::string what =
      where + ": buffer view " + std::to_string(v.view) + " (" + kMeshopt + ")";
  if (v.mode != Mode::Attributes)
    throw InputError(what + " holds indices; only vertex data are written back");
  if (v.filter == Filter::Octahedral || v.filter == Filter::Quaternion)
    throw InputError(what + " uses filter " +
                     (v.filter == Filter::Octahedral ? "OCTAHEDRAL" : "QUATERNION") +
                     ", which encodes directions, not positions; its data cannot carry a mark");
  if (data.size() != v.count * v.stride)
    throw InternalError(what + ": re-encoding got the wrong number of bytes");
  std::string filtered = data;
  if (v.filter == Filter::Exponential) {
    // The stream's raw values (before the filter) tell how many mantissa bits the input kept.
    std::string raw(v.count * v.stride, '\0');
    if (meshopt_decodeVertexBuffer(raw.data(), v.count, v.stride,
                                   reinterpret_cast<const unsigned char*>(previous.data()),
                                   previous.size()) != 0)
      throw InputError(what + " does not decode");
    std::vector<float> f(data.size() / 4);
    std::memcpy(f.data(), data.data(), data.size());
    meshopt_encodeFilterExp(filtered.data(), v.count, v.stride, exponent_filter_bits(raw),
                            f.data());
  }
  std::string out(meshopt_encodeVertexBufferBound(v.count, v.stride), '\0');
  const std::size_t n = meshopt_encodeVertexBuffer(reinterpret_cast<unsigned char*>(out.data()),
                                                   out.size(), filtered.data(), v.count, v.stride);
  if (n == 0) throw InternalError(what + ": meshoptimizer could not encode the vertex data");
  out.resize(n);
  return out;
}

}  // namespace cagemark::gltf
