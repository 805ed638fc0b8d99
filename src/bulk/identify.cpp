#include "bulk/identify.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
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

using identify_detail::StageTimer;

namespace {

/// Bytes the cached reference will hold once analysed (the basis dominates: dense up to 1500
/// vertices, else the planned columns).
std::size_t bytes_of(const ReferenceCage& r) {
  const std::size_t v = r.cage.original.positions.rows();
  const std::size_t cols = v <= 1500 ? v : r.cage.plan.first_column + r.cage.plan.used();
  return 8 * (v * cols + cols * 3 + 3 * v) + 4 * r.cage.original.topology.face_vertices.size() +
         4096;
}

}  // namespace

const CageAnalysis& ReferenceCage::analysis(const SpectralOptions& spectral,
                                            const BasisSource& basis) const {
  std::call_once(once_, [&] {
    // checked_analysis recomputes plan.beta in place: done once, before any extraction reads it.
    analysis_ = checked_analysis(const_cast<CageRecord&>(cage), spectral, basis);
  });
  return analysis_;
}

const Positions& ReferenceCage::marked(const SpectralOptions& spectral, const BasisSource& basis,
                                       const Bytes& key) const {
  const CageAnalysis& a = analysis(spectral, basis);
  std::call_once(marked_once_, [&] {
    marked_ = embed_positions(cage.original, Prepared{cage.plan, a}, cage.message, key);
  });
  return marked_;
}

Identifier::Identifier(Registry& registry, IdentifyOptions options)
    : registry_(&registry),
      options_(std::move(options)),
      bases_(std::make_unique<BasisCache>(options_.spectral, options_.basis_cache_bytes)),
      key_id_(key_id(options_.key)) {
  if (options_.key.empty()) throw UsageError("no key: set CAGEMARK_KEY or pass --key-file");
}

Identifier::Identifier(const std::vector<std::pair<std::string, std::string>>& records,
                       IdentifyOptions options)
    : options_(std::move(options)),
      bases_(std::make_unique<BasisCache>(options_.spectral, options_.basis_cache_bytes)),
      key_id_(key_id(options_.key)) {
  if (options_.key.empty()) throw UsageError("no key: set CAGEMARK_KEY or pass --key-file");
  for (const auto& [name, text] : records) {
    // As in single verify, a record of another key is refused (RecordError), not skipped.
    Record rec = parse_record(text, options_.key);
    ++fixed_records_;
    for (CageRecord& c : rec.cages) {
      auto ref = std::make_shared<ReferenceCage>();
      ref->asset = name;
      ref->cage = c;
      ref->analysis(options_.spectral, bases_->source());  // checked up front
      fixed_.push_back(std::move(ref));
    }
  }
}

std::size_t Identifier::reference_count() const {
  return registry_ ? registry_->size() : fixed_records_;
}

std::shared_ptr<const ReferenceCage> Identifier::reference(const CageCandidate& c) {
  if (!registry_) return fixed_.at(static_cast<std::size_t>(c.cage_id));
  {
    std::lock_guard<std::mutex> lock(cache_mutex_);
    auto it = cache_.find(c.group_key);
    if (it != cache_.end()) {
      lru_.splice(lru_.begin(), lru_, it->second.pos);
      return it->second.ref;
    }
  }
  // Computed outside the lock: two threads may both compute a new group once; they agree.
  auto ref = std::make_shared<ReferenceCage>();
  ref->record_id = c.record_id;
  const Record rec = parse_record(registry_->record_text(c.record_id), options_.key);
  bool found = false;
  for (const CageRecord& cr : rec.cages)
    if (cr.index == c.cage_index) {
      ref->cage = cr;
      found = true;
    }
  if (!found)
    throw RecordError("registry record " + std::to_string(c.record_id) + " has no cage " +
                      std::to_string(c.cage_index));
  const std::size_t bytes = bytes_of(*ref);
  std::lock_guard<std::mutex> lock(cache_mutex_);
  if (cache_.count(c.group_key)) return cache_[c.group_key].ref;
  lru_.push_front(c.group_key);
  cache_[c.group_key] = {ref, lru_.begin(), bytes};
  cache_used_ += bytes;
  while (cache_used_ > options_.cache_bytes && lru_.size() > 1) {
    auto victim = cache_.find(lru_.back());
    cache_used_ -= victim->second.bytes;
    cache_.erase(victim);
    lru_.pop_back();
  }
  return ref;
}

