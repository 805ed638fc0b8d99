// Identifier's planning steps: which recorded cages a suspect mesh is tried against, in which
// order and tier (exact digests, same topology, the others), and the synchronisations run while
// planning.
#include <algorithm>
#include <limits>
#include <set>
#include <tuple>

#include "bulk/identify_steps.h"
#include "core/error.h"
#include "mesh/mesh.h"
#include "mesh/profile.h"
#include "registration/transform.h"
#include "watermark/detection.h"

namespace cagemark {

using identify_detail::profile_distance;
using identify_detail::StageTimer;

namespace {

/// Reorders `near` ((profile distance, index) pairs, in the index's signature order) by the sum
/// of the two ranks, ties to the nearer profile.
void order_by_rank_sum(std::vector<std::pair<double, std::size_t>>& near) {
  std::vector<std::size_t> by_profile(near.size());
  for (std::size_t k = 0; k < near.size(); ++k) by_profile[k] = k;
  std::stable_sort(by_profile.begin(), by_profile.end(),
                   [&](std::size_t a, std::size_t b) { return near[a].first < near[b].first; });
  std::vector<std::size_t> profile_rank(near.size());
  for (std::size_t r = 0; r < by_profile.size(); ++r) profile_rank[by_profile[r]] = r;
  std::vector<std::tuple<std::size_t, double, std::size_t>> keyed;  // rank sum, profile, index
  for (std::size_t k = 0; k < near.size(); ++k)
    keyed.emplace_back(k + profile_rank[k], near[k].first, near[k].second);
  std::stable_sort(keyed.begin(), keyed.end());
  for (std::size_t k = 0; k < near.size(); ++k)
    near[k] = {std::get<1>(keyed[k]), std::get<2>(keyed[k])};
}

}  // namespace

void Identifier::split_tiers(const AssetMesh& mesh, MeshPlan& plan, Identification& best) {
  StageTimer timer(best, "load");
  for (const Group& g : plan.groups) {
    std::shared_ptr<const ReferenceCage> ref;
    try {
      ref = reference(g.representative);
    } catch (const RecordError& e) {
      if (best.reason.empty()) best.reason = e.what();
      continue;
    }
    if (g.representative.via == "sha256")
      plan.exact.push_back({&g, ref, {}});
    else if (ref->cage.original.topology == mesh.cage.topology)
      plan.same_topology.push_back({&g, ref, {}});
    else
      plan.others.push_back({&g, ref, {}});
  }
}

void Identifier::shortlist_others(const AssetMesh& mesh, std::vector<Try>& others) const {
  const std::vector<double> sp = radial_profile(mesh.cage.positions);
  const double nv = static_cast<double>(mesh.cage.num_vertices());
  std::vector<std::pair<double, std::size_t>> near;
  std::vector<std::size_t> far;
  for (std::size_t i = 0; i < others.size(); ++i) {
    const double rv = static_cast<double>(others[i].ref->cage.original.num_vertices());
    // Of another density, only cages the suspect is denser than: a tessellated, simplified
    // or remeshed copy keeps more vertices than its cage (the attacks handled go down to
    // 1.3x), and synchronising a suspect onto a finer cage (an unrelated small mesh onto a
    // big cage's signature twin) is seconds of ICP for nothing.
    if (nv <= 1.25 * rv && nv >= 0.8 * rv)
      near.emplace_back(
          profile_distance(sp, radial_profile(others[i].ref->cage.original.positions)), i);
    else if (nv > 1.25 * rv)
      far.push_back(i);
  }
  // Ranked by the sum of two ranks: the signature distance (the index's order: exact for
  // moved copies, since the marked cages are indexed) and the radial profile (exact
  // invariants too, but measured on the unmarked original, which the mark shifts by about
  // as much as a 72-vertex cage's near variants differ). Either alone lost the record
  // among 10k variants of one mesh; ties go to the nearer profile.
  order_by_rank_sum(near);
  std::vector<Try> kept;
  std::vector<bool> taken(others.size(), false);
  for (std::size_t k = 0; k < near.size() && kept.size() < options_.max_groups; ++k) {
    taken[near[k].second] = true;
    kept.push_back(others[near[k].second]);
  }
  // Past the budget, the listed cages of a kept one's topology stay too (look-alikes of one
  // mesh): they take the vertex map its registration finds (decode_mesh) and cost a fit and a
  // decode each, so a flood of look-alikes cannot push the true record out of the budget.
  const std::size_t registrations = kept.size();
  for (const auto& [profile, i] : near) {
    if (taken[i] || kept.size() >= options_.max_same_topology + registrations) continue;
    for (std::size_t k = 0; k < registrations; ++k)
      if (kept[k].ref->cage.original.topology == others[i].ref->cage.original.topology) {
        taken[i] = true;
        Try t = others[i];
        t.sibling_only = true;
        kept.push_back(std::move(t));
        break;
      }
  }
  std::size_t affine = 0;
  for (std::size_t i = 0; i < others.size() && affine < options_.max_affine; ++i)
    if (!taken[i] && others[i].group->representative.via == "counts") {
      taken[i] = true;
      kept.push_back(others[i]);
      ++affine;
    }
  // Cages the suspect is denser than, nearest in vertex order first (stable: index order
  // otherwise). A tessellation in the refiner's usual order starts with the cage's own vertex
  // points, so the true record's cage fits the suspect's first rows far better than a
  // look-alike's; its synchronisation then answers in its cheap vertex-order step, while a
  // look-alike's runs the full surface fit. Geometry only: the search list stays fixed.
  {
    std::vector<std::pair<double, std::size_t>> lead;
    for (std::size_t i : far) {
      const Positions& rp = others[i].ref->cage.original.positions;
      const Positions head = mesh.cage.positions.topRows(rp.rows());
      double r = std::numeric_limits<double>::infinity();
      try {
        const double side = bounding_box(head).largest_side();
        if (side > 0)
          r = std::sqrt((fit_affine(rp, head).apply(rp) - head).rowwise().squaredNorm().mean()) /
              side;
      } catch (const InputError&) {
        // a degenerate (flat) reference: last
      }
      lead.emplace_back(r, i);
    }
    std::stable_sort(lead.begin(), lead.end(),
                     [](const auto& x, const auto& y) { return x.first < y.first; });
    for (std::size_t k = 0; k < lead.size(); ++k) far[k] = lead[k].second;
  }
  for (std::size_t k = 0; k < far.size() && k < options_.max_groups; ++k)
    kept.push_back(others[far[k]]);
  others = std::move(kept);
}

void Identifier::presynchronise(const AssetMesh& mesh, MeshPlan& plan, Identification& best) {
  bool all_far = registry_ && !options_.exhaustive && !plan.others.empty() && plan.exact.empty() &&
                 plan.same_topology.empty();
  const double snv = static_cast<double>(mesh.cage.num_vertices());
  for (const Try& t : plan.others) {
    const double rv = static_cast<double>(t.ref->cage.original.num_vertices());
    all_far = all_far && snv > 1.25 * rv;
  }
  if (!all_far) return;
  Try& first = plan.others.front();
  Correspondence sim;
  {
    StageTimer timer(best, "sync");
    // Fitted by a similarity only: the cage keeps the suspect's own shape (an affine fit would
    // bend it towards this reference's), so its signature finds the suspect's record even when
    // a flood of look-alikes kept that record off the list. The affine fit is applied after.
    // Without the far-surface gate: the nearest record is often a look-alike of the suspect's
    // own (another variant of its base mesh), whose surface lies farther from the suspect than
    // the gate allows, yet whose fit gives the suspect's cage all the same.
    sim = correspond_to(*first.ref, mesh, true, Align::Similarity, /*far_gate=*/false);
    first.c = options_.align == Align::Similarity
                  ? sim
                  : transfer_correspondence(sim, first.ref->cage.original, first.ref->cage.original,
                                            options_.align);
    first.tried = true;
    ++best.synchronisations;
  }
  ++plan.presynced;
  if (!first.c.found) return;
  std::vector<CageCandidate> more;
  try {
    const Topology& ft = first.ref->cage.original.topology;
    more = registry_->candidates(
        key_id_, surface_signature(ft, sim.positions), vertex_signature(ft, sim.positions),
        options_.tolerance, std::max<std::size_t>(1, options_.fetch_factor) * options_.max_groups,
        0);
  } catch (const InputError&) {
    // a degenerate fitted cage: nothing to look up
  }
  std::set<std::string> listed;
  for (const Try& t : plan.others) listed.insert(t.group->representative.group_key);
  std::vector<Try> found;
  for (const CageCandidate& c : more) {
    if (found.size() >= options_.max_groups) break;
    if (!listed.insert(c.group_key).second) continue;
    std::shared_ptr<const ReferenceCage> ref;
    try {
      ref = reference(c);
    } catch (const RecordError& e) {
      if (best.reason.empty()) best.reason = e.what();
      continue;
    }
    CageCandidate rep = c;
    rep.via = "sync:" + c.via;
    plan.groups.push_back({rep, registry_->group(key_id_, c.group_key)});
    found.push_back({&plan.groups.back(), ref, {}});
  }
  plan.others.insert(plan.others.begin() + 1, found.begin(), found.end());
}

void Identifier::rank_same_topology(const AssetMesh& mesh, MeshPlan& plan) const {
  std::vector<std::pair<double, std::size_t>> rank;
  const double suspect_side = bounding_box(mesh.cage.positions).largest_side();
  for (std::size_t i = 0; i < plan.same_topology.size(); ++i) {
    Try& t = plan.same_topology[i];
    t.c = correspond_to(*t.ref, mesh, true);
    t.tried = true;
    const Positions& rp = t.ref->cage.original.positions;
    double r = std::numeric_limits<double>::infinity();
    try {
      const Positions fitted = fit_affine(rp, mesh.cage.positions).apply(rp);
      r = std::sqrt((fitted - mesh.cage.positions).rowwise().squaredNorm().mean()) / suspect_side;
    } catch (const InputError&) {
      // a degenerate (flat) reference: ranked last
    }
    rank.emplace_back(r, i);
  }
  std::stable_sort(rank.begin(), rank.end());
  std::vector<Try> ranked;
  ranked.reserve(rank.size());
  for (const auto& [r, i] : rank) ranked.push_back(std::move(plan.same_topology[i]));
  plan.same_topology = std::move(ranked);
  if (registry_ && !options_.exhaustive && plan.same_topology.size() > options_.max_same_topology)
    plan.same_topology.resize(options_.max_same_topology);
}

std::size_t Identifier::plan_mesh(const AssetMesh& mesh, const std::string& sha, bool copies_only,
                                  MeshPlan& plan, Identification& best, std::size_t& groups_found) {
  const auto t0 = std::chrono::steady_clock::now();
  for (Group& g : groups_for(mesh, sha, copies_only)) plan.groups.push_back(std::move(g));
  best.index_ms +=
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  groups_found += plan.groups.size();
  split_tiers(mesh, plan, best);
  if (registry_ && !options_.exhaustive) shortlist_others(mesh, plan.others);
  // A tessellated suspect (every candidate of another density): synchronise against the
  // nearest one now, while planning. Its fitted cage is the suspect's own cage (whichever
  // variant the fit started from), so its signature, looked up in the cage index with the
  // tight box, finds the record itself even among thousands of variants whose subdivided
  // surfaces crowd the wide box. Those records join the list (ranked by that distance) and
  // cost no synchronisation of their own when they share the topology (see decode_mesh). All
  // of this depends on geometry only: the list is still fixed before anything is decoded.
  presynchronise(mesh, plan, best);
  // Copies in the original vertex order need only an affine fit: done now for every listed
  // cage of the suspect's topology, ranked by its residual (geometry only), and the
  // max_groups best are kept. A registry of many variants of one mesh (LODs, skins, or the
  // bench's decoys) otherwise had every fresh unmarked variant decoded against ~48 of them.
  // The residual is measured in the suspect's frame (each reference fitted onto the suspect,
  // over the suspect's box): c.fit_rms, over each reference's own box, favoured references
  // stretched along one axis, and an affine fit absorbs much of a small cage's
  // low-frequency mark, so unmarked stretched variants outranked the true record.
  {
    StageTimer timer(best, "fit");
    rank_same_topology(mesh, plan);
  }
  std::size_t searched = 0;
  for (const auto* tier : {&plan.exact, &plan.same_topology, &plan.others})
    for (const Try& t : *tier) searched += t.group->members.size();
  return searched;
}

}  // namespace cagemark
