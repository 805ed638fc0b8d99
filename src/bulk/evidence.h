#pragma once
/// \file evidence.h
/// Pictures of where a detected suspect differs from its reference, for the HTML report: a
/// distance heat map rendered to SVG by our own orthographic painter, and a binary glTF copy of
/// the same surface with the distance as vertex colours (COLOR_0) for any glTF viewer.
///
/// The surface shown is the suspect's cage as verification fitted it onto the reference (its
/// vertices matched to the reference's and its pose removed), subdivided like the reference;
/// each of its vertices is coloured by its distance to the reference's subdivided surface at the
/// same level (CGAL closest points), as a fraction of the reference's bounding-box side. The
/// mark itself is such a displacement (α = 0.005 by default), so the map shows the mark plus
/// whatever the suspect went through.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "mesh/cage.h"

namespace cagemark {

/// A triangle surface with one value per vertex.
struct DistanceField {
  Positions positions;  ///< #V by 3 (reference frame)
  std::vector<std::array<std::uint32_t, 3>> triangles;
  std::vector<double> distance;  ///< #V, fraction of the bbox side
  int level = 0;                 ///< subdivision level shown
  double max = 0, mean = 0, p95 = 0;
};

/// Distances of the fitted suspect cage's subdivided surface to the reference's. `fitted` is
/// #V(reference) by 3. The level is the highest (≤ 2) that keeps the surface under
/// `max_triangles`. InputError when `fitted` does not match the reference.
DistanceField distance_field(const Cage& reference, const Positions& fitted,
                             std::size_t max_triangles = 40000);

/// Colour of a value in [0, 1] on a perceptually uniform blue–green–yellow map (viridis-like),
/// as sRGB bytes.
std::array<std::uint8_t, 3> heat_colour(double t);

/// SVG 1.1 picture of the field: triangles projected orthographically (a three-quarter view of
/// the principal axes), painted back to front, coloured by distance / scale (scale = the 95th
/// percentile, so one far vertex does not wash out the rest), with a colour bar and `title`.
std::string heatmap_svg(const DistanceField& field, const std::string& title);

/// glTF 2.0 binary (GLB) of the field: one triangle mesh with POSITION, COLOR_0 (linear RGB of
/// heat_colour) and _DISTANCE (the raw values, an application-specific attribute).
std::string heatmap_glb(const DistanceField& field, const std::string& name);

}  // namespace cagemark