std::vector<Identifier::Group> Identifier::groups_for(const AssetMesh& mesh, const std::string& sha,
                                                      bool copies_only) {
  std::vector<Group> groups;
  if (!registry_) {
    for (std::size_t i = 0; i < fixed_.size(); ++i) {
      CageCandidate c;
      c.cage_id = static_cast<std::int64_t>(i);
      c.cage_index = fixed_[i]->cage.index;
      c.message_hex = bits_to_hex(fixed_[i]->cage.message);
      c.via = "record";
      groups.push_back({c, {c}});
    }
    return groups;
  }
  std::vector<CageCandidate> reps;
  if (!sha.empty()) reps = registry_->candidates_by_output(key_id_, sha);
  if (copies_only) {
    // the byte-copy stage: nothing else
  } else if (options_.exhaustive) {
    for (const CageCandidate& c : registry_->all_groups(key_id_)) reps.push_back(c);
  } else {
    try {
      const SurfaceSignature s = surface_signature(mesh.cage.topology, mesh.cage.positions);
      const VertexSignature v = vertex_signature(mesh.cage.topology, mesh.cage.positions);
      const std::size_t f = std::max<std::size_t>(1, options_.fetch_factor);
      for (const CageCandidate& c : registry_->candidates(
               key_id_, s, v, options_.tolerance, f * options_.max_groups, f * options_.max_affine))
        reps.push_back(c);
    } catch (const InputError&) {
      // No surface to describe (e.g. a point cloud): only the byte-copy index can help.
    }
  }
  std::set<std::string> seen;
  for (const CageCandidate& r : reps)
    if (seen.insert(r.group_key).second)
      groups.push_back({r, registry_->group(key_id_, r.group_key)});
  return groups;
}

CageJudge Identifier::judge_for(const ReferenceCage& ref) const {
  // Lazy: the reference's spectral analysis is computed only if a synchronisation asks.
  return [this, &ref](const Positions& cage) {
    try {
      return mark_judge(ref.cage.plan, ref.analysis(options_.spectral, bases_->source()),
                        options_.key)(cage);
    } catch (const RecordError&) {
      return 0.0;  // a damaged record: no judgement (the decode reports it)
    }
  };
}

Correspondence Identifier::correspond_to(const ReferenceCage& ref, const AssetMesh& mesh,
                                         bool allow_sync, std::optional<Align> align,
                                         bool far_gate) const {
  MarkBand band;
  const Positions* marked = nullptr;
  try {
    // The band only matters to a suspect with fewer vertices than the cage (resampling), the
    // marked cage only to a synchronisation: neither costs an analysis otherwise.
    if (mesh.cage.num_vertices() < ref.cage.original.num_vertices()) {
      const CageAnalysis& a = ref.analysis(options_.spectral, bases_->source());
      band = MarkBand{&a.basis.vectors, static_cast<Eigen::Index>(ref.cage.plan.first_column)};
    }
    if (allow_sync) marked = &ref.marked(options_.spectral, bases_->source(), options_.key);
  } catch (const RecordError&) {
    // a damaged record: matched without band or early rejection (the decode reports it)
  }
  return correspond(ref.cage.original, mesh.cage.topology, mesh.cage.positions,
                    align.value_or(options_.align), allow_sync, judge_for(ref), true, band, marked,
                    far_gate);
}

