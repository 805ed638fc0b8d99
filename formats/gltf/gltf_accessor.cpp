// Accessor access with every range checked first: a glTF file is input from anywhere, and an
// accessor that points past its view or buffer must be a message, never a read out of bounds.
#include "formats/gltf/gltf_accessor.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "core/error.h"

namespace cagemark::gltf {

namespace {

std::string acc_name(int a) { return "accessor " + std::to_string(a); }

std::uint64_t load_le(const char* p, int n) {
  std::uint64_t v = 0;
  for (int i = n - 1; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(p[i]);
  return v;
}

void store_le(char* p, std::uint64_t v, int n) {
  for (int i = 0; i < n; ++i) p[i] = static_cast<char>((v >> (8 * i)) & 0xff);
}

double decode(const char* p, int type) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
      return static_cast<std::int8_t>(load_le(p, 1));
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return static_cast<double>(load_le(p, 1));
    case TINYGLTF_COMPONENT_TYPE_SHORT:
      return static_cast<std::int16_t>(load_le(p, 2));
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
      return static_cast<double>(load_le(p, 2));
    case TINYGLTF_COMPONENT_TYPE_INT:
      return static_cast<std::int32_t>(load_le(p, 4));
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
      return static_cast<double>(load_le(p, 4));
    case TINYGLTF_COMPONENT_TYPE_FLOAT: {
      const std::uint32_t bits = static_cast<std::uint32_t>(load_le(p, 4));
      float f;
      std::memcpy(&f, &bits, 4);
      return f;
    }
    default:
      throw InputError("unknown accessor component type " + std::to_string(type));
  }
}

/// Range [lo, hi] and normalisation divisor of an integer component type.
void int_range(int type, double& lo, double& hi, double& divisor) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
      lo = -128, hi = 127, divisor = 127;
      return;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      lo = 0, hi = 255, divisor = 255;
      return;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
      lo = -32768, hi = 32767, divisor = 32767;
      return;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
      lo = 0, hi = 65535, divisor = 65535;
      return;
    case TINYGLTF_COMPONENT_TYPE_INT:
      lo = -2147483648.0, hi = 2147483647.0, divisor = 2147483647.0;
      return;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
      lo = 0, hi = 4294967295.0, divisor = 4294967295.0;
      return;
    default:
      throw InputError("unknown accessor component type " + std::to_string(type));
  }
}

bool is_signed(int type) {
  return type == TINYGLTF_COMPONENT_TYPE_BYTE || type == TINYGLTF_COMPONENT_TYPE_SHORT ||
         type == TINYGLTF_COMPONENT_TYPE_INT;
}

void check_range(std::size_t begin, std::size_t length, std::size_t limit,
                 const std::string& what) {
  if (begin > limit || length > limit - begin)
    throw InputError(what + " reaches past the end of its data (" + std::to_string(begin) + " + " +
                     std::to_string(length) + " > " + std::to_string(limit) + " bytes)");
}

const tinygltf::BufferView& view_of(const tinygltf::Model& m, int v, const BufferBytes& buffers,
                                    const std::string& what) {
  if (v < 0 || static_cast<std::size_t>(v) >= m.bufferViews.size())
    throw InputError(what + " names buffer view " + std::to_string(v) + ", which does not exist");
  const tinygltf::BufferView& bv = m.bufferViews[static_cast<std::size_t>(v)];
  if (bv.buffer < 0 || static_cast<std::size_t>(bv.buffer) >= buffers.size())
    throw InputError("buffer view " + std::to_string(v) + " names buffer " +
                     std::to_string(bv.buffer) + ", which does not exist");
  check_range(bv.byteOffset, bv.byteLength, buffers[static_cast<std::size_t>(bv.buffer)].size(),
              "buffer view " + std::to_string(v));
  return bv;
}

}  // namespace

BufferBytes model_buffers(const tinygltf::Model& m) {
  BufferBytes b;
  for (const auto& buf : m.buffers)
    b.emplace_back(reinterpret_cast<const char*>(buf.data.data()), buf.data.size());
  return b;
}

int components_of(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR:
      return 1;
    case TINYGLTF_TYPE_VEC2:
      return 2;
    case TINYGLTF_TYPE_VEC3:
      return 3;
    case TINYGLTF_TYPE_VEC4:
    case TINYGLTF_TYPE_MAT2:
      return 4;
    case TINYGLTF_TYPE_MAT3:
      return 9;
    case TINYGLTF_TYPE_MAT4:
      return 16;
    default:
      throw InputError("unknown accessor type " + std::to_string(type));
  }
}

int component_size(int t) {
  switch (t) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
      return 2;
    case TINYGLTF_COMPONENT_TYPE_INT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
      return 4;
    default:
      throw InputError("unknown accessor component type " + std::to_string(t));
  }
}

