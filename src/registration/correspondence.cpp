#include "registration/correspondence.h"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <queue>
#include <string>
#include <unordered_set>

#include "core/error.h"
#include "mesh/mesh.h"
#include "registration/face_map.h"
#include "registration/point_index.h"
#include "registration/transform.h"

namespace cagemark {

namespace {

using detail::FaceGraph;
using detail::kNone;
using detail::Propagator;

// Seeds tried per connected component, each against its kCandidates nearest suspect vertices.
// A wrong candidate usually fails within a few faces; one that succeeds is an automorphism of the
// component (rings of a surface of revolution have many), and the least-cost map among all
// successes is the maximum-likelihood choice. Trying several candidates matters where the noise
// exceeds the vertex spacing: there the nearest suspect vertex is often not the true image.
// The fallback (more seeds) runs only if every one of these fails.
constexpr std::size_t kSeeds = 8;
constexpr std::size_t kCandidates = 6;
constexpr std::size_t kFallbackSeeds = 64;
// Up to this many faces, candidate lists come from all automorphisms rather than from seeds.
constexpr std::size_t kExhaustiveFaces = 3000;
// The exhaustive enumeration bounds each map's cost on a patch of 1/kBoundShare of the vertices.
constexpr std::size_t kBoundShare = 8;

struct Seed {
  std::uint32_t r;
  std::uint32_t s[kCandidates];  // the nearest suspect vertices (kNone if fewer exist)
  double ratio;                  // d1 / d2: small = an unambiguous nearest neighbour
};

double squared_distance(const Positions& a, std::uint32_t i, const Positions& b, std::uint32_t j) {
  return (a.row(i) - b.row(j)).squaredNorm();
}

struct Attempt {
  std::uint32_t fr = kNone, fs = kNone;
  int o = 0, d = 1;
  double cost = std::numeric_limits<double>::infinity();
};

// Residual of a candidate map after the best affine fit of the suspect's vertices onto the
// reference's (least squares on [s 1]). Used to rank the alternative maps of a symmetric cage
// (the rings of a surface of revolution): unlike raw distances it does not trust the ICP pose,
// which strong non-uniform scaling or shear can leave turned by a ring step or more. Falls back
// to raw squared distances for a component too flat or too small for an affine fit.
double affine_cost(const Propagator& prop, const Positions& ref, const Positions& sus) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Zero();
  Eigen::Matrix<double, 4, 3> B = Eigen::Matrix<double, 4, 3>::Zero();
  double raw = 0;
  for (std::uint32_t v : prop.logged_vertices) {
    Eigen::Vector4d h;
    h << sus.row(prop.r2s[v]).transpose(), 1.0;
    M += h * h.transpose();
    B += h * ref.row(v);
    raw += squared_distance(ref, v, sus, prop.r2s[v]);
  }
  Eigen::LDLT<Eigen::Matrix4d> ldlt(M);
  const double scale = M.diagonal().maxCoeff();
  if (prop.logged_vertices.size() < 8 || ldlt.info() != Eigen::Success ||
      ldlt.vectorD().cwiseAbs().minCoeff() < 1e-9 * scale)
    return raw;
  const Eigen::Matrix<double, 4, 3> X = ldlt.solve(B);
  // A mirrored map (det < 0) fits a nearly mirror-symmetric cage almost as well as the true one;
  // attacks and pipelines keep orientation, so mirrored candidates rank after every proper one.
  const double mirrored = X.topRows<3>().determinant() < 0 ? 1e100 : 0.0;
  double cost = mirrored;
  for (std::uint32_t v : prop.logged_vertices) {
    Eigen::Vector4d h;
    h << sus.row(prop.r2s[v]).transpose(), 1.0;
    cost += (X.transpose() * h - ref.row(v).transpose()).squaredNorm();
  }
  return cost;
}

// Lower bound of affine_cost() for any map that extends the partial one in `prop`: the least
// affine residual over a subset of the vertices never exceeds the least over all of them (nor
// the raw distances, nor the residual plus the mirrored penalty). 0 when the subset is too
// small or flat to fit.
double affine_cost_bound(const Propagator& prop, const Positions& ref, const Positions& sus) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Zero();
  Eigen::Matrix<double, 4, 3> B = Eigen::Matrix<double, 4, 3>::Zero();
  for (std::uint32_t v : prop.logged_vertices) {
    Eigen::Vector4d h;
    h << sus.row(prop.r2s[v]).transpose(), 1.0;
    M += h * h.transpose();
    B += h * ref.row(v);
  }
  Eigen::LDLT<Eigen::Matrix4d> ldlt(M);
  const double scale = M.diagonal().maxCoeff();
  if (prop.logged_vertices.size() < 8 || ldlt.info() != Eigen::Success ||
      ldlt.vectorD().cwiseAbs().minCoeff() < 1e-9 * scale)
    return 0;
  const Eigen::Matrix<double, 4, 3> X = ldlt.solve(B);
  double cost = 0;
  for (std::uint32_t v : prop.logged_vertices) {
    Eigen::Vector4d h;
    h << sus.row(prop.r2s[v]).transpose(), 1.0;
    cost += (X.transpose() * h - ref.row(v).transpose()).squaredNorm();
  }
  // Rounding: the subset's fit is solved apart from the full one; never claim more than 1 − 1e-9.
  return cost * (1 - 1e-9);
}

