#pragma once
/// \file parsed_cage.h
/// What each per-format reader returns to the dispatch in cage_io.cpp: the cage (not yet
/// validated) and the 3 coordinate slots per vertex. Internal to formats/.
#include <string>
#include <vector>

#include "formats/scalar.h"
#include "mesh/cage.h"

namespace cagemark::detail {

struct ParsedCage {
  Cage cage;
  std::vector<CoordinateSlot> slots;  ///< 3 per vertex, x y z, increasing offsets
  bool scheme_from_name = false;      ///< OBJ: the scheme came from the name's prefix alone
};

/// OBJ with OpenSubdiv tag lines (formats/obj/).
ParsedCage parse_obj(const std::string& bytes, const std::string& name);
std::string write_obj(const Cage& cage);

/// OFF and its COFF/NOFF/CNOFF/STOFF variants (formats/off/).
ParsedCage parse_off(const std::string& bytes, const std::string& name);
std::string write_off(const Cage& cage);

/// PLY ascii / binary little / big endian (formats/ply/).
ParsedCage parse_ply(const std::string& bytes, const std::string& name);
std::string write_ply(const Cage& cage, bool binary);

}  // namespace cagemark::detail
