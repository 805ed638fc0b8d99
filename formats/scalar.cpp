#include "formats/scalar.h"

#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>

#include "core/error.h"

namespace cagemark {

namespace {

bool host_is_big_endian() {
  const std::uint16_t one = 1;
  unsigned char first;
  std::memcpy(&first, &one, 1);
  return first == 0;
}

// Copies n bytes from src to dst, reversing them when the stored order differs from the host's.
void copy_ordered(void* dst, const void* src, std::size_t n, bool big_endian) {
  static const bool host_big = host_is_big_endian();
  if (big_endian == host_big) {
    std::memcpy(dst, src, n);
    return;
  }
  auto* d = static_cast<unsigned char*>(dst);
  const auto* s = static_cast<const unsigned char*>(src);
  for (std::size_t i = 0; i < n; ++i) d[i] = s[n - 1 - i];
}

template <typename T>
T load(const char* p, bool big_endian) {
  T v;
  copy_ordered(&v, p, sizeof(T), big_endian);
  return v;
}

template <typename T>
void store(char* p, bool big_endian, T v) {
  copy_ordered(p, &v, sizeof(T), big_endian);
}

// Rounds v to the integer type's range or refuses: a moved coordinate that an integer property
// cannot hold must not be silently clamped.
template <typename T>
T rounded(double v, ScalarType t) {
  const double r = std::nearbyint(v);
  if (!(r >= static_cast<double>(std::numeric_limits<T>::min()) &&
        r <= static_cast<double>(std::numeric_limits<T>::max())))
    throw UsageError("coordinate " + std::to_string(v) +
                     " does not fit the file's property type '" + scalar_name(t) +
                     "'; write to a format with floating-point coordinates");
  return static_cast<T>(r);
}

}  // namespace

std::size_t scalar_size(ScalarType t) {
  switch (t) {
    case ScalarType::Int8:
    case ScalarType::UInt8:
      return 1;
    case ScalarType::Int16:
    case ScalarType::UInt16:
      return 2;
    case ScalarType::Int32:
    case ScalarType::UInt32:
    case ScalarType::Float32:
      return 4;
    case ScalarType::Float64:
      return 8;
  }
  return 8;
}

bool scalar_is_integer(ScalarType t) {
  return t != ScalarType::Float32 && t != ScalarType::Float64;
}

const char* scalar_name(ScalarType t) {
  switch (t) {
    case ScalarType::Int8:
      return "char";
    case ScalarType::UInt8:
      return "uchar";
    case ScalarType::Int16:
      return "short";
    case ScalarType::UInt16:
      return "ushort";
    case ScalarType::Int32:
      return "int";
    case ScalarType::UInt32:
      return "uint";
    case ScalarType::Float32:
      return "float";
    case ScalarType::Float64:
      return "double";
  }
  return "?";
}

std::optional<ScalarType> parse_scalar_name(std::string_view n) {
  if (n == "char" || n == "int8") return ScalarType::Int8;
  if (n == "uchar" || n == "uint8") return ScalarType::UInt8;
  if (n == "short" || n == "int16") return ScalarType::Int16;
  if (n == "ushort" || n == "uint16") return ScalarType::UInt16;
  if (n == "int" || n == "int32") return ScalarType::Int32;
  if (n == "uint" || n == "uint32") return ScalarType::UInt32;
  if (n == "float" || n == "float32") return ScalarType::Float32;
  if (n == "double" || n == "float64") return ScalarType::Float64;
  return std::nullopt;
}

std::int64_t read_binary_integer(const char* p, ScalarType t, bool be) {
  switch (t) {
    case ScalarType::Int8:
      return load<std::int8_t>(p, be);
    case ScalarType::UInt8:
      return load<std::uint8_t>(p, be);
    case ScalarType::Int16:
      return load<std::int16_t>(p, be);
    case ScalarType::UInt16:
      return load<std::uint16_t>(p, be);
    case ScalarType::Int32:
      return load<std::int32_t>(p, be);
    case ScalarType::UInt32:
      return load<std::uint32_t>(p, be);
    case ScalarType::Float32:
    case ScalarType::Float64:
      break;
  }
  throw InternalError("read_binary_integer called with a floating-point type");
}

double read_binary_scalar(const char* p, ScalarType t, bool be) {
  if (t == ScalarType::Float32) return static_cast<double>(load<float>(p, be));
  if (t == ScalarType::Float64) return load<double>(p, be);
  return static_cast<double>(read_binary_integer(p, t, be));
}

void write_binary_scalar(char* p, ScalarType t, bool be, double v) {
  switch (t) {
    case ScalarType::Int8:
      store(p, be, rounded<std::int8_t>(v, t));
      return;
    case ScalarType::UInt8:
      store(p, be, rounded<std::uint8_t>(v, t));
      return;
    case ScalarType::Int16:
      store(p, be, rounded<std::int16_t>(v, t));
      return;
    case ScalarType::UInt16:
      store(p, be, rounded<std::uint16_t>(v, t));
      return;
    case ScalarType::Int32:
      store(p, be, rounded<std::int32_t>(v, t));
      return;
    case ScalarType::UInt32:
      store(p, be, rounded<std::uint32_t>(v, t));
      return;
    case ScalarType::Float32:
      if (std::isfinite(v) && std::fabs(v) > static_cast<double>(std::numeric_limits<float>::max()))
        throw UsageError("coordinate " + std::to_string(v) +
                         " does not fit the file's property type 'float'");
      store(p, be, static_cast<float>(v));
      return;
    case ScalarType::Float64:
      store(p, be, v);
      return;
  }
}

void append_shortest(std::string& out, double v) {
  char buf[64];
  auto res = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, res.ptr);
}

void append_text_scalar(std::string& out, ScalarType t, double v) {
  if (!scalar_is_integer(t)) {
    append_shortest(out, v);
    return;
  }
  // Through the binary path so the range check and rounding are the same for text and binary.
  char tmp[8];
  write_binary_scalar(tmp, t, false, v);
  const std::int64_t i = read_binary_integer(tmp, t, false);
  char buf[32];
  auto res = std::to_chars(buf, buf + sizeof buf, i);
  out.append(buf, res.ptr);
}

}  // namespace cagemark
