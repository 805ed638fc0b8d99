#pragma once
/// \file obj_tags.h
/// OpenSubdiv's OBJ tag lines: `t <name> <nint>/<nfloat>/<nstring> ints... floats... strings...`.
/// Internal to formats/obj/.
#include <string>
#include <vector>

#include "formats/text/text_scan.h"
#include "mesh/cage.h"

namespace cagemark::detail {

/// Applies one tag line (tokens[0] == "t") to tags: crease, corner, interpolateboundary, hole,
/// smoothtriangles. facevaryinginterpolateboundary and unknown tags are ignored (they stay in
/// the source for rewrites). A malformed known tag throws InputError naming label and line.
void apply_obj_tag(const std::vector<Token>& tokens, std::size_t line, const std::string& label,
                   SubdivTags& tags);

/// Appends the tag lines that reproduce tags: interpolateboundary (always), smoothtriangles
/// (when set), one `t crease 2/1/0` line per crease, one `t corner 1/1/0` per corner, and one
/// `t hole` line with every hole face.
void append_obj_tags(std::string& out, const SubdivTags& tags);

}  // namespace cagemark::detail