// Tries every alignment of a face of seed r onto the faces of suspect vertex s that puts r on s;
// keeps the consistent one with the least squared distance in `best` (nothing is committed):
// after ICP the pose is known, and raw distances use it.
void try_seed(Propagator& prop, const Positions& ref, const Positions& sus, std::uint32_t r,
              std::uint32_t s, Attempt& best, std::vector<Attempt>* all) {
  if (s == kNone || prop.r2s[r] != kNone || prop.s2r[s] != kNone) return;
  const std::uint32_t fr = prop.R.vertex_faces[r].front();
  const int ir = prop.R.corner_of(fr, r), n = static_cast<int>(prop.R.size(fr));
  for (std::uint32_t fs : prop.S.vertex_faces[s]) {
    if (static_cast<int>(prop.S.size(fs)) != n) continue;
    const int js = prop.S.corner_of(fs, s);
    for (int d : {1, -1}) {
      const int o = ((js - d * ir) % n + n) % n;
      if (prop.propagate(fr, fs, o, d)) {
        double cost = 0;
        for (std::uint32_t v : prop.logged_vertices)
          cost += squared_distance(ref, v, sus, prop.r2s[v]);
        if (cost < best.cost) best = {fr, fs, o, d, cost};
        if (all) all->push_back({fr, fs, o, d, cost});
      }
      prop.undo();
    }
  }
}

// Maps one edge-connected component of the reference; false if no seed gives a consistent map.
// With `all`, every consistent attempt is also appended there (for candidate lists).
bool match_component(Propagator& prop, const Positions& ref, const Positions& sus,
                     std::vector<Seed> seeds, std::vector<Attempt>* all = nullptr) {
  std::stable_sort(seeds.begin(), seeds.end(),
                   [](const Seed& a, const Seed& b) { return a.ratio < b.ratio; });
  Attempt best;
  for (std::size_t i = 0; i < std::min(kSeeds, seeds.size()); ++i)
    for (std::uint32_t s : seeds[i].s) try_seed(prop, ref, sus, seeds[i].r, s, best, all);
  for (std::size_t i = kSeeds; best.fr == kNone && i < std::min(kFallbackSeeds, seeds.size()); ++i)
    for (std::uint32_t s : seeds[i].s) try_seed(prop, ref, sus, seeds[i].r, s, best, all);
  if (best.fr == kNone) return false;
  if (!prop.propagate(best.fr, best.fs, best.o, best.d))
    throw InternalError("match_vertices: a propagation that succeeded once failed on replay");
  prop.commit();
  return true;
}

// Vertices in no face carry no topology: pair them greedily by distance (meant for a handful).
bool match_isolated(Propagator& prop, const Positions& ref, const Positions& sus) {
  std::vector<std::uint32_t> ri, si;
  for (std::uint32_t v = 0; v < prop.R.vertex_faces.size(); ++v)
    if (prop.R.vertex_faces[v].empty()) ri.push_back(v);
  for (std::uint32_t v = 0; v < prop.S.vertex_faces.size(); ++v)
    if (prop.S.vertex_faces[v].empty()) si.push_back(v);
  if (ri.size() != si.size()) return false;
  std::vector<std::pair<double, std::pair<std::uint32_t, std::uint32_t>>> pairs;
  for (std::uint32_t a : ri)
    for (std::uint32_t b : si) pairs.push_back({squared_distance(ref, a, sus, b), {a, b}});
  std::sort(pairs.begin(), pairs.end());
  for (const auto& [d2, ab] : pairs)
    if (prop.r2s[ab.first] == kNone && prop.s2r[ab.second] == kNone)
      prop.pair_vertices(ab.first, ab.second);
  prop.commit();
  return true;
}

