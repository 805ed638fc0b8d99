// Step 3 of synchronise(): the vertex fit by grown nearest-neighbour matches (sync/steps.h).
// Tools that ignore the cage's creases and corners (OpenMesh's subdividers, importers that drop
// the OBJ `t` tags) refine the same cage by the smooth rules: when the tagged reference matches
// nothing, steps 1 and 3 are tried again with the tags removed (same control points, so the
// fitted cage is the reference's all the same).
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>

#include "mesh/mesh.h"
#include "registration/correspondence.h"
#include "registration/icp.h"
#include "registration/initial_pose.h"
#include "registration/transform.h"
#include "sync/families.h"
#include "sync/sampling.h"
#include "sync/steps.h"

namespace cagemark::sync_detail {

namespace {

// A match that came close but was not accepted, for the refits and other starts.
struct Attempt {
  double fraction;
  VertexFit fit;
  SparseRows rows;
  std::vector<std::array<std::uint32_t, 3>> triangles;
  std::string name;
  std::vector<Similarity> poses;
  Positions start;
};

// What the search carries across candidates and variants.
struct MatchSearch {
  VertexFit best;
  std::vector<Attempt> attempts;
  bool swept = false;  // the untagged registration came from the turn sweep
};

// The cage's near-symmetries: non-identity automorphisms of its connectivity that map its
// vertices within symmetry_rms of the bbox side onto each other, listed on first use.
class CageSymmetries {
 public:
  CageSymmetries(const Cage& reference, const SyncTuning& tuning, double side)
      : reference_(reference), tuning_(tuning), side_(side) {}
  const std::vector<std::vector<std::uint32_t>>& maps() {
    if (listed_) return maps_;
    listed_ = true;
    const Positions& x = reference_.positions;
    for (auto& map : match_vertex_candidates(reference_.topology, x, reference_.topology, x,
                                             tuning_.symmetry_maps)) {
      Positions y(x.rows(), 3);
      for (std::size_t i = 0; i < map.size(); ++i)
        y.row(static_cast<Eigen::Index>(i)) = x.row(static_cast<Eigen::Index>(map[i]));
      const double rms =
          std::sqrt((fit_similarity(y, x).apply(y) - x).rowwise().squaredNorm().mean());
      if (!is_identity_map(map) && rms < tuning_.symmetry_rms * side_)
        maps_.push_back(std::move(map));
    }
    return maps_;
  }

