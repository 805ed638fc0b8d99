#pragma once
/// \file identify.h
/// 1:N identification: which recorded asset, and which message (recipient), a suspect carries.
///
/// For each mesh of the suspect: candidate groups come from the registry's indexes (the file's
/// SHA-256 among recorded outputs, the surface signature's range query, the counts + affine
/// vertex signature), never from a scan unless `exhaustive`. A group is every record sharing one
/// original cage and plan — all recipients of one asset — so the suspect is brought into
/// correspondence and decoded once per group, and the decoded bits are compared with each
/// member's message. The best member's false-alarm probability (already corrected for the
/// vertex maps tried) is then corrected for the N records of the search list:
/// 1 − (1 − p)^N (watermark/detection.h).
#include <cstdint>
#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "bulk/basis_cache.h"
#include "bulk/collusion.h"
#include "formats/asset.h"
#include "pipeline/suspect.h"
#include "pipeline/verify.h"
#include "registry/registry.h"

namespace cagemark {

struct IdentifyOptions {
  Bytes key;
  double threshold = kDefaultThreshold;
  Align align = Align::Affine;
  SpectralOptions spectral;
  SignatureTolerance tolerance;
  /// Candidate groups tried per suspect mesh that need a registration (relabelled, moved, Draco
  /// copies), nearest radial profile first; also the cap on the cages of the suspect's very
  /// topology (copies in the original vertex order: only an affine fit, so every one the index
  /// finds, up to `fetch_factor` times the budgets, is fitted and the best by residual are kept)
  /// and on the cages of another density (tessellated suspects).
  std::size_t max_groups = 8;
  /// At most this many synchronisations (a tessellated suspect: by far the costliest step) per
  /// suspect mesh, tried after every cheaper candidate, and only for cages of which the suspect
  /// has over 1.25x the vertices (a remesh at the cage's own density, or a suspect coarser than
  /// the cage: `exhaustive`).
  std::size_t max_sync = 2;
  /// Cages of the suspect's very topology (copies in the original vertex order) decoded at
  /// most, best affine-fit residual first. Each costs an affine fit and a decode on the shared
  /// basis of that topology (milliseconds), so every one the index lists is kept: a flood of
  /// unmarked look-alikes closer to the original than the mark itself ties the true record on
  /// residual, and a cut at a few would let it hide the true record.
  std::size_t max_same_topology = 64;
  std::size_t max_affine = 4;    ///< second-tier candidates from counts + affine moments
  std::size_t fetch_factor = 4;  ///< index rows fetched per budgeted candidate
  /// Stop trying candidates once the best record's false-alarm probability, multiplied by the
  /// number of records on the suspect's search list, is below the threshold: the verdict would
  /// then be the same had every record of the list been tried (the reported probability is
  /// corrected for the whole list). Off: every candidate of the list is tried.
  bool early_stop = true;
  bool exhaustive = false;  ///< try every group of the key (a scan; for small registries)
  std::size_t cache_bytes = std::size_t(1) << 30;  ///< bound on cached spectral analyses
  /// Bound on the cached Laplacian bases, one per topology: a flood of look-alike records of one
  /// mesh shares one eigen-decomposition, which is most of a never-seen reference's cost.
  std::size_t basis_cache_bytes = std::size_t(256) << 20;
};

/// A reference cage ready for extraction: the authenticated record's cage and, computed on
/// first use (most candidates are rejected before extraction), its spectral analysis with the
/// plan's β recomputed — shared by every suspect tried against it.
struct ReferenceCage {
  std::int64_t record_id = 0;  ///< 0 for a record given by path
  std::string asset;           ///< registry asset column, or the record's output path
  CageRecord cage;             ///< plan.beta is valid once analysis() has returned
  /// Thread-safe; RecordError when the basis differs from the recorded digest. `basis`: where
  /// the Laplacian's eigenvectors come from (a cache shared by the cages of one topology).
  const CageAnalysis& analysis(const SpectralOptions& spectral,
                               const BasisSource& basis = {}) const;
  /// The cage this record's mark gives (its original, plan, message and the key: what the embed
  /// wrote), computed once; a synchronisation uses it to reject unmarked copies early
  /// (SyncOptions::marked). Every recipient of a group shares the original and plan, so their
  /// marks move the cage by the same amount: one marked cage serves the whole group. Thread-safe;
  /// RecordError as analysis().
  const Positions& marked(const SpectralOptions& spectral, const BasisSource& basis,
                          const Bytes& key) const;