bool same_face_counts(const Topology& a, const Topology& b) {
  if (a.num_vertices != b.num_vertices || a.num_faces() != b.num_faces() ||
      a.face_vertices.size() != b.face_vertices.size())
    return false;
  auto sa = a.face_sizes, sb = b.face_sizes;
  std::sort(sa.begin(), sa.end());
  std::sort(sb.begin(), sb.end());
  return sa == sb;
}

// Final check, independent of how the map was built: a bijection under which every reference
// edge is a suspect edge (with equal edge counts, edges then correspond one to one).
bool verify(const std::vector<std::uint32_t>& map, const Topology& rt, const Topology& st) {
  std::vector<bool> used(st.num_vertices, false);
  for (std::uint32_t s : map) {
    if (s == kNone || s >= st.num_vertices || used[s]) return false;
    used[s] = true;
  }
  const auto re = unique_edges(rt), se = unique_edges(st);
  if (re.size() != se.size()) return false;
  std::unordered_set<std::uint64_t> sset;
  sset.reserve(se.size());
  for (const auto& [a, b] : se) sset.insert(detail::undirected_edge_key(a, b));
  for (const auto& [a, b] : re)
    if (!sset.count(detail::undirected_edge_key(map[a], map[b]))) return false;
  return true;
}

}  // namespace

