#include "scene/assemble.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <tuple>

#include "core/error.h"
#include "mesh/mesh.h"

namespace cagemark {

namespace {

constexpr std::size_t kNone = std::numeric_limits<std::size_t>::max();
/// Distances are checked against the anchor and the first few pieces chosen (the largest):
/// enough to pin a rigid placement, and the cost stays linear in the pieces.
constexpr std::size_t kDistanceChecks = 4;

/// A scene piece a reference piece's signatures found: the nearest level and its area.
struct Match {
  std::size_t part = 0;
  double distance = 0;
  double level_area = 0;
  std::string level;
};

std::vector<Match> matches_of(const ReferencePart& r, const SceneParts& scene,
                              const AssembleOptions& o) {
  const SignatureTolerance tol;
  std::map<std::size_t, Match> best;
  const double nr = static_cast<double>(r.part.vertices.size());
  for (const LevelSignature& l : r.levels) {
    const bool cage = l.level == "cage";
    const auto& hw = cage ? tol.cage : tol.subdivided;
    for (const NearPart& n :
         scene.near(l.signature, hw, cage ? o.cage_signature_distance : o.signature_distance)) {
      // A piece of about the reference piece's size is a copy of the cage (Draco, noise, a
      // level of detail): compared with the cage only; a denser one with the refined levels.
      const double ratio = static_cast<double>(scene.parts()[n.part].part.vertices.size()) / nr;
      if (cage != (ratio <= tol.subdivided_vertex_ratio)) continue;
      if (cage && ratio < o.min_vertex_ratio) continue;
      auto it = best.find(n.part);
      if (it == best.end() || n.distance < it->second.distance)
        best[n.part] = {n.part, n.distance, l.signature.area, l.level};
    }
  }
  std::vector<Match> out;
  out.reserve(best.size());
  for (auto& [k, m] : best) out.push_back(m);
  std::sort(out.begin(), out.end(), [](const Match& a, const Match& b) {
    return a.distance < b.distance || (a.distance == b.distance && a.part < b.part);
  });
  return out;
}

/// The chosen pieces put together in the scene's (mesh, placement, index) order: for a merge
/// that kept each mesh's vertex and face order, that is the reference's own order.
void build_mesh(const SceneParts& scene, Assembly& a) {
  using Key = std::tuple<std::size_t, std::size_t, std::uint32_t>;
  std::vector<std::tuple<Key, std::size_t, std::uint32_t>> verts, faces;
  for (std::size_t p : a.parts) {
    if (p == kNone) continue;
    const ScenePart& sp = scene.parts()[p];
    for (std::uint32_t v = 0; v < sp.part.vertices.size(); ++v)
      verts.emplace_back(Key{sp.mesh, sp.placement, sp.part.vertices[v]}, p, v);
    for (std::uint32_t f = 0; f < sp.part.faces.size(); ++f)
      faces.emplace_back(Key{sp.mesh, sp.placement, sp.part.faces[f]}, p, f);
  }
  std::sort(verts.begin(), verts.end());
  std::sort(faces.begin(), faces.end());
  std::map<std::size_t, std::vector<std::uint32_t>>
      index_of;  // piece -> new index of each local vertex
  a.positions.resize(static_cast<Eigen::Index>(verts.size()), 3);
  for (std::size_t i = 0; i < verts.size(); ++i) {
    const auto& [key, p, v] = verts[i];
    auto& idx = index_of[p];
    idx.resize(scene.parts()[p].part.vertices.size());
    idx[v] = static_cast<std::uint32_t>(i);
    a.positions.row(static_cast<Eigen::Index>(i)) = scene.parts()[p].part.positions.row(v);
  }
  a.topology = Topology{};
  a.topology.num_vertices = verts.size();
  std::map<std::size_t, std::vector<std::size_t>> offsets_of;
  for (const auto& [p, idx] : index_of)
    offsets_of[p] = scene.parts()[p].part.topology.face_offsets();
  for (const auto& [key, p, f] : faces) {
    const Topology& t = scene.parts()[p].part.topology;
    const std::size_t o = offsets_of[p][f];
    a.topology.face_sizes.push_back(t.face_sizes[f]);
    for (std::size_t i = 0; i < t.face_sizes[f]; ++i)
      a.topology.face_vertices.push_back(index_of[p][t.face_vertices[o + i]]);
  }
}

}  // namespace

ReferenceParts reference_parts(const Cage& cage, const AssembleOptions& o) {
  ReferenceParts out;
  out.vertices = cage.num_vertices();
  out.side = cage.num_vertices() ? bounding_box(cage.positions).largest_side() : 0;
  for (Part& p : split_parts(cage.topology, cage.positions)) {
    ReferencePart r;
    r.shape = part_shape(p.topology, p.positions);
    if (r.shape.has_signature) {
      Cage piece;
      piece.topology = p.topology;
      piece.positions = p.positions;
      piece.tags.scheme = cage.tags.scheme;  // creases and holes index the whole cage: left out
      piece.tags.boundary = cage.tags.boundary;
      try {
        r.levels = reference_signatures(piece, o.level_max_faces);
      } catch (const Error&) {
        r.levels = {{"cage", r.shape.signature}};
      }
    }
    r.part = std::move(p);
    out.parts.push_back(std::move(r));
  }
  double largest = -1;
  for (std::size_t i = 0; i < out.parts.size(); ++i)
    if (out.parts[i].shape.has_signature && out.parts[i].shape.area > largest) {
      largest = out.parts[i].shape.area;
      out.anchor = i;
      out.usable = true;
    }
  return out;
}

namespace {

/// An assembly in progress from one anchor match: the scale it sets and the pieces chosen.
struct Placing {
  Placing(const ReferenceParts& r, const SceneParts& s, const AssembleOptions& opt)
      : ref(r), scene(s), o(opt) {}
  const ReferenceParts& ref;
  const SceneParts& scene;
  const AssembleOptions& o;
  double scale = 1, scale2 = 1, vertex_ratio = 1;
  Assembly a;
  std::vector<std::size_t> pinned;
  std::set<std::size_t> used;
  double error = 0;
  std::size_t found_vertices = 0;

