#pragma once
/// \file verify.h
/// `cagemark verify`: bring a suspect into correspondence with a record's cage and extract.
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/prf.h"
#include "pipeline/suspect.h"
#include "record/record.h"
#include "scene/assemble.h"
#include "watermark/mark.h"

namespace cagemark {

/// Default detection threshold on the false-alarm probability.
constexpr double kDefaultThreshold = 1e-6;

/// Budgets and gates of the scene-level search (pipeline/scene_verify.h).
struct SceneBudget {
  /// Synchronisations (or resamplings) per recorded cage, nearest signature first: a copy that
  /// needs one is nearly always the nearest candidate; each costs up to seconds.
  std::size_t max_synchronisations = 3;
  /// Candidates denser than the cage are synchronised only when their signature lies within
  /// this many half-widths (SignatureTolerance: cage for the cage level, subdivided for its
  /// refinements) of a level of the cage: the registry's gate, which leaves a factor 2 over the
  /// spread measured for tessellations (test_registry). Wider lets unrelated meshes of a
  /// 100-mesh scene through, at seconds each.
  double sync_signature_distance = 1.0;
  /// Candidates coarser than the cage (levels of detail) are resampled (lod/resample.h, tens of
  /// milliseconds) within this many half-widths: simplification to 25 % moves a signature
  /// further than tessellation does.
  double resample_signature_distance = 2.0;
  /// A suspect of one mesh whose signature matches no level is still synchronised (nearest
  /// first, within the budget): one synchronisation is the whole cost there, and a heavily
  /// smoothed or remeshed copy may sit outside the gate. Scenes of several meshes are gated.
  bool synchronise_single_mesh = true;
  /// Assemblies of pieces are synchronised only when they hold at least this share of the
  /// cage's vertices (a merged copy keeps every piece; a partial match is another object).
  double sync_min_coverage = 0.8;
  /// A mesh of another topology but 80–125 % of the cage's vertices (Draco, welded) is tried
  /// without synchronisation only within this many half-widths of the cage's own signature, or
  /// with the cage's affine-invariant vertex moments (a non-uniformly scaled copy).
  double nearest_signature_distance = 3.0;
  /// A vertex correspondence (identity, registration, nearest) fitting the cage within this
  /// share of its bounding-box side is the cage's own copy: the search ends there, marked or
  /// not (a mark moves vertices by ~1 % of the box; another mesh of the same counts fits far
  /// worse).
  double copy_fit = 0.02;
  /// Wall-clock limit of the whole verify in seconds (0: none): once passed, no further
  /// candidate (whole mesh, assembly, synchronisation) is tried and the verdicts say so. The work
  /// budget above is deterministic; this is the safety net of a CI stage.
  double time_limit_s = 0;
  AssembleOptions assemble;
};
/// What every reported false-alarm probability assumes (printed by verify and dispute).
constexpr const char* kFalseAlarmAssumption =
    "the probability assumes the record (its original, message and key) was fixed before the "
    "suspect "
    "existed; a record made after the suspect can be tuned to it, so check the record's signed "
    "time "
    "(`cagemark record check`) and, between claimants, use `cagemark dispute`";

struct VerifyOptions {
  std::string suspect;
  std::string record;
  Bytes key;
  double threshold = kDefaultThreshold;
  Align align = Align::Affine;
  SpectralOptions spectral;
  /// Worker threads over the recorded cages (0 = all cores).
  int jobs = 0;
  SceneBudget budget;
  std::string public_key;  ///< owner's public key (PEM): the record (or a registry's rows) must be
                           ///< signed by it
  std::vector<std::string> tsa_certs;  ///< TSA certificates: the record's token is verified
};

/// Verdict for one recorded cage.
struct CageVerdict {
  std::size_t cage_index = 0;
  std::string cage_name;
  std::size_t suspect_mesh = 0;  ///< which mesh of the suspect asset matched
  bool detected = false;
  std::string
      correspondence;  ///< "identity", "registration", "nearest", "synchronisation" or "none"
  std::string reason;  ///< when no extraction was possible
  double fit_rms = 0;
  /// Correspondence "synchronisation": detected level, mode, iterations, every iteration's
  /// residual, level scores, registration and timings (SyncResult::to_json). Null otherwise.
  nlohmann::json synchronisation;
  std::size_t candidates_tried = 0;  ///< vertex maps tried (FAP is multiplied by this)
  /// Whole-cage symmetries of a several-component cage chosen among by the mark's own decoding
  /// confidence, blind to the expected message (no FAP factor; 0 = none).
  /// Correspondence::symmetries_judged.
  std::size_t symmetries_judged = 0;
  Extraction extraction;
  Bits expected;
  /// Suspect candidates (whole meshes, assemblies of pieces) extracted for this cage: the
  /// false-alarm probability is multiplied by it (a union bound). 0 when none was extracted.
  std::size_t suspect_candidates = 0;
  /// The match was put together from the scene's pieces (scene/assemble.h): pieces found and
  /// their meshes, coverage, anchor level. Null for a whole-mesh match.
  nlohmann::json scene;
  /// Method "resampled": Correspondence::resampling. Null otherwise.
  nlohmann::json resampling;
  /// Set when a budget ended the search before every candidate was tried (what and why).
  std::string budget;
  /// This cage's share of the run, milliseconds: the record's spectral analysis and the search
  /// over the suspect's meshes (both 0 when not measured).
  double spectral_ms = 0, search_ms = 0;
  nlohmann::json to_json() const;
};

struct VerifyReport {
  std::string suspect, record;
  bool detected = false;  ///< any recorded cage detected
  std::vector<CageVerdict> cages;
  double threshold = kDefaultThreshold;
  std::string reason;  ///< why nothing could be extracted (e.g. the record's key differs)
  std::vector<std::string> notes;  ///< about the record (e.g. an older format)
  /// The record's RFC 3161 time: {time, verified, note}; null when it carries no token.
  nlohmann::json signed_time;
  std::map<std::string, double> timings_ms;
  /// Stable schema: detected, message (hex), bits_total, bits_matched, correlation,
  /// false_alarm_probability, bit_error_rate (best cage), cages[], threshold, timings_ms;
  /// false_alarm_assumption (what the probability assumes), signed_time, notes.
  nlohmann::json to_json() const;
};

/// The judge verify hands to correspond (CageJudge): the blind decoding confidence
/// (decoding_confidence) of the mark extracted from a candidate cage. Blind, so the choice it
/// makes needs no false-alarm correction; the plan, analysis and key must outlive it.
CageJudge mark_judge(const Plan& plan, const CageAnalysis& analysis, const Bytes& key);

/// Verifies one suspect mesh (already read) against one recorded cage. The analysis may be
/// precomputed with analyse_for_plan (benches reuse it); it is checked against the digest.
/// allow_synchronisation false: a mesh with no vertex correspondence (neither the cage, nor
/// relabelled, nor a Draco/welded copy) gives correspondence "none" at once.
CageVerdict verify_cage(const CageRecord& rec, const CageAnalysis& analysis,
                        const Topology& suspect_topology, const Positions& suspect_positions,
                        const Bytes& key, Align align, double threshold,
                        bool allow_synchronisation = true, bool synchronise_coarse = true);

/// Verifies one recorded cage against the meshes of a suspect asset and returns the best
/// verdict by `better` (CageVerdict::suspect_mesh says which mesh), stopping as soon as `enough`
/// holds for it. Every mesh is first tried without synchronisation (milliseconds each); only
/// when none of them is enough are the meshes without a vertex correspondence synchronised
/// (seconds each). Otherwise each cage of a multi-mesh asset would first be fitted to the
/// meshes before its own: the Cesium Milk Truck's wheels onto its body took 13 of a 14 s verify.
CageVerdict verify_cage_among(
    const CageRecord& rec, const CageAnalysis& analysis, const std::vector<const Cage*>& meshes,
    const Bytes& key, Align align, double threshold,
    const std::function<bool(const CageVerdict&, const CageVerdict&)>& better,
    const std::function<bool(const CageVerdict&)>& enough);

/// Recomputes the reference analysis (and the plan's β in rec.plan) and checks it against the
/// record's basis digest (RecordError naming the first differing column if this build computes
/// another basis).
CageAnalysis checked_analysis(CageRecord& rec, const SpectralOptions& spectral,
                              const BasisSource& basis = {});

/// The marked positions of every cage of an authenticated record (record order), recomputed from
/// its original, plan, message and the key — what the embed wrote. One spectral analysis per
/// cage (RecordError as checked_analysis).
std::vector<Positions> marked_positions(const Record& record, const Bytes& key,
                                        const SpectralOptions& spectral = {});

VerifyReport verify_file(const VerifyOptions& options);

}  // namespace cagemark