 private:
  const Cage& reference_;
  const SyncTuning& tuning_;
  double side_;
  bool listed_ = false;
  std::vector<std::vector<std::uint32_t>> maps_;
};

// Starts turned about the reference's principal axes, for the vertex match when no registration
// pose closes it. A cage of revolution (the rook, the bishop: 24 segments) has an ICP minimum at
// every segment step, and a turned start matches most vertices turned too (the grown matches
// then close a turned correspondence on most rows). The turns are those of the moment search
// (canonical_rotations, identity left out): axial moments, 47 turns 7.5° apart about the distinct
// axis and 48 with the axis reversed; distinct moments, the three half-turns; isotropic, none
// (the rotation group is too large to screen this way).
std::vector<Positions> turned_starts(const Positions& reference, const Similarity& pose) {
  const Moments m = moments_of(reference);
  const Degeneracy d = degeneracy_of(m.moments);
  if (d.kind == Degeneracy::Isotropic) return {};
  const Similarity back = pose.inverse();
  std::vector<Positions> out;
  for (const Eigen::Matrix3d& g : canonical_rotations(d, /*sign_flips=*/true)) {
    if (g.isIdentity()) continue;
    const Eigen::Matrix3d r = m.axes * g * m.axes.transpose();
    Positions x = reference;
    for (Eigen::Index i = 0; i < x.rows(); ++i)
      x.row(i) = (m.centroid + r * (reference.row(i).transpose() - m.centroid)).transpose();
    out.push_back(back.apply(x));
  }
  return out;
}

// A variant's poses and start, registered on first use: the untagged surface differs from the
// tagged one along every crease, so it is registered again (a full search: refining the tagged
// poses locally kept a turned basin) — only once a candidate's vertex count is in range.
struct VariantPose {
  std::function<Registration()> make;
  const Positions* reference = nullptr;
  std::vector<Similarity> poses;
  Positions start;
  bool swept = false;
  void ensure() {
    if (!poses.empty()) return;
    const Registration r = make();
    poses = r.poses;
    swept = r.swept;
    start = poses.front().inverse().apply(*reference);
  }
};

// One candidate's rows matched from the variant's pose; when matching almost worked the pose is
// refined by ICP of the suspect's vertices onto the candidate's refined vertices (two samplings
// of one surface, about equally many) and the match is tried again. Returns the first match's
// share.
double match_candidate(const SyncContext& ctx, VariantPose& vp, const SparseRows& rows,
                       const LevelCandidate& c, const std::string& name, MatchSearch& s,
                       SyncResult& res) {
  const SyncOptions& o = ctx.options;
  const SyncTuning& tu = ctx.tuning();
  const SurfaceMesh& surf = ctx.surf;
  vp.ensure();
  VertexFit f =
      fit_to_vertices(rows, c.triangles, vp.start, surf.vertices, surf.triangles,
                      ctx.suspect_vertices, 8, o.match_fraction, tu.vertex_rms, /*refit=*/false);
  res.vertex_attempts[name + " (match)"] = f.fraction;
  const double fraction = f.fraction;
  if (!f.accepted && fraction > tu.close_match) {
    IcpOptions pose;
    pose.try_sign_flips = false;
    pose.tolerance = 1e-8;
    // An even stride of the suspect's vertices: as good a pose, at a fraction of the
    // nearest-neighbour queries on a dense suspect.
    const IcpResult r =
        align_icp(even_stride(surf.vertices, tu.pose_refine_points), rows * vp.start, pose);
    if (r.transform.s > tu.pose_refine_min_scale && r.transform.s < tu.pose_refine_max_scale) {
      VertexFit g =
          fit_to_vertices(rows, c.triangles, r.transform.inverse().apply(vp.start), surf.vertices,
                          surf.triangles, ctx.suspect_vertices, 8, o.match_fraction, tu.vertex_rms,
                          /*refit=*/false);
      res.vertex_attempts[name + " (match, refined pose)"] = g.fraction;
      if (g.accepted || g.fraction > f.fraction) f = std::move(g);
    }
  }
  if (f.accepted) {
    s.best = std::move(f);
    res.level = name;
  } else if (fraction > tu.close_match) {
    s.attempts.push_back({f.fraction, std::move(f), rows, c.triangles, name, vp.poses, vp.start});
  }
  return fraction;
}

// The candidates of one variant (the tagged reference, or `ref` untagged with `suffix`)
// matched in order, each also on the limit surface when its refined vertices came close.
void match_variant(const SyncContext& ctx, const Cage& ref, const std::vector<LevelCandidate>& vc,
                   const std::string& suffix,
                   const std::function<bool(const LevelCandidate&)>& in_range, VariantPose& vp,
                   MatchSearch& s, SyncResult& res, bool limit_twins = true) {
  const double close = ctx.tuning().close_match;
  for (const LevelCandidate& c : vc) {
    if (s.best.accepted) break;
    if (!in_range(c)) continue;  // (the untagged cage: it has no tags to ignore)
    const double fraction = match_candidate(ctx, vp, c.mesh_rows, c, c.name + suffix, s, res);
    // Tools that put refined vertices on the limit surface (the level-2 one is a candidate);
    // not worth trying when the refined vertices matched nothing like a vertex set.
    if (limit_twins && !c.limit && c.level != 2 && c.name != "cage" && !s.best.accepted &&
        fraction > close)
      match_candidate(ctx, vp, refine(ref, c.level, true).S, c, "limit " + c.name + suffix, s, res);
    if (c.name == "2" && fraction <= close) break;  // nor its limit-surface twin, next
  }
}

// Nothing matched exactly (another implementation's rules on part of the rows, or a turned
// pose): the close matches get the refits (refit_vertices), closest first, until one coincides
// on sure_match of the rows.
void refit_close_matches(const SyncContext& ctx, MatchSearch& s, SyncResult& res) {
  const SyncTuning& tu = ctx.tuning();
  std::stable_sort(s.attempts.begin(), s.attempts.end(),
                   [](const Attempt& x, const Attempt& y) { return x.fraction > y.fraction; });
  for (Attempt& at : s.attempts) {
    if (s.best.accepted && s.best.fraction >= tu.sure_match) break;
    refit_vertices(at.rows, at.triangles, ctx.surf.vertices, ctx.surf.triangles,
                   ctx.suspect_vertices, ctx.options.match_fraction, tu.vertex_rms, at.fit);
    res.vertex_attempts[at.name + " (refit)"] = at.fit.accepted ? at.fit.fraction : 0.0;
    if (at.fit.accepted && (!s.best.accepted || at.fit.fraction > s.best.fraction)) {
      s.best = at.fit;
      res.level = at.name;
    }
  }
}

// Other starts, for the closest match: the registration's other near-equal poses, the start
// permuted by each near-automorphism of the cage (same vertex counts only), and starts turned
// about the cage's principal axes (turned_starts). A near-symmetric cage registered turned also
// coincides on most rows in the turned correspondence, so an accepted refit below sure_match may
// be such a one. Each start is screened by the share of its refined vertices mutually nearest to
// a suspect vertex (cheap); the best other_starts are matched, and the match whose rows coincide
// most wins.
void match_from_other_starts(const SyncContext& ctx, CageSymmetries& symmetries, MatchSearch& s,
                             SyncResult& res, std::size_t which = 0, bool refit = true) {
  const SyncTuning& tu = ctx.tuning();
  const Attempt& at = s.attempts[which];
  const double nsv = static_cast<double>(ctx.surf.num_vertices());
  std::vector<std::pair<std::string, Positions>> starts;
  for (std::size_t i = 1; i < at.poses.size(); ++i)
    starts.emplace_back("pose " + std::to_string(i + 1),
                        at.poses[i].inverse().apply(ctx.reference.positions));
  if (std::abs(nsv - static_cast<double>(at.rows.rows())) < 0.5)
    for (const auto& map : symmetries.maps()) {
      Positions permuted(at.start.rows(), 3);
      for (std::size_t i = 0; i < map.size(); ++i)
        permuted.row(static_cast<Eigen::Index>(i)) =
            at.start.row(static_cast<Eigen::Index>(map[i]));
      starts.emplace_back("turned", std::move(permuted));
    }
  for (Positions& x : turned_starts(ctx.reference.positions, at.poses.front()))
    starts.emplace_back("axis turn", std::move(x));
  std::vector<std::pair<double, std::size_t>> screened(starts.size());
  tbb::parallel_for(std::size_t{0}, starts.size(), [&](std::size_t i) {
    screened[i] = {mutual_nearest(at.rows * starts[i].second, ctx.suspect_vertices, 0.5).fraction,
                   i};
  });
  std::stable_sort(screened.begin(), screened.end(),
                   [](const auto& x, const auto& y) { return x.first > y.first; });
  for (std::size_t k = 0; k < std::min<std::size_t>(tu.other_starts, screened.size()); ++k) {
    const auto& [label, x] = starts[screened[k].second];
    VertexFit g =
        fit_to_vertices(at.rows, at.triangles, x, ctx.surf.vertices, ctx.surf.triangles,
                        ctx.suspect_vertices, 8, ctx.options.match_fraction, tu.vertex_rms, refit);
    if (g.accepted && (!s.best.accepted || g.fraction > s.best.fraction + 0.01)) {
      s.best = std::move(g);
      res.level = at.name;
      res.vertex_attempts[at.name + " (match, " + label + ")"] = s.best.fraction;
      if (s.best.fraction >= tu.sure_match) break;
    }
  }
}

// The candidates of another rule family (families.h): bilinear at levels 1..max_level (its
// refined vertices are its limit too), Loop's own candidates but the cage.
std::vector<LevelCandidate> family_candidates(const Cage& fc, Family f, const SyncOptions& o) {
  std::vector<LevelCandidate> out;
  if (f == Family::Bilinear) {
    for (int l = 1; l <= std::min(o.max_level, 3); ++l) out.push_back(make_candidate(fc, l, false));
    return out;
  }
  for (LevelCandidate& c : level_candidates(fc, o.max_level, o.try_limit))
    if (c.name != "cage") out.push_back(std::move(c));
  return out;
}

// Other rule families than the cage's own and its untagged twin: a DCC tool's simple (bilinear)
// subdivision, another tool's Loop of the cage triangulated. Each is the same control points
// refined by other rules: its vertex order is tried (step 1), then its candidates within the
// vertex-count tolerance are matched from the tagged registration (the family's surface lies
// near the cage's own; the pose refinement takes up the difference) and the close ones refitted.
// A match is accepted only when the vertices coincide (no refits: those accept 3/4 of the rows,
// which another family's vertex set can give), so a wrong family is not taken. The paired share
// does not tell the families apart (their vertices lie within a fraction of the spacing of each
// other): the closest attempts by matched RMS over the spacing get the other starts (a turned
// correspondence of a near-symmetric cage). Returns true when `res` is the answer.
bool match_other_families(const SyncContext& ctx, const Registration& reg,
                          CageSymmetries& symmetries, MatchSearch& fam, SyncResult& res) {
  const SyncOptions& o = ctx.options;
  const SyncTuning& tu = ctx.tuning();
  const double nsv = static_cast<double>(ctx.surf.num_vertices());
  for (Family f : other_families(ctx.reference)) {
    if (f == Family::Untagged || fam.best.accepted) continue;  // (the untagged twin came first)
    const Cage fc = family_cage(ctx.reference, f);
    const std::string suffix = family_suffix(f);
    SyncResult order_res;
    if (fit_vertices_in_order(fc, ctx.surf, o, order_res)) {
      for (const auto& [k, v] : res.vertex_attempts) order_res.vertex_attempts.emplace(k, v);
      order_res.level += suffix;
      order_res.timings_ms = res.timings_ms;
      res = std::move(order_res);
      return true;
    }
    for (const auto& [k, v] : order_res.vertex_attempts) res.vertex_attempts[k + suffix] = v;
    const std::vector<std::size_t> counts = refined_vertex_counts(fc, std::min(o.max_level, 3));
    auto count_in_range = [&](std::size_t n) {
      const double nr = static_cast<double>(n);
      return n <= static_cast<std::size_t>(tu.dense_rows) &&
             std::abs(nsv - nr) <= o.vertex_count_tolerance * nr;
    };
    if (std::none_of(counts.begin() + 1, counts.end(), count_in_range)) continue;
    const std::vector<LevelCandidate> cands = family_candidates(fc, f, o);
    auto in_range = [&](const LevelCandidate& c) {
      return count_in_range(static_cast<std::size_t>(c.mesh_rows.rows()));
    };
    VariantPose vp;
    vp.reference = &ctx.reference.positions;
    vp.make = [&] { return Registration{reg.poses, false}; };
    match_variant(ctx, fc, cands, suffix, in_range, vp, fam, res,
                  /*limit_twins=*/f != Family::Bilinear);
  }
  if (fam.best.accepted || fam.attempts.empty()) return false;
  auto relative_rms = [](const Attempt& a) {
    return a.fit.rms.empty() || !(a.fit.spacing > 0) ? std::numeric_limits<double>::infinity()
                                                     : a.fit.rms.back() / a.fit.spacing;
  };
  std::stable_sort(
      fam.attempts.begin(), fam.attempts.end(),
      [&](const Attempt& x, const Attempt& y) { return relative_rms(x) < relative_rms(y); });
  for (std::size_t k = 0;
       k < std::min<std::size_t>(tu.family_other_starts, fam.attempts.size()) && !fam.best.accepted;
       ++k)
    match_from_other_starts(ctx, symmetries, fam, res, k, /*refit=*/false);
  // For the judge: the closest by paired share first, as the cage's own attempts.
  std::stable_sort(fam.attempts.begin(), fam.attempts.end(),
                   [](const Attempt& x, const Attempt& y) { return x.fraction > y.fraction; });
  return false;
}

// The accepted match as the answer: the correspondence is now known, so Procrustes onto the
// reference replaces ICP's pose.
void report_match(const SyncContext& ctx, const VertexFit& best, double to_rel, SyncResult& res) {
  res.mode = "vertex match";
  res.matched_fraction = best.fraction;
  res.iterations = best.rounds;
  for (double r : best.rms) res.vertex_residuals.push_back(r * to_rel);
  res.residuals = res.vertex_residuals;
  res.registration = fit_similarity(best.cage, ctx.reference.positions);
  res.cage = res.registration.apply(best.cage);
}

}  // namespace

MatchOutcome match_vertices(const SyncContext& ctx, const Registration& reg, SyncResult& res) {
  const SyncOptions& o = ctx.options;
  const SyncTuning& tu = ctx.tuning();
  const Cage& reference = ctx.reference;
  const double nsv = static_cast<double>(ctx.surf.num_vertices());
  const double to_rel = reg.poses.front().s / ctx.side;
  MatchOutcome out;
  MatchSearch s;
  const Cage plain = untagged(reference);
  const bool tagged = tagged_reference(reference);
  CageSymmetries symmetries(reference, tu, ctx.side);
  for (int variant = 0; variant < (tagged ? 2 : 1) && !s.best.accepted; ++variant) {
    const Cage& ref = variant == 0 ? reference : plain;
    const std::string suffix = variant == 0 ? "" : " untagged";
    if (variant == 1) {
      SyncResult order_res;
      if (fit_vertices_in_order(plain, ctx.surf, o, order_res)) {
        for (const auto& [k, v] : res.vertex_attempts) order_res.vertex_attempts.emplace(k, v);
        order_res.level += suffix;
        order_res.timings_ms = res.timings_ms;
        res = std::move(order_res);
        out.final = true;
        out.swept = s.swept;
        return out;
      }
      for (const auto& [k, v] : order_res.vertex_attempts) res.vertex_attempts[k + suffix] = v;
    }
    // Candidates matched: a vertex count within tolerance of the suspect's, and not dense. The
    // untagged variant has the tagged one's counts: without such a level there is nothing to
    // match, nor its candidates and registration to build.
    auto in_range = [&](const LevelCandidate& c) {
      const double nr = static_cast<double>(c.mesh_rows.rows());
      return (variant == 0 || c.name != "cage") && c.mesh_rows.rows() <= tu.dense_rows &&
             std::abs(nsv - nr) <= o.vertex_count_tolerance * nr;
    };
    if (variant == 1 && std::none_of(ctx.candidates.begin(), ctx.candidates.end(), in_range)) break;
    const std::vector<LevelCandidate> variant_cands =
        variant == 0 ? std::vector<LevelCandidate>{}
                     : level_candidates(plain, o.max_level, o.try_limit);
    const std::vector<LevelCandidate>& vc = variant == 0 ? ctx.candidates : variant_cands;
    VariantPose vp;
    vp.reference = &reference.positions;
    if (variant == 0)
      vp.make = [&] { return Registration{reg.poses, false}; };
    else
      vp.make = [&] { return register_suspect(ctx, plain, vc); };
    match_variant(ctx, ref, vc, suffix, in_range, vp, s, res);
    s.swept = s.swept || vp.swept;
  }
  refit_close_matches(ctx, s, res);
  if (!s.attempts.empty() && (!s.best.accepted || s.best.fraction < tu.sure_match))
    match_from_other_starts(ctx, symmetries, s, res);
  out.swept = s.swept;
  MatchSearch fam;  // the other families, after every try of the cage's own rules
  if (!s.best.accepted && o.families && match_other_families(ctx, reg, symmetries, fam, res)) {
    out.final = true;
    return out;
  }
  if (fam.best.accepted) s.best = std::move(fam.best);
  if (!s.best.accepted && o.judge)
    for (std::vector<Attempt>* pool : {&s.attempts, &fam.attempts})
      for (Attempt& at : *pool) {  // closest first
        if (out.close_matches.size() >= tu.judged_matches || at.fraction < tu.judged_match_fraction)
          break;
        out.close_matches.push_back({at.name, at.fraction, std::move(at.fit)});
      }
  if (s.best.accepted) {
    report_match(ctx, s.best, to_rel, res);
    out.final = true;
  }
  return out;
}

}  // namespace cagemark::sync_detail
