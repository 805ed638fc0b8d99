#include "pipeline/verify.h"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <exception>
#include <optional>

#include "core/clock.h"
#include "core/error.h"
#include "core/file_io.h"
#include "core/limits.h"
#include "evidence/identity.h"
#include "evidence/timestamp.h"
#include "formats/asset.h"
#include "formats/suspect_read.h"
#include "pipeline/scene_verify.h"
#include "watermark/detection.h"

namespace cagemark {

nlohmann::json CageVerdict::to_json() const {
  nlohmann::json j;
  j["cage_index"] = cage_index;
  j["cage_name"] = cage_name;
  j["suspect_mesh"] = suspect_mesh;
  j["detected"] = detected;
  j["correspondence"] = correspondence;
  if (!reason.empty()) j["reason"] = reason;
  j["fit_rms"] = fit_rms;
  if (!synchronisation.is_null()) j["synchronisation"] = synchronisation;
  j["candidates_tried"] = candidates_tried;
  if (symmetries_judged > 0) j["symmetries_judged"] = symmetries_judged;
  j["message"] = extraction.decoded.empty() ? "" : bits_to_hex(extraction.decoded);
  j["expected_message"] = bits_to_hex(expected);
  j["bits_total"] = extraction.bits_total;
  j["bits_matched"] = extraction.bits_matched;
  j["bit_error_rate"] = extraction.bit_error_rate;
  j["correlation"] = extraction.correlation;
  j["false_alarm_probability"] = extraction.false_alarm_probability;
  j["mark_strength"] = extraction.mark_strength;
  if (extraction.part != MarkPart::Whole)
    j["mark_part"] = extraction.part == MarkPart::Carriers   ? "carriers"
                     : extraction.part == MarkPart::Spectral ? "spectral"
                                                             : "joint";
  j["suspect_candidates"] = suspect_candidates;
  if (!scene.is_null()) j["scene"] = scene;
  if (!resampling.is_null()) j["resampling"] = resampling;
  if (!budget.empty()) j["budget"] = budget;
  if (spectral_ms > 0 || search_ms > 0)
    j["timings_ms"] = {{"spectral", spectral_ms}, {"search", search_ms}};
  return j;
}

nlohmann::json VerifyReport::to_json() const {
  nlohmann::json j;
  j["suspect"] = suspect;
  j["record"] = record;
  j["detected"] = detected;
  j["threshold"] = threshold;
  if (!reason.empty()) j["reason"] = reason;
  j["false_alarm_assumption"] = kFalseAlarmAssumption;
  j["signed_time"] = signed_time;
  j["notes"] = notes;
  // Top-level figures are those of the best cage (lowest false-alarm probability).
  const CageVerdict* best = nullptr;
  for (const auto& c : cages)
    if (!best || c.extraction.false_alarm_probability < best->extraction.false_alarm_probability)
      best = &c;
  if (best) {
    nlohmann::json b = best->to_json();
    for (const char* k : {"message", "bits_total", "bits_matched", "bit_error_rate", "correlation",
                          "false_alarm_probability", "correspondence", "mark_strength"})
      j[k] = b[k];
  }
  nlohmann::json cj = nlohmann::json::array();
  for (const auto& c : cages) cj.push_back(c.to_json());
  j["cages"] = cj;
  j["timings_ms"] = timings_ms;
  return j;
}

CageAnalysis checked_analysis(CageRecord& rec, const SpectralOptions& spectral,
                              const BasisSource& basis) {
  CageAnalysis a = analyse_for_plan(rec.original, rec.plan, spectral, basis);
  const BasisDigest d = basis_digest(a.basis, rec.plan.used());
  const std::string diff = compare_digest(rec.basis_digest, d);
  if (!diff.empty())
    throw RecordError(
        "this cagemark computes a different spectral basis for the recorded cage "
        "than the one that embedded the mark (" +
        diff +
        "); verifying would give a wrong verdict — use the cagemark version that "
        "wrote the record (" +
        std::string("see its tool.version") + ")");
  return a;
}

std::vector<Positions> marked_positions(const Record& record, const Bytes& key,
                                        const SpectralOptions& spectral) {
  std::vector<Positions> out;
  for (CageRecord rc : record.cages) {
    Prepared p;
    p.analysis = checked_analysis(rc, spectral);
    p.plan = rc.plan;
    out.push_back(embed_positions(rc.original, p, rc.message, key));
  }
  return out;
}

CageJudge mark_judge(const Plan& plan, const CageAnalysis& analysis, const Bytes& key) {
  return [&plan, &analysis, &key](const Positions& cage) {
    return blind_confidence(plan, analysis, cage, key);
  };
}

CageVerdict verify_cage(const CageRecord& rec, const CageAnalysis& analysis, const Topology& st,
                        const Positions& sp, const Bytes& key, Align align, double threshold,
                        bool allow_synchronisation, bool synchronise_coarse) {
  CageVerdict v;
  v.cage_index = rec.index;
  v.cage_name = rec.label.empty() ? rec.original.name : rec.label;
  v.expected = rec.message;
  v.extraction.bits_total = rec.plan.bits;
  const MarkBand band{&analysis.basis.vectors, static_cast<Eigen::Index>(rec.plan.first_column)};
  // The cage the record's mark gives: a synchronisation rejects unmarked copies early.
  const Positions marked =
      embed_positions(rec.original, Prepared{rec.plan, analysis}, rec.message, key);
  Correspondence c =
      correspond(rec.original, st, sp, align, allow_synchronisation,
                 mark_judge(rec.plan, analysis, key), synchronise_coarse, band, &marked);
  if (!c.found) {
    v.correspondence = "none";
    v.reason = c.reason;
    v.synchronisation = c.details;  // a rejected synchronisation's measures (shape, unmarked)
    v.extraction.false_alarm_probability = 1.0;
    return v;
  }
  v.correspondence = c.method;
  v.fit_rms = c.fit_rms;
  v.synchronisation = c.details;
  v.resampling = c.resampling;
  v.extraction = extract(rec.plan, analysis, c.positions, key, rec.message);
  // Symmetric cages: the other topologically consistent maps, decided by the mark itself; the
  // false-alarm probability is corrected (Bonferroni) for every map tried.
  v.candidates_tried = 1 + c.alternatives.size();
  v.symmetries_judged = c.symmetries_judged;
  for (const Positions& alt : c.alternatives) {
    Extraction e = extract(rec.plan, analysis, alt, key, rec.message);
    if (e.false_alarm_probability < v.extraction.false_alarm_probability) v.extraction = e;
  }
  v.extraction.false_alarm_probability =
      std::min(1.0, v.extraction.false_alarm_probability * static_cast<double>(v.candidates_tried));
  v.detected = v.extraction.false_alarm_probability < threshold;
  return v;
}

CageVerdict verify_cage_among(
    const CageRecord& rec, const CageAnalysis& analysis, const std::vector<const Cage*>& meshes,
    const Bytes& key, Align align, double threshold,
    const std::function<bool(const CageVerdict&, const CageVerdict&)>& better,
    const std::function<bool(const CageVerdict&)>& enough) {
  CageVerdict best;
  bool have = false;
  auto consider = [&](CageVerdict v, std::size_t m) {
    v.suspect_mesh = m;
    // A synchronised verdict replaces the same mesh's "none" of the first pass ("not tried").
    if (!have || better(v, best) || (best.correspondence == "none" && best.suspect_mesh == m)) {
      best = std::move(v);
      have = true;
    }
  };
  std::vector<std::size_t> unmatched;
  for (std::size_t m = 0; m < meshes.size(); ++m) {
    CageVerdict v =
        verify_cage(rec, analysis, meshes[m]->topology, meshes[m]->positions, key, align, threshold,
                    /*allow_synchronisation=*/false);
    if (v.correspondence == "none") unmatched.push_back(m);
    consider(std::move(v), m);
    if (enough(best)) return best;
  }
  for (std::size_t m : unmatched) {
    consider(verify_cage(rec, analysis, meshes[m]->topology, meshes[m]->positions, key, align,
                         threshold),
             m);
    if (enough(best)) break;
  }
  return best;
}

namespace {

/// The record's token time, verified when TSA certificates are given.
nlohmann::json signed_time_of(const Record& rec, const std::vector<std::string>& certs) {
  if (rec.timestamp_token.empty()) return nullptr;
  std::string der;
  try {
    der = base64_decode(rec.timestamp_token);
  } catch (const InputError&) {
    return {{"time", nullptr}, {"verified", false}, {"note", "the token is not base64"}};
  }
  TimestampToken info;
  if (certs.empty()) {
    try {
      info = parse_token(der);
    } catch (const RecordError& e) {
      return {{"time", nullptr}, {"verified", false}, {"note", e.what()}};
    }
    return {{"time", info.time},
            {"verified", false},
            {"note", "not checked against a TSA chain (give --tsa-cert)"}};
  }
  const std::string why = verify_token(der, timestamp_imprint(rec), certs, &info);
  return {{"time", why.empty() ? nlohmann::json(info.time) : nlohmann::json()},
          {"verified", why.empty()},
          {"note", why.empty() ? "verified against the given TSA certificates" : why}};
}

}  // namespace

VerifyReport verify_file(const VerifyOptions& o) {
  const auto t_start = Clock::now();
  if (o.key.empty()) throw UsageError("no key: set CAGEMARK_KEY or pass --key-file");
  if (o.record.empty()) throw UsageError("verify needs --record PATH");
  if (!(o.threshold > 0 && o.threshold < 1)) throw UsageError("--threshold must be in (0, 1)");
  VerifyReport report;
  report.suspect = o.suspect;
  report.record = o.record;
  report.threshold = o.threshold;

  auto t0 = Clock::now();
  // A record of another key is refused like a tampered one (exit 4): a record whose key id was
  // edited and a record made with another key cannot be told apart.
  const std::string record_text = read_record_file(o.record);
  Record rec = parse_record(record_text, o.key, limits().max_json_depth);
  report.timings_ms["record"] = ms_since(t0);
  report.notes = rec.notes;
  if (!o.public_key.empty()) {
    // The owner's identity, when the caller names it: a record signed by anyone else is refused.
    const RecordCheck check = check_record(record_text, IdentityKey::load_public(o.public_key), {});
    if (!check.signature_ok)
      throw RecordError("the record is not signed by the given public key: " + check.signature);
  }
  report.signed_time = signed_time_of(rec, o.tsa_certs);
  t0 = Clock::now();
  std::unique_ptr<Asset> suspect = read_suspect_asset(o.suspect);
  report.timings_ms["read"] = ms_since(t0);

  // Every recorded cage against the suspect scene (pipeline/scene_verify.h), the cages in
  // parallel; the best match counts for each cage.
  t0 = Clock::now();
  std::vector<SuspectScene::Mesh> meshes;
  for (const AssetMesh& m : suspect->meshes) {
    SuspectScene::Mesh sm;
    sm.cage = &m.cage;
    sm.placements = m.placements;
    meshes.push_back(std::move(sm));
  }
  const SuspectScene scene(std::move(meshes));
  report.timings_ms["scene"] = ms_since(t0);
  const Deadline deadline(o.budget.time_limit_s);
  std::vector<CageVerdict> verdicts(rec.cages.size());
  std::vector<double> spectral_ms(rec.cages.size(), 0), extract_ms(rec.cages.size(), 0);
  std::vector<std::exception_ptr> errors(rec.cages.size());
  tbb::task_arena arena(o.jobs > 0 ? o.jobs : tbb::task_arena::automatic);
  arena.execute([&] {
    tbb::parallel_for(std::size_t{0}, rec.cages.size(), std::size_t{1}, [&](std::size_t i) {
      try {
        const auto t1 = Clock::now();
        CageRecord& cr = rec.cages[i];
        std::optional<CageAnalysis> a;
        const AnalysisSource analysis = [&]() -> const CageAnalysis& {
          if (!a) {
            const auto t2 = Clock::now();
            a = checked_analysis(cr, o.spectral);
            spectral_ms[i] = ms_since(t2);
          }
          return *a;
        };
        verdicts[i] =
            verify_in_scene(cr, analysis, scene, o.key, o.align, o.threshold, o.budget, deadline);
        extract_ms[i] = ms_since(t1) - spectral_ms[i];
      } catch (...) {
        errors[i] = std::current_exception();
      }
    });
  });
  for (const std::exception_ptr& e : errors)
    if (e) std::rethrow_exception(e);
  for (std::size_t i = 0; i < verdicts.size(); ++i) {
    // Summed over the cages (CPU time across the workers, not wall time).
    report.timings_ms["spectral"] += spectral_ms[i];
    report.timings_ms["extract"] += extract_ms[i];
    verdicts[i].spectral_ms = spectral_ms[i];
    verdicts[i].search_ms = extract_ms[i];
    report.detected = report.detected || verdicts[i].detected;
    report.cages.push_back(std::move(verdicts[i]));
  }
  report.timings_ms["total"] = ms_since(t_start);
  return report;
}

}  // namespace cagemark