std::vector<Slot> element_slots(const tinygltf::Model& m, int a, const BufferBytes& buffers) {
  if (a < 0 || static_cast<std::size_t>(a) >= m.accessors.size())
    throw InputError(acc_name(a) + " does not exist");
  const tinygltf::Accessor& acc = m.accessors[static_cast<std::size_t>(a)];
  const std::string what = acc_name(a);
  const std::size_t esize = static_cast<std::size_t>(components_of(acc.type)) *
                            static_cast<std::size_t>(component_size(acc.componentType));
  const std::size_t count = acc.count;
  std::vector<Slot> slots(count);
  if (acc.bufferView >= 0) {
    const tinygltf::BufferView& bv = view_of(m, acc.bufferView, buffers, what);
    const std::size_t stride = bv.byteStride ? bv.byteStride : esize;
    if (stride < esize)
      throw InputError(what + ": byte stride " + std::to_string(stride) + " < element size");
    if (count > 0) check_range(acc.byteOffset, stride * (count - 1) + esize, bv.byteLength, what);
    for (std::size_t i = 0; i < count; ++i)
      slots[i] = {bv.buffer, bv.byteOffset + acc.byteOffset + i * stride};
  }
  if (acc.sparse.isSparse) {
    const auto& sp = acc.sparse;
    if (sp.count < 0 || static_cast<std::size_t>(sp.count) > count)
      throw InputError(what + ": sparse count " + std::to_string(sp.count) +
                       " exceeds the accessor's count");
    const std::size_t n = static_cast<std::size_t>(sp.count);
    const tinygltf::BufferView& iv =
        view_of(m, sp.indices.bufferView, buffers, what + " (sparse indices)");
    const tinygltf::BufferView& vv =
        view_of(m, sp.values.bufferView, buffers, what + " (sparse values)");
    const int isize = component_size(sp.indices.componentType);
    check_range(static_cast<std::size_t>(sp.indices.byteOffset),
                n * static_cast<std::size_t>(isize), iv.byteLength, what + " (sparse indices)");
    check_range(static_cast<std::size_t>(sp.values.byteOffset), n * esize, vv.byteLength,
                what + " (sparse values)");
    const char* ip = buffers[static_cast<std::size_t>(iv.buffer)].data() + iv.byteOffset +
                     static_cast<std::size_t>(sp.indices.byteOffset);
    for (std::size_t k = 0; k < n; ++k) {
      const std::uint64_t idx = load_le(ip + k * static_cast<std::size_t>(isize), isize);
      if (idx >= count)
        throw InputError(what + ": sparse index " + std::to_string(idx) + " is out of range");
      slots[idx] = {vv.buffer,
                    vv.byteOffset + static_cast<std::size_t>(sp.values.byteOffset) + k * esize};
    }
  }
  return slots;
}

std::vector<double> read_accessor(const tinygltf::Model& m, int a, const BufferBytes& buffers,
                                  bool normalize) {
  const std::vector<Slot> slots = element_slots(m, a, buffers);
  const tinygltf::Accessor& acc = m.accessors[static_cast<std::size_t>(a)];
  const int nc = components_of(acc.type), cs = component_size(acc.componentType);
  std::vector<double> out(slots.size() * static_cast<std::size_t>(nc), 0.0);
  for (std::size_t i = 0; i < slots.size(); ++i) {
    if (slots[i].buffer < 0) continue;
    const char* p = buffers[static_cast<std::size_t>(slots[i].buffer)].data() + slots[i].offset;
    for (int c = 0; c < nc; ++c) {
      const double raw = decode(p + c * cs, acc.componentType);
      out[i * static_cast<std::size_t>(nc) + static_cast<std::size_t>(c)] =
          normalize ? dequantize_component(raw, acc.componentType, acc.normalized) : raw;
    }
  }
  return out;
}

double quantize_component(double v, int type, bool normalized) {
  if (type == TINYGLTF_COMPONENT_TYPE_FLOAT) return static_cast<double>(static_cast<float>(v));
  double lo, hi, d;
  int_range(type, lo, hi, d);
  return std::clamp(std::round(normalized ? v * d : v), lo, hi);
}

double dequantize_component(double raw, int type, bool normalized) {
  if (type == TINYGLTF_COMPONENT_TYPE_FLOAT || !normalized) return raw;
  double lo, hi, d;
  int_range(type, lo, hi, d);
  const double f = raw / d;
  return is_signed(type) ? std::max(f, -1.0) : f;
}

void store_component(char* dst, int type, double raw) {
  if (type == TINYGLTF_COMPONENT_TYPE_FLOAT) {
    const float f = static_cast<float>(raw);
    std::uint32_t bits;
    std::memcpy(&bits, &f, 4);
    store_le(dst, bits, 4);
    return;
  }
  const auto v = static_cast<std::int64_t>(raw);
  store_le(dst, static_cast<std::uint64_t>(v), component_size(type));
}

std::string pack(const std::vector<double>& raw, int type) {
  const int cs = component_size(type);
  std::string out(raw.size() * static_cast<std::size_t>(cs), '\0');
  for (std::size_t i = 0; i < raw.size(); ++i)
    store_component(&out[i * static_cast<std::size_t>(cs)], type, raw[i]);
  return out;
}

}  // namespace cagemark::gltf
