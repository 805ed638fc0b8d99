#include "bulk/identify.h"

#include <algorithm>
#include <chrono>

#include "core/error.h"
#include "watermark/detection.h"

namespace cagemark {

namespace {

std::size_t bytes_of(const ReferenceCage& r) {
  return 8 * static_cast<std::size_t>(r.analysis.basis.vectors.size() + r.analysis.coefficients.size() +
                                      3 * r.cage.original.positions.size()) +
         4 * r.cage.original.topology.face_vertices.size() + 4096;
}

}  // namespace

Identifier::Identifier(Registry& registry, IdentifyOptions options)
    : registry_(&registry), options_(std::move(options)), key_id_(key_id(options_.key)) {
  if (options_.key.empty()) throw UsageError("no key: set CAGEMARK_KEY or pass --key-file");
  key_records_ = registry.size(key_id_);
}

Identifier::Identifier(const std::vector<std::pair<std::string, std::string>>& records,
                       IdentifyOptions options)
    : options_(std::move(options)), key_id_(key_id(options_.key)) {
  if (options_.key.empty()) throw UsageError("no key: set CAGEMARK_KEY or pass --key-file");
  for (const auto& [name, text] : records) {
    Record rec;
    try {
      rec = parse_record(text, options_.key);
    } catch (const ForeignKeyError& e) {
      // As in single verify: under this key no mark can be shown; a result, not an error.
      fixed_reason_ = e.what();
      continue;
    }
    ++fixed_records_;
    for (CageRecord& c : rec.cages) {
      auto ref = std::make_shared<ReferenceCage>();
      ref->asset = name;
      ref->cage = c;
      ref->analysis = checked_analysis(ref->cage, options_.spectral);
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
  ref->analysis = checked_analysis(ref->cage, options_.spectral);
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

std::vector<Identifier::Group> Identifier::groups_for(const AssetMesh& mesh, const std::string& sha) {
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
  const std::size_t exact = reps.size();
  if (options_.exhaustive) {
    for (const CageCandidate& c : registry_->all_groups(key_id_)) reps.push_back(c);
  } else {
    try {
      const SurfaceSignature s = surface_signature(mesh.cage.topology, mesh.cage.positions);
      const VertexSignature v = vertex_signature(mesh.cage.topology, mesh.cage.positions);
      for (const CageCandidate& c :
           registry_->candidates(key_id_, s, v, options_.tolerance, options_.max_groups, options_.max_affine))
        reps.push_back(c);
    } catch (const InputError&) {
      // No surface to describe (e.g. a point cloud): only the byte-copy index can help.
    }
  }
  const double nv = static_cast<double>(mesh.cage.num_vertices());
  std::size_t syncs = 0;
  for (std::size_t i = 0; i < reps.size(); ++i) {
    bool dup = false;
    for (const Group& g : groups) dup = dup || g.representative.group_key == reps[i].group_key;
    if (dup) continue;
    if (i >= exact && !options_.exhaustive) {
      if (groups.size() >= exact + options_.max_groups + options_.max_affine) break;
      // correspond() synchronises when no vertex map can exist (suspect.cpp: counts beyond 10 %).
      const double rv = static_cast<double>(reps[i].vertices);
      if (rv > 0 && (nv < 0.9 * rv || nv > 1.1 * rv) && ++syncs > options_.max_sync) continue;
    }
    groups.push_back({reps[i], registry_->group(key_id_, reps[i].group_key)});
  }
  return groups;
}

void Identifier::try_group(const Group& g, const AssetMesh& mesh, std::size_t mesh_index,
                           Identification& best) {
  std::shared_ptr<const ReferenceCage> ref;
  try {
    ref = reference(g.representative);
  } catch (const RecordError& e) {
    // A damaged or foreign record in the registry must not stop the others being tried.
    if (best.reason.empty()) best.reason = e.what();
    return;
  }
  ++best.groups_tried;
  best.records_tried += g.members.size();
  const CageRecord& rc = ref->cage;
  const Correspondence c = correspond(rc.original, mesh.cage.topology, mesh.cage.positions, options_.align);
  if (!c.found) {
    if (best.verdict.correspondence.empty() && best.reason.empty()) best.reason = c.reason;
    return;
  }
  std::vector<const Positions*> maps = {&c.positions};
  for (const Positions& a : c.alternatives) maps.push_back(&a);
  // Decoding does not depend on the expected message: decode each map once, then compare the
  // bits with every member's message.
  std::vector<Extraction> decoded;
  for (const Positions* m : maps) decoded.push_back(extract(rc.plan, ref->analysis, *m, options_.key, rc.message));
  const double n_maps = static_cast<double>(maps.size());
  double best_p = 2;
  std::size_t best_member = 0, best_map = 0;
  for (std::size_t k = 0; k < g.members.size(); ++k) {
    const Bits bits = hex_to_bits(g.members[k].message_hex, rc.plan.bits);
    for (std::size_t m = 0; m < maps.size(); ++m) {
      const double p = decoded[m].no_signal
                           ? 1.0
                           : std::min(1.0, n_maps * false_alarm_probability(
                                                        count_equal(decoded[m].decoded, bits), rc.plan.bits));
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
  v.expected = hex_to_bits(member.message_hex, rc.plan.bits);
  v.extraction = extract(rc.plan, ref->analysis, *maps[best_map], options_.key, v.expected);
  v.extraction.false_alarm_probability = best_p;
  best.verdict = v;
  best.single_false_alarm_probability = best_p;
  best.record_id = member.record_id;
  best.suspect_mesh = mesh_index;
  best.via = g.representative.via;
  best.reference = ref;
  best.fitted = *maps[best_map];
  best.sync = c.details.empty() ? nlohmann::json() : c.details;
  best.reason.clear();
}

Identification Identifier::identify(const Asset& suspect, const std::string& sha) {
  Identification best;
  if (!registry_ && fixed_.empty()) {
    best.reason = fixed_reason_.empty() ? "no record to try" : fixed_reason_;
    return best;
  }
  std::size_t groups_found = 0;
  auto decisive = [&] {
    return registry_ && options_.early_stop && !best.verdict.correspondence.empty() &&
           best.single_false_alarm_probability * static_cast<double>(std::max<std::size_t>(1, key_records_)) <
               options_.threshold;
  };
  for (std::size_t m = 0; m < suspect.meshes.size() && !decisive(); ++m) {
    const auto t0 = std::chrono::steady_clock::now();
    const std::vector<Group> groups = groups_for(suspect.meshes[m], sha);
    best.index_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    groups_found += groups.size();
    for (const Group& g : groups) {
      try_group(g, suspect.meshes[m], m, best);
      if (decisive()) break;
    }
  }
  if (!registry_) best.records_tried = fixed_records_;
  if (groups_found == 0)
    best.reason = "no recorded cage resembles the suspect (the signature index found no candidate)";
  best.false_alarm_probability =
      best.verdict.correspondence.empty()
          ? 1.0
          : false_alarm_probability_corrected(best.single_false_alarm_probability,
                                              std::max<std::size_t>(1, best.records_tried));
  best.detected = best.false_alarm_probability < options_.threshold;
  best.verdict.detected = best.detected;
  if (best.verdict.correspondence.empty()) return best;
  if (registry_ && best.record_id) {
    if (auto e = registry_->entry(best.record_id)) {
      best.asset = e->asset;
      best.recipient = e->recipient;
    }
  } else if (best.reference) {
    best.asset = best.reference->asset;
  }
  return best;
}

}  // namespace cagemark