void Identifier::try_group(const Group& g, const ReferenceCage& ref,
                           std::shared_ptr<const ReferenceCage> keep, const Correspondence& c,
                           std::size_t mesh_index, Identification& best) {
  StageTimer timer(best, "decode");
  const CageAnalysis* analysis = nullptr;
  try {
    analysis = &ref.analysis(options_.spectral, bases_->source());
  } catch (const RecordError& e) {
    // A damaged record (or one of another cagemark's basis) must not stop the others being tried.
    if (best.reason.empty()) best.reason = e.what();
    return;
  }
  ++best.groups_tried;
  best.records_tried += g.members.size();
  const CageRecord& rc = ref.cage;
  std::vector<const Positions*> maps = {&c.positions};
  for (const Positions& a : c.alternatives) maps.push_back(&a);
  // Decoding does not depend on the expected message: decode each map once, then compare the
  // bits with every member's message (unscrambled with that member's mask: decoded_as).
  std::vector<Extraction> decoded;
  decoded.reserve(maps.size());
  for (const Positions* m : maps)
    decoded.push_back(extract(rc.plan, *analysis, *m, options_.key, rc.message));
  keep_stronger(best.collusion, test_group_collusion(rc.plan, options_.key, decoded, g.members,
                                                     static_cast<double>(best.records_searched),
                                                     options_.threshold));
  const double n_maps = static_cast<double>(maps.size());
  double best_p = 2;
  std::size_t best_member = 0, best_map = 0;
  for (std::size_t k = 0; k < g.members.size(); ++k) {
    const Bits bits = hex_to_bits(g.members[k].message_hex, rc.plan.bits);
    for (std::size_t m = 0; m < maps.size(); ++m) {
      const double p = decoded[m].no_signal
                           ? 1.0
                           : std::min(1.0, n_maps * false_alarm_probability(
                                                        count_equal(decoded_as(rc.plan, decoded[m],
                                                                               options_.key, bits),
                                                                    bits),
                                                        rc.plan.bits));
      if (p < best_p) {
        best_p = p;
        best_member = k;
        best_map = m;
      }
    }
  }
  if (!best.verdict.correspondence.empty() && best_p >= best.single_false_alarm_probability) return;
  const CageCandidate& member = g.members[best_member];
  CageVerdict v;
  v.cage_index = rc.index;
  v.cage_name = rc.label.empty() ? rc.original.name : rc.label;
  v.suspect_mesh = mesh_index;
  v.correspondence = c.method;
  v.fit_rms = c.fit_rms;
  v.candidates_tried = maps.size();
  v.symmetries_judged = c.symmetries_judged;
  v.expected = hex_to_bits(member.message_hex, rc.plan.bits);
  v.extraction = extract(rc.plan, *analysis, *maps[best_map], options_.key, v.expected);
  v.extraction.false_alarm_probability = best_p;
  best.verdict = v;
  best.single_false_alarm_probability = best_p;
  best.record_id = member.record_id;
  best.suspect_mesh = mesh_index;
  best.via = g.representative.via;
  best.reference = std::move(keep);
  best.fitted = *maps[best_map];
  best.sync = c.details.empty() ? nlohmann::json() : c.details;
  best.reason.clear();
}

bool Identifier::decisive(const Identification& best, double hypotheses) const {
  return registry_ && options_.early_stop && !best.verdict.correspondence.empty() &&
         best.single_false_alarm_probability * hypotheses < options_.threshold;
}

void Identifier::attempt(Try& t, bool allow_sync, const AssetMesh& mesh, std::size_t m,
                         Identification& best) {
  // Once per candidate: a synchronisation that failed while planning is not run again.
  if (!t.tried) {
    const auto t0 = std::chrono::steady_clock::now();
    t.c = correspond_to(*t.ref, mesh, allow_sync);
    t.tried = true;
    // A synchronisation that was tried (found or not) is "sync"; vertex maps are "register".
    const bool synced =
        allow_sync && !t.c.needs_synchronisation && (t.c.method == "synchronisation" || !t.c.found);
    best.synchronisations += synced ? 1 : 0;
    best.stage_ms[synced ? "sync" : "register"] +=
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  }
  if (!t.c.found) {
    if (best.verdict.correspondence.empty() && best.reason.empty() && !t.c.needs_synchronisation)
      best.reason = t.c.reason;
    return;
  }
  try_group(*t.group, *t.ref, t.ref, t.c, m, best);
}

