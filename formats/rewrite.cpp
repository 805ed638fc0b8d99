// Write-back with only coordinates changed: copy the source between coordinate slots, and put a
// new token (text) or new bytes (binary, same width) in a slot only when its value changed, so an
// unchanged cage gives back the very same bytes.
#include <cmath>
#include <cstring>

#include "core/error.h"
#include "formats/cage_io.h"

namespace cagemark {

namespace {

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

}  // namespace

std::string rewrite_positions(const CageDocument& doc, const Positions& p) {
  const std::size_t nv = doc.cage.num_vertices();
  if (static_cast<std::size_t>(p.rows()) != nv)
    throw UsageError("rewrite_positions: " + std::to_string(p.rows()) +
                     " positions given for a cage of " + std::to_string(nv) +
                     " vertices; one row per vertex is needed");
  const auto& slots = doc.coordinate_slots();
  if (slots.size() != 3 * nv || static_cast<std::size_t>(doc.cage.positions.rows()) != nv)
    throw UsageError(
        "rewrite_positions: the document was not made by parse_cage (or was modified)");
  const std::string& src = doc.source;
  std::string out;
  out.reserve(src.size() + src.size() / 8);
  std::size_t copied = 0;
  for (std::size_t k = 0; k < slots.size(); ++k) {
    const auto row = static_cast<Eigen::Index>(k / 3);
    const int col = static_cast<int>(k % 3);
    const double v = p(row, col);
    if (!std::isfinite(v))
      throw UsageError("rewrite_positions: vertex " + std::to_string(row) +
                       " has a non-finite coordinate; every coordinate must be finite");
    if (same_bits(v, doc.cage.positions(row, col))) continue;
    const CoordinateSlot& s = slots[k];
    if (s.offset < copied || s.offset + s.length > src.size())
      throw UsageError(
          "rewrite_positions: the document's source no longer matches its coordinate slots");
    out.append(src, copied, s.offset - copied);
    if (s.text) {
      append_text_scalar(out, s.type, v);
    } else {
      char buf[8];
      write_binary_scalar(buf, s.type, s.big_endian, v);
      out.append(buf, s.length);
    }
    copied = s.offset + s.length;
  }
  out.append(src, copied, std::string::npos);
  return out;
}

}  // namespace cagemark
