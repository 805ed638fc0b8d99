#include "dispute/dispute.h"

#include <algorithm>
#include <set>

#include "core/error.h"
#include "core/file_io.h"
#include "core/limits.h"
#include "evidence/identity.h"
#include "record/record.h"

namespace cagemark {

nlohmann::json MarkFinding::to_json() const {
  return {{"detected", detected},
          {"bits_matched", bits_matched},
          {"bits_total", bits_total},
          {"false_alarm_probability", false_alarm_probability},
          {"correspondence", correspondence}};
}

nlohmann::json ClaimResult::to_json() const {
  nlohmann::json j;
  j["id"] = id;
  j["record"] = record;
  j["refused"] = refused;
  if (refused) j["refusal"] = refusal;
  j["digest_ok"] = digest_ok;
  j["digest"] = digest;
  j["signature_ok"] = signature_ok;
  j["signature"] = signature;
  j["fingerprint"] = fingerprint;
  j["signed_time"] = time_verified ? nlohmann::json(signed_time) : nlohmann::json();
  j["timestamp"] = timestamp;
  j["mark_in_asset"] = mark_in_asset.to_json();
  nlohmann::json others = nlohmann::json::object();
  for (const auto& [other, f] : mark_in_other_originals) others[other] = f.to_json();
  j["mark_in_other_originals"] = others;
  j["notes"] = notes;
  return j;
}

nlohmann::json DisputeReport::to_json() const {
  nlohmann::json j;
  j["asset"] = asset;
  nlohmann::json c = nlohmann::json::array();
  for (const ClaimResult& r : claims) c.push_back(r.to_json());
  j["claims"] = c;
  j["verdict"] = {{"first", verdict.first}, {"reasons", verdict.reasons}};
  j["false_alarm_assumption"] =
      "each probability assumes the claimant's record was fixed before the cages it is tested on "
      "existed; the signed times and the marks in each other's originals are what show that";
  return j;
}

namespace {

MarkFinding finding_of(const CageVerdict& v) {
  MarkFinding f;
  f.detected = v.detected;
  f.bits_matched = v.extraction.bits_matched;
  f.bits_total = v.extraction.bits_total;
  f.false_alarm_probability = v.extraction.false_alarm_probability;
  f.correspondence = v.correspondence;
  return f;
}

/// The better of two findings (lower false-alarm probability).
void keep_best(std::optional<MarkFinding>& best, const MarkFinding& f) {
  if (!best || f.false_alarm_probability < best->false_alarm_probability) best = f;
}

struct Loaded {
  ClaimResult result;
  Record record;  ///< authenticated with the disclosed key (valid unless refused)
  std::vector<CageAnalysis> analyses;
  Bytes key;
};

/// Authenticity, identity and time of one claim, without looking at any cage yet.
Loaded load_claim(const Claim& c, const DisputeOptions& o) {
  Loaded l;
  l.key = c.key;
  ClaimResult& r = l.result;
  r.id = c.id;
  r.record = c.record;
  std::string text;
  try {
    text = read_file(c.record, limits().max_file_bytes);
  } catch (const InputError& e) {
    r.refused = true;
    r.refusal = e.what();
    return l;
  }
  std::vector<std::string> certs = o.tsa_certs;
  certs.insert(certs.end(), c.tsa_certs.begin(), c.tsa_certs.end());
  if (!c.public_key.empty()) {
    const IdentityKey pub = IdentityKey::load_public(c.public_key);
    const RecordCheck rc = check_record(text, pub, certs, limits().max_json_depth);
    r.digest_ok = rc.digest_ok;
    r.digest = rc.digest;
    r.signature_ok = rc.signature_ok;
    r.signature = rc.signature;
    r.timestamp = rc.timestamp;
    r.time_verified = rc.timestamp_checked && rc.timestamp_ok;
    r.signed_time = rc.signed_time;
    r.fingerprint = rc.fingerprint;
  } else {
    r.signature = "no public key given for this claimant: the identity is not checked";
    r.timestamp =
        "not checked (the token is checked together with the signature: give public-key=)";
  }
  try {
    l.record = parse_record(text, c.key, limits().max_json_depth);
    r.digest_ok = true;
    if (r.digest.empty()) r.digest = "ok";
    r.notes = l.record.notes;
  } catch (const RecordError& e) {
    r.refused = true;
    r.refusal = std::string("the record is refused with the disclosed key: ") + e.what();
    if (!r.digest_ok && r.digest.empty()) r.digest = e.what();
    return l;
  }
  if (!c.public_key.empty() && !r.signature_ok) {
    r.refused = true;
    r.refusal = "the record is not signed by the claimant's public key: " + r.signature;
    return l;
  }
  for (CageRecord& cr : l.record.cages) l.analyses.push_back(checked_analysis(cr, o.spectral));
  return l;
}

/// The claimant's mark looked for in another claimant's recorded originals.
MarkFinding mark_in(const Loaded& who, const Loaded& where, const DisputeOptions& o) {
  std::optional<MarkFinding> best;
  for (std::size_t i = 0; i < who.record.cages.size(); ++i)
    for (const CageRecord& other : where.record.cages)
      keep_best(best, finding_of(verify_cage(who.record.cages[i], who.analyses[i],
                                             other.original.topology, other.original.positions,
                                             who.key, o.align, o.threshold)));
  return best.value_or(MarkFinding{});
}

std::string list(const std::vector<std::string>& ids) {
  std::string s;
  for (std::size_t i = 0; i < ids.size(); ++i)
    s += (i ? (i + 1 == ids.size() ? " and " : ", ") : "") + ids[i];
  return s;
}

}  // namespace

DisputeReport run_dispute(const DisputeOptions& o) {
  if (o.claims.size() < 2)
    throw UsageError("a dispute needs at least two claims (--claim, twice or more)");
  std::set<std::string> ids;
  for (const Claim& c : o.claims)
    if (!ids.insert(c.id).second)
      throw UsageError("two claims are named '" + c.id + "'; give each an id=");
  std::vector<Loaded> loaded;
  for (const Claim& c : o.claims) loaded.push_back(load_claim(c, o));
  DisputeReport report;
  report.asset = o.asset;
  for (Loaded& l : loaded) {
    if (l.result.refused) continue;
    VerifyOptions vo;
    vo.suspect = o.asset;
    vo.record = l.result.record;
    vo.key = l.key;
    vo.threshold = o.threshold;
    vo.align = o.align;
    vo.spectral = o.spectral;
    std::optional<MarkFinding> best;
    for (const CageVerdict& v : verify_file(vo).cages) keep_best(best, finding_of(v));
    l.result.mark_in_asset = best.value_or(MarkFinding{});
    for (const Loaded& other : loaded)
      if (&other != &l && !other.result.refused)
        l.result.mark_in_other_originals[other.result.id] = mark_in(l, other, o);
  }
  for (Loaded& l : loaded) report.claims.push_back(std::move(l.result));
  report.verdict = decide(report.claims);
  return report;
}

namespace {

bool mark_in_original(const ClaimResult& a, const ClaimResult& b) {
  const auto it = a.mark_in_other_originals.find(b.id);
  return it != a.mark_in_other_originals.end() && it->second.detected;
}

/// a's mark is in b's original and b's is not in a's: b's original was made from a's marked asset.
bool precedes(const ClaimResult& a, const ClaimResult& b) {
  return mark_in_original(a, b) && !mark_in_original(b, a);
}

/// The claim with the strictly earliest verified signed time among `v`, when all have one.
const ClaimResult* earliest(const std::vector<const ClaimResult*>& v) {
  const ClaimResult* first = nullptr;
  bool tie = false;
  for (const ClaimResult* c : v) {
    if (!c->time_verified) return nullptr;
    if (!first || c->signed_time < first->signed_time) {
      first = c;
      tie = false;
    } else if (c->signed_time == first->signed_time) {
      tie = true;
    }
  }
  return tie ? nullptr : first;
}

}  // namespace

DisputeVerdict decide(const std::vector<ClaimResult>& claims) {
  DisputeVerdict v;
  std::vector<const ClaimResult*> valid, in_asset;
  for (const ClaimResult& c : claims) {
    if (c.refused) {
      v.reasons.push_back("claim " + c.id + " is refused: " + c.refusal);
      continue;
    }
    valid.push_back(&c);
    if (c.mark_in_asset.detected) in_asset.push_back(&c);
    if (!c.signature_ok)
      v.reasons.push_back("claim " + c.id + ": identity not established (" + c.signature + ")");
    if (!c.time_verified)
      v.reasons.push_back("claim " + c.id + " has no verified signed time (" + c.timestamp + ")");
  }
  for (const ClaimResult* a : valid)
    for (const ClaimResult* b : valid)
      if (a != b && precedes(*a, *b))
        v.reasons.push_back(a->id + "'s mark is in " + b->id + "'s recorded original and " + b->id +
                            "'s is not in " + a->id + "'s: " + b->id +
                            "'s original was made from " + a->id + "'s marked asset");
  if (in_asset.empty()) {
    v.reasons.emplace_back("no valid claim's mark is detected in the asset");
    return v;
  }
  // A claim preceded by any valid claim cannot be first, whatever else holds.
  std::vector<const ClaimResult*> candidates;
  for (const ClaimResult* c : in_asset) {
    bool preceded = false;
    for (const ClaimResult* d : valid) preceded = preceded || (d != c && precedes(*d, *c));
    if (!preceded) candidates.push_back(c);
  }
  std::vector<std::string> found;
  found.reserve(in_asset.size());
  for (const ClaimResult* c : in_asset) found.push_back(c->id);
  if (in_asset.size() == 1) {
    if (candidates.empty()) {
      v.reasons.push_back("only " + in_asset[0]->id +
                          "'s mark is in the asset, but its original was made from another "
                          "claimant's marked asset");
      return v;
    }
    v.first = in_asset[0]->id;
    v.reasons.push_back("only " + v.first + "'s mark is detected in the asset");
    return v;
  }
  v.reasons.push_back("marks of " + list(found) + " are detected in the asset");
  const ClaimResult* by_marks = nullptr;
  for (const ClaimResult* c : candidates) {
    bool all = true;
    for (const ClaimResult* d : in_asset) all = all && (d == c || precedes(*c, *d));
    if (all) by_marks = c;
  }
  const ClaimResult* by_time = earliest(in_asset);
  if (by_marks && by_time && by_time != by_marks) {
    v.reasons.push_back("the marks show " + by_marks->id + " first but the signed times show " +
                        by_time->id + " first (" + by_time->signed_time + " < " +
                        by_marks->signed_time + "): contradictory evidence");
    return v;
  }
  if (by_marks) {
    v.first = by_marks->id;
    v.reasons.push_back(v.first +
                        "'s mark is in every other claimant's original, and theirs not in " +
                        v.first + "'s" + (by_time ? "; the signed times agree" : ""));
    return v;
  }
  if (by_time) {
    v.first = by_time->id;
    v.reasons.push_back("the marks do not order the claims; " + v.first +
                        "'s record was timestamped first (" + by_time->signed_time + ")");
    return v;
  }
  v.reasons.emplace_back("neither the marks nor verified signed times order the claims");
  return v;
}

}  // namespace cagemark