std::vector<std::vector<std::uint32_t>> match_vertex_candidates(const Topology& ref_topology,
                                                                const Positions& ref,
                                                                const Topology& suspect_topology,
                                                                const Positions& suspect_aligned,
                                                                std::size_t max_maps) {
  if (static_cast<std::size_t>(ref.rows()) != ref_topology.num_vertices)
    throw InputError("match_vertices: the reference has " + std::to_string(ref.rows()) +
                     " positions for " + std::to_string(ref_topology.num_vertices) + " vertices");
  if (static_cast<std::size_t>(suspect_aligned.rows()) != suspect_topology.num_vertices)
    throw InputError("match_vertices: the suspect has " + std::to_string(suspect_aligned.rows()) +
                     " positions for " + std::to_string(suspect_topology.num_vertices) +
                     " vertices");
  if (max_maps == 0) return {};
  if (!same_face_counts(ref_topology, suspect_topology) || ref_topology.num_vertices == 0)
    return {};
  const FaceGraph R(ref_topology, "reference"), S(suspect_topology, "suspect");
  if (!R.manifold || !S.manifold || R.edge_faces.size() != S.edge_faces.size()) return {};

  // Ratio test against the suspect's two nearest vertices, for every reference vertex.
  const PointIndex index(suspect_aligned);
  std::vector<Seed> seed_of(ref_topology.num_vertices);
  for (std::uint32_t r = 0; r < ref_topology.num_vertices; ++r) {
    const auto nb = index.nearest_k(Eigen::Vector3d(ref.row(r)), kCandidates);
    Seed& sd = seed_of[r];
    sd.r = r;
    for (std::size_t k = 0; k < kCandidates; ++k) sd.s[k] = k < nb.size() ? nb[k].index : kNone;
    const double d1 = std::sqrt(nb[0].squared_distance);
    const double d2 = nb.size() > 1 ? std::sqrt(nb[1].squared_distance) : 0.0;
    sd.ratio = d2 > 0 ? d1 / d2 : 1.0;
  }

  Propagator prop(R, S);
  const auto comps = R.components();
  // Alternatives are listed for a one-component cage only (several components would multiply).
  std::vector<Attempt> attempts;
  const bool list = max_maps > 1 && comps.size() == 1;
  for (const auto& comp : comps) {
    std::vector<Seed> seeds;
    std::vector<bool> in(ref_topology.num_vertices, false);
    for (std::uint32_t f : comp)
      for (std::uint32_t i = 0; i < R.size(f); ++i) {
        const std::uint32_t v = R.vertex(f, i);
        if (!in[v]) in[v] = true, seeds.push_back(seed_of[v]);
      }
    if (!match_component(prop, ref, suspect_aligned, std::move(seeds), list ? &attempts : nullptr))
      return {};
  }
  if (!match_isolated(prop, ref, suspect_aligned)) return {};
  if (!verify(prop.r2s, ref_topology, suspect_topology)) return {};
  std::vector<std::vector<std::uint32_t>> maps{prop.r2s};
  if (!list) return maps;
  // Small cages: enumerate every consistent map outright (each automorphism of the connectivity
  // fixes where reference face 0 goes), so a pose that ICP got wrong by several ring steps of a
  // surface of revolution — e.g. under strong non-uniform scaling — still yields the true map.
  // Only the cheapest maps are kept, so each start is first propagated over a patch of
  // kBoundShare of the vertices, whose affine residual bounds the whole map's cost from below;
  // whole maps are then completed in order of that bound, and emitted in (cost, start) order
  // once no bound left can beat them — exactly the order of sorting every whole map by cost.
  auto emit = [&](const Attempt& a) {
    Propagator alt(R, S);
    if (!alt.propagate(a.fr, a.fs, a.o, a.d)) return;
    alt.commit();
    if (!match_isolated(alt, ref, suspect_aligned)) return;
    if (std::find(maps.begin(), maps.end(), alt.r2s) != maps.end()) return;
    if (!verify(alt.r2s, ref_topology, suspect_topology)) return;
    maps.push_back(alt.r2s);
  };
  if (ref_topology.num_faces() <= kExhaustiveFaces) {
    const std::uint32_t fr = comps.front().front();
    const int n = static_cast<int>(R.size(fr));
    const std::size_t patch = std::max<std::size_t>(32, ref_topology.num_vertices / kBoundShare);
    struct Start {
      Attempt a;
      double bound;
      std::size_t order;  // position in the enumeration (ties keep it)
    };
    std::vector<Start> starts;
    Propagator probe(R, S);
    for (std::uint32_t fs = 0; fs < suspect_topology.num_faces(); ++fs) {
      if (static_cast<int>(S.size(fs)) != n) continue;
      for (int d : {1, -1})
        for (int o = 0; o < n; ++o) {
          if (probe.propagate_partly(fr, fs, o, d, patch))
            starts.push_back({{fr, fs, o, d, 0.0},
                              affine_cost_bound(probe, ref, suspect_aligned),
                              starts.size()});
          probe.undo();
        }
    }
    std::stable_sort(starts.begin(), starts.end(),
                     [](const Start& x, const Start& y) { return x.bound < y.bound; });
    // Whole maps completed so far, cheapest (then earliest) first out.
    auto later = [](const Start& x, const Start& y) {
      return x.a.cost > y.a.cost || (x.a.cost == y.a.cost && x.order > y.order);
    };
    std::priority_queue<Start, std::vector<Start>, decltype(later)> done(later);
    std::size_t next = 0;
    while (maps.size() < max_maps && (next < starts.size() || !done.empty())) {
      const double bound =
          next < starts.size() ? starts[next].bound : std::numeric_limits<double>::infinity();
      if (!done.empty() && done.top().a.cost < bound) {
        emit(done.top().a);
        done.pop();
        continue;
      }
      Start st = starts[next++];
      const bool whole = probe.propagate(st.a.fr, st.a.fs, st.a.o, st.a.d);
      if (whole) {
        st.a.cost = affine_cost(probe, ref, suspect_aligned);
        done.push(st);
      }
      probe.undo();
    }
    return maps;
  }
  // The committed best map is first; the other distinct consistent maps follow by cost.
  std::stable_sort(attempts.begin(), attempts.end(),
                   [](const Attempt& a, const Attempt& b) { return a.cost < b.cost; });
  for (const Attempt& a : attempts) {
    if (maps.size() >= max_maps) break;
    emit(a);
  }
  return maps;
}

