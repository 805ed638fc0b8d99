#pragma once
/// \file scalar.h
/// Scalar storage types (the PLY set) and where one vertex coordinate lives in a source file, so
/// that a document can be written back with only its coordinates changed.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace cagemark {

/// A stored scalar type. Names follow PLY ("char"/"int8", "uchar"/"uint8", ... "double"/"float64").
enum class ScalarType : std::uint8_t {
  Int8,
  UInt8,
  Int16,
  UInt16,
  Int32,
  UInt32,
  Float32,
  Float64
};

/// Size in bytes of one value of type t (1, 2, 4 or 8).
std::size_t scalar_size(ScalarType t);
/// True for the six integer types.
bool scalar_is_integer(ScalarType t);
/// Canonical PLY name ("char", "uchar", "short", "ushort", "int", "uint", "float", "double").
const char* scalar_name(ScalarType t);
/// Parses a PLY type name, both spellings ("int" or "int32", ...); nullopt when unknown.
std::optional<ScalarType> parse_scalar_name(std::string_view name);

/// Where one coordinate of one vertex lives in CageDocument::source.
struct CoordinateSlot {
  std::size_t offset = 0;                 ///< first byte of the token / value in the source
  std::uint32_t length = 0;               ///< token length (text) or scalar_size(type) (binary)
  ScalarType type = ScalarType::Float64;  ///< declared type (text OBJ/OFF: Float64)
  bool text = true;         ///< decimal token (OBJ, OFF, ASCII PLY) or raw binary value
  bool big_endian = false;  ///< binary only: byte order of the stored value
};

/// Reads a binary scalar at p (scalar_size(t) bytes, given byte order) as a double.
double read_binary_scalar(const char* p, ScalarType t, bool big_endian);
/// Reads a binary integer scalar at p; t must be an integer type.
std::int64_t read_binary_integer(const char* p, ScalarType t, bool big_endian);
/// Encodes v as type t (integers: rounded to nearest) into p (scalar_size(t) bytes).
/// Throws UsageError when v does not fit the type's range.
void write_binary_scalar(char* p, ScalarType t, bool big_endian, double v);

/// Appends the shortest decimal text that parses back to exactly v (std::to_chars).
void append_shortest(std::string& out, double v);
/// Appends v as text for a slot of declared type t: integer types get the rounded integer
/// (UsageError when out of range), float types the shortest round-trip double.
void append_text_scalar(std::string& out, ScalarType t, double v);

}  // namespace cagemark
