#pragma once
/// \file vertex_subset.h
/// Step 5b of synchronise(): a coarse suspect simplified by a tool that kept its vertices where
/// they were holds a subset of a refinement's vertices; fit the cage point to point on them.
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "mesh/cage.h"
#include "subdiv/subdivide.h"

namespace cagemark {

/// A simplified suspect whose simplifier moved no vertex — edge collapses onto one end
/// (OpenMesh's decimater, meshoptimizer's simplify as gltfpack runs it) keep each survivor where
/// it was — has a SUBSET of a refinement's vertices as its own: each is one row of `rows`·P.
/// Non-rigid ICP from `start` (a surface fit: its refined vertices slide along the suspect's
/// few large facets, by up to 0.75 of their spacing): every suspect vertex is paired with its
/// nearest refined vertex within a radius that shrinks from 0.6 to 0.1 of the refined vertices'
/// median spacing (and nearer than 0.8 × the second nearest; one suspect vertex per row), rows·P
/// is solved point to point onto the pairs — held towards `start` while the radius shrinks
/// (λ = 1e-2 of the normal matrix's mean diagonal), then exactly (1e-9) with six Cauchy
/// reweightings (scale 2e-3 of the spacing: a few wrong pairs must not bend the cage) — and the
/// pairing is redone from the new cage until it settles. Given up early when too few pair (below
/// 0.6 of the suspect's vertices after one solve, 0.85 after two and later). Accepted when the
/// pairs are more than `min_redundancy` × the control points and either at least `min_fraction`
/// of the suspect's vertices are paired with a median residual below `max_rms_ratio` × the
/// spacing (the vertex matches' bound, SyncTuning::vertex_rms), or more than 1.5 × the control
/// points are fitted exactly (`exact_evidence`). Pairs from another implementation's boundary rules
/// (OpenMesh: (4v + a + b) / 6) are off by a few hundredths of the spacing and stay in, weighted
/// down.
struct SubsetFit {
  bool accepted = false;
  Positions cage;         ///< #n by 3, units of the inputs (the start if nothing was solved)
  std::size_t pairs = 0;  ///< suspect vertices paired at the end
  double fraction = 0;    ///< pairs / suspect vertices
  double rms = 0;         ///< RMS residual of the pairs after the last solve (units of the inputs)
  double median = 0;  ///< their median residual (the acceptance and the choice between candidates)
  /// Pairs the last solve fits exactly (residual below 1e-4 of the spacing: the rows the suspect
  /// holds as they are; another implementation's boundary rules, a wrong pair or a wrong level
  /// are off), and whether they are more than 1.5 x the control points: with 3n unknowns a
  /// solve can fit up to n pairs of any vertex set exactly, so only more are evidence.
  std::size_t exact = 0;
  bool exact_evidence = false;
  double spacing = 0;  ///< median spacing of the refined vertices at the start
  int rounds = 0;      ///< pairings solved
};
SubsetFit fit_vertex_subset(const SparseRows& rows, const Positions& start,
                            const Positions& suspect, double min_fraction = 0.9,
                            double min_redundancy = 1.1, double max_rms_ratio = 0.02);

/// What step 5b keeps: the accepted subset fit (fit.accepted false: none), its candidate's
/// name, and when it came from another pose's trial fit, that pose and the judge's values of the
/// surface fit and of the subset fit.
struct SubsetChoice {
  SubsetFit fit;
  std::string name;
  int pose = -1;
  double surface_judgement = 0, subset_judgement = 0;
};

/// The subset fit of `suspect` (its vertices) over every candidate (name, refined rows) from
/// `fitted`, the chosen pose's surface fit: the best accepted one — exact pairs beyond what the
/// unknowns could fit of any vertex set first (most wins), then the lowest median residual
/// relative to the spacing. Each candidate's share paired goes to `attempts` as
/// "<name> (subset)". None accepted, though one candidate paired at least `close` of the
/// vertices, and `judge` (may be empty) values `fitted` below `judge_floor`: the other poses'
/// trial fits (`other_trials`: pose index, cage) are tried as well, and the best of each judged;
/// the highest is kept if it beats `fitted` by `judge_margin`.
SubsetChoice choose_vertex_subset(
    const std::vector<std::pair<std::string, const SparseRows*>>& candidates,
    const Positions& fitted, const std::vector<std::pair<std::size_t, Positions>>& other_trials,
    const Positions& suspect, const std::function<double(const Positions&)>& judge, double close,
    double judge_floor, double judge_margin, std::map<std::string, double>& attempts);

}  // namespace cagemark
