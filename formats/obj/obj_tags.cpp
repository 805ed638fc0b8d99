#include "formats/obj/obj_tags.h"

#include <algorithm>
#include <cmath>

#include "formats/scalar.h"

namespace cagemark::detail {

namespace {

struct TagArgs {
  std::vector<std::int64_t> ints;
  std::vector<double> floats;
  std::vector<std::string_view> strings;
};

// Parses "<nint>/<nfloat>/<nstring>"; false when malformed.
bool parse_counts(std::string_view t, std::int64_t counts[3]) {
  for (int k = 0; k < 3; ++k) {
    const std::size_t slash = k < 2 ? t.find('/') : std::string_view::npos;
    if (k < 2 && slash == std::string_view::npos) return false;
    const auto v = parse_int(t.substr(0, slash));
    if (!v || *v < 0) return false;
    counts[k] = *v;
    if (k < 2) t.remove_prefix(slash + 1);
  }
  return true;
}

std::uint32_t vertex_index(std::int64_t v, const char* tag, std::size_t line,
                           const std::string& label) {
  if (v < 0 || v > static_cast<std::int64_t>(UINT32_MAX))
    fail_at_line(label, line,
                 std::string("'") + tag + "' tag index " + std::to_string(v) +
                     " is out of range; tag indices are 0-based and non-negative");
  return static_cast<std::uint32_t>(v);
}

// OpenSubdiv clamps negative sharpness to 0; non-finite sharpness has no meaning (>= 10 is
// already infinitely sharp), so it is refused.
double sharpness(double s, const char* tag, std::size_t line, const std::string& label) {
  if (!std::isfinite(s))
    fail_at_line(label, line,
                 std::string("'") + tag +
                     "' tag sharpness is not finite; use a finite number (>= 10 is "
                     "infinitely sharp)");
  return std::max(0.0, s);
}

void apply_crease(const TagArgs& a, std::size_t line, const std::string& label, SubdivTags& tags) {
  const std::size_t n = a.ints.size(), f = a.floats.size();
  std::vector<std::uint32_t> v;
  for (auto i : a.ints) v.push_back(vertex_index(i, "crease", line, label));
  if (n >= 2 && n % 2 == 0 && (f == 1 || f == n / 2)) {
    // OpenSubdiv's regression reader takes the ints two by two: separate edges.
    for (std::size_t k = 0; k < n / 2; ++k)
      tags.creases.push_back(
          {v[2 * k], v[2 * k + 1], sharpness(a.floats[f == 1 ? 0 : k], "crease", line, label)});
  } else if (n >= 3 && f == n - 1) {
    for (std::size_t k = 0; k + 1 < n; ++k)
      tags.creases.push_back({v[k], v[k + 1], sharpness(a.floats[k], "crease", line, label)});
  } else {
    fail_at_line(label, line,
                 "'crease' tag has " + std::to_string(n) + " vertex indices and " +
                     std::to_string(f) +
                     " sharpness values; it needs 2k indices with 1 or k values (k edges), or "
                     "n >= 3 indices with n-1 values (a chain)");
  }
}

void apply_corner(const TagArgs& a, std::size_t line, const std::string& label, SubdivTags& tags) {
  const std::size_t n = a.ints.size(), f = a.floats.size();
  if (n == 0 || !(f == 1 || f == n))
    fail_at_line(label, line,
                 "'corner' tag has " + std::to_string(n) + " vertex indices and " +
                     std::to_string(f) +
                     " sharpness values; it needs n >= 1 indices and 1 or n values");
  for (std::size_t k = 0; k < n; ++k)
    tags.corners.push_back({vertex_index(a.ints[k], "corner", line, label),
                            sharpness(a.floats[f == 1 ? 0 : k], "corner", line, label)});
}

void apply_boundary(const TagArgs& a, std::size_t line, const std::string& label,
                    SubdivTags& tags) {
  if (a.ints.size() != 1 || a.ints[0] < 0 || a.ints[0] > 2)
    fail_at_line(label, line,
                 "'interpolateboundary' tag needs exactly one integer: 0 (none), 1 "
                 "(edge-and-corner) or 2 (edge-only)");
  static const BoundaryInterpolation kinds[] = {BoundaryInterpolation::None,
                                                BoundaryInterpolation::EdgeAndCorner,
                                                BoundaryInterpolation::EdgeOnly};
  tags.boundary = kinds[a.ints[0]];
}

void apply_smooth_triangles(const TagArgs& a, std::size_t line, const std::string& label,
                            SubdivTags& tags) {
  if (a.strings.size() != 1 || (a.strings[0] != "catmark" && a.strings[0] != "smooth"))
    fail_at_line(label, line, "'smoothtriangles' tag needs one string: 'catmark' or 'smooth'");
  tags.smooth_triangles = a.strings[0] == "smooth";
}

}  // namespace

void apply_obj_tag(const std::vector<Token>& tok, std::size_t line, const std::string& label,
                   SubdivTags& tags) {
  if (tok.size() < 2) fail_at_line(label, line, "tag line 't' has no tag name");
  const std::string_view name = tok[1].text;
  const bool known = name == "crease" || name == "corner" || name == "interpolateboundary" ||
                     name == "hole" || name == "smoothtriangles";
  if (!known) return;  // facevaryinginterpolateboundary, creasemethod, ...: kept, not used
  std::int64_t counts[3];
  if (tok.size() < 3 || !parse_counts(tok[2].text, counts))
    fail_at_line(label, line,
                 "'" + std::string(name) +
                     "' tag needs its argument counts as <ints>/<floats>/<strings>, "
                     "e.g. 't crease 2/1/0 0 1 2.5'");
  const std::size_t given = tok.size() - 3;
  if (counts[0] > static_cast<std::int64_t>(given) ||
      counts[1] > static_cast<std::int64_t>(given) ||
      counts[2] > static_cast<std::int64_t>(given) ||
      static_cast<std::size_t>(counts[0] + counts[1] + counts[2]) != given)
    fail_at_line(label, line,
                 "'" + std::string(name) + "' tag declares " + std::string(tok[2].text) +
                     " arguments but has " + std::to_string(given));
  TagArgs a;
  std::size_t k = 3;
  for (std::int64_t i = 0; i < counts[0]; ++i, ++k) {
    auto v = parse_int(tok[k].text);
    if (!v) fail_at_line(label, line, "tag argument " + quote(tok[k].text) + " is not an integer");
    a.ints.push_back(*v);
  }
  for (std::int64_t i = 0; i < counts[1]; ++i, ++k) {
    auto v = parse_double(tok[k].text);
    if (!v) fail_at_line(label, line, "tag argument " + quote(tok[k].text) + " is not a number");
    a.floats.push_back(*v);
  }
  for (std::int64_t i = 0; i < counts[2]; ++i, ++k) a.strings.push_back(tok[k].text);

  if (name == "crease") {
    apply_crease(a, line, label, tags);
  } else if (name == "corner") {
    apply_corner(a, line, label, tags);
  } else if (name == "interpolateboundary") {
    apply_boundary(a, line, label, tags);
  } else if (name == "hole") {
    for (auto f : a.ints) {
      if (f < 0 || f > static_cast<std::int64_t>(UINT32_MAX))
        fail_at_line(
            label, line,
            "'hole' tag face " + std::to_string(f) + " is out of range; face indices are 0-based");
      tags.holes.push_back(static_cast<std::uint32_t>(f));
    }
  } else {
    apply_smooth_triangles(a, line, label, tags);
  }
}

void append_obj_tags(std::string& out, const SubdivTags& tags) {
  // OpenSubdiv's values: 0 none, 1 edge-and-corner, 2 edge-only.
  const char* ib = tags.boundary == BoundaryInterpolation::None            ? "0"
                   : tags.boundary == BoundaryInterpolation::EdgeAndCorner ? "1"
                                                                           : "2";
  out += "t interpolateboundary 1/0/0 ";
  out += ib;
  out += '\n';
  if (tags.smooth_triangles) out += "t smoothtriangles 0/0/1 smooth\n";
  // One edge per line: OpenSubdiv's reader indexes per-edge sharpness oddly when a line holds
  // several, so single-edge lines are the form every reader agrees on.
  for (const Crease& c : tags.creases) {
    out += "t crease 2/1/0 " + std::to_string(c.v0) + ' ' + std::to_string(c.v1) + ' ';
    append_shortest(out, c.sharpness);
    out += '\n';
  }
  for (const Corner& c : tags.corners) {
    out += "t corner 1/1/0 " + std::to_string(c.v) + ' ';
    append_shortest(out, c.sharpness);
    out += '\n';
  }
  if (!tags.holes.empty()) {
    out += "t hole " + std::to_string(tags.holes.size()) + "/0/0";
    for (auto h : tags.holes) out += ' ' + std::to_string(h);
    out += '\n';
  }
}

}  // namespace cagemark::detail