void Identifier::decode_siblings(SyncQueue& q, std::size_t m, double hypotheses,
                                 Identification& best) {
  std::vector<std::pair<double, std::size_t>> siblings;
  for (std::size_t j = 0; j < q.need_sync.size(); ++j) {
    if (q.done[j]) continue;
    Try& t = *q.need_sync[j];
    for (const Try* s : q.synced)
      if (s->ref->cage.original.topology == t.ref->cage.original.topology) {
        t.c = transfer_correspondence(s->c, s->ref->cage.original, t.ref->cage.original,
                                      options_.align);
        t.tried = true;
        siblings.emplace_back(t.c.fit_rms, j);
        q.done[j] = true;
        break;
      }
  }
  std::stable_sort(siblings.begin(), siblings.end());
  for (const auto& [rms, j] : siblings) {
    if (decisive(best, hypotheses)) break;
    const Try& t = *q.need_sync[j];
    try_group(*t.group, *t.ref, t.ref, t.c, m, best);
  }
}

void Identifier::synchronise_queue(SyncQueue& q, const AssetMesh& mesh, std::size_t m,
                                   std::size_t syncs, double hypotheses, Identification& best,
                                   std::size_t& sync_skipped) {
  const double nv = static_cast<double>(mesh.cage.num_vertices());
  for (std::size_t k = 0; k < q.need_sync.size(); ++k) {
    Try* t = q.need_sync[k];
    if (decisive(best, hypotheses)) break;
    if (q.done[k]) continue;
    const double rv = static_cast<double>(t->ref->cage.original.num_vertices());
    const bool other_density = nv > 1.25 * rv;  // the suspect is denser than this cage
    if (registry_ && !options_.exhaustive && (!other_density || syncs >= options_.max_sync)) {
      ++sync_skipped;
      continue;
    }
    ++syncs;
    q.done[k] = true;
    t->c = Correspondence{};
    t->tried = false;  // its vertex-map attempt asked for this synchronisation
    attempt(*t, true, mesh, m, best);
    if (!t->c.found) continue;
    q.synced.push_back(t);
    decode_siblings(q, m, hypotheses, best);
  }
}

void Identifier::decode_mesh(const AssetMesh& mesh, std::size_t m, MeshPlan& plan,
                             double hypotheses, Identification& best, std::size_t& sync_skipped) {
  for (Try& t : plan.exact) {
    if (decisive(best, hypotheses)) break;
    attempt(t, true, mesh, m, best);
  }
  if (decisive(best, hypotheses)) return;
  for (Try& t : plan.same_topology) {
    if (decisive(best, hypotheses)) break;
    try_group(*t.group, *t.ref, t.ref, t.c, m, best);
  }
  SyncQueue q;
  std::vector<const Try*> registered;  // vertex maps found without synchronisation
  for (Try& t : plan.others) {
    if (decisive(best, hypotheses)) break;
    if (t.sibling_only) {
      const Try* from = nullptr;
      for (const Try* r : registered)
        if (r->ref->cage.original.topology == t.ref->cage.original.topology &&
            (!from || r->c.fit_rms < from->c.fit_rms))
          from = r;
      if (!from) continue;  // no registration of its topology succeeded: nothing to decode
      t.c = transfer_correspondence(from->c, from->ref->cage.original, t.ref->cage.original,
                                    options_.align);
      t.tried = true;
    }
    attempt(t, false, mesh, m, best);
    if (t.c.found && !t.sibling_only) registered.push_back(&t);
    if (t.c.needs_synchronisation) q.need_sync.push_back(&t);
  }
  // Variants of one base mesh (same topology, other shapes) share a synchronised cage: it is
  // the suspect's, whichever variant the fit started from. It is moved onto each of them
  // (transfer_correspondence) and they are decoded in order of fit residual, without a
  // synchronisation of their own — a vertex-order fit solves any variant exactly, so the
  // first one synchronised is often merely a sibling of the right record.
  for (const Try& t : plan.others)
    if (t.c.found && t.c.method == "synchronisation") q.synced.push_back(&t);
  q.done.assign(q.need_sync.size(), false);
  decode_siblings(q, m, hypotheses, best);
  synchronise_queue(q, mesh, m, plan.presynced, hypotheses, best, sync_skipped);
}

