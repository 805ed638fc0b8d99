#include <numeric>
#include <string>

#include "attacks/attacks.h"
#include "core/error.h"

namespace cagemark {

namespace {

// Uniform random permutation (Fisher–Yates, from the back, DetRng::below for each swap).
std::vector<std::uint32_t> random_permutation(std::size_t n, DetRng& rng) {
  std::vector<std::uint32_t> perm(n);
  std::iota(perm.begin(), perm.end(), 0u);
  for (std::size_t i = n; i > 1; --i) std::swap(perm[i - 1], perm[rng.below(i)]);
  return perm;
}

}  // namespace

Reordered reorder(const Topology& t, const Positions& p, DetRng& rng) {
  if (static_cast<std::size_t>(p.rows()) != t.num_vertices)
    throw InputError("reorder: " + std::to_string(p.rows()) + " positions given for " +
                     std::to_string(t.num_vertices) + " vertices");
  const auto off = t.face_offsets();
  if (off.back() != t.face_vertices.size())
    throw InputError("reorder: the face sizes add up to " + std::to_string(off.back()) +
                     " but there are " + std::to_string(t.face_vertices.size()) + " face indices");
  for (std::uint32_t v : t.face_vertices)
    if (v >= t.num_vertices)
      throw InputError("reorder: a face references vertex " + std::to_string(v) + " of " +
                       std::to_string(t.num_vertices));

  Reordered r;
  r.new_of_old = random_permutation(t.num_vertices, rng);
  // old_face_at[k] = input face placed at position k.
  const std::vector<std::uint32_t> old_face_at = random_permutation(t.num_faces(), rng);
  r.face_new_of_old.resize(t.num_faces());
  r.topology.num_vertices = t.num_vertices;
  r.topology.face_sizes.reserve(t.num_faces());
  r.topology.face_vertices.reserve(t.face_vertices.size());
  for (std::uint32_t k = 0; k < old_face_at.size(); ++k) {
    const std::uint32_t f = old_face_at[k];
    r.face_new_of_old[f] = k;
    const std::uint32_t n = t.face_sizes[f];
    // A cyclic shift keeps the orientation (the order of the corners around the face).
    const std::uint64_t shift = n > 0 ? rng.below(n) : 0;
    r.topology.face_sizes.push_back(n);
    for (std::uint32_t i = 0; i < n; ++i)
      r.topology.face_vertices.push_back(r.new_of_old[t.face_vertices[off[f] + (i + shift) % n]]);
  }
  r.positions.resize(p.rows(), 3);
  for (std::size_t v = 0; v < t.num_vertices; ++v)
    r.positions.row(r.new_of_old[v]) = p.row(static_cast<Eigen::Index>(v));
  return r;
}

SubdivTags reorder_tags(const SubdivTags& tags, const Reordered& r) {
  SubdivTags out = tags;
  auto vertex = [&](std::uint32_t v) {
    if (v >= r.new_of_old.size())
      throw InputError("reorder_tags: a tag references vertex " + std::to_string(v) + " of " +
                       std::to_string(r.new_of_old.size()));
    return r.new_of_old[v];
  };
  for (Crease& c : out.creases) c.v0 = vertex(c.v0), c.v1 = vertex(c.v1);
  for (Corner& c : out.corners) c.v = vertex(c.v);
  for (std::uint32_t& h : out.holes) {
    if (h >= r.face_new_of_old.size())
      throw InputError("reorder_tags: a hole references face " + std::to_string(h) + " of " +
                       std::to_string(r.face_new_of_old.size()));
    h = r.face_new_of_old[h];
  }
  return out;
}

}  // namespace cagemark
