#pragma once
/// \file inspect.h
/// `cagemark inspect`: what an asset holds and what each of its cages can carry.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "mesh/cage.h"
#include "mesh/manifold_split.h"
#include "mesh/mesh.h"

namespace cagemark {

/// One cage, as embed would see it (the scheme resolved as embed resolves it).
struct CageInspection {
  std::string name, label;
  nlohmann::json where;  ///< format-specific location (as in records)
  std::string topology;  ///< describe(): "289 vertices, 288 faces (288 quads)"
  std::size_t vertices = 0, faces = 0, edges = 0, components = 0;
  std::size_t triangles = 0, quads = 0, ngons = 0;
  Scheme scheme = Scheme::CatmullClark;
  bool scheme_given = false;  ///< false: chosen by embed's rule (all triangles -> Loop)
  BoundaryInterpolation boundary = BoundaryInterpolation::EdgeAndCorner;
  std::size_t creases = 0, corners = 0, holes = 0;
  BoundingBox bbox;
  std::vector<double> eigenvalues;  ///< the lowest (up to 16) non-null eigenvalues of L
  std::vector<double> amplitudes;   ///< their amplitudes (paper Eq. 6), normalised cage
  std::size_t coefficients = 0;     ///< non-null coefficients per axis (the capacity)
  std::size_t max_bits_rate_1_2 = 0, max_bits_rate_1_3 = 0;
  std::size_t vertices_needed_32_bits_rate_1_2 = 0, vertices_needed_32_bits_rate_1_3 = 0;
  /// The symmetry group at the default strength's tolerance (symmetry/group.h group_json) and
  /// what `embed --layout auto` would do with a 32-bit mark: layout, carriers, note.
  nlohmann::json symmetry;
  std::string symmetry_text;  ///< one line for people
  /// A non-manifold cage: what its manifold split (mesh/manifold_split.h, the cage embed marks)
  /// cuts and copies: {problem, non_manifold_edges, split_vertices, bow_tie_vertices,
  /// added_vertices, text}. Null for a 2-manifold. Capacity, spectrum and symmetry are the
  /// split's.
  nlohmann::json non_manifold;
  nlohmann::json to_json() const;
};

struct AssetInspection {
  std::string path, format;
  std::vector<CageInspection> cages;
  /// The reader's notes (Asset::notes): e.g. USD meshes not marked and why, layers followed.
  std::vector<std::string> notes;
  /// {"path", "format", "cages": [...], "notes": [...]} (schema in docs/schemas.md).
  nlohmann::json to_json() const;
};

/// Reads the asset at `path` and describes every cage (a spectrum of up to 16 eigenpairs each).
AssetInspection inspect_file(const std::string& path);

/// What the manifold split of a non-manifold cage did (edges cut, vertices split, bow-ties,
/// copies added), as embed's report and inspect give it.
nlohmann::json manifold_split_json(const ManifoldSplit& s);

}  // namespace cagemark
