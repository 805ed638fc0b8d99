#include "registration/face_map.h"

#include <string>
#include <utility>

#include "core/error.h"

namespace cagemark::detail {

std::uint64_t undirected_edge_key(std::uint32_t a, std::uint32_t b) {
  if (a > b) std::swap(a, b);
  return (static_cast<std::uint64_t>(a) << 32) | b;
}

FaceGraph::FaceGraph(const Topology& topology, const char* which)
    : t(topology), off(topology.face_offsets()) {
  if (off.back() != t.face_vertices.size())
    throw InputError(std::string(which) + " topology: the face sizes add up to " +
                     std::to_string(off.back()) + " but " + std::to_string(t.face_vertices.size()) +
                     " face indices are given");
  vertex_faces.resize(t.num_vertices);
  edge_faces.reserve(t.face_vertices.size());
  for (std::uint32_t f = 0; f < t.num_faces(); ++f) {
    for (std::uint32_t i = 0; i < size(f); ++i) {
      const std::uint32_t v = vertex(f, i), w = vertex(f, (i + 1) % size(f));
      if (v >= t.num_vertices)
        throw InputError(std::string(which) + " topology: face " + std::to_string(f) +
                         " references vertex " + std::to_string(v) + " but there are only " +
                         std::to_string(t.num_vertices));
      vertex_faces[v].push_back(f);
      auto [it, fresh] =
          edge_faces.try_emplace(undirected_edge_key(v, w), std::array<std::uint32_t, 2>{f, kNone});
      if (!fresh) {
        if (it->second[1] != kNone) manifold = false;
        it->second[1] = f;
      }
    }
  }
  corner_across.assign(t.face_vertices.size(), kNone);
  for (std::uint32_t f = 0; f < t.num_faces(); ++f)
    for (std::uint32_t i = 0; i < size(f); ++i) {
      const auto& faces =
          edge_faces.find(undirected_edge_key(vertex(f, i), vertex(f, (i + 1) % size(f))))->second;
      corner_across[off[f] + i] = faces[0] == f ? faces[1] : faces[1] == f ? faces[0] : kNone;
    }
}

int FaceGraph::corner_of(std::uint32_t f, std::uint32_t v) const {
  for (std::uint32_t i = 0; i < size(f); ++i)
    if (vertex(f, i) == v) return static_cast<int>(i);
  return -1;
}

std::uint32_t FaceGraph::across(std::uint32_t f, std::uint32_t a, std::uint32_t b) const {
  // (a, b) is an edge of f when they are neighbouring corners, in either direction.
  const std::uint32_t n = size(f);
  for (std::uint32_t i = 0; i < n; ++i) {
    if (vertex(f, i) != a) continue;
    if (vertex(f, (i + 1) % n) == b) return corner_across[off[f] + i];
    if (vertex(f, (i + n - 1) % n) == b) return corner_across[off[f] + (i + n - 1) % n];
  }
  return kNone;
}

std::vector<std::vector<std::uint32_t>> FaceGraph::components() const {
  std::vector<std::vector<std::uint32_t>> comps;
  std::vector<bool> seen(t.num_faces(), false);
  for (std::uint32_t f0 = 0; f0 < t.num_faces(); ++f0) {
    if (seen[f0]) continue;
    comps.emplace_back();
    std::vector<std::uint32_t> stack{f0};
    seen[f0] = true;
    while (!stack.empty()) {
      const std::uint32_t f = stack.back();
      stack.pop_back();
      comps.back().push_back(f);
      for (std::uint32_t i = 0; i < size(f); ++i) {
        const std::uint32_t h = across(f, vertex(f, i), vertex(f, (i + 1) % size(f)));
        if (h != kNone && !seen[h]) {
          seen[h] = true;
          stack.push_back(h);
        }
      }
    }
  }
  return comps;
}

Propagator::Propagator(const FaceGraph& r, const FaceGraph& s)
    : R(r),
      S(s),
      r2s(r.t.num_vertices, kNone),
      s2r(s.t.num_vertices, kNone),
      fr2s(r.t.num_faces(), kNone),
      fs2r(s.t.num_faces(), kNone) {}

bool Propagator::propagate(std::uint32_t fr, std::uint32_t fs, int o, int d) {
  return propagate_partly(fr, fs, o, d, std::numeric_limits<std::size_t>::max());
}

bool Propagator::propagate_partly(std::uint32_t fr, std::uint32_t fs, int o, int d,
                                  std::size_t vertex_limit) {
  queue_.clear();
  if (!assign(fr, fs, o, d, queue_)) return false;
  return spread(vertex_limit);
}

bool Propagator::resume() { return spread(std::numeric_limits<std::size_t>::max()); }

bool Propagator::spread(std::size_t vertex_limit) {
  std::vector<std::uint32_t>& queue = queue_;
  while (!queue.empty() && logged_vertices.size() < vertex_limit) {
    const std::uint32_t f = queue.back();
    queue.pop_back();
    const std::uint32_t g = fr2s[f], n = R.size(f);
    for (std::uint32_t i = 0; i < n; ++i) {
      const std::uint32_t a = R.vertex(f, i), b = R.vertex(f, (i + 1) % n);
      const std::uint32_t fa = R.corner_across[R.off[f] + i], ga = S.across(g, r2s[a], r2s[b]);
      if ((fa == kNone) != (ga == kNone)) return false;  // boundary edge against an interior one
      if (fa == kNone) continue;
      if (fr2s[fa] != kNone) {
        if (fr2s[fa] != ga) return false;
        continue;
      }
      const int m = static_cast<int>(R.size(fa));
      if (static_cast<int>(S.size(ga)) != m) return false;
      const int ia = R.corner_of(fa, a), ib = R.corner_of(fa, b);
      const int ja = S.corner_of(ga, r2s[a]), jb = S.corner_of(ga, r2s[b]);
      if (ia < 0 || ib < 0 || ja < 0 || jb < 0) return false;
      // Walking a→b in each neighbour fixes the relative direction (faces may be listed in
      // either orientation); a ↦ r2s[a] fixes the offset. The neighbour is then fully mapped.
      const int dr = (ib == (ia + 1) % m) ? 1 : -1, ds = (jb == (ja + 1) % m) ? 1 : -1;
      const int dd = dr * ds;
      if (!assign(fa, ga, ((ja - dd * ia) % m + m) % m, dd, queue)) return false;
    }
  }
  return true;
}

bool Propagator::assign(std::uint32_t fr, std::uint32_t fs, int o, int d,
                        std::vector<std::uint32_t>& queue) {
  const int n = static_cast<int>(R.size(fr));
  if (static_cast<int>(S.size(fs)) != n || fr2s[fr] != kNone || fs2r[fs] != kNone) return false;
  fr2s[fr] = fs;
  fs2r[fs] = fr;
  logged_faces_.push_back(fr);
  for (int i = 0; i < n; ++i) {
    const std::uint32_t a = R.vertex(fr, static_cast<std::uint32_t>(i));
    const std::uint32_t b = S.vertex(fs, static_cast<std::uint32_t>(((o + d * i) % n + n) % n));
    if (r2s[a] == kNone && s2r[b] == kNone) {
      r2s[a] = b;
      s2r[b] = a;
      logged_vertices.push_back(a);
    } else if (r2s[a] != b || s2r[b] != a) {
      return false;
    }
  }
  queue.push_back(fr);
  return true;
}

void Propagator::pair_vertices(std::uint32_t r, std::uint32_t s) {
  r2s[r] = s;
  s2r[s] = r;
  logged_vertices.push_back(r);
}

void Propagator::undo() {
  for (std::uint32_t f : logged_faces_) {
    fs2r[fr2s[f]] = kNone;
    fr2s[f] = kNone;
  }
  for (std::uint32_t v : logged_vertices) {
    s2r[r2s[v]] = kNone;
    r2s[v] = kNone;
  }
  commit();
}

void Propagator::commit() {
  queue_.clear();
  logged_faces_.clear();
  logged_vertices.clear();
}

}  // namespace cagemark::detail