 private:
  mutable std::once_flag once_, marked_once_;
  mutable CageAnalysis analysis_;
  mutable Positions marked_;
};

/// The answer for one suspect.
struct Identification {
  bool detected = false;
  std::string reason;            ///< why nothing was detected, when there is one reason
  std::int64_t record_id = 0;    ///< best record (0: none tried, or a record file)
  std::string asset, recipient;  ///< of the best record
  std::size_t suspect_mesh = 0;
  CageVerdict verdict;                 ///< best record: bits, correlation, correspondence, fit
  double false_alarm_probability = 1;  ///< corrected for records_searched
  double single_false_alarm_probability = 1;  ///< the best record alone
  /// Records decoded, and records on the search list (fixed from the suspect's geometry before
  /// any decoding; >= records_tried, which stops at the first decisive record). The correction
  /// uses records_searched, which keeps it valid despite the early stop.
  std::size_t records_tried = 0, groups_tried = 0, records_searched = 0;
  std::size_t synchronisations = 0;  ///< surface fits run (the costly step; <= max_sync a mesh)
  std::string via;                   ///< how the best group was found ("sha256", "surface:2", ...)
  double index_ms = 0;               ///< spent finding candidates (signatures + registry queries)
  /// Wall time by stage (ms): "load" (reading and authenticating the listed references), "fit"
  /// (the same-topology tier's affine fits), "register" (vertex maps of relabelled or Draco
  /// copies), "sync" (synchronisations), "decode" (analyses, extractions, collusion tests).
  std::map<std::string, double> stage_ms;
  /// Synchronisation of a tessellated suspect (Correspondence::details: detected level, mode,
  /// residuals, ...); null for suspects matched vertex to vertex.
  nlohmann::json sync;
  /// For the report: the reference and the suspect's cage fitted onto it (#V by 3, reference
  /// order and frame; empty when no correspondence was found).
  std::shared_ptr<const ReferenceCage> reference;
  Positions fitted;
  /// Whether the suspect is an average of several recipients' copies (bulk/collusion.h): the
  /// most significant group's test; named colluders make the suspect detected.
  CollusionReport collusion;
};

/// Where references come from: a registry (with its indexes) or a fixed list of records given by
/// path (`verify --record`: every cage of every record is tried, and N counts those records).
class Identifier {
 public:
  Identifier(Registry& registry, IdentifyOptions options);
  /// `records`: (display name, record text) pairs, authenticated here. RecordError when one is
  /// tampered or made with another key ("not made with this key, or tampered").
  Identifier(const std::vector<std::pair<std::string, std::string>>& records,
             IdentifyOptions options);

  /// Identifies a suspect asset; `sha256` is the hex SHA-256 of its file (for the byte-copy
  /// index; may be empty). Thread-safe.
  Identification identify(const Asset& suspect, const std::string& sha256);

  std::size_t reference_count() const;  ///< records in the registry / records given
  const IdentifyOptions& options() const { return options_; }
  const BasisCache& bases() const { return *bases_; }  ///< the shared Laplacian bases

