#pragma once
/// \file ply.h
/// PLY header model and parser. Internal to formats/ply/.
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "formats/scalar.h"

namespace cagemark::detail {

enum class PlyEncoding { Ascii, BinaryLittleEndian, BinaryBigEndian };

struct PlyProperty {
  std::string name;
  bool is_list = false;
  ScalarType count_type = ScalarType::UInt8;  ///< lists only
  ScalarType value_type = ScalarType::Float32;
};

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;  ///< as declared; never trusted for allocation
  std::vector<PlyProperty> properties;
};

struct PlyHeader {
  PlyEncoding encoding = PlyEncoding::Ascii;
  std::vector<PlyElement> elements;
  std::size_t body_offset = 0;  ///< first byte after the end_header line
  std::size_t body_line = 0;    ///< line number of the body's first line (ASCII messages)
};

/// True when bytes start with the PLY magic: "ply" followed by LF, CRLF or CR.
bool has_ply_magic(std::string_view bytes);

/// Parses the header. Line ends are those of the magic line: a lone CR (as in Draco's Box.ply)
/// or LF (with an optional CR before it). InputError, naming label and line, when malformed.
PlyHeader parse_ply_header(std::string_view bytes, const std::string& label);

}  // namespace cagemark::detail