std::vector<std::uint32_t> match_vertices(const Topology& ref_topology, const Positions& ref,
                                          const Topology& suspect_topology,
                                          const Positions& suspect_aligned) {
  auto maps = match_vertex_candidates(ref_topology, ref, suspect_topology, suspect_aligned, 1);
  return maps.empty() ? std::vector<std::uint32_t>{} : maps.front();
}

bool is_identity_map(const std::vector<std::uint32_t>& map) {
  for (std::size_t i = 0; i < map.size(); ++i)
    if (map[i] != i) return false;
  return true;
}

namespace {

/// Whether one candidate pose G carries every vertex near a distinct vertex (within near2 of
/// the image), in a strided order; fills map and the sum of squared distances.
bool pose_fits(const Similarity& t, const Positions& x, const PointIndex& index,
               const std::vector<double>& near2, std::size_t stride,
               std::vector<std::uint32_t>& map, std::vector<bool>& used, double& sum) {
  const std::size_t nv = static_cast<std::size_t>(x.rows());
  std::fill(used.begin(), used.end(), false);
  sum = 0;
  for (std::size_t k = 0, i = 0; k < nv; ++k, i = (i + stride) % nv) {
    const PointIndex::Neighbour nb =
        index.nearest(t.apply(Eigen::Vector3d(x.row(static_cast<Eigen::Index>(i)))));
    if (nb.squared_distance > near2[nb.index] || used[nb.index]) return false;
    used[nb.index] = true;
    map[i] = nb.index;
    sum += nb.squared_distance;
  }
  return true;
}

/// Least-squares similarity from -> to, or (mirrored) the one after reflecting `from` in the
/// plane x = 0: G = S ∘ diag(−1, 1, 1), so det G.R = −1.
bool fit_pose(const Positions& from, const Positions& to, bool mirrored, Similarity& t) {
  try {
    if (!mirrored) {
      t = fit_similarity(from, to);
      return true;
    }
    Positions flipped = from;
    flipped.col(0) = -flipped.col(0);
    t = fit_similarity(flipped, to);
    t.R.col(0) = -t.R.col(0);
    return true;
  } catch (const InputError&) {
    return false;  // the component's vertices coincide: no pose from it
  }
}

}  // namespace