void Identifier::conclude(Identification& best, std::size_t groups_found,
                          std::size_t sync_skipped) const {
  if (best.verdict.correspondence.empty() && best.reason.empty() && sync_skipped)
    best.reason =
        "the candidates would need synchronisation beyond the budget (--exhaustive tries them)";
  if (!registry_) best.records_tried = fixed_records_;
  if (groups_found == 0)
    best.reason = "no recorded cage resembles the suspect (the signature index found no candidate)";
  best.false_alarm_probability =
      best.verdict.correspondence.empty()
          ? 1.0
          : false_alarm_probability_corrected(best.single_false_alarm_probability,
                                              std::max(best.records_searched, best.records_tried));
  name_colluders(best.collusion, registry_);
  best.detected =
      best.false_alarm_probability < options_.threshold || !best.collusion.named.empty();
  best.verdict.detected = best.detected;
  if (best.verdict.correspondence.empty()) return;
  if (registry_ && best.record_id) {
    if (auto e = registry_->entry(best.record_id)) {
      best.asset = e->asset;
      best.recipient = e->recipient;
    }
  } else if (best.reference) {
    best.asset = best.reference->asset;
  }
}

Identification Identifier::identify(const Asset& suspect, const std::string& sha) {
  Identification best;
  if (!registry_ && fixed_.empty()) {
    best.reason = "no record to try";
    return best;
  }
  // ---- 1. the search list, fixed before anything is decoded --------------------------------
  // For every mesh of the suspect, the candidate groups from the indexes, sorted into cost tiers
  // (cheapest first): byte copies (sha256); up to max_groups cages with the suspect's very
  // topology (an affine fit each, the best residuals kept — a 4-number signature cannot rank
  // many variants of one mesh);
  // then, by signature + radial-profile rank, up to max_groups registrations (relabelled, moved,
  // Draco) plus max_affine of the counts tier; last, up to max_groups cages the suspect is
  // denser than, nearest signature first, of which at most max_sync are synchronised
  // (tessellated suspects; see presynchronise).
  // The list depends only on the suspect's geometry and the registry, never on decoded bits, so
  // a Bonferroni correction over all its records bounds the false-alarm probability of the whole
  // search even though it stops at the first decisive record (see `decisive`).
  // Stage 0, byte copies: a suspect whose file is a recorded output is tried against those
  // records alone first (one SHA-256 lookup). Unmarked or unrelated suspects never have such a
  // record, so this stage adds nothing to their false-alarm probability; it spares copies the
  // signature search. Stage 1 is the search below with every index.
  bool copies_only = registry_ && !options_.exhaustive && !sha.empty() &&
                     !registry_->candidates_by_output(key_id_, sha).empty();
  std::size_t groups_found = 0, sync_skipped = 0;
  for (;; copies_only = false) {
    std::vector<MeshPlan> plans(suspect.meshes.size());  // sized once: Try::group points into it
    std::size_t searched = 0;
    for (std::size_t m = 0; m < suspect.meshes.size(); ++m)
      searched += plan_mesh(suspect.meshes[m], sha, copies_only, plans[m], best, groups_found);
    best.records_searched = std::max(best.records_searched, registry_ ? searched : fixed_records_);
    const double hypotheses = static_cast<double>(std::max<std::size_t>(1, best.records_searched));
    // ---- 2. decode, cheapest tier first, until the verdict is decisive -----------------------
    // Decisive: the best record's probability times every record of the search list is below the
    // threshold. Trying the rest of the list could not undo the detection, and the reported
    // probability (corrected for the whole list) is a valid bound whatever stopped the search:
    // P(any false detection) <= sum over the list of P(p_i * N < threshold) <= threshold.
    for (std::size_t m = 0; m < suspect.meshes.size() && !decisive(best, hypotheses); ++m)
      decode_mesh(suspect.meshes[m], m, plans[m], hypotheses, best, sync_skipped);
    if (!copies_only || decisive(best, hypotheses)) break;
  }
  conclude(best, groups_found, sync_skipped);
  return best;
}

}  // namespace cagemark
