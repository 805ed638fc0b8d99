#pragma once
/// \file usda_values.h
/// Readers of the list values a cage needs: `[1, 2, 3]`, `[0.5, 2]` and `[(x, y, z), ...]`, with
/// trailing commas allowed (as Sdf does). Internal to formats/usd/.
#include <cstdint>
#include <string>
#include <vector>

#include "formats/usd/usda_lexer.h"
#include "formats/usd/usda_scan.h"

namespace cagemark::usd {

/// An int[] list; InputError on a non-integer element or a missing ',' / ']'.
void read_int_list(Lexer& lx, const std::string& attr, std::vector<std::int64_t>& out);

/// A float[] (as_float: each value rounded to float, as USD stores it) or double[] list; `inf`,
/// `-inf` and `nan` are numbers here (validation refuses them where they matter).
void read_float_list(Lexer& lx, const std::string& attr, bool as_float, std::vector<double>& out);

/// A point3f[] / point3d[] list of (x, y, z) tuples into points.values (rounded to the declared
/// precision) and points.slots (where each number's text is, for the in-place rewrite).
void read_point_list(Lexer& lx, RawPoints& points);

/// v as the declared float holds it: the nearest float, ±inf beyond the float range (a plain
/// cast would be undefined there), nan kept.
double as_stored_float(double v);

}  // namespace cagemark::usd
