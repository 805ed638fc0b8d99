#include "pipeline/suspect.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"
#include "lod/resample.h"
#include "mesh/manifold_split.h"
#include "mesh/mesh.h"
#include "registration/correspondence.h"
#include "registration/icp.h"
#include "registration/point_index.h"
#include "registration/transform.h"
#include "sync/synchronise.h"

namespace cagemark {

const char* align_name(Align a) {
  switch (a) {
    case Align::None:
      return "none";
    case Align::Similarity:
      return "similarity";
    case Align::Affine:
      return "affine";
  }
  return "?";
}

Align parse_align(const std::string& s) {
  if (s == "none") return Align::None;
  if (s == "similarity") return Align::Similarity;
  if (s == "affine") return Align::Affine;
  throw UsageError("unknown --align '" + s + "' (expected none, similarity or affine)");
}

namespace {

/// Vertex maps tried at most for a symmetric relabelled cage (the false-alarm probability is
/// multiplied by the number actually tried).
constexpr std::size_t kMaxCandidateMaps = 8;
/// A several-component cage's symmetries move every vertex within this share of the bbox side
/// of a vertex (the synchronisation's near-automorphisms use the same 5 %).
constexpr double kSymmetryTolerance = 0.05;
/// A nearest-order copy competes with its resampling only when fewer than this share of the
/// cage's vertices survived (see correspond_manifold).
constexpr double kResampleBelow = 0.98;

Positions global_fit(const Positions& suspect, const Positions& reference, Align align) {
  switch (align) {
    case Align::None:
      return suspect;
    case Align::Similarity:
      return fit_similarity(suspect, reference).apply(suspect);
    case Align::Affine:
      return fit_affine(suspect, reference).apply(suspect);
  }
  return suspect;
}

/// The suspect's bounding box mapped onto the reference's, axis by axis (scale and translation,
/// no rotation). Undoes the integer grid of a KHR_mesh_quantization copy (gltfpack -vp,
/// glTF-Transform quantize: the dequantisation moves into the node transform, which the reader
/// does not apply, so the mesh sits in grid units) without turning it: ICP may turn a symmetric
/// cage (a surface of revolution such as a chess pawn) about its axis, and the nearest vertices
/// are then the wrong ones. The mark moves the box by about α, far inside the 2 % accepted.
Positions box_aligned(const Positions& sp, const Positions& reference) {
  const BoundingBox a = bounding_box(sp), b = bounding_box(reference);
  const double sa = a.largest_side(), sb = b.largest_side();
  Positions out(sp.rows(), 3);
  for (int c = 0; c < 3; ++c) {
    const double ea = a.extent()(c), eb = b.extent()(c);
    // A flat axis (a planar cage) has no extent to match: take the uniform scale there.
    const double scale = (ea > 1e-6 * sa && eb > 1e-6 * sb) ? eb / ea : (sa > 0 ? sb / sa : 1.0);
    out.col(c) = (sp.col(c).array() - a.center()(c)) * scale + b.center()(c);
  }
  return out;
}

/// A suspect left where the reference lies (a relabelling that kept the mesh's space, a merge
/// that kept the scene's frame): the bounding boxes agree and the median distance from a
/// reference vertex to the nearest suspect vertex is under 2 % of the box side (the mark moves
/// vertices by ~1 %). Its vertex maps are then found without registration, whose many ICP starts
/// cost as much as the spectral analysis; a copy that is not in place still gets them.
bool in_place(const Positions& sp, const Positions& reference) {
  if (sp.rows() < 3 || reference.rows() < 3) return false;
  const BoundingBox a = bounding_box(sp), b = bounding_box(reference);
  const double side = b.largest_side(), tol = 0.02 * side;
  if (!(side > 0) || (a.center() - b.center()).norm() > tol ||
      std::abs(a.largest_side() - side) > tol)
    return false;
  const PointIndex index(sp);
  std::vector<double> d(static_cast<std::size_t>(reference.rows()));
  for (Eigen::Index r = 0; r < reference.rows(); ++r)
    d[static_cast<std::size_t>(r)] = index.nearest(reference.row(r).transpose()).squared_distance;
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  return d[d.size() / 2] <= tol * tol;
}

/// Suspects that went through Draco or a welding optimiser: vertex order changed and the count
/// too (duplicates merged, vertices collapsed by quantisation, degenerate faces dropped,
/// non-manifold vertices split, polygons triangulated, primitives quantised on separate grids
/// so that their seams no longer weld: +11 % on the Cesium Milk Truck), so no bijection exists.
/// Each reference vertex takes its nearest suspect vertex; a vertex merged away just reads its
/// neighbour's position (noise the code absorbs). Accepted only for counts from 80 % to 125 %
/// of the reference's, when the vertices nearly coincide (median distance under 2 % of the
/// bounding box side: the mark's displacement plus Draco's rounding at 6 bits and finer), and
/// when the suspect's faces are the reference's (at least half of them have their corners'
/// nearest reference vertices in one reference face): a remeshed surface of a similar count
/// fails that and is left to synchronisation. The suspect is first taken as it is (pipelines
/// keep the mesh's space, and ICP could turn a symmetric cage, such as two equal wheels, onto
/// itself), then with its bounding box mapped onto the reference's (a quantised copy in grid
/// units, see box_aligned), then registered by ICP (`registered`: the suspect → reference pose
/// when the caller has already run that very ICP, align_icp(sp, reference) with the default
/// options; it is computed here otherwise).
bool nearest_vertex_order(const Cage& reference, const Topology& st, const Positions& sp,
                          Positions& ordered, std::string& reason,
                          const Similarity* registered = nullptr) {
  const double nr = static_cast<double>(reference.num_vertices()),
               ns = static_cast<double>(sp.rows());
  if (sp.rows() < 3 || ns < 0.8 * nr || ns > 1.25 * nr || st.num_faces() == 0) return false;
  const double side = bounding_box(reference.positions).largest_side();
  const Topology& rt = reference.topology;
  std::vector<std::vector<std::uint32_t>> faces_of(rt.num_vertices);
  const std::vector<std::size_t> roff = rt.face_offsets(), soff = st.face_offsets();
  for (std::size_t f = 0; f < rt.num_faces(); ++f)
    for (std::size_t i = roff[f]; i < roff[f + 1]; ++i)
      faces_of[rt.face_vertices[i]].push_back(static_cast<std::uint32_t>(f));
  const PointIndex ref_index(reference.positions);
  auto fits = [&](const Positions& moved) {
    const PointIndex index(moved);
    ordered.resize(reference.positions.rows(), 3);
    std::vector<double> d(static_cast<std::size_t>(reference.positions.rows()));
    for (Eigen::Index r = 0; r < reference.positions.rows(); ++r) {
      const PointIndex::Neighbour n = index.nearest(reference.positions.row(r).transpose());
      ordered.row(r) = sp.row(n.index);
      d[static_cast<std::size_t>(r)] = std::sqrt(n.squared_distance);
    }
    std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
    if (d[d.size() / 2] > 0.02 * side) return false;
    std::vector<std::uint32_t> near(static_cast<std::size_t>(moved.rows()));
    for (Eigen::Index v = 0; v < moved.rows(); ++v)
      near[static_cast<std::size_t>(v)] = ref_index.nearest(moved.row(v).transpose()).index;
    std::size_t inside = 0;
    for (std::size_t f = 0; f < st.num_faces(); ++f) {
      const std::uint32_t first = near[st.face_vertices[soff[f]]];
      for (std::uint32_t rf : faces_of[first]) {
        bool all = true;
        for (std::size_t i = soff[f] + 1; i < soff[f + 1] && all; ++i) {
          const std::uint32_t r = near[st.face_vertices[i]];
          all =
              std::find(rt.face_vertices.begin() + static_cast<std::ptrdiff_t>(roff[rf]),
                        rt.face_vertices.begin() + static_cast<std::ptrdiff_t>(roff[rf + 1]),
                        r) != rt.face_vertices.begin() + static_cast<std::ptrdiff_t>(roff[rf + 1]);
        }
        if (all) {
          ++inside;
          break;
        }
      }
    }
    return 2 * inside >= st.num_faces();
  };
  if (fits(sp) || fits(box_aligned(sp, reference.positions)) ||
      fits((registered ? *registered : align_icp(sp, reference.positions).transform).apply(sp)))
    return true;
  reason =
      "suspect has nearly the reference's vertex count but its vertices and faces are not "
      "the reference's, as it is or after registration";
  return false;
}

nlohmann::json resample_json(const ResampleResult& r) {
  return {{"mode", "resampled"},
          {"survivors", r.survivors},
          {"projected", r.projected},
          {"band_filled", r.filled},
          {"poses_judged", 1 + r.alternatives.size()},
          {"rms", r.rms},
          {"surface_rms", r.surface_rms},
          {"registration",
           {{"scale", r.pose.s},
            {"rotation_deg", rotation_angle(r.pose.R) * 180.0 / 3.14159265358979323846}}}};
}

/// A resampling's poses (near-symmetries pair as many vertices turned as in place): the one
/// whose cage the judge finds clearest becomes the result. The judge is blind to the expected
/// message, so the choice needs no false-alarm correction (see judge_component_symmetries).
void choose_resampled_pose(ResampleResult& lod, const Positions& reference, Align align,
                           const CageJudge& judge) {
  if (!judge || lod.alternatives.empty()) return;
  if (align == Align::None) align = Align::Similarity;
  double best = judge(global_fit(lod.cage, reference, align));
  for (ResampledCandidate& c : lod.alternatives) {
    const double j = judge(global_fit(c.cage, reference, align));
    if (!(j > best)) continue;
    best = j;
    std::swap(lod.cage, c.cage);
    std::swap(lod.pose, c.pose);
    std::swap(lod.survivors, c.survivors);
    std::swap(lod.projected, c.projected);
    std::swap(lod.filled, c.filled);
  }
}

/// Row i of the result is row map[i] of `p` (a vertex map onto the reference's order).
Positions rows_in_order(const Positions& p, const std::vector<std::uint32_t>& map) {
  Positions out(static_cast<Eigen::Index>(map.size()), 3);
  for (std::size_t i = 0; i < map.size(); ++i)
    out.row(static_cast<Eigen::Index>(i)) = p.row(static_cast<Eigen::Index>(map[i]));
  return out;
}

/// A cage matched to the reference by a pose that registration found (ICP onto the reference, or
/// a synchronisation's fit) is, for a symmetric cage (a surface of revolution, a mirror-symmetric
/// helmet...), possibly the marked cage turned onto itself: its vertices permuted by an
/// automorphism. `ordered` is in the reference's order (any frame), so the consistent vertex maps
/// of it onto the reference list those permutations; they become alternatives, the mark decides
/// among them (and the false-alarm probability is corrected for the number tried).
void add_symmetric_alternatives(const Cage& reference, const Positions& ordered, Align align,
                                Correspondence& c) {
  const Topology& rt = reference.topology;
  // Vertex matching compares positions: the pose that made `ordered` fit is undone first (a
  // Draco copy's nearest order is still in the suspect's frame).
  const Positions aligned = fit_similarity(ordered, reference.positions).apply(ordered);
  const auto maps =
      match_vertex_candidates(rt, reference.positions, rt, aligned, kMaxCandidateMaps);
  if (maps.size() <= 1) return;
  bool identity_listed = false;
  const std::size_t before = c.alternatives.size();
  for (const auto& map : maps) {
    if (is_identity_map(map)) {
      identity_listed = true;
      continue;
    }
    c.alternatives.push_back(global_fit(rows_in_order(ordered, map), reference.positions, align));
  }
  // The matched order itself stays the primary candidate; keep the count at kMaxCandidateMaps.
  if (!identity_listed && c.alternatives.size() > before) c.alternatives.pop_back();
}

/// A cage of several equal components (four icosahedra in a square; a car's wheels) is
/// symmetric as a whole, and the matcher lists no automorphism for it (per component they would
/// multiply): a copy registered at one of its symmetries (a half turn swapping the components in
/// pairs) matches exactly with its vertices permuted. The whole-cage symmetries
/// (component_symmetries) are the candidates, `ordered` among them. With a judge, the one with
/// the clearest mark replaces `ordered`: the judge reads the decoding's own confidence, never the
/// expected message, so the comparison with that message stays one test (a Bonferroni factor of
/// 4 would leave a 20-bit mark, 2^-20 ≈ 9.5e-7 at best, above the 1e-6 threshold). Without a
/// judge they become alternatives, corrected as the others.
void judge_component_symmetries(const Cage& reference, Positions& ordered, Align align,
                                const CageJudge& judge, Correspondence& c) {
  const double side = bounding_box(reference.positions).largest_side();
  const auto maps = component_symmetries(reference.topology, reference.positions,
                                         kSymmetryTolerance * side, kMaxCandidateMaps);
  if (maps.size() <= 1) return;
  c.symmetries_judged = maps.size();
  if (!judge) {
    for (const auto& map : maps)
      if (!is_identity_map(map))
        c.alternatives.push_back(
            global_fit(rows_in_order(ordered, map), reference.positions, align));
    c.symmetries_judged = 0;
    return;
  }
  double best = judge(global_fit(ordered, reference.positions, align));
  Positions chosen;
  for (const auto& map : maps) {
    if (is_identity_map(map)) continue;
    Positions candidate = rows_in_order(ordered, map);
    const double v = judge(global_fit(candidate, reference.positions, align));
    if (v > best) {
      best = v;
      chosen = std::move(candidate);
    }
  }
  if (chosen.rows() > 0) ordered = std::move(chosen);
}

/// The axis of a cage whose vertex moments are those of a body of revolution (two principal
/// moments within 3 %), through its centroid; false otherwise.
bool revolution_axis(const Positions& p, Eigen::Vector3d& centre, Eigen::Vector3d& axis) {
  centre = p.colwise().mean().transpose();
  const Eigen::MatrixXd x = p.rowwise() - centre.transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(x.transpose() * x);
  const Eigen::Vector3d& l = es.eigenvalues();  // ascending
  if (!(l(2) > 0)) return false;
  if (l(2) - l(1) < 0.03 * l(2)) {
    axis = es.eigenvectors().col(0);
    return true;
  }
  if (l(1) - l(0) < 0.03 * l(1)) {
    axis = es.eigenvectors().col(2);
    return true;
  }
  return false;
}

/// A relabelled, moved copy of a cage of revolution (a pair of wheels on one axle): ICP stops at
/// any turn about the axis, every turn by a symmetry fits the vertices exactly, and the mark
/// alone tells them apart. When the judge is unsure of every map found (< 0.85), the registered
/// suspect is turned about the axis over the full circle, in steps of at most 5 degrees and a
/// quarter of the shortest vertex spacing at the rim, as it is and end for end (a half-turn
/// about a perpendicular axis); each turn's nearest-vertex map is judged
/// (blind: no false-alarm correction) and the clearest replaces `ordered` when it beats it by 0.05.
void judge_turns(const Cage& reference, const Positions& sp, const Similarity& pose, Align align,
                 const CageJudge& judge, Correspondence& c, Positions& ordered) {
  constexpr double kPi = 3.14159265358979323846;
  double best = judge(global_fit(ordered, reference.positions, align));
  for (const Positions& alt : c.alternatives) best = std::max(best, judge(alt));
  if (best >= 0.85) return;
  Eigen::Vector3d centre, axis;
  if (!revolution_axis(reference.positions, centre, axis)) return;
  double rim = 0, spacing = std::numeric_limits<double>::infinity();
  for (Eigen::Index v = 0; v < reference.positions.rows(); ++v) {
    const Eigen::Vector3d d = reference.positions.row(v).transpose() - centre;
    rim = std::max(rim, (d - d.dot(axis) * axis).norm());
  }
  for (const auto& [a, b] : unique_edges(reference.topology))
    spacing = std::min(spacing, (reference.positions.row(a) - reference.positions.row(b)).norm());
  if (!(rim > 0) || !(spacing > 0)) return;
  const double step = std::min(5.0 * kPi / 180.0, 0.25 * spacing / rim);
  // At most ~1M nearest-vertex queries in all (a dense cage then steps coarser than a quarter
  // of its spacing: a turn that misses the exact one maps some vertices wrong and is judged low).
  const int cap = std::max(
      72, static_cast<int>(500000 / std::max<Eigen::Index>(1, reference.positions.rows())));
  const int turns = std::min({1440, cap, static_cast<int>(std::ceil(2 * kPi / step))});
  // A half-turn about a perpendicular axis too: it swaps the ends (the two wheels), which no
  // turn about the axis does.
  const Eigen::Vector3d side_axis =
      axis.cross(std::abs(axis.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY())
          .normalized();
  const Eigen::Matrix3d flip = Eigen::AngleAxisd(kPi, side_axis).toRotationMatrix();
  // The reference is turned the other way instead of the suspect: one index of the suspect.
  const PointIndex index(pose.apply(sp));
  auto turned_map = [&](int k, std::vector<std::uint32_t>& map) {
    const Eigen::Matrix3d R =
        Eigen::AngleAxisd(2 * kPi * (k % turns) / turns, axis).toRotationMatrix() *
        (k >= turns ? flip : Eigen::Matrix3d::Identity());
    double sum = 0;
    map.resize(static_cast<std::size_t>(reference.positions.rows()));
    for (Eigen::Index r = 0; r < reference.positions.rows(); ++r) {
      const Eigen::Vector3d q =
          R.transpose() * (reference.positions.row(r).transpose() - centre) + centre;
      const PointIndex::Neighbour n = index.nearest(q);
      map[static_cast<std::size_t>(r)] = n.index;
      sum += n.squared_distance;
    }
    return sum;
  };
  // Every turn's residual first (queries only); the mark is judged at the turns that fit the
  // vertices about as well as the best one does, local minima of the residual.
  std::vector<double> residual(static_cast<std::size_t>(2 * turns));
  std::vector<std::uint32_t> map;
  for (int k = 0; k < 2 * turns; ++k) residual[static_cast<std::size_t>(k)] = turned_map(k, map);
  const double least = *std::min_element(residual.begin(), residual.end());
  Positions chosen;
  int judged = 0;
  for (int k = 1; k < 2 * turns && judged < 64; ++k) {
    const int base = k >= turns ? turns : 0, i = k - base;
    const int previous = base + (i + turns - 1) % turns, next = base + (i + 1) % turns;
    const double here = residual[static_cast<std::size_t>(k)];
    const double before = residual[static_cast<std::size_t>(previous)];
    const double after = residual[static_cast<std::size_t>(next)];
    if (here > 2 * least + 1e-18 || here > before || here > after) continue;
    ++judged;
    turned_map(k, map);
    const Positions candidate = rows_in_order(sp, map);
    const double j = judge(global_fit(candidate, reference.positions, align));
    if (j > best + 0.05) {
      best = j;
      chosen = candidate;
    }
  }
  if (chosen.rows() > 0) ordered = std::move(chosen);
}

}  // namespace

namespace {

Correspondence correspond_manifold(const Cage& reference, const Topology& st, const Positions& sp,
                                   Align align, bool allow_synchronisation, const CageJudge& judge,
                                   bool synchronise_coarse, const MarkBand& band,
                                   const Positions* marked, bool far_gate) {
  Correspondence c;
  const Topology& rt = reference.topology;
  Positions ordered;
  if (st == rt) {
    c.method = "identity";
    ordered = sp;
  } else if (st.num_vertices == rt.num_vertices && st.num_faces() == rt.num_faces() &&
             st.face_vertices.size() == rt.face_vertices.size()) {
    // Same counts, other labels: matched where the suspect lies when it lies on the reference;
    // otherwise the pose is undone without correspondence first (ICP), then matched.
    Similarity pose;  // suspect -> reference: the identity for a copy in place
    std::vector<std::vector<std::uint32_t>> maps;
    if (in_place(sp, reference.positions))
      maps = match_vertex_candidates(rt, reference.positions, st, sp, kMaxCandidateMaps);
    if (maps.empty()) {
      pose = align_icp(sp, reference.positions).transform;
      maps =
          match_vertex_candidates(rt, reference.positions, st, pose.apply(sp), kMaxCandidateMaps);
    }
    if (maps.empty()) {
      if (nearest_vertex_order(reference, st, sp, ordered, c.reason, &pose)) c.method = "nearest";
    } else {
      ordered = rows_in_order(sp, maps[0]);
      c.method = "registration";
    }
    // A relabelled suspect has necessarily been through another tool: always undo its pose.
    if (align == Align::None) align = Align::Similarity;
    for (std::size_t k = 1; k < maps.size(); ++k)
      c.alternatives.push_back(global_fit(rows_in_order(sp, maps[k]), reference.positions, align));
    // A requantised copy of a cage with symmetric parts (the Milk Truck's two wheels) may match
    // topologically the wrong way round; the nearest-vertex order is one more candidate.
    Positions near;
    std::string unused;
    if (!maps.empty() && nearest_vertex_order(reference, st, sp, near, unused, &pose))
      c.alternatives.push_back(global_fit(near, reference.positions, align));
    if (!c.method.empty() && judge) judge_turns(reference, sp, pose, align, judge, c, ordered);
  } else if (nearest_vertex_order(reference, st, sp, ordered, c.reason)) {
    c.method = "nearest";  // Draco / welded copy: order and count changed (see above)
    if (align == Align::None) align = Align::Similarity;
    // A moved Draco copy of a symmetric cage may have been registered turned onto itself (the
    // mirror-symmetric helmet: 17/32 bits in the nearest order, 32/32 in its mirror map).
    add_symmetric_alternatives(reference, ordered, align, c);
  }
  // A coarser copy (a level of detail) in the nearest-vertex range: each collapsed-away vertex
  // read its neighbour's position there; the resampling projects it instead. The judge (blind)
  // keeps the clearer of the two. Not when nearly every vertex survived (gltfpack drops a few
  // unused or degenerate ones): the few neighbours' positions read are noise the code absorbs,
  // and the resampling's registration would cost as much as the rest of the cage's search.
  if (c.method == "nearest" && judge &&
      static_cast<double>(st.num_vertices) <
          kResampleBelow * static_cast<double>(rt.num_vertices)) {
    ResampleResult lod = resample_coarse(reference, st, sp, {}, band);
    if (lod.ok) choose_resampled_pose(lod, reference.positions, align, judge);
    if (lod.ok && judge(global_fit(lod.cage, reference.positions, align)) >
                      judge(global_fit(ordered, reference.positions, align))) {
      ordered = lod.cage;
      c.method = "resampled";
      c.alternatives.clear();
      c.resampling = resample_json(lod);
    }
  }
  if (c.method.empty() && !allow_synchronisation) {
    c.needs_synchronisation = true;
    if (c.reason.empty()) c.reason = "no vertex map onto the reference; synchronisation not tried";
    return c;
  }
  if (c.method.empty() && st.num_vertices < rt.num_vertices) {
    // Coarser than the cage (a level of detail): resampled onto the cage (lod/resample.h).
    ResampleResult lod = resample_coarse(reference, st, sp, {}, band);
    if (lod.ok) choose_resampled_pose(lod, reference.positions, align, judge);
    if (lod.ok) {
      ordered = lod.cage;
      c.method = "resampled";
      c.reason.clear();
      c.resampling = resample_json(lod);
      if (align == Align::None) align = Align::Similarity;
      add_symmetric_alternatives(reference, ordered, align, c);
    } else {
      c.reason = lod.reason;
      if (!synchronise_coarse) {
        c.needs_synchronisation = true;
        return c;
      }
    }
  }
  if (c.method.empty()) {
    // Subdivided, tessellated, simplified, remeshed...: fit the reference cage to the surface.
    try {
      SyncOptions so;
      if (marked) so.marked = *marked;
      if (!far_gate) so.tuning.far_gate = so.tuning.far_gate_marks = 0;
      const Align sync_align = align == Align::None ? Align::Similarity : align;
      if (judge)
        so.judge = [&](const Positions& cage) {
          return judge(global_fit(cage, reference.positions, sync_align));
        };
      SyncResult s = synchronise(reference, st, sp, so);
      if (!s.rejected.empty()) {  // not this reference's surface: no correspondence, a result
        c.details = s.to_json();
        c.reason = "synchronisation rejected the suspect: " + s.rejected;
        return c;
      }
      ordered = std::move(s.cage);
      c.details = s.to_json();
      c.method = "synchronisation";
      c.reason.clear();
      if (align == Align::None) align = Align::Similarity;
      // A symmetric cage (a surface of revolution, a mirror-symmetric helmet...) has refined
      // surfaces that a proper rotation maps onto themselves: registration may have found such
      // a turn, and the fitted cage is then the marked cage with its vertices permuted by an
      // automorphism (see add_symmetric_alternatives).
      add_symmetric_alternatives(reference, ordered, align, c);
    } catch (const InputError& e) {
      c.reason = "suspect has " + std::to_string(st.num_vertices) + " vertices and " +
                 std::to_string(st.num_faces()) + " faces, the reference cage " +
                 std::to_string(rt.num_vertices) + " and " + std::to_string(rt.num_faces()) +
                 (c.reason.empty() ? "" : " (" + c.reason + ")") +
                 "; synchronisation failed: " + e.what();
      return c;
    }
  }
  if (c.method != "identity") judge_component_symmetries(reference, ordered, align, judge, c);
  c.positions = global_fit(ordered, reference.positions, align);
  const double side = bounding_box(reference.positions).largest_side();
  c.fit_rms = std::sqrt((c.positions - reference.positions).rowwise().squaredNorm().mean()) / side;
  c.found = true;
  return c;
}

}  // namespace

Correspondence correspond(const Cage& reference, const Topology& st, const Positions& sp,
                          Align align, bool allow_synchronisation, const CageJudge& judge,
                          bool synchronise_coarse, const MarkBand& band, const Positions* marked,
                          bool far_gate) {
  // A non-manifold reference carries its mark on its manifold split (mesh/manifold_split.h):
  // the correspondence is found there — a suspect with the reference's own topology expanded the
  // same way, any other suspect as it is — and merged back, one row per original vertex (the
  // mean of the copies, as embed wrote them).
  const MarkingCage m = marking_cage(reference);
  if (!m.split)
    return correspond_manifold(reference, st, sp, align, allow_synchronisation, judge,
                               synchronise_coarse, band, marked, far_gate);
  const ManifoldSplit& s = *m.split;
  const bool same = st == reference.topology;
  CageJudge split_judge;
  if (judge) split_judge = [&](const Positions& cage) { return judge(merge_rows(cage, s)); };
  const Positions split_marked = marked ? split_rows(*marked, s) : Positions();
  Correspondence c = correspond_manifold(
      m.cage, same ? s.topology : st, same ? split_rows(sp, s) : sp, align, allow_synchronisation,
      split_judge, synchronise_coarse, band, marked ? &split_marked : nullptr, far_gate);
  if (!c.found) return c;
  c.positions = merge_rows(c.positions, s);
  for (Positions& a : c.alternatives) a = merge_rows(a, s);
  return c;
}

Correspondence transfer_correspondence(const Correspondence& c, const Cage& from, const Cage& to,
                                       Align align) {
  if (!(from.topology == to.topology))
    throw InputError("transfer_correspondence: the two references have different topologies");
  Correspondence out = c;
  if (!c.found) return out;
  if (align == Align::None) align = Align::Similarity;  // as correspond() for moved suspects
  out.positions = global_fit(c.positions, to.positions, align);
  out.alternatives.clear();
  for (const Positions& a : c.alternatives)
    out.alternatives.push_back(global_fit(a, to.positions, align));
  const double side = bounding_box(to.positions).largest_side();
  out.fit_rms = std::sqrt((out.positions - to.positions).rowwise().squaredNorm().mean()) / side;
  return out;
}

}  // namespace cagemark
