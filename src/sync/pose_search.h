#pragma once
// Step 2 of synchronisation: the suspect's pose against the reference's level-2 surface.
#include <vector>

#include "mesh/mesh.h"
#include "metrics/closest_point.h"
#include "registration/icp.h"
#include "registration/transform.h"

namespace cagemark {

/// Poses (suspect -> reference) of the area samples `moving` against `fixed`: the first is the
/// best; the others fit nearly as well (near-symmetric poses the surface fit decides between).
/// `accept` is the RMS (reference units) under which a pose near the identity is taken at once.
/// `settled` (optional) is set when the identity start was accepted at once (an unmoved or
/// merely shifted and scaled suspect: no moment search ran). `full_search` false: the identity
/// and principal-axes starts' pose only, never the moment search (a quick first pose).
/// `quick` (optional): the ICP of those two starts, computed into it when its starts_tried is 0
/// and reused when not (a second call on the same `moving` and `fixed`: the same result).
std::vector<Similarity> initial_registration(const Positions& moving, const Positions& fixed,
                                             double accept, bool* settled = nullptr,
                                             bool full_search = true, IcpResult* quick = nullptr);

/// Mean distance of `points` (suspect units) mapped by `pose` to `surface` (reference units), each
/// capped at `cap`. Deterministic (serial sum). With `hint` (one triangle per point, or empty:
/// then filled), each point's search starts from its triangle there and leaves its new one:
/// the same score, found faster when the pose moved little since the hints were left.
double surface_score(const Positions& points, const Similarity& pose, const TriangleIndex& surface,
                     double cap, std::vector<std::uint32_t>* hint = nullptr);

/// A pose turned about an axis of revolution to a local minimum of the surface distance.
struct TurnedPose {
  Similarity pose;   ///< suspect -> reference
  double score = 0;  ///< mean distance of the swept points to the surface, capped (reference units)
  double turn = 0;   ///< radians about the axis, relative to the pose swept from
  double prominence = 0;  ///< depth of the minimum below the grid's ridges 10 degrees either side
};

/// Turn sweep for a reference with an axis of revolution (two equal principal moments): ICP
/// stops wherever it starts on such a surface, since turning about the axis barely changes a
/// point-to-point score (the bishop's moved copies were registered 43-72 degrees off). Here
/// `points` (suspect units, at most a few thousand) are mapped by `pose`, turned about the
/// axis through `centre` in 2.5-degree steps over the full turn and scored by their mean
/// distance to the reference `surface`, each capped at `cap`. The `max_poses` most prominent
/// local minima are refined by golden-section search to ~0.01 degree and returned, most
/// prominent first. Deterministic.
std::vector<TurnedPose> sweep_turns(const Positions& points, const Similarity& pose,
                                    const Eigen::Vector3d& centre, const Eigen::Vector3d& axis,
                                    const TriangleIndex& surface, double cap,
                                    std::size_t max_poses);

/// Step 2 for a reference whose area samples `fixed` have an axis of revolution (axial
/// moments; otherwise `icp_poses` come back unchanged): the turn sweep (sweep_turns, 500 of
/// `moving`) from the first ICP pose, and from the first pose with the axis reversed if any,
/// each first refined by point-to-plane ICP onto `fixed` (rotation and translation); the 16 most
/// prominent minima of each sweep are refined the same way and scored again. Returns the
/// distinct refined poses scoring within 10 % of the best, best first, at most 8 — ICP's own
/// first pose leads while it scores within that too — then every other distinct ICP pose (a
/// judge may prefer one: the refinement can fit a wrong turn better than the right one, since
/// it absorbs part of the mark's low frequencies). On a surface with an n-fold
/// near-symmetry (the rook's 8 crenels) those are its turns, which no distance tells apart: the
/// surface fit's judge decides (SyncOptions::judge). `surface` is the reference's level-2
/// surface, `side` its bounding-box side (distances are capped at 2 % of it). `minima` and
/// `points`: the most prominent minima of each sweep refined and the suspect samples swept (0:
/// the defaults, 16 and 500; fewer for a quick look).
std::vector<Similarity> axial_poses(const Positions& moving,
                                    const std::vector<Similarity>& icp_poses,
                                    const Positions& fixed, const TriangleIndex& surface,
                                    double side, std::size_t minima = 0, Eigen::Index points = 0);

}  // namespace cagemark
