#pragma once
/// \file resample.h
/// A suspect coarser than the cage itself — a level of detail made by a simplifier (edge
/// collapses by meshoptimizer, quadric decimation, Blender's decimate), with fewer vertices
/// than the marked cage — resampled onto the reference cage's vertices so that the mark can be
/// read in the cage's own vertex order:
/// 1. poses: the suspect's vertices registered onto the reference's from several starts (ICP
///    with scale and its runner-ups, no move, the bounding boxes), each refitted on the pairs
///    found (Procrustes); the distinct poses that pair about as many vertices as the best are
///    all resampled (alternatives), the caller chooses;
/// 2. survivors: a suspect vertex that is the mutual nearest of a reference vertex, within
///    `pair_fraction` of that vertex's shortest edge, is taken as that vertex, where it is (a
///    collapse that keeps one endpoint keeps that vertex's mark);
/// 3. the rest: every other reference vertex is projected onto the suspect's surface (closest
///    point), in the fitted pose;
/// 4. with the band the mark can occupy (lod/band_fill.h): the cage rebuilt from the band's
///    coefficients fitted to the survivors, the projected vertices down-weighted — they carry the
///    simplifier's chordal error, much larger than the mark, in their normal direction, and
///    taken as they are would drown the low frequencies the mark lives in — then the survivors
///    paired again against the fitted cage and the fit repeated; the best pose's unfilled cage
///    is one more alternative.
/// The result is in the reference's frame and vertex order; extraction then proceeds as for
/// any other correspondence.
#include <cstddef>
#include <string>
#include <vector>

#include "lod/band_fill.h"
#include "mesh/cage.h"
#include "registration/transform.h"

namespace cagemark {

struct ResampleOptions {
  /// A survivor lies within this share of its reference vertex's shortest edge: the mark moves a
  /// vertex by a fraction of an edge, a collapsed-away vertex's nearest survivor is at least an
  /// edge away (half of it would still be unambiguous; less keeps neighbours out).
  double pair_fraction = 0.4;
  /// Pose refits on the pairs (each followed by re-pairing): the ICP pose is biased by the
  /// vertices that have no partner, the pairs' Procrustes fit is not.
  int pose_refits = 2;
  /// ICP's runner-up poses within this factor of the winner's score, at most icp_alternatives,
  /// are tried too: a shape with near-symmetries fits turned poses about as well (the Milk
  /// Truck's wheels requantised by gltfpack, in a frame turned by their node's 10°: the right
  /// pose was ICP's fourth at a factor of 3).
  double icp_alternative_ratio = 3;
  int icp_alternatives = 6;
  /// Accepted only when the suspect lies on the reference: the RMS distance of its vertices to
  /// their nearest reference vertex, after the pose, below this share of the bounding-box side
  /// (a simplified copy's moved vertices sit within an edge of the cage's; another shape does not).
  double max_rms = 0.03;
  /// ... and the RMS distance of its vertices to the reference's surface stays below this share
  /// of the side: a simplifier's vertices (kept or placed at a quadric optimum) sit on the
  /// marked surface, within the mark's ~1 % of the original; another shape of a similar outline
  /// does not.
  double max_surface_rms = 0.015;
  /// ... and the suspect has at most this share of the reference's vertices (a denser suspect is
  /// a refinement: synchronisation's case).
  double max_vertex_ratio = 1.0;
  /// Band fill: a projected vertex's weight against a survivor's 1 in the first fit, and its
  /// floor in the re-fits (which weigh each kind by the inverse of its mean squared distance to
  /// the previous fit: survivors a simplifier moved — quadric placement — are no better than
  /// projections). A projection is off the marked surface by the simplifier's chordal error
  /// (several times the mark), yet still holds the band where survivors are sparse: 0.01 read
  /// the Duck, knight and Milk Truck at 75 % better than both 0 and 0.1.
  double projected_weight = 0.01;
  /// Band fill: ridge λ as a share of the mean diagonal of the normal matrix; keeps coefficients
  /// that the survivors do not determine (fewer survivors than band columns) near zero.
  double ridge = 0.01;
  /// Band fill: re-pairings against the fitted cage (each followed by a refit).
  int fill_rounds = 2;
  /// Other poses are resampled too when they pair at least this share of the best pose's pairs
  /// (a near-symmetric shape pairs as many vertices turned as in place), at most max_poses in
  /// all; the caller chooses among them (verify: by the blind decoding confidence).
  double alternative_pairs = 0.8;
  int max_poses = 8;
};

/// The cage resampled at one pose.
struct ResampledCandidate {
  Positions cage;  ///< #V(reference) by 3, reference order, in the reference's frame
  Similarity pose;
  std::size_t survivors = 0, projected = 0;
  bool filled = false;  ///< band-filled (step 4), else survivors and projections as measured
};

struct ResampleResult {
  bool ok = false;
  std::string reason;         ///< why not, when !ok
  Positions cage;             ///< #V(reference) by 3, reference order, in the reference's frame
  Similarity pose;            ///< suspect → reference
  std::size_t survivors = 0;  ///< reference vertices taken from a suspect vertex
  std::size_t projected = 0;  ///< reference vertices projected onto the suspect's surface
  bool filled = false;        ///< cage rebuilt from the band's fitted coefficients (step 4)
  double rms = 0;             ///< suspect vertices to nearest reference vertex, / bbox side
  double surface_rms = 0;     ///< suspect vertices to the reference's surface, / bbox side
  /// The same at other poses that pair about as many vertices (near-symmetries), best first.
  std::vector<ResampledCandidate> alternatives;
};

/// Resamples a coarse suspect (polygons, #S by 3, any pose) onto `reference`. Deterministic.
/// Never throws for a suspect that is not the reference's or not a clean mesh (a copy quantised
/// until faces fold: ok = false, reason); only the surface is used, not its manifoldness.
/// With a non-empty `band` (#V(reference) rows) the cage is band-filled (step 4).
ResampleResult resample_coarse(const Cage& reference, const Topology& suspect_topology,
                               const Positions& suspect_positions,
                               const ResampleOptions& options = {}, const MarkBand& band = {});

}  // namespace cagemark
