#pragma once
/// \file invariant_layout.h
/// The symmetry-aware layout (Layout::Invariant): the code word on the cage's group-invariant
/// carriers (symmetry/invariant.h) instead of coefficients 1..m of P, Q, R.
///
/// Averaging a cage over its symmetry group projects a mark onto the invariant subspace; a
/// spectral mark keeps only ~1/|G| of its energy there (the pawn's 24-fold group kept 17-23 of
/// 32 bits). Carriers lie in that subspace, so symmetrisation changes them by the original's
/// own asymmetry only. The capacity is what the group leaves: the invariant fields are about
/// 3·#V/|G| dimensions, of which the lowest-frequency two rate-1/3 code words' worth are
/// carriers. The code is the strongest that fits (rate 1/3, then 1/2, then the message bits
/// themselves, repeated), copies of the interleaved code word fill the carriers, and the
/// spectral plan's energy (3·Σ(αβ)²) is shared equally among them, so the two layouts cost
/// about the same vertex displacement.
#include <Eigen/Core>

#include "watermark/codec.h"
#include "watermark/mark.h"

namespace cagemark {

/// Turns a prepared spectral plan into the invariant one when the options ask for it (Auto or
/// Invariant) and the cage's group allows: finds the group and its carriers, chooses the code, and
/// fills the plan's symmetry fields. Leaves the spectral plan (with Plan::layout_note saying why)
/// when the group is trivial, or under Auto when the carriers cannot hold the payload;
/// CapacityError for the latter under Invariant.
void plan_invariant(const Cage& cage, const WatermarkOptions& options,
                    const SpectralOptions& spectral, Prepared& prepared);

/// Verify side: the group and carriers for a recorded invariant plan, found on the record's
/// original with the recorded tolerance. RecordError when the group's digest or the carrier
/// count differ from the record's (another build finds another group).
void analyse_invariant(const Cage& original, const Plan& plan, CageAnalysis& analysis,
                       const SpectralOptions& spectral);

/// Displacement (#V × 3, normalised units) carrying `codeword`: carrier j holds code bit
/// perm_c[j mod m] of copy c = j / m (the axis-0 interleavers of keyed_tables).
Positions invariant_delta(const Plan& plan, const InvariantCarriers& carriers, const Bits& codeword,
                          const KeyedTables& tables);

/// Soft code word (±1 scale) from the suspect's displacement from the original (#V × 3,
/// normalised): each carrier's projection over the amplitude, averaged over its code bit's copies.
std::vector<double> invariant_soft(const Plan& plan, const InvariantCarriers& carriers,
                                   const Positions& diff, const KeyedTables& tables);

}  // namespace cagemark
