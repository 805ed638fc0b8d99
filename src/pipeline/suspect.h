#pragma once
/// \file suspect.h
/// Bringing a suspect into correspondence with a reference cage: same vertex order (identity),
/// or recovered after a relabelling and a change of pose (moment-based start + ICP with scale,
/// then topology-guided matching); then the global fit that removes the pose (similarity) or any
/// global linear deformation (affine — our extension; the paper registers rigidly).
#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "lod/band_fill.h"
#include "mesh/mesh.h"

namespace cagemark {

enum class Align {
  None,        ///< use the suspect's coordinates as they are (the paper's Sec. 4.3 experiments)
  Similarity,  ///< least-squares rotation + uniform scale + translation onto the reference
  Affine,      ///< least-squares affine map onto the reference (removes non-uniform scaling)
};
const char* align_name(Align a);
Align parse_align(const std::string& s);

struct Correspondence {
  bool found = false;
  std::string method;   ///< "identity", "registration" (relabelled/moved), "nearest" (Draco,
                        ///< welded), "resampled" (coarser, lod/resample.h), "synchronisation"
                        ///< (a subdivided/tessellated suspect, sync/synchronise.h), "" if none
  std::string reason;   ///< why not found
  Positions positions;  ///< #V(reference) × 3: suspect vertex matched to each reference vertex,
                        ///< after the global fit (in the reference's units)
  double fit_rms = 0;   ///< RMS distance to the reference after the fit, relative to its bbox side
  /// Other vertex maps consistent with topology and geometry (symmetric cages), fitted the same
  /// way; extraction tries each and corrects the false-alarm probability for the number tried.
  std::vector<Positions> alternatives;
  /// A cage of several equal components: the whole-cage symmetries (component_symmetries) that
  /// the judge chose among, the identity included (0 = none listed). The choice is blind to the
  /// expected message, so it needs no false-alarm correction (see correspond()).
  std::size_t symmetries_judged = 0;
  /// Synchronisation only: SyncResult::to_json() (detected level, mode, iterations, every
  /// iteration's residual, level scores, registration, timings). Empty otherwise.
  nlohmann::json details;
  /// Method "resampled" (a suspect coarser than the cage, lod/resample.h): survivors, projected,
  /// rms, registration {scale, rotation_deg}. Empty otherwise.
  nlohmann::json resampling;
  /// Only with allow_synchronisation off: no vertex map exists, synchronisation was skipped.
  bool needs_synchronisation = false;
};

/// Scores a candidate cage (reference vertex order, after the global fit): higher = a clearer
/// mark. verify passes mark_judge (pipeline/verify.h).
using CageJudge = std::function<double(const Positions&)>;

/// `align` chooses the global fit once correspondence is known. A suspect that is neither the
/// cage, a relabelled copy nor a welded copy of it (another vertex or face count, no consistent
/// vertex map) is synchronised: the reference cage is fitted to it (paper Sec. 3.4) and the fitted
/// cage is the correspondence. Align::None is then raised to Similarity, as for relabelled
/// suspects. With `allow_synchronisation` off that costly last step is skipped (found = false,
/// needs_synchronisation = true): 1:N identification tries the cheap candidates first.
/// `judge` (optional) decides, in a synchronisation, between registration poses that fit the
/// suspect equally well (SyncOptions::judge), and, for a cage of several equal components,
/// between its whole-cage symmetries (a registration cannot tell them apart); without a judge
/// those become alternatives.
/// `synchronise_coarse` false: a suspect coarser than the cage that resampling refused is not
/// synchronised either (a scene's many meshes: synchronising a coarse mesh that is not the
/// cage's level of detail costs seconds and finds nothing).
/// `band` (optional): the basis columns the mark can occupy, for the reference's marking cage
/// (its manifold split when it has one); a coarser suspect's resampled cage is then band-filled
/// from its surviving vertices (lod/band_fill.h) instead of taken with its projected ones.
/// `marked` (optional): the cage the record's mark gives (SyncOptions::marked) — a
/// synchronisation then rejects an unmarked copy of the reference early, and a suspect far from
/// its surface (SyncTuning::far_gate) unless `far_gate` is false (a synchronisation run for its
/// fitted cage, whichever record it leads to).
Correspondence correspond(const Cage& reference, const Topology& suspect_topology,
                          const Positions& suspect_positions, Align align,
                          bool allow_synchronisation = true, const CageJudge& judge = {},
                          bool synchronise_coarse = true, const MarkBand& band = {},
                          const Positions* marked = nullptr, bool far_gate = true);

/// A correspondence found against one reference, moved onto another reference cage of the same
/// topology (variants of one base mesh): the suspect's cage in vertex order is the same, only
/// the global fit changes. A synchronisation's fitted cage is the suspect's cage whichever
/// variant it started from (the vertex-order fit solves for the cage; the surface fit converges
/// onto the suspect), so 1:N identification synchronises once and ranks the variants by fit_rms.
/// InputError when the topologies differ.
Correspondence transfer_correspondence(const Correspondence& c, const Cage& from, const Cage& to,
                                       Align align);

}  // namespace cagemark