std::vector<CageSymmetry> cage_symmetries(const Topology& topology, const Positions& x,
                                          const SymmetrySearch& search) {
  if (static_cast<std::size_t>(x.rows()) != topology.num_vertices)
    throw InputError("cage_symmetries: " + std::to_string(x.rows()) + " positions for " +
                     std::to_string(topology.num_vertices) + " vertices");
  if (search.max_maps == 0 || topology.num_faces() == 0 || topology.num_faces() > kExhaustiveFaces)
    return {};
  const FaceGraph g(topology, "cage");
  if (!g.manifold) return {};
  const auto comps = g.components();
  if (comps.size() < (search.single_component ? 1u : 2u)) return {};
  auto vertices_of = [&](const std::vector<std::uint32_t>& comp) {
    std::vector<std::uint32_t> v;
    for (std::uint32_t f : comp)
      for (std::uint32_t i = 0; i < g.size(f); ++i) v.push_back(g.vertex(f, i));
    std::sort(v.begin(), v.end());
    v.erase(std::unique(v.begin(), v.end()), v.end());
    return v;
  };
  // The smallest component is the one mapped around (fewest faces to propagate per start).
  std::size_t smallest = 0;
  for (std::size_t c = 1; c < comps.size(); ++c)
    if (comps[c].size() < comps[smallest].size()) smallest = c;
  const std::vector<std::uint32_t>& c0 = comps[smallest];
  const std::vector<std::uint32_t> v0 = vertices_of(c0);
  const std::uint32_t f0 = c0.front();
  const std::uint32_t n = g.size(f0);
  const PointIndex index(x);
  const double tol2 = search.tolerance * search.tolerance;
  const std::size_t nv = topology.num_vertices;
  // A vertex's image must also lie within half the distance to its image's nearest other vertex
  // (a coarser tolerance than the spacing would let any pose that maps the parts' centres onto
  // each other pass, vertex by nearest vertex, and only the edge check would refuse it).
  std::vector<double> near2(nv, tol2);
  for (std::size_t i = 0; i < nv; ++i) {
    const auto nb = index.nearest_k(Eigen::Vector3d(x.row(static_cast<Eigen::Index>(i))), 2);
    if (nb.size() == 2) near2[i] = std::min(tol2, 0.25 * nb[1].squared_distance);
  }
  std::size_t stride =
      std::max<std::size_t>(1, static_cast<std::size_t>(0.618 * static_cast<double>(nv)));
  while (std::gcd(stride, nv) != 1) ++stride;  // coprime: every vertex visited once
  std::vector<CageSymmetry> found;
  Propagator prop(g, g);
  Positions from(static_cast<Eigen::Index>(v0.size()), 3), to(from.rows(), 3);
  std::vector<std::uint32_t> map(nv), prop_image(v0.size());
  std::vector<bool> used(nv);
  for (const auto& cj : comps) {
    if (cj.size() != c0.size() || vertices_of(cj).size() != v0.size()) continue;
    for (std::uint32_t fs : cj) {
      if (g.size(fs) != n) continue;
      for (int d : {1, -1})
        for (int o = 0; o < static_cast<int>(n); ++o) {
          const bool whole = prop.propagate(f0, fs, o, d);
          if (whole)
            for (std::size_t k = 0; k < v0.size(); ++k) {
              prop_image[k] = prop.r2s[v0[k]];
              from.row(static_cast<Eigen::Index>(k)) = x.row(v0[k]);
              to.row(static_cast<Eigen::Index>(k)) = x.row(prop_image[k]);
            }
          prop.undo();
          if (!whole || v0.size() < 3) continue;
          for (bool mirrored : {false, true}) {
            if (mirrored && !search.reflections) continue;
            Similarity t;
            if (!fit_pose(from, to, mirrored, t)) continue;
            // The mapped component itself first (a mirror map of it fits no proper pose).
            const bool trusted = search.trust_connectivity && comps.size() == 1;
            bool near = true;
            for (std::size_t k = 0; k < v0.size() && near && !trusted; ++k)
              near = (t.apply(Eigen::Vector3d(from.row(static_cast<Eigen::Index>(k)).transpose())) -
                      to.row(static_cast<Eigen::Index>(k)).transpose())
                         .squaredNorm() <= near2[prop_image[k]];
            if (!near) continue;
            // Then every vertex, in a strided order, each image a distinct vertex: a pose that only
            // fits part of the cage (a grid of equal parts shifted by one) fails after a few of
            // them, not after the parts it fits.
            double sum = 0;
            if (trusted) {
              bool fits = true;
              for (std::size_t k = 0; k < v0.size() && fits; ++k) {
                const double d2 =
                    (t.apply(Eigen::Vector3d(from.row(static_cast<Eigen::Index>(k)).transpose())) -
                     to.row(static_cast<Eigen::Index>(k)).transpose())
                        .squaredNorm();
                fits = d2 <= tol2;
                map[v0[k]] = prop_image[k];
                sum += d2;
              }
              if (!fits || v0.size() != nv || !verify(map, topology, topology)) continue;
            } else if (!pose_fits(t, x, index, near2, stride, map, used, sum) ||
                       !verify(map, topology, topology)) {
              continue;
            }
            if (std::any_of(found.begin(), found.end(),
                            [&](const CageSymmetry& f) { return f.map == map; }))
              continue;
            found.push_back({map, t, std::sqrt(sum / static_cast<double>(nv))});
          }
        }
    }
  }
  // The identity first (its RMS is rounding, like an exact symmetry's), then by RMS.
  std::stable_sort(found.begin(), found.end(), [&](const CageSymmetry& a, const CageSymmetry& b) {
    const bool ia = is_identity_map(a.map), ib = is_identity_map(b.map);
    return ia != ib ? ia : a.rms < b.rms;
  });
  if (found.size() > search.max_maps) found.resize(search.max_maps);
  return found;
}

std::vector<std::vector<std::uint32_t>> component_symmetries(const Topology& topology,
                                                             const Positions& x, double tolerance,
                                                             std::size_t max_maps) {
  SymmetrySearch search;
  search.tolerance = tolerance;
  search.max_maps = max_maps;
  std::vector<std::vector<std::uint32_t>> out;
  for (CageSymmetry& s : cage_symmetries(topology, x, search)) out.push_back(std::move(s.map));
  return out;
}

}  // namespace cagemark