 private:
  struct Group {
    CageCandidate representative;
    std::vector<CageCandidate> members;
  };
  /// `copies_only`: only the records whose output has this SHA-256 (the byte-copy stage).
  std::vector<Group> groups_for(const AssetMesh& mesh, const std::string& sha256, bool copies_only);
  std::shared_ptr<const ReferenceCage> reference(const CageCandidate& c);
  /// Decodes the suspect against one group once its correspondence is known.
  /// mark_judge for a reference (the synchronisation's choice between equally fitting poses),
  /// computing its analysis on first use; 0 for every pose when that fails (the decode reports
  /// it). `ref` must outlive the judge.
  CageJudge judge_for(const ReferenceCage& ref) const;
  /// correspond() as verify calls it: with the reference's mark band for a suspect coarser than
  /// the cage (the resampled cage band-filled from its surviving vertices) and, when a
  /// synchronisation is allowed, the group's marked cage (early rejection of unmarked copies and
  /// of far suspects: sync/synchronise.h). `align`: the global fit, options.align unless given.
  /// `far_gate` false: no far-surface gate (a synchronisation run for its fitted cage, whoever's
  /// record it leads to: presynchronise).
  Correspondence correspond_to(const ReferenceCage& ref, const AssetMesh& mesh, bool allow_sync,
                               std::optional<Align> align = std::nullopt,
                               bool far_gate = true) const;
  void try_group(const Group& g, const ReferenceCage& ref,
                 std::shared_ptr<const ReferenceCage> keep, const Correspondence& c,
                 std::size_t mesh_index, Identification& best);

  // The steps of identify(), in the order it runs them (identify.cpp).
  struct Try;
  struct MeshPlan;
  struct SyncQueue;
  /// Step 1 for one suspect mesh: its search list by cost tier; returns the records listed.
  std::size_t plan_mesh(const AssetMesh& mesh, const std::string& sha256, bool copies_only,
                        MeshPlan& plan, Identification& best, std::size_t& groups_found);
  /// Sorts plan.groups into the exact / same-topology / other tiers (fetching each reference).
  void split_tiers(const AssetMesh& mesh, MeshPlan& plan, Identification& best);
  /// Keeps the budgeted candidates of the other tier: near density by rank, counts, denser.
  void shortlist_others(const AssetMesh& mesh, std::vector<Try>& others) const;
  /// A suspect denser than every candidate: synchronised onto the first now, and the records
  /// the fitted cage's signature finds join the other tier.
  void presynchronise(const AssetMesh& mesh, MeshPlan& plan, Identification& best);
  /// Affine fit of every same-topology candidate, ranked by residual, max_groups kept.
  void rank_same_topology(const AssetMesh& mesh, MeshPlan& plan) const;
  /// True once no other record of the search list could change the verdict.
  bool decisive(const Identification& best, double hypotheses) const;
  /// Step 2 for one suspect mesh: decodes its tiers in order until decisive.
  void decode_mesh(const AssetMesh& mesh, std::size_t m, MeshPlan& plan, double hypotheses,
                   Identification& best, std::size_t& sync_skipped);
  /// Brings the suspect into correspondence with one candidate (if not yet) and decodes it.
  void attempt(Try& t, bool allow_sync, const AssetMesh& mesh, std::size_t m, Identification& best);
  /// Decodes the waiting candidates that share a synchronised candidate's topology.
  void decode_siblings(SyncQueue& q, std::size_t m, double hypotheses, Identification& best);
  /// Synchronises the waiting candidates within the max_sync budget (`syncs` already run).
  void synchronise_queue(SyncQueue& q, const AssetMesh& mesh, std::size_t m, std::size_t syncs,
                         double hypotheses, Identification& best, std::size_t& sync_skipped);
  /// Step 3: the reason, the corrected probability, the verdict, the best record's names.
  void conclude(Identification& best, std::size_t groups_found, std::size_t sync_skipped) const;

  Registry* registry_ = nullptr;
  IdentifyOptions options_;
  std::unique_ptr<BasisCache> bases_;
  std::string key_id_;
  std::vector<std::shared_ptr<const ReferenceCage>> fixed_;  ///< record-file mode
  std::size_t fixed_records_ = 0;

  // LRU cache of references by group key, bounded by the bytes of their bases.
  std::mutex cache_mutex_;
  std::list<std::string> lru_;
  struct Cached {
    std::shared_ptr<const ReferenceCage> ref;
    std::list<std::string>::iterator pos;
    std::size_t bytes = 0;
  };
  std::map<std::string, Cached> cache_;
  std::size_t cache_used_ = 0;
};

}  // namespace cagemark