  /// Worst centroid-distance mismatch of scene piece `s` standing for reference piece `i`
  /// against the pinned pieces, in units of what is allowed (> 1: refused).
  double offset_error(std::size_t i, const ScenePart& s) const {
    double worst = 0;
    for (std::size_t j : pinned) {
      const ScenePart& sj = scene.parts()[a.parts[j]];
      const double expected =
          scale * (ref.parts[i].shape.centroid - ref.parts[j].shape.centroid).norm();
      const double got = (s.shape.centroid - sj.shape.centroid).norm();
      const double allowed =
          scale * (o.offset_tolerance * (ref.parts[i].shape.radius + ref.parts[j].shape.radius) +
                   o.offset_slack * ref.side);
      worst = std::max(worst, std::abs(got - expected) / allowed);
    }
    return worst;
  }
  bool area_agrees(const ScenePart& s, double level_area) const {
    return level_area > 0 &&
           std::abs(std::log(s.shape.area / (scale2 * level_area))) <= o.area_tolerance;
  }
  void choose(std::size_t i, std::size_t part, double distance) {
    a.parts[i] = part;
    used.insert(part);
    error += distance;
    found_vertices += ref.parts[i].part.vertices.size();
    if (pinned.size() < kDistanceChecks) pinned.push_back(i);
  }
};

/// Area of a reference piece's surface at a level (its cage's where that level is not signed).
double level_area(const ReferencePart& r, const std::string& level) {
  for (const LevelSignature& l : r.levels)
    if (l.level == level) return l.signature.area;
  return r.shape.area;
}

/// Pieces by signature: each reference piece takes the matching scene piece whose offsets agree
/// best.
void place_by_signature(Placing& pl, const std::vector<std::size_t>& order,
                        const std::vector<std::vector<Match>>& cand) {
  for (std::size_t i : order) {
    double best = std::numeric_limits<double>::infinity();
    const Match* chosen = nullptr;
    for (const Match& m : cand[i]) {
      if (pl.used.count(m.part)) continue;
      const ScenePart& s = pl.scene.parts()[m.part];
      if (!pl.area_agrees(s, m.level_area)) continue;
      const double worst = pl.offset_error(i, s);
      if (worst > 1) continue;
      if (m.distance + worst < best) {
        best = m.distance + worst;
        chosen = &m;
      }
    }
    if (chosen) pl.choose(i, chosen->part, chosen->distance);
  }
}

/// Pieces the signatures missed (small ones the mark reshaped, Draco's seam splits) taken by
/// their place alone: an unused scene piece near where the reference puts it, of the vertex
/// count and area the anchor's scale predicts, whose offsets to the pinned pieces agree.
void place_by_position(Placing& pl, const std::vector<std::size_t>& order) {
  const ScenePart& as = pl.scene.parts()[pl.a.parts[pl.ref.anchor]];
  double reach = 0;
  for (const ReferencePart& r : pl.ref.parts)
    reach = std::max(reach, (r.shape.centroid - pl.ref.parts[pl.ref.anchor].shape.centroid).norm());
  const std::vector<std::size_t> near =
      pl.scene.within(as.shape.centroid, pl.scale * reach * 1.1 + 1e-12);
  for (std::size_t i : order) {
    if (pl.a.parts[i] != kNone) continue;
    const ReferencePart& ri = pl.ref.parts[i];
    double best = std::numeric_limits<double>::infinity();
    std::size_t chosen = kNone;
    for (std::size_t p : near) {
      if (pl.used.count(p)) continue;
      const ScenePart& s = pl.scene.parts()[p];
      const double ratio = static_cast<double>(s.part.vertices.size()) /
                           static_cast<double>(ri.part.vertices.size());
      if (ratio > 1.5 * pl.vertex_ratio || ratio * 1.5 < pl.vertex_ratio) continue;
      if (!pl.area_agrees(s, level_area(ri, pl.a.anchor_level))) continue;
      const double worst = pl.offset_error(i, s);
      if (worst <= 1 && worst < best) {
        best = worst;
        chosen = p;
      }
    }
    if (chosen != kNone) pl.choose(i, chosen, pl.o.cage_signature_distance);
  }
}

}  // namespace

std::vector<Assembly> assemble(const ReferenceParts& ref, const SceneParts& scene,
                               const AssembleOptions& o) {
  std::vector<Assembly> out;
  if (!ref.usable) return out;
  const std::size_t k = ref.parts.size();
  std::vector<std::vector<Match>> cand(k);
  for (std::size_t i = 0; i < k; ++i)
    if (ref.parts[i].shape.has_signature) cand[i] = matches_of(ref.parts[i], scene, o);
  // The other pieces, largest first: they pin the placement best and are checked against.
  std::vector<std::size_t> order;
  for (std::size_t i = 0; i < k; ++i)
    if (i != ref.anchor) order.push_back(i);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return ref.parts[a].shape.area > ref.parts[b].shape.area;
  });
  std::set<std::vector<std::size_t>> seen;
  const auto& anchors = cand[ref.anchor];
  for (std::size_t ai = 0; ai < anchors.size() && ai < o.max_anchors; ++ai) {
    const Match& am = anchors[ai];
    const ScenePart& as = scene.parts()[am.part];
    if (!(am.level_area > 0) || !(as.shape.area > 0)) continue;
    Placing pl(ref, scene, o);
    // The scale: from the pieces' RMS radii for a copy at the cage's resolution (noise
    // inflates areas), from the areas for a tessellation (whose radius is its level's).
    const double radius_ratio = as.shape.rms_radius / ref.parts[ref.anchor].shape.rms_radius;
    pl.scale = am.level == "cage" && radius_ratio > 0 ? radius_ratio
                                                      : std::sqrt(as.shape.area / am.level_area);
    pl.scale2 = pl.scale * pl.scale;
    pl.vertex_ratio = static_cast<double>(as.part.vertices.size()) /
                      static_cast<double>(ref.parts[ref.anchor].part.vertices.size());
    pl.a.parts.assign(k, kNone);
    pl.a.anchor_level = am.level;
    pl.a.mesh = as.mesh;
    pl.a.placement = as.placement;
    pl.choose(ref.anchor, am.part, am.distance);
    place_by_signature(pl, order, cand);
    if (pl.used.size() < k) place_by_position(pl, order);
    Assembly& a = pl.a;
    a.pieces_found = pl.used.size();
    a.coverage = static_cast<double>(pl.found_vertices) /
                 static_cast<double>(std::max<std::size_t>(1, ref.vertices));
    a.error = pl.error / static_cast<double>(a.pieces_found);
    if (a.coverage < o.min_coverage) continue;
    std::vector<std::size_t> key(pl.used.begin(), pl.used.end());
    if (!seen.insert(key).second) continue;
    // Exactly one placed mesh's pieces, nothing else: the mesh itself.
    a.whole_mesh =
        scene.pieces_of(a.mesh, a.placement) == key.size() &&
        std::all_of(key.begin(), key.end(), [&](std::size_t p) {
          return scene.parts()[p].mesh == a.mesh && scene.parts()[p].placement == a.placement;
        });
    build_mesh(scene, a);
    out.push_back(std::move(a));
  }
  std::stable_sort(out.begin(), out.end(), [](const Assembly& x, const Assembly& y) {
    return x.coverage > y.coverage || (x.coverage == y.coverage && x.error < y.error);
  });
  return out;
}

}  // namespace cagemark
