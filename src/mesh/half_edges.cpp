#include "mesh/half_edges.h"

#include <algorithm>

namespace cagemark::detail {

HalfEdges::HalfEdges(const Topology& t) {
  const auto off = t.face_offsets();
  const std::size_t corners = t.face_vertices.size();
  next_of.resize(corners);
  face_of.resize(corners);
  prev_of.resize(corners);
  for (std::size_t f = 0; f < t.num_faces(); ++f) {
    const std::size_t n = t.face_sizes[f];
    for (std::size_t i = 0; i < n; ++i) {
      next_of[off[f] + i] = t.face_vertices[off[f] + (i + 1) % n];
      prev_of[off[f] + i] = t.face_vertices[off[f] + (i + n - 1) % n];
      face_of[off[f] + i] = static_cast<std::uint32_t>(f);
    }
  }
  row.assign(t.num_vertices + 1, 0);
  for (std::size_t c = 0; c < corners; ++c) ++row[t.face_vertices[c] + 1];
  for (std::size_t v = 0; v < t.num_vertices; ++v) row[v + 1] += row[v];
  out.resize(corners);
  std::vector<std::size_t> fill(row.begin(), row.end() - 1);
  for (std::size_t c = 0; c < corners; ++c)
    out[fill[t.face_vertices[c]]++] = static_cast<std::uint32_t>(c);
  auto by_next = [&](std::uint32_t x, std::uint32_t y) {
    return next_of[x] < next_of[y] || (next_of[x] == next_of[y] && x < y);
  };
  for (std::size_t v = 0; v < t.num_vertices; ++v)
    std::sort(out.begin() + static_cast<std::ptrdiff_t>(row[v]),
              out.begin() + static_cast<std::ptrdiff_t>(row[v + 1]), by_next);
}

std::size_t HalfEdges::find(std::uint32_t a, std::uint32_t b, std::size_t before) const {
  const auto lo = out.begin() + static_cast<std::ptrdiff_t>(row[a]),
             hi = out.begin() + static_cast<std::ptrdiff_t>(row[a + 1]);
  const auto it = std::lower_bound(
      lo, hi, b, [&](std::uint32_t c, std::uint32_t target) { return next_of[c] < target; });
  return it != hi && next_of[*it] == b && *it < before ? *it : SIZE_MAX;
}

std::size_t HalfEdges::count(std::uint32_t a, std::uint32_t b) const {
  const auto lo = out.begin() + static_cast<std::ptrdiff_t>(row[a]),
             hi = out.begin() + static_cast<std::ptrdiff_t>(row[a + 1]);
  const auto first = std::lower_bound(
      lo, hi, b, [&](std::uint32_t c, std::uint32_t target) { return next_of[c] < target; });
  const auto last = std::upper_bound(
      first, hi, b, [&](std::uint32_t target, std::uint32_t c) { return target < next_of[c]; });
  return static_cast<std::size_t>(last - first);
}

}  // namespace cagemark::detail
